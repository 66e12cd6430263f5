#pragma once
/// \file geometric_diffusion.h
/// Anisotropic geometric diffusion (Bajaj, Wu and Xu 2003; the paper's eq. 1): smoothing
/// along the level sets of the image, weighted by their principal curvatures, and
/// (by default) none across them, so that noise is removed while boundaries stay put.
#include <openvdb/openvdb.h>

namespace myomesh {

struct GeometricDiffusionOptions {
    int iterations = 10;  ///< explicit time steps (>= 1)
    double dt = 0.1;      ///< time step in voxel units, 0 < dt <= 1/6 (the explicit stability bound)
    /// Curvature scale in 1/voxel (> 0): g(k) = 1/(1 + k^2/lambda^2), so a level set bent
    /// with radius 1/lambda voxels diffuses at half the rate of a flat one along that
    /// direction. Default 2: only sub-voxel bends (corners, single-voxel spikes of the
    /// smoothed image) are held back, a bend of radius 1 voxel still diffuses at 80 %.
    /// Smaller values keep more fine detail and remove less noise: on the SNR-5 test
    /// sphere, 10 steps of 0.1 raise the PSNR by 4.5 dB at lambda 2, 3.3 dB at 1, 2.2 dB
    /// at 0.5.
    double lambda = 2.0;
    /// g_n, the diffusion coefficient along the normal, in [0, 1]. 0 (the default): no
    /// diffusion across the level sets, so edges are not blurred.
    double normalWeight = 0.0;
};

template <typename GridT>
struct GeometricDiffusionResult {
    typename GridT::Ptr grid;   ///< the diffused volume
    int iterations = 0;
    double dt = 0.0, lambda = 0.0, normalWeight = 0.0;
    double epsilon = 0.0;       ///< gradient regulariser used: 1e-3 x (max - min) of the input
};

/// Anisotropic geometric diffusion of the active voxels of \p input:
///   d_t phi = |grad phi| div( D grad phi / |grad phi| ),
///   D = g(k1) e1 e1^T + g(k2) e2 e2^T + g_n n n^T,  g(s) = 1/(1 + s^2/lambda^2),
/// where n is the normal and k1, k2, e1, e2 the principal curvatures and directions of
/// the level set through each voxel, the eigen-pairs of P H P / |grad phi| on the tangent
/// plane (H the Hessian, P = I - n n^T).
///
/// How it is computed (in index space: voxel units, whatever the voxel size):
/// - D comes from a lightly smoothed copy S of phi (one pass of the cubic B-spline value
///   stencil (1,4,1)/6 along each axis); with D from phi itself the flux would be exactly
///   g_n n and the scheme would collapse to mean-curvature flow. Derivatives of S and the
///   gradient magnitude of phi use the cubic B-spline stencils: value (1,4,1)/6, first
///   derivative (-1,0,1)/2, second (1,-2,1), as 27-point tensor products.
/// - The divergence is in conservative form: fluxes D_f g_f / sqrt(|g_f|^2 + eps^2) on the
///   half-voxel faces (D_f the mean of D at the two voxels, g_f the face gradient: the
///   difference across the face, central differences averaged over the two voxels along
///   the face), summed per voxel and multiplied by the B-spline |grad phi| there. A constant
///   volume has zero fluxes and stays exactly constant. eps = 1e-3 x the input's range, so
///   the scheme is equivariant under I -> a I + b and flat regions give no NaN. Where
///   |grad S| < eps (no level set to follow) D = I.
/// - Explicit steps, with the result of reading one grid and writing another (in place,
///   slab by slab, with the new values of the last slab held back), parallel over blocks:
///   dense groups of 1 x 2 x 4 leaves from one padded copy of their neighbourhood
///   (14 x 22 x 38), other leaves from one of (8+6)^3 each, with the same values either
///   way; the per-voxel tensor, flux and update loops run on 4 SSE lanes where the
///   compiler targets SSE2 (the same IEEE operations as the scalar fallback).
/// - The active set is fixed. A face to an inactive voxel carries no flux (zero-flux
///   boundary); in the stencils an inactive voxel takes the nearest active value along
///   z, then y, then x (clamp-to-edge replication at the border of a box).
/// - With \p mask, voxels outside it (not active in the mask) keep their values and act
///   as fixed neighbours.
///
/// A constant volume is returned unchanged. Errors (myomesh::Error): "--iterations"
/// (must be at least 1), "--dt" (must be in (0, 1/6]), "--lambda" (must be > 0),
/// "--normal-weight" (must be in [0, 1]), "(input)" (no active voxels).
/// Progress: one step per iteration (myomesh::Progress).
template <typename GridT>
GeometricDiffusionResult<GridT> geometricDiffusion(const GridT& input, const GeometricDiffusionOptions& options = {},
                                                   const openvdb::BoolGrid* mask = nullptr);

extern template GeometricDiffusionResult<openvdb::FloatGrid> geometricDiffusion<openvdb::FloatGrid>(
    const openvdb::FloatGrid&, const GeometricDiffusionOptions&, const openvdb::BoolGrid*);

namespace geometric_diffusion_detail {
/// geometricDiffusion with the grouping of dense leaves into one block switchable (for
/// tests: it must not change any value); \p groupBlocks (if given) receives the number of
/// groups stepped as one block in each iteration.
GeometricDiffusionResult<openvdb::FloatGrid> geometricDiffusion(const openvdb::FloatGrid& input,
                                                               const GeometricDiffusionOptions& options,
                                                               const openvdb::BoolGrid* mask, bool groups,
                                                               std::size_t* groupBlocks = nullptr);
} // namespace geometric_diffusion_detail

} // namespace myomesh
