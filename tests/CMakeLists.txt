# Each test_*.cc is one GoogleTest program run through CTest.
# MYOMESH_SHARED_DATA points at ../shared/data; tests that need it skip when it is absent.
set(MYOMESH_SHARED_DATA "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Real test data (../shared/data)")
file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cc)
list(FILTER test_sources EXCLUDE REGEX "test_support.cc$")
include(GoogleTest)
foreach(src ${test_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src} test_support.cc)
  target_link_libraries(${name} PRIVATE myomesh_model myomesh_skeleton myomesh_segment myomesh_preprocess myomesh_phantom myomesh_io GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    MYOMESH_SHARED_DATA="${MYOMESH_SHARED_DATA}"
    MYOMESH_BINARY="$<TARGET_FILE:myomesh>")
  add_dependencies(${name} myomesh)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()
