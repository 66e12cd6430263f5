add_executable(myomesh
  myomesh/main.cc
  myomesh/command_info.cc
  myomesh/command_convert.cc
  myomesh/command_phantom.cc
  myomesh/cli_common.cc)
target_link_libraries(myomesh PRIVATE myomesh_phantom myomesh_io CLI11::CLI11)

add_executable(bench_read_mrc bench/bench_read_mrc.cc)
target_link_libraries(bench_read_mrc PRIVATE myomesh_io)
