# One static library per pipeline stage; each folder is one stage.
add_library(myomesh_core STATIC
  core/error.cc
  core/provenance.cc
  core/atomic_output.cc
  core/progress.cc
  core/volume.cc
  core/volume_statistics.cc)
target_include_directories(myomesh_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(myomesh_core PUBLIC OpenVDB::openvdb TBB::tbb nlohmann_json::nlohmann_json)

add_library(myomesh_io STATIC
  io/sample_type.cc
  io/grid_stream_builder.cc
  io/mrc.cc
  io/tiff.cc
  io/raw.cc
  io/vdb.cc
  io/volume_file.cc)
target_link_libraries(myomesh_io PUBLIC myomesh_core PRIVATE TIFF::TIFF)

add_library(myomesh_phantom STATIC
  phantom/em_phantom.cc
  phantom/lm_phantom.cc
  phantom/write_phantom.cc
  phantom/phantom_common.h
  phantom/em_geometry.h)
target_link_libraries(myomesh_phantom PUBLIC myomesh_io)

add_library(myomesh_preprocess STATIC
  preprocess/estimate_noise.cc
  preprocess/bilateral_filter.cc
  preprocess/geometric_diffusion.cc
  preprocess/local_contrast_enhancement.cc)
target_link_libraries(myomesh_preprocess PUBLIC myomesh_core)

add_library(myomesh_segment STATIC
  segment/seeds.cc
  segment/multi_seeded_fast_marching.cc
  segment/segment_em_dyad.cc)
target_link_libraries(myomesh_segment PUBLIC myomesh_core)

add_library(myomesh_skeleton STATIC
  skeleton/simple_point.cc
  skeleton/betti_numbers.cc
  skeleton/thin.cc
  skeleton/skeleton_graph.cc
  skeleton/skeleton_statistics.cc
  skeleton/read_mask.cc)
target_link_libraries(myomesh_skeleton PUBLIC myomesh_io)

add_library(myomesh_model STATIC
  model/isovalue.cc)
target_link_libraries(myomesh_model PUBLIC myomesh_core)
