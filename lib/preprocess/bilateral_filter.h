#pragma once
/// \file bilateral_filter.h
/// The bilateral filter (Tomasi and Manduchi 1998; Jiang et al. 2003 for EM maps):
/// edge-preserving smoothing by a weighted mean of the neighbours, the weight falling
/// with distance in space and with the difference in intensity.
#include <openvdb/openvdb.h>

namespace myomesh {

enum class RangeKernel {
    Gaussian,   ///< k(d) = exp(-d^2 / (2 sigma_r^2))
    Lorentzian, ///< k(d) = 1 / (1 + d^2 / sigma_r^2)
};

struct BilateralOptions {
    /// Spatial sigma in voxels of the smallest voxel size (> 0). With anisotropic voxels
    /// the offset along each axis is measured in units of the smallest voxel size:
    /// |p - q|^2 = sum_a (d_a * voxel_a / min voxel)^2, so the kernel is isotropic in nm.
    double sigmaSpace = 1.0;
    /// Window radius in voxels along every axis (>= 1): a (2r+1)^3 window.
    int radius = 2;
    /// Range sigma in intensity units; <= 0 means automatic: rangeFactor times the noise
    /// standard deviation from estimateNoise().
    double sigmaRange = 0.0;
    /// The automatic range sigma in units of the estimated noise sigma (> 0). 2 by default:
    /// two noisy samples of the same region differ by sqrt(2) noise sigmas on average and
    /// keep a weight of about 0.8, while a step of 5 noise sigmas or more is mostly ignored.
    double rangeFactor = 2.0;
    RangeKernel rangeKernel = RangeKernel::Gaussian;
};

template <typename GridT>
struct BilateralResult {
    typename GridT::Ptr grid;          ///< the filtered volume
    double sigmaSpace = 0.0;           ///< spatial sigma used (voxels of the smallest size)
    openvdb::Vec3d axisScale{1.0};     ///< voxel size per axis / smallest voxel size
    int radius = 0;                    ///< window radius used
    double sigmaRange = 0.0;           ///< range sigma used (intensity units)
    bool sigmaRangeAutomatic = false;  ///< true when sigmaRange came from the noise estimate
    double noiseSigma = -1.0;          ///< the noise estimate (when automatic), else -1
    RangeKernel rangeKernel = RangeKernel::Gaussian;
};

/// Bilateral filter of the active voxels of \p input:
///   out(p) = sum_q w(p,q) I(q) / sum_q w(p,q),
///   w(p,q) = exp(-|p - q|^2 / (2 sigma_s^2)) * k(I(p) - I(q)),
/// over the active voxels q of the (2r+1)^3 window around p (inactive neighbours are
/// skipped and the weights renormalised). Reads the unfiltered input only (never in
/// place). With \p mask, voxels outside it (not active in the mask) are copied unchanged;
/// they still serve as neighbours. The output has the input's transform, metadata and
/// active voxels.
///
/// Speed: the spatial kernel is computed once; each leaf gathers its (8+2r)^3
/// neighbourhood into a dense block and filters rows of 8 voxels on 4 SSE lanes. The
/// Gaussian range kernel exp(-t/2), t = d^2/sigma_r^2, is a polynomial exp2 (relative
/// error < 3e-6, no std::exp and no table gather in the inner loop) and 0 beyond t = 32
/// (where it is below 1e-7); the Lorentzian is computed exactly.
///
/// No-ops (documented): a constant volume is returned unchanged; so is a volume whose
/// automatic range sigma is 0 (no measurable noise), the exact limit of the filter as
/// sigma_r -> 0.
/// Errors (myomesh::Error): "--sigma-space" (must be > 0), "--radius" (1..16),
/// "--sigma-range" (not a number), "--range-factor" (must be > 0), "(input)" (no active voxels).
template <typename GridT>
BilateralResult<GridT> bilateralFilter(const GridT& input, const BilateralOptions& options = {},
                                       const openvdb::BoolGrid* mask = nullptr);

extern template BilateralResult<openvdb::FloatGrid> bilateralFilter<openvdb::FloatGrid>(
    const openvdb::FloatGrid&, const BilateralOptions&, const openvdb::BoolGrid*);

} // namespace myomesh
