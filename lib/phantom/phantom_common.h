#pragma once
/// \file phantom_common.h
/// Private helpers of the phantoms (not installed, not part of the API):
/// - a counter-based random number generator: each value is a hash of (seed, stream,
///   index), so a voxel's noise depends on nothing but its index and the result is the
///   same whatever the thread count or the order of evaluation;
/// - dense x-fastest volumes (blurred with core/gaussian_blur.h);
/// - copying dense arrays into grids in which every voxel of the index box is active
///   (background-valued voxels too, so readers and writers see the full dims);
/// - Gauss-Legendre quadrature nodes for the exact volumes of the ground truth.
#include "core/gaussian_blur.h"
#include "core/splitmix64.h"
#include "core/volume.h"

#include <openvdb/openvdb.h>
#include <openvdb/tree/LeafManager.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace myomesh::phantom_detail {

/// 64 random bits for item \p index of random stream \p stream under \p seed.
inline std::uint64_t randomBits(std::uint64_t seed, std::uint64_t stream, std::uint64_t index)
{
    return splitmix64(splitmix64(seed ^ splitmix64(stream)) ^ splitmix64(index ^ 0xD1B54A32D192ED03ull));
}

/// Uniform in the open interval (0, 1): 53 random bits, offset by half a step so 0 never occurs.
inline double uniformOpen01(std::uint64_t bits)
{
    return (static_cast<double>(bits >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

/// Uniform in [lo, hi) for item \p index of a stream.
inline double uniformAt(std::uint64_t seed, std::uint64_t stream, std::uint64_t index, double lo, double hi)
{
    return lo + (hi - lo) * uniformOpen01(randomBits(seed, stream, index));
}

/// Standard normal for item \p index of a stream (Box-Muller on two hashed uniforms).
inline double standardNormalAt(std::uint64_t seed, std::uint64_t stream, std::uint64_t index)
{
    const double u1 = uniformOpen01(randomBits(seed, stream, 2 * index));
    const double u2 = uniformOpen01(randomBits(seed, stream, 2 * index + 1));
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

/// Dimensions of a dense volume; samples are stored x fastest, then y, then z (as in MRC).
struct DenseDims {
    int nx = 0, ny = 0, nz = 0;
    std::size_t count() const { return std::size_t(nx) * std::size_t(ny) * std::size_t(nz); }
    std::size_t index(int i, int j, int k) const
    {
        return std::size_t(i) + std::size_t(nx) * (std::size_t(j) + std::size_t(ny) * std::size_t(k));
    }
    openvdb::Coord dim() const { return openvdb::Coord(nx, ny, nz); }
    openvdb::CoordBBox indexBox() const
    {
        return openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(nx - 1, ny - 1, nz - 1));
    }
};

/// Calls f(k) for every z slice k in parallel; f must only write data of its own slice.
template <typename F>
void forEachSlice(int nz, const F& f)
{
    tbb::parallel_for(tbb::blocked_range<int>(0, nz), [&](const tbb::blocked_range<int>& range) {
        for (int k = range.begin(); k != range.end(); ++k) f(k);
    });
}

/// The phantoms' blur kernels reach 4 sigma (weights down to 3e-4 of the peak); the embedded
/// data and the tests' expected values were made with it.
constexpr double kBlurRadiusSigmas = 4.0;

/// A grid of \p values (x fastest over \p dims) with every voxel of the index box active,
/// the nm transform (index (i,j,k) at (i,j,k) * voxelSizeNm), the index box, `modality`
/// and `units` metadata, and \p name.
template <typename GridT>
typename GridT::Ptr gridFromDense(const std::vector<typename GridT::ValueType>& values, const DenseDims& dims,
                                  const openvdb::Vec3d& voxelSizeNm, typename GridT::ValueType background,
                                  const std::string& name, const std::string& modality)
{
    initializeOpenVdb();
    using TreeT = typename GridT::TreeType;
    auto grid = GridT::create(background);
    grid->setTransform(makeTransformNm(voxelSizeNm));
    grid->setName(name);
    // denseFill makes every voxel of the box a leaf voxel, active even where it equals the background.
    grid->tree().denseFill(dims.indexBox(), background, /*active=*/true);
    openvdb::tree::LeafManager<TreeT> leaves(grid->tree());
    leaves.foreach([&](typename TreeT::LeafNodeType& leaf, std::size_t) {
        for (auto voxel = leaf.beginValueOn(); voxel; ++voxel) {
            const openvdb::Coord c = voxel.getCoord();
            voxel.setValue(values[dims.index(c.x(), c.y(), c.z())]);
        }
    });
    setVolumeIndexBox(*grid, dims.indexBox());
    grid->insertMeta(meta::kModality, openvdb::StringMetadata(modality));
    grid->insertMeta(meta::kUnits, openvdb::StringMetadata("nm"));
    return grid;
}

/// Nodes and weights of the n-point Gauss-Legendre rule on [-1, 1] (Newton on P_n).
inline std::pair<std::vector<double>, std::vector<double>> gaussLegendreRule(int n)
{
    std::vector<double> nodes(n), weights(n);
    for (int i = 0; i < (n + 1) / 2; ++i) {
        double x = std::cos(M_PI * (i + 0.75) / (n + 0.5)), derivative = 0.0;
        for (int iteration = 0; iteration < 100; ++iteration) {
            double p0 = 1.0, p1 = x; // P_0, P_1, then the recurrence up to P_n
            for (int m = 2; m <= n; ++m) {
                const double p2 = ((2 * m - 1) * x * p1 - (m - 1) * p0) / m;
                p0 = p1;
                p1 = p2;
            }
            derivative = n * (x * p1 - p0) / (x * x - 1.0);
            const double step = p1 / derivative;
            x -= step;
            if (std::abs(step) < 1e-16) break;
        }
        nodes[i] = -x;
        nodes[n - 1 - i] = x;
        weights[i] = weights[n - 1 - i] = 2.0 / ((1.0 - x * x) * derivative * derivative);
    }
    return {nodes, weights};
}

/// Integral of f over [lo, hi] by composite Gauss-Legendre: \p panels equal panels of
/// \p order points each (exact for polynomials of degree 2 order - 1 per panel).
template <typename F>
double integrateGaussLegendre(const F& f, double lo, double hi, int panels, int order = 20)
{
    const auto rule = gaussLegendreRule(order);
    const double width = (hi - lo) / panels;
    double sum = 0.0;
    for (int p = 0; p < panels; ++p) {
        const double centre = lo + (p + 0.5) * width;
        for (int q = 0; q < order; ++q) sum += rule.second[q] * f(centre + 0.5 * width * rule.first[q]);
    }
    return sum * 0.5 * width;
}

} // namespace myomesh::phantom_detail
