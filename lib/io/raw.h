#pragma once
/// \file raw.h
/// Raw volumes: samples only, x fastest, then y, then z. The layout (dims, sample type,
/// byte order, header bytes) comes from ReadOptions::raw or, when that is absent, from a
/// sidecar `FILE.json` as written by writeRaw (dims, dtype, endian, voxel_size_nm,
/// origin_nm, provenance).
#include "io/volume_file.h"

namespace myomesh {

VolumePtr readRaw(const std::string& path, const ReadOptions& options = {});
/// Writes the samples (little-endian) and the `.json` sidecar, both atomically.
void writeRaw(const openvdb::GridBase& grid, const std::string& path, const WriteOptions& options = {});

} // namespace myomesh
