# A project outside myomesh that uses its installed package (tests/consumer/check_install.cmake
# installs myomesh into a temporary prefix and builds this against it).
cmake_minimum_required(VERSION 3.18)
project(myomesh_consumer LANGUAGES CXX)

find_package(myomesh 0.1 REQUIRED)
# Every stage is exported, and the program.
foreach(target core io phantom preprocess segment skeleton model mesh surface improve tetmesh figures pipeline myomesh)
  if(NOT TARGET myomesh::${target})
    message(FATAL_ERROR "myomesh::${target} is not exported")
  endif()
endforeach()

add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE myomesh::mesh)
