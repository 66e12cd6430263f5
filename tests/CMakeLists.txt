# Each test_*.cc is one GoogleTest program run through CTest.
# MYOMESH_SHARED_DATA points at ../shared/data; tests that need it skip when it is absent.
set(MYOMESH_SHARED_DATA "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Real test data (../shared/data)")
file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cc)
list(FILTER test_sources EXCLUDE REGEX "test_support.cc$")
include(GoogleTest)
foreach(src ${test_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src} test_support.cc)
  # Mesh tests link only the mesh libraries, so they build without the volume stages.
  if(name MATCHES "^test_(mesh_|improve_mesh|surface_departure)")
    set(libs myomesh_improve myomesh_mesh)
  elseif(name MATCHES "^test_figures")
    set(libs myomesh_figures myomesh_io myomesh_mesh PNG::PNG)
  elseif(name MATCHES "^test_model_mesh")
    set(libs myomesh_surface myomesh_mesh myomesh_model)
  elseif(name MATCHES "^test_tetmesh")
    set(libs myomesh_tetmesh myomesh_mesh)
  elseif(name MATCHES "^test_pipeline")
    set(libs myomesh_pipeline)
  else()
    set(libs myomesh_tetmesh myomesh_improve myomesh_surface myomesh_mesh myomesh_model myomesh_skeleton
        myomesh_segment myomesh_preprocess myomesh_phantom myomesh_io)
  endif()
  target_link_libraries(${name} PRIVATE ${libs} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    MYOMESH_SHARED_DATA="${MYOMESH_SHARED_DATA}"
    MYOMESH_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    MYOMESH_BINARY="$<TARGET_FILE:myomesh>")
  # Only the CLI tests need the program, so library tests build without it.
  if(name MATCHES "^test_cli")
    add_dependencies(${name} myomesh)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()

# The installed package: `cmake --install` into a scratch prefix, then tests/consumer
# configured, built and run against it (3 s; needs the libraries and the program built).
# Not in the fuzz build, whose sanitizer flags the consumer would not have.
if(NOT MYOMESH_FUZZ)
  add_test(NAME Install.Consumer COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${CMAKE_BINARY_DIR} -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_consumer -DGENERATOR=${CMAKE_GENERATOR}
    -DCXX_COMPILER=${CMAKE_CXX_COMPILER} -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/check_install.cmake)
  set_tests_properties(Install.Consumer PROPERTIES TIMEOUT 300)
endif()
