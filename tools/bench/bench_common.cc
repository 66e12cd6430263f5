#include "bench_common.h"

#include <openvdb/tools/Dense.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

namespace myomesh::bench {

namespace {

std::uint64_t statusField(const char* key)
{
    std::ifstream in("/proc/self/status");
    std::string line;
    while (std::getline(in, line))
        if (line.rfind(key, 0) == 0) {
            std::istringstream ss(line.substr(std::strlen(key)));
            std::uint64_t kb = 0;
            ss >> kb;
            return kb * 1024;
        }
    return 0;
}

std::uint64_t mix(std::uint64_t x)
{
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}

} // namespace

std::uint64_t residentBytes() { return statusField("VmRSS:"); }
std::uint64_t peakResidentBytes() { return statusField("VmHWM:"); }

void resetPeakRss()
{
    std::ofstream f("/proc/self/clear_refs");
    f << "5";
}

std::vector<float> syntheticEmVolume(int n, std::uint64_t seed)
{
    std::vector<float> v(std::size_t(n) * n * n);
    const double c = n / 2.0;
    tbb::parallel_for(0, n, [&](int k) {
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                // A tube along x wobbling in y, a tube along z, and a sphere.
                const double y0 = c + 0.15 * n * std::sin(6.2832 * i / n);
                const double t1 = std::hypot(j - y0, k - c) - 0.12 * n;
                const double t2 = std::hypot(i - 0.25 * n, j - 0.7 * n) - 0.06 * n;
                const double s = std::sqrt((i - 0.75 * n) * (i - 0.75 * n) + (j - 0.25 * n) * (j - 0.25 * n) +
                                           (k - 0.3 * n) * (k - 0.3 * n)) - 0.1 * n;
                const bool inside = t1 < 0 || t2 < 0 || s < 0;
                const std::size_t index = (std::size_t(k) * n + j) * n + i;
                const std::uint64_t r = mix(seed ^ mix(index));
                const double u1 = (double(r >> 11) + 0.5) / 9007199254740992.0;
                const double u2 = double(mix(r) >> 11) / 9007199254740992.0;
                const double gauss = std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
                v[index] = float((inside ? 0.15 : 0.75) + 0.12 * gauss);
            }
    });
    return v;
}

openvdb::FloatGrid::Ptr denseToGrid(const std::vector<float>& values, int n)
{
    // Dense<float, LayoutXYZ> is z-fastest; our array is x-fastest: copy voxel by voxel per leaf.
    auto grid = openvdb::FloatGrid::create(0.0f);
    const openvdb::CoordBBox box(openvdb::Coord(0), openvdb::Coord(n - 1));
    grid->tree().fill(box, 0.0f, true);
    grid->tree().voxelizeActiveTiles();
    std::vector<openvdb::FloatTree::LeafNodeType*> leaves;
    grid->tree().getNodes(leaves);
    tbb::parallel_for(std::size_t(0), leaves.size(), [&](std::size_t l) {
        for (auto it = leaves[l]->beginValueOn(); it; ++it) {
            const openvdb::Coord p = it.getCoord();
            it.setValue(values[(std::size_t(p.z()) * n + p.y()) * n + p.x()]);
        }
    });
    return grid;
}

double copyBandwidth(std::size_t bytes, int repeats)
{
    std::vector<float> a(bytes / sizeof(float), 1.0f), b(bytes / sizeof(float), 0.0f);
    double best = 1e30;
    for (int r = 0; r < repeats; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, a.size(), 1 << 16), [&](const tbb::blocked_range<std::size_t>& rg) {
            std::memcpy(b.data() + rg.begin(), a.data() + rg.begin(), rg.size() * sizeof(float));
        });
        best = std::min(best, secondsSince(t0));
        a[r] = b[r + 1]; // keep the copies observable
    }
    return 2.0 * double(bytes) / best;
}

} // namespace myomesh::bench
