# One static library per pipeline stage; each folder is one stage.
add_library(myomesh_core STATIC
  core/error.cc
  core/provenance.cc
  core/atomic_output.cc
  core/progress.cc
  core/volume.cc
  core/volume_statistics.cc
  core/gaussian_blur.cc
  core/warnings.cc)
# Installed: include/myomesh holds the stage folders and myomesh/version.h (cmake/install.cmake).
target_include_directories(myomesh_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}> $<BUILD_INTERFACE:${CMAKE_BINARY_DIR}/generated>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/myomesh> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(myomesh_core PUBLIC cxx_std_17)
target_link_libraries(myomesh_core PUBLIC OpenVDB::openvdb TBB::tbb nlohmann_json::nlohmann_json)

add_library(myomesh_io STATIC
  io/sample_type.cc
  io/grid_stream_builder.cc
  io/mrc.cc
  io/tiff.cc
  io/raw.cc
  io/check_vdb_layout.cc
  io/length_unit.cc
  io/vdb.cc
  io/volume_file.cc)
target_link_libraries(myomesh_io PUBLIC myomesh_core PRIVATE TIFF::TIFF)

add_library(myomesh_phantom STATIC
  phantom/em_phantom.cc
  phantom/lm_phantom.cc
  phantom/write_phantom.cc
  phantom/narrow_band_level_set.cc
  phantom/narrow_band_level_set.h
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
  segment/segment_em_dyad.cc
  segment/blur_model_fit.cc
  segment/segmentation_warnings.cc)
target_link_libraries(myomesh_segment PUBLIC myomesh_core)

add_library(myomesh_skeleton STATIC
  skeleton/simple_point.cc
  skeleton/betti_numbers.cc
  skeleton/thin.cc
  skeleton/skeleton_graph.cc
  skeleton/skeleton_statistics.cc
  skeleton/network_warnings.cc
  skeleton/compare_network.cc
  skeleton/read_mask.cc)
target_link_libraries(myomesh_skeleton PUBLIC myomesh_io)

add_library(myomesh_model STATIC
  model/isovalue.cc
  model/pqr.cc
  model/pack.cc
  model/rasterize_density.cc)
target_link_libraries(myomesh_model PUBLIC myomesh_skeleton myomesh_io)

# Surface meshes: the indexed triangle mesh, its files, its topology and its quality report.
add_library(myomesh_mesh STATIC
  mesh/triangle_mesh.cc
  mesh/shape_meshes.cc
  mesh/mesh_file.cc
  mesh/triangle_intersection.cc
  mesh/triangle_bvh.cc
  mesh/mesh_topology.cc
  mesh/mesh_quality.cc
  mesh/orient_mesh.cc
  mesh/surface_topology_warnings.cc
  mesh/surface_departure.cc
  mesh/orient3d.cc)
target_link_libraries(myomesh_mesh PUBLIC myomesh_core OpenMeshCore)
# Shewchuk's error-free arithmetic needs each product and sum rounded on its own (no FMA).
set_source_files_properties(mesh/orient3d.cc PROPERTIES COMPILE_OPTIONS -ffp-contract=off)

# Isosurfaces of density grids and the repairs that make them closed and oriented.
add_library(myomesh_surface STATIC
  mesh/extract_surface.cc
  mesh/voxelize_mesh.cc
  mesh/fade_density_near_mesh.cc)
target_link_libraries(myomesh_surface PUBLIC myomesh_mesh)

# Feature-preserving quality improvement (GAMer-style smoothing, flips, coarsening, refinement).
add_library(myomesh_improve STATIC
  mesh/improve_mesh.cc
  mesh/improve_mesh_in_slabs.cc
  mesh/improve_warnings.cc)
target_link_libraries(myomesh_improve PUBLIC myomesh_mesh)

# Tetrahedral meshes: TetGen in a child process, tetrahedral mesh files.
add_library(myomesh_tetmesh STATIC
  tetmesh/tetrahedralize.cc
  tetmesh/tetrahedralize_in_slabs.cc
  tetmesh/tet_mesh_file.cc)
target_link_libraries(myomesh_tetmesh PUBLIC myomesh_mesh PRIVATE TetGen::tet)
target_compile_definitions(myomesh_tetmesh PRIVATE TETLIBRARY)

# Report figures: slices with the segmentation overlaid (PNG), renderings of surfaces (SVG).
add_library(myomesh_figures STATIC
  pipeline/figures.cc)
target_link_libraries(myomesh_figures PUBLIC myomesh_mesh myomesh_core PRIVATE PNG::PNG)

# End-to-end pipelines: configuration, presets, the run folder's manifest and report.
add_library(myomesh_pipeline STATIC
  pipeline/pipeline_config.cc
  pipeline/run_pipeline.cc
  pipeline/stage_process.cc
  pipeline/write_report.cc
  pipeline/report_figures.cc)
target_link_libraries(myomesh_pipeline PUBLIC myomesh_figures myomesh_skeleton myomesh_io myomesh_mesh myomesh_core)
