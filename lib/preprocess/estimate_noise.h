#pragma once
/// \file estimate_noise.h
/// A robust estimate of the standard deviation of additive white noise in a volume.
#include <openvdb/openvdb.h>

#include <cstdint>

namespace myomesh {

struct NoiseEstimate {
    double sigma = 0.0;          ///< estimated noise standard deviation, in intensity units
    std::uint64_t samples = 0;   ///< voxels the median was taken over
};

/// Estimates the noise standard deviation of \p grid (Immerkaer-style, made robust with
/// the median absolute value):
///   L = I * (1,-2,1) (x) (1,-2,1) (x) (1,-2,1)  (the 27-point tensor product of second
///       differences; it annihilates any image that is linear along some axis, so smooth
///       ramps and flat regions give L = 0 and only noise and edges remain),
///   sigma = 1.4826 * median(|L|) / ||stencil||,  ||stencil|| = sqrt(6)^3 = 14.697,
/// because for white noise of standard deviation s, L is Gaussian with standard deviation
/// s * ||stencil|| and 1.4826 * median|.| is the consistent standard-deviation estimator
/// of a zero-mean Gaussian. The median ignores the minority of voxels on edges.
///
/// Uses the active voxels whose whole 3x3x3 neighbourhood is active (and, with a mask,
/// that are active in the mask). Above 2^22 such voxels a fixed sub-lattice of them (every
/// k-th in leaf order) is used, which keeps memory small and the result the same for any
/// thread count. Throws Error("(input)", ...) when the volume has no active voxels or no
/// voxel with a full neighbourhood (a volume thinner than 3 voxels).
template <typename GridT>
NoiseEstimate estimateNoise(const GridT& grid, const openvdb::BoolGrid* mask = nullptr);

extern template NoiseEstimate estimateNoise<openvdb::FloatGrid>(const openvdb::FloatGrid&, const openvdb::BoolGrid*);

} // namespace myomesh
