add_executable(myomesh
  myomesh/main.cc
  myomesh/command_info.cc
  myomesh/command_convert.cc
  myomesh/command_phantom.cc
  myomesh/command_preprocess.cc
  myomesh/command_isovalue.cc
  myomesh/command_segment.cc
  myomesh/command_skeleton.cc
  myomesh/command_compare_network.cc
  myomesh/command_model.cc
  myomesh/command_mesh.cc
  myomesh/command_tetmesh.cc
  myomesh/command_run.cc
  myomesh/cli_common.cc)
target_link_libraries(myomesh PRIVATE myomesh_pipeline myomesh_tetmesh myomesh_improve myomesh_surface myomesh_mesh myomesh_skeleton myomesh_segment myomesh_model myomesh_preprocess myomesh_phantom myomesh_io CLI11::CLI11)

add_executable(bench_read_mrc bench/bench_read_mrc.cc)
target_link_libraries(bench_read_mrc PRIVATE myomesh_io)

add_executable(bench_preprocess bench/bench_preprocess.cc bench/bench_common.cc)
target_link_libraries(bench_preprocess PRIVATE myomesh_preprocess myomesh_core)

add_executable(bench_segment bench/bench_segment.cc bench/bench_common.cc)
target_link_libraries(bench_segment PRIVATE myomesh_segment myomesh_preprocess myomesh_phantom myomesh_io)

add_executable(bench_improve bench/bench_improve.cc)
target_link_libraries(bench_improve PRIVATE myomesh_improve myomesh_mesh)

add_executable(bench_departure bench/bench_departure.cc bench/bench_common.cc)
target_link_libraries(bench_departure PRIVATE myomesh_mesh)

add_executable(bench_mesh bench/bench_mesh.cc bench/bench_common.cc)
target_link_libraries(bench_mesh PRIVATE myomesh_improve myomesh_surface myomesh_mesh myomesh_model myomesh_phantom myomesh_io)
