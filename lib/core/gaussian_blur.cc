#include "core/gaussian_blur.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>

namespace myomesh {

std::vector<double> gaussianKernel(double sigma, double radiusInSigmas)
{
    const int radius = std::max(1, int(std::ceil(radiusInSigmas * sigma)));
    std::vector<double> kernel(2 * radius + 1);
    double sum = 0.0;
    for (int t = -radius; t <= radius; ++t) sum += kernel[t + radius] = std::exp(-0.5 * t * t / (sigma * sigma));
    for (double& w : kernel) w /= sum;
    return kernel;
}

void gaussianBlur(std::vector<float>& values, const openvdb::Coord& dims, const openvdb::Vec3d& sigma,
                  double radiusInSigmas)
{
    const int n[3] = {dims.x(), dims.y(), dims.z()};
    const std::size_t stride[3] = {1, std::size_t(n[0]), std::size_t(n[0]) * std::size_t(n[1])};
    if (n[0] < 0 || n[1] < 0 || n[2] < 0 || values.size() != stride[2] * std::size_t(n[2]))
        throw std::invalid_argument("gaussianBlur: values.size() is not the product of dims");
    std::vector<float> out;
    for (int axis = 0; axis < 3; ++axis) {
        if (!(sigma[axis] > 0.0) || n[axis] < 2) continue;
        const std::vector<double> kernel = gaussianKernel(sigma[axis], radiusInSigmas);
        const int r = int(kernel.size() / 2), len = n[axis];
        const std::size_t s = stride[axis];
        out.resize(values.size());
        // The lines along `axis` are indexed by the two other coordinates; parallel over the slower one.
        const int a1 = axis == 0 ? 1 : 0, a2 = axis == 2 ? 1 : 2;
        tbb::parallel_for(tbb::blocked_range<int>(0, n[a2]), [&](const tbb::blocked_range<int>& range) {
            // The line padded by r clamped samples at each end, so the taps need no bounds tests.
            std::vector<float> line(std::size_t(len) + 2 * std::size_t(r));
            for (int c2 = range.begin(); c2 != range.end(); ++c2)
                for (int c1 = 0; c1 < n[a1]; ++c1) {
                    const std::size_t base = std::size_t(c1) * stride[a1] + std::size_t(c2) * stride[a2];
                    bool any = false;
                    for (int t = 0; t < len && !any; ++t) any = values[base + std::size_t(t) * s] != 0.0f;
                    if (!any) {
                        for (int t = 0; t < len; ++t) out[base + std::size_t(t) * s] = 0.0f;
                        continue;
                    }
                    for (int t = -r; t < len + r; ++t)
                        line[std::size_t(t + r)] = values[base + std::size_t(std::clamp(t, 0, len - 1)) * s];
                    for (int t = 0; t < len; ++t) {
                        const float* l = &line[std::size_t(t)];
                        double sum = 0.0;
                        for (int q = 0; q <= 2 * r; ++q) sum += kernel[q] * l[q];
                        out[base + std::size_t(t) * s] = float(sum);
                    }
                }
        });
        values.swap(out);
    }
}

} // namespace myomesh
