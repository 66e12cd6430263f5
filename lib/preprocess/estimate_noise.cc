#include "preprocess/estimate_noise.h"

#include "core/error.h"
#include "preprocess/preprocess_common.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace myomesh {

using namespace preprocess_detail;

template <typename GridT>
NoiseEstimate estimateNoise(const GridT& grid, const openvdb::BoolGrid* mask)
{
    requireActiveVoxels(grid);
    // Work on a voxelized view so that active tiles count as voxels.
    typename GridT::ConstPtr view;
    if (grid.tree().hasActiveTiles()) view = makeOutputGrid(grid);
    const GridT& g = view ? *view : grid;

    const auto leaves = constLeaves(g.tree());
    const std::uint64_t active = g.tree().activeVoxelCount();
    const std::uint64_t maxSamples = std::uint64_t(1) << 22;
    const std::uint64_t stride = std::max<std::uint64_t>(1, (active + maxSamples - 1) / maxSamples);

    std::vector<std::vector<float>> perLeaf(leaves.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size()), [&](const tbb::blocked_range<size_t>& r) {
        auto acc = g.getConstAccessor();
        std::unique_ptr<openvdb::BoolGrid::ConstAccessor> maskAcc;
        if (mask) maskAcc.reset(new openvdb::BoolGrid::ConstAccessor(mask->getConstAccessor()));
        PaddedBlock<GridT> block(1);
        const int n = block.n();
        for (size_t li = r.begin(); li != r.end(); ++li) {
            const auto* leaf = leaves[li];
            block.gather(acc, leaf->origin());
            const LeafMask writable = writableVoxels(maskAcc.get(), leaf->origin());
            const float* v = block.values();
            const std::uint8_t* on = block.active();
            auto& out = perLeaf[li];
            for (auto it = leaf->cbeginValueOn(); it; ++it) {
                const openvdb::Index off = it.pos();
                if (!writable.isOn(off)) continue;
                if (stride > 1 && (std::uint64_t(li) * 512 + off) % stride != 0) continue;
                const int x = int(off >> 6) + 1, y = int((off >> 3) & 7) + 1, z = int(off & 7) + 1;
                bool full = true;
                double L = 0.0;
                static const double w[3] = {1.0, -2.0, 1.0};
                for (int dx = -1; dx <= 1 && full; ++dx)
                    for (int dy = -1; dy <= 1 && full; ++dy) {
                        const size_t b = (size_t(x + dx) * n + size_t(y + dy)) * n + size_t(z);
                        const double wxy = w[dx + 1] * w[dy + 1];
                        for (int dz = -1; dz <= 1; ++dz) {
                            if (!on[b + dz]) { full = false; break; }
                            L += wxy * w[dz + 1] * double(v[b + dz]);
                        }
                    }
                if (full) out.push_back(float(std::fabs(L)));
            }
        }
    });

    std::vector<float> all;
    size_t total = 0;
    for (const auto& p : perLeaf) total += p.size();
    if (total == 0)
        throw Error("(input)", "cannot estimate the noise: no active voxel has a full 3x3x3 neighbourhood of active voxels");
    all.reserve(total);
    for (auto& p : perLeaf) {
        all.insert(all.end(), p.begin(), p.end());
        std::vector<float>().swap(p);
    }
    // The median of |L| (upper median for an even count): an order statistic, so the
    // value does not depend on how nth_element permutes.
    const size_t mid = all.size() / 2;
    std::nth_element(all.begin(), all.begin() + std::ptrdiff_t(mid), all.end());
    const double median = all[mid];
    NoiseEstimate e;
    e.samples = all.size();
    e.sigma = 1.482602218505602 * median / std::pow(6.0, 1.5);
    return e;
}

template NoiseEstimate estimateNoise<openvdb::FloatGrid>(const openvdb::FloatGrid&, const openvdb::BoolGrid*);

} // namespace myomesh
