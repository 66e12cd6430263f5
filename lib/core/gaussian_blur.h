#pragma once
/// \file gaussian_blur.h
/// Separable Gaussian blur of a dense float volume, and its sampled 1D kernel.
/// Each output sample is a double-precision sum over the kernel's taps in a fixed order,
/// so the result is the same whatever the thread count.
#include <openvdb/openvdb.h>

#include <vector>

namespace myomesh {

/// The 1D Gaussian of standard deviation \p sigma samples, sampled at the integer offsets
/// -r..r, r = max(1, ceil(radiusInSigmas * sigma)), and normalised to sum 1 (entry t + r is
/// the weight of offset t).
std::vector<double> gaussianKernel(double sigma, double radiusInSigmas);

/// Convolves \p values in place with a 3D Gaussian, one axis at a time (x, y, then z).
/// \param values          dense samples, x fastest: (i, j, k) at i + nx (j + ny k)
/// \param dims            nx, ny, nz; values.size() must be nx ny nz
/// \param sigma           standard deviation along x, y and z, in voxels; an axis whose
///                        sigma is <= 0 (or that is one voxel long) is left alone
/// \param radiusInSigmas  where the kernels are truncated, in sigmas (see gaussianKernel)
/// Samples beyond the box repeat the nearest face sample, so a constant volume stays constant.
/// Lines that are all zero are skipped: their blur is exactly zero.
void gaussianBlur(std::vector<float>& values, const openvdb::Coord& dims, const openvdb::Vec3d& sigma,
                  double radiusInSigmas);

} // namespace myomesh
