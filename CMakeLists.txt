cmake_minimum_required(VERSION 3.18)
project(myomesh VERSION 0.1.0 DESCRIPTION "From 3D microscopy of heart muscle cells to measurements and meshes" LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
# Deprecation warnings stay on: the deprecated OpenVDB calls still made are bracketed where
# they are (OPENVDB_NO_DEPRECATION_WARNING_BEGIN/END).
add_compile_options(-Wall -Wextra)

# Fuzzing build (tests/fuzz/README.md): clang, everything under AddressSanitizer and
# UndefinedBehaviorSanitizer with libFuzzer's coverage instrumentation; adds the fuzz_*
# targets. Off by default: the normal build is unchanged.
option(MYOMESH_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; ASan + UBSan)" OFF)
if(MYOMESH_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "MYOMESH_FUZZ needs clang (libFuzzer): CC=clang-14 CXX=clang++-14 cmake -DMYOMESH_FUZZ=ON ...")
  endif()
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fsanitize=fuzzer-no-link -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# OpenVDB ships a find module, not a package config: Debian's libopenvdb-dev puts it in the
# multiarch folder (lib/<arch>/cmake/OpenVDB), a source build in lib/cmake/OpenVDB.
# cmake/myomeshConfig.cmake.in looks for it the same way.
find_path(MYOMESH_OPENVDB_MODULE_DIR FindOpenVDB.cmake
  PATHS ${CMAKE_PREFIX_PATH} ${CMAKE_SYSTEM_PREFIX_PATH}
  PATH_SUFFIXES lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenVDB lib/cmake/OpenVDB lib64/cmake/OpenVDB
  NO_DEFAULT_PATH
  DOC "Folder of OpenVDB's FindOpenVDB.cmake")
if(MYOMESH_OPENVDB_MODULE_DIR)
  list(APPEND CMAKE_MODULE_PATH ${MYOMESH_OPENVDB_MODULE_DIR})
endif()
find_package(OpenVDB REQUIRED COMPONENTS openvdb)
find_package(TBB REQUIRED)
find_package(OpenMesh REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(TIFF REQUIRED)
find_package(PNG REQUIRED)
find_path(TETGEN_INCLUDE_DIR tetgen.h REQUIRED)
find_library(TETGEN_LIBRARY tet REQUIRED)
# TetGen has no CMake package: a target of our own, linked by the tetmesh stage only.
add_library(TetGen::tet UNKNOWN IMPORTED)
set_target_properties(TetGen::tet PROPERTIES IMPORTED_LOCATION "${TETGEN_LIBRARY}"
  INTERFACE_INCLUDE_DIRECTORIES "${TETGEN_INCLUDE_DIR}")

include(GNUInstallDirs) # before lib/: its install include folder is CMAKE_INSTALL_INCLUDEDIR
configure_file(lib/core/version.h.in ${CMAKE_BINARY_DIR}/generated/myomesh/version.h @ONLY)

add_subdirectory(lib)
add_subdirectory(tools)
include(cmake/install.cmake)
if(MYOMESH_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

include(CTest)
if(BUILD_TESTING)
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
