#pragma once
/// \file read_mask.h
/// Reads a binary mask from any volume format: a bool VDB grid (active true voxels), a
/// label volume (Int32 grid, or integer TIFF/MRC samples) or a 0/non-zero volume.
/// Foreground: value == label when \p label >= 0, else every non-zero voxel of a volume
/// with at most two distinct values. The result is a BoolGrid whose active voxels are the
/// foreground (value true), with the file's transform and metadata.
///
/// Errors (myomesh::Error naming the file): no foreground voxel; every voxel foreground;
/// a label volume with several labels and no \p label; a grey-level image (many distinct
/// values); a \p label that no voxel has.
#include <openvdb/openvdb.h>

#include <optional>
#include <string>

namespace myomesh {

openvdb::BoolGrid::Ptr readMask(const std::string& path, int label = -1,
                                const std::optional<openvdb::Vec3d>& voxelSizeNm = std::nullopt);

/// The same checks and conversion for a grid already in memory (\p subject names it in errors).
openvdb::BoolGrid::Ptr maskFromVolume(const openvdb::GridBase& grid, const std::string& subject, int label = -1);

} // namespace myomesh
