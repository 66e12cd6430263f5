# ctest Install.Consumer: `cmake --install` of the build into a temporary prefix, then
# configure, build and run tests/consumer against it, and the installed program.
# -D BUILD_DIR, SOURCE_DIR, WORK_DIR, GENERATOR, CXX_COMPILER, BUILD_TYPE.
file(REMOVE_RECURSE ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)

function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc}):\n${out}\n${err}")
  endif()
  set(output "${out}" PARENT_SCOPE)
endfunction()

run("install" ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})
# Only the prefix: the consumer must not see the source or build tree.
run("configure the consumer" ${CMAKE_COMMAND} -S ${SOURCE_DIR}/tests/consumer -B ${WORK_DIR}/build -G ${GENERATOR}
    -DCMAKE_CXX_COMPILER=${CXX_COMPILER} -DCMAKE_BUILD_TYPE=${BUILD_TYPE} -DCMAKE_PREFIX_PATH=${prefix})
run("build the consumer" ${CMAKE_COMMAND} --build ${WORK_DIR}/build)
run("run the consumer" ${WORK_DIR}/build/consumer)
message(STATUS "consumer: ${output}")
if(NOT output MATCHES "^myomesh [0-9.]+: 1280 triangles, genus 0, 0 self-intersections, area [0-9.]+ nm\\^2")
  message(FATAL_ERROR "unexpected consumer output: ${output}")
endif()
run("run the installed program" ${prefix}/bin/myomesh --version)
message(STATUS "installed program: ${output}")
file(REMOVE_RECURSE ${WORK_DIR})
