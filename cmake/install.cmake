# `cmake --install build --prefix DIR`: the stage libraries (static), their headers, the
# myomesh program and a CMake package, so that another project can
#   find_package(myomesh) and target_link_libraries(app PRIVATE myomesh::mesh)
# Headers keep their include paths (#include "mesh/improve_mesh.h", <myomesh/version.h>).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(MYOMESH_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/myomesh)

# Every library lib/CMakeLists.txt defines, so that a new stage is installed without an edit
# here; each is exported as myomesh::<stage> (myomesh_mesh: myomesh::mesh).
get_property(myomesh_lib_targets DIRECTORY ${PROJECT_SOURCE_DIR}/lib PROPERTY BUILDSYSTEM_TARGETS)
foreach(target ${myomesh_lib_targets})
  get_target_property(type ${target} TYPE)
  if(type MATCHES "_LIBRARY$")
    string(REGEX REPLACE "^myomesh_" "" stage ${target})
    set_target_properties(${target} PROPERTIES EXPORT_NAME ${stage})
    list(APPEND myomesh_installed_libs ${target})
  endif()
endforeach()

install(TARGETS ${myomesh_installed_libs} myomesh EXPORT myomeshTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# include/myomesh/<stage>/*.h and include/myomesh/version.h: the first folder gives
# "mesh/...", the second <myomesh/version.h>.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/lib/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/myomesh
  FILES_MATCHING PATTERN "*.h")
install(FILES ${CMAKE_BINARY_DIR}/generated/myomesh/version.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/myomesh)

install(EXPORT myomeshTargets NAMESPACE myomesh:: DESTINATION ${MYOMESH_INSTALL_CMAKEDIR})
configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/myomeshConfig.cmake.in
  ${CMAKE_BINARY_DIR}/myomeshConfig.cmake INSTALL_DESTINATION ${MYOMESH_INSTALL_CMAKEDIR})
# 0.x: a minor version may break the API.
write_basic_package_version_file(${CMAKE_BINARY_DIR}/myomeshConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/myomeshConfig.cmake ${CMAKE_BINARY_DIR}/myomeshConfigVersion.cmake
  DESTINATION ${MYOMESH_INSTALL_CMAKEDIR})
