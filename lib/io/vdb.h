#pragma once
/// \file vdb.h
/// OpenVDB files. Reads float, double, int32, int64, bool and mask grids (double and
/// int64 are narrowed to float and int32; mask grids become bool). Writes one grid with
/// its grid class (fog volume or level set), its name (`density`, `labels`, `mask` by
/// default, as Blender and Houdini expect), the transform in nm and provenance metadata,
/// all visible with `vdb_print -m`.
#include "io/volume_file.h"

#include <vector>

namespace myomesh {

VolumePtr readVdb(const std::string& path, const ReadOptions& options = {});
/// Reads every grid of a file, converted as readVdb does.
std::vector<VolumePtr> readVdbGrids(const std::string& path);
void writeVdb(const openvdb::GridBase& grid, const std::string& path, const WriteOptions& options = {});
/// Writes several grids into one file (each keeps its own name and class).
void writeVdbGrids(const std::vector<VolumeConstPtr>& grids, const std::string& path, const WriteOptions& options = {});

} // namespace myomesh
