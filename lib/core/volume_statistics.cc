#include "core/volume_statistics.h"

#include "core/leaf_list.h"
#include "core/volume.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace myomesh {

namespace {

struct Partial {
    std::uint64_t n = 0;
    double sum = 0.0, sumSq = 0.0;
    double min = std::numeric_limits<double>::infinity();
    double max = -std::numeric_limits<double>::infinity();
    void add(double v, std::uint64_t count)
    {
        n += count;
        sum += v * double(count);
        sumSq += v * v * double(count);
        min = std::min(min, v);
        max = std::max(max, v);
    }
    void merge(const Partial& o)
    {
        n += o.n;
        sum += o.sum;
        sumSq += o.sumSq;
        min = std::min(min, o.min);
        max = std::max(max, o.max);
    }
};

template <typename GridT>
VolumeStatistics statisticsOf(const GridT& grid)
{
    using TreeT = typename GridT::TreeType;
    const auto leaves = constLeaves(grid.tree());

    std::vector<Partial> partials(leaves.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size()), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i != r.end(); ++i) {
            Partial p;
            for (auto v = leaves[i]->cbeginValueOn(); v; ++v) p.add(double(*v), 1);
            partials[i] = p;
        }
    });
    Partial total;
    for (const auto& p : partials) total.merge(p);
    // Active tiles above the leaf level.
    auto tile = grid.tree().cbeginValueOn();
    tile.setMaxDepth(TreeT::ValueOnCIter::LEAF_DEPTH - 1);
    for (; tile; ++tile) total.add(double(*tile), tile.getVoxelCount());

    VolumeStatistics s;
    s.activeVoxels = total.n;
    if (total.n) {
        s.min = total.min;
        s.max = total.max;
        s.mean = total.sum / double(total.n);
        s.stddev = std::sqrt(std::max(0.0, total.sumSq / double(total.n) - s.mean * s.mean));
    }
    return s;
}

} // namespace

VolumeStatistics computeVolumeStatistics(const openvdb::GridBase& grid)
{
    return visitVolume(grid, [](const auto& g) { return statisticsOf(g); });
}

} // namespace myomesh
