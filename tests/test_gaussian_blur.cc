// Tests of the dense separable Gaussian blur (core/gaussian_blur.h): the kernel's reach and
// normalisation, constants kept, an impulse spread as the product of the axis kernels,
// zero lines and unblurred axes left exactly as they were, and the size check.
#include "core/gaussian_blur.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <stdexcept>
#include <vector>

namespace {

using namespace myomesh;
using openvdb::Coord;
using openvdb::Vec3d;

TEST(GaussianBlur, KernelReachAndNormalisation)
{
    EXPECT_EQ(gaussianKernel(1.0, 3.0).size(), 7u);
    EXPECT_EQ(gaussianKernel(1.0, 4.0).size(), 9u);
    EXPECT_EQ(gaussianKernel(1.1, 3.0).size(), 9u); // ceil(3.3) = 4
    EXPECT_EQ(gaussianKernel(0.1, 3.0).size(), 3u); // at least one tap each side
    const std::vector<double> k = gaussianKernel(2.5, 4.0);
    EXPECT_NEAR(std::accumulate(k.begin(), k.end(), 0.0), 1.0, 1e-15);
    for (std::size_t t = 0; t < k.size(); ++t) EXPECT_EQ(k[t], k[k.size() - 1 - t]);
    EXPECT_NEAR(k[k.size() / 2 + 1] / k[k.size() / 2], std::exp(-0.5 / (2.5 * 2.5)), 1e-15);
}

TEST(GaussianBlur, ConstantStaysConstant)
{
    const Coord dims(6, 5, 4);
    std::vector<float> v(6 * 5 * 4, 0.37f);
    gaussianBlur(v, dims, Vec3d(2.0, 1.5, 3.0), 4.0); // kernels wider than the box: all clamped
    for (float x : v) EXPECT_EQ(x, 0.37f);
}

TEST(GaussianBlur, ImpulseSpreadsAsTheProductOfTheAxisKernels)
{
    const int n = 11, c = 5;
    const Coord dims(n, n, n);
    auto at = [&](int i, int j, int k) { return std::size_t(i) + std::size_t(n) * (j + std::size_t(n) * k); };
    std::vector<float> v(std::size_t(n) * n * n, 0.0f);
    v[at(c, c, c)] = 1.0f;
    const Vec3d sigma(1.0, 0.6, 0.0); // z not blurred
    gaussianBlur(v, dims, sigma, 3.0);
    const std::vector<double> kx = gaussianKernel(sigma[0], 3.0), ky = gaussianKernel(sigma[1], 3.0);
    const int rx = int(kx.size() / 2), ry = int(ky.size() / 2);
    for (int k = 0; k < n; ++k)
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                const bool inside = k == c && std::abs(i - c) <= rx && std::abs(j - c) <= ry;
                const double expected = inside ? kx[i - c + rx] * ky[j - c + ry] : 0.0;
                if (inside) EXPECT_NEAR(v[at(i, j, k)], expected, 1e-7 * expected) << i << " " << j << " " << k;
                else EXPECT_EQ(v[at(i, j, k)], 0.0f) << i << " " << j << " " << k; // zero lines stay exactly zero
            }
}

TEST(GaussianBlur, RejectsASizeThatIsNotTheProductOfDims)
{
    std::vector<float> v(10, 1.0f);
    EXPECT_THROW(gaussianBlur(v, Coord(3, 3, 1), Vec3d(1.0), 3.0), std::invalid_argument);
}

} // namespace
