#pragma once
/// \file fade_density_near_mesh.h
/// Keeps an isosurface clear of a closed surface: the density fades to zero inside the
/// surface and within a margin outside it. Two objects modelled separately (the T-tubule and
/// the jSR blobs) overlap where their segmentations touch, and TetGen needs their surfaces
/// apart. With d the signed distance to the mesh (negative inside, from OpenVDB's
/// meshToSignedDistanceField on the density's own voxels) the weight is 0 for d <= inner,
/// 1 for d >= outer and linear between; the faded density's isosurface then keeps at least
/// inner (less a voxel's interpolation) from the surface. Objects farther apart than outer
/// (the paper's 12 nm cleft at 3.5 nm voxels with the default margins) are unchanged.
#include "mesh/triangle_mesh.h"

#include <openvdb/openvdb.h>

#include <cstdint>
#include <string>

namespace myomesh {

struct FadeNearMeshOptions {
    double innerVoxels = 1.5; ///< the density is 0 closer than this to the surface (or inside it)
    double outerVoxels = 2.5; ///< and unchanged beyond this
};

struct FadeNearMeshReport {
    std::uint64_t fadedVoxels = 0; ///< active voxels whose value was lowered
    std::uint64_t zeroedVoxels = 0; ///< of them, set to 0
};

/// Multiplies the active values of \p density by the weight above (distances in voxels of
/// \p density). Parallel over leaves, the same result for any thread count. Throws
/// Error(subject) for an empty mesh or margins that are not 0 <= inner < outer.
FadeNearMeshReport fadeDensityNearMesh(openvdb::FloatGrid& density, const TriangleMesh& mesh,
                                       const FadeNearMeshOptions& options = {}, const std::string& subject = "--outside");

} // namespace myomesh
