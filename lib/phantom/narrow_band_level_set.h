#pragma once
/// \file narrow_band_level_set.h
/// OpenVDB narrow-band level sets of the phantoms' structures, what `sdf.vdb` holds, made
/// from the analytic signed distances (private to the phantom library).
#include <openvdb/openvdb.h>

namespace myomesh::phantom_detail {

/// OpenVDB's default half-width (openvdb::LEVEL_SET_HALF_WIDTH), in voxels.
constexpr int kLevelSetHalfWidthVoxels = 3;

/// \brief The narrow band of a sampled signed distance, as an OpenVDB level set.
///
/// The voxels of \p field's index box whose |distance| is below the background (the
/// half-width in nm) stay active with their distance; every other voxel becomes inactive
/// at -background inside and +background outside (then pruned to tiles). The grid class is
/// level set; name, transform, index box and metadata are \p field's. The sign, and so the
/// inside, is \p field's at every voxel. The analytic distances are sampled, not
/// recomputed from a mesh: OpenVDB's levelSetRebuild moved the surface of the 2-voxel lm
/// tubes by up to 0.8 voxel (and flipped the sign of 1,146 voxels) where the analytic
/// distance is exact.
///
/// \param field signed distance (nm, negative inside) whose background is the half-width
///              in nm, a whole number (>= 1) of voxels (of the coarsest axis's: an
///              anisotropic grid is no OpenVDB level set in the strict sense, but its band
///              is as wide in nm along every axis)
/// \throws Error naming the grid if the background is not a positive whole number of voxels
///         or the index box is empty
openvdb::FloatGrid::Ptr narrowBandLevelSet(const openvdb::FloatGrid& field);

} // namespace myomesh::phantom_detail
