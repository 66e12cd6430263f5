#pragma once
/// \file local_contrast_enhancement.h
/// Localized contrast enhancement (Yu and Bajaj 2004): an adaptive one-dimensional
/// transfer function per voxel, from the local average, minimum and maximum, that maps the
/// narrow local intensity window to a broader one and pushes a voxel away from its local
/// mean (darker than the mean: darker; brighter: brighter).
#include <openvdb/openvdb.h>

namespace myomesh {

struct LocalContrastOptions {
    /// Propagation rate r in [0, 1] of the recursive local statistics; their reach is
    /// about 1/(1 - r) voxels (20 at the default 0.95). r = 0: the window is the voxel
    /// itself and the output equals the input.
    double rate = 0.95;
};

template <typename GridT>
struct LocalContrastResult {
    typename GridT::Ptr grid;          ///< the enhanced volume
    double rate = 0.0;                 ///< propagation rate used
    double inputMin = 0.0, inputMax = 0.0; ///< the active range mapped to [0, 255] and back
};

/// The transfer function of one voxel, on the [0, 255] scale: intensity I, local average
/// A, local minimum M and maximum X (M <= I, A <= X). With W = X - M,
/// W' = sqrt(W (510 - W)), x = W'(I - M)/W, mu = W'(A - M)/W, alpha = (mu - x)/(128 sqrt2 W'),
/// y solves alpha (x + y)(x + y - 2W') = sqrt2 (y - x); of its two roots the one that tends
/// to y = x as alpha -> 0, computed in the cancellation-free form
/// s = x + y = 4 sqrt2 x / (B + sqrt(B^2 - 8 sqrt2 alpha x)), B = 2 alpha W' + sqrt2.
/// y is clamped to [0, W'] and the result M + y to [0, 255]. W = 0 (a flat window): I.
double localContrastTransfer(double intensity, double average, double minimum, double maximum);

/// Localized contrast enhancement of the active voxels of \p input:
/// 1. rescale the active intensities to [0, 255] (their min -> 0, max -> 255);
/// 2. local average A: first-order recursive sweeps A_i <- (1-r) A_i + r A_{i-1} along x,
///    y and z, each forwards then backwards (lines in parallel);
/// 3. local minimum M and maximum X: the same recursion, applied only where it lowers M
///    (raises X), an exponentially decaying erosion/dilation envelope with M <= I <= X;
/// 4. the transfer function above per voxel; map back to the input range.
/// The recursion runs along the active voxels only: an inactive voxel (or a missing leaf)
/// ends a run and the next active voxel starts afresh. With \p mask, voxels outside it
/// (not active in the mask) are copied unchanged but still feed the local statistics.
///
/// Because everything happens on the [0, 255]-rescaled range, an affine change of the
/// input I -> a I + b with a > 0 changes the output by the same map (to float rounding).
/// (Not for a < 0: the stretched window [M, M + W'] is anchored at the local minimum.)
///
/// Local contrast, as the tests measure it: for two classes P, Q of voxels (from a label
/// volume) within a window, |mean_P - mean_Q| / (std_P + std_Q), averaged over windows
/// that hold enough voxels of both; the enhancement raises it.
///
/// A constant volume is returned unchanged. Errors (myomesh::Error): "--rate" (must be
/// in [0, 1]), "(input)" (no active voxels). Memory: the output grid plus half a
/// grid: A, M and X are kept as 16-bit fixed point (steps of 1/256 on the [0, 255] scale), A
/// and M in the output grid's own buffers.
template <typename GridT>
LocalContrastResult<GridT> localContrastEnhancement(const GridT& input, const LocalContrastOptions& options = {},
                                                    const openvdb::BoolGrid* mask = nullptr);

extern template LocalContrastResult<openvdb::FloatGrid> localContrastEnhancement<openvdb::FloatGrid>(
    const openvdb::FloatGrid&, const LocalContrastOptions&, const openvdb::BoolGrid*);

} // namespace myomesh
