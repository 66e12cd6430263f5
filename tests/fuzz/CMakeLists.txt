# libFuzzer targets, one per reader (built with -DMYOMESH_FUZZ=ON; see README.md here).
# The flags for ASan, UBSan and coverage come from the top-level CMakeLists.txt; the
# targets add libFuzzer's main (-fsanitize=fuzzer). `make fuzz` builds them all.

# The PQR, seed-file and configuration readers live in libraries whose other files
# (packing, fast marching, the run loop and report) the readers do not use; compiling just
# the reader's file keeps the sanitized build short.
add_library(myomesh_fuzz_readers STATIC
  ${PROJECT_SOURCE_DIR}/lib/model/pqr.cc
  ${PROJECT_SOURCE_DIR}/lib/model/isovalue.cc
  ${PROJECT_SOURCE_DIR}/lib/segment/seeds.cc
  ${PROJECT_SOURCE_DIR}/lib/pipeline/pipeline_config.cc)
target_link_libraries(myomesh_fuzz_readers PUBLIC myomesh_core)

set(fuzz_volume_targets mrc tiff raw vdb)
set(fuzz_mesh_targets off obj ply stl vtk)
set(fuzz_other_targets pqr seeds_csv seeds_json pipeline_config)

add_custom_target(fuzz)
foreach(t ${fuzz_volume_targets} ${fuzz_mesh_targets} ${fuzz_other_targets})
  add_executable(fuzz_${t} fuzz_${t}.cc)
  target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  if(t IN_LIST fuzz_volume_targets)
    target_link_libraries(fuzz_${t} PRIVATE myomesh_io)
  elseif(t IN_LIST fuzz_mesh_targets)
    target_link_libraries(fuzz_${t} PRIVATE myomesh_mesh)
  else()
    target_link_libraries(fuzz_${t} PRIVATE myomesh_fuzz_readers)
  endif()
  add_dependencies(fuzz fuzz_${t})
endforeach()
