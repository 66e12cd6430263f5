#include "skeleton/thin.h"

#include "skeleton/padded_blocks.h"
#include "skeleton/simple_point.h"
#include "skeleton/skeleton_graph.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <memory>
#include <vector>

namespace myomesh {
namespace {

using openvdb::Coord;
using skeleton_detail::PaddedBlocks;
constexpr std::uint32_t kCentreBit = 1u << 13;

/// The working copy of the object: its padded blocks, and per block and direction a mask
/// of the rows (bit 8 z + y) near a deletion since that direction's last collection. A
/// voxel's tests depend on its 3x3x3 neighbourhood only, so rows without a mark cannot hold
/// a new candidate: the collection skips them, with the same result as rescanning every
/// border point.
class ThinningSet : public PaddedBlocks {
public:
    explicit ThinningSet(const openvdb::BoolGrid& grid) : PaddedBlocks(grid), dirty_(blockCount() * 6, 0)
    {
        for (int pz = 0; pz < 10; ++pz)
            for (int py = 0; py < 10; ++py) {
                std::uint64_t m = 0;
                for (int z = std::max(0, pz - 2); z <= std::min(7, pz); ++z)
                    for (int y = std::max(0, py - 2); y <= std::min(7, py); ++y) m |= std::uint64_t(1) << (z * 8 + y);
                nearRows_[pz * 10 + py] = m;
            }
    }
    std::uint64_t& dirty(std::size_t b, int d) { return dirty_[b * 6 + d]; }
    void markAllDirty() { std::fill(dirty_.begin(), dirty_.end(), ~std::uint64_t(0)); }

    /// Deletes a voxel and marks the rows of its 26-neighbours in every direction.
    void erase(std::size_t b, int lx, int ly, int lz)
    {
        PaddedBlocks::erase(b, lx, ly, lz, [&](std::size_t s, int, int py, int pz) {
            const std::uint64_t m = nearRows_[pz * 10 + py];
            std::uint64_t* d = &dirty_[s * 6];
            for (int k = 0; k < 6; ++k) d[k] |= m;
        });
    }
    /// Deletes the voxel at \p c if it is in the set.
    void erase(const Coord& c)
    {
        const int s = slotOf(c);
        if (s < 0) return;
        const int lx = c.x() & 7, ly = c.y() & 7, lz = c.z() & 7;
        if ((row(std::size_t(s), ly, lz) >> lx) & 1) erase(std::size_t(s), lx, ly, lz);
    }

private:
    std::vector<std::uint64_t> dirty_;
    std::uint64_t nearRows_[100]; // rows (bit 8 z + y) within one of padded row (py, pz)
};

/// isSimplePoint behind a direct-mapped cache of recent answers: neighbourhoods repeat along
/// a surface, and a hit costs a load. Entries hold the whole 26-bit key, so a collision only
/// costs a recomputation; concurrent updates are relaxed word stores, each entry
/// self-contained, so answers never depend on scheduling.
class SimplePointCache {
public:
    SimplePointCache() : entries_(new std::atomic<std::uint32_t>[kSize]) {
        for (std::size_t i = 0; i < kSize; ++i) entries_[i].store(0, std::memory_order_relaxed);
    }
    bool simple(std::uint32_t config)
    {
        const std::uint32_t key = config & ~kCentreBit & ((1u << 27) - 1);
        std::atomic<std::uint32_t>& e = entries_[(key * 0x9E3779B1u) >> (32 - kBits)];
        const std::uint32_t v = e.load(std::memory_order_relaxed);
        if ((v & kValid) && (v & ((1u << 27) - 1)) == key) return v & kAnswer;
        const bool s = isSimplePoint(key);
        e.store(key | kValid | (s ? kAnswer : 0u), std::memory_order_relaxed);
        return s;
    }

private:
    static constexpr int kBits = 16;
    static constexpr std::size_t kSize = std::size_t(1) << kBits;
    static constexpr std::uint32_t kAnswer = 1u << 27, kValid = 1u << 28;
    std::unique_ptr<std::atomic<std::uint32_t>[]> entries_;
};

inline bool isCurveEnd(std::uint32_t config)
{
    const std::uint32_t n = config & ((1u << 27) - 1) & ~kCentreBit;
    return n && !(n & (n - 1));
}

/// Thins \p set in place; returns the number of passes. Directions U, D, N, S, E, W.
int thinSet(ThinningSet& set, ThinningMode mode, SimplePointCache& cache)
{
    const bool curve = mode == ThinningMode::Curve;
    const std::size_t n = set.blockCount();
    std::vector<std::uint64_t> anchored(curve ? 0 : n * 8, 0); // surface mode: points kept for good
    std::vector<std::uint64_t> candidates(n * 8, 0);
    std::vector<std::size_t> withCandidates;
    set.markAllDirty();
    int passes = 0;
    for (;;) {
        ++passes;
        std::uint64_t deleted = 0;
        for (int d = 0; d < 6; ++d) {
            // Collection, per block in parallel: each task writes its own block's words only.
            tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 16), [&](const tbb::blocked_range<std::size_t>& r) {
                for (std::size_t b = r.begin(); b != r.end(); ++b) {
                    std::uint64_t* cand = &candidates[b * 8];
                    std::fill_n(cand, 8, 0);
                    std::uint64_t rowsToScan = set.dirty(b, d);
                    set.dirty(b, d) = 0;
                    const std::uint16_t* rows = set.rows(b);
                    for (; rowsToScan; rowsToScan &= rowsToScan - 1) {
                        const int bit = __builtin_ctzll(rowsToScan), lz = bit >> 3, ly = bit & 7;
                        const int i = (lz + 1) * 10 + ly + 1;
                        const std::uint32_t row = rows[i], object = (row >> 1) & 0xFF;
                        if (!object) continue;
                        std::uint32_t next; // the row of the neighbours in direction d, aligned with `object`
                        switch (d) {
                        case 0: next = rows[i + 10] >> 1; break;
                        case 1: next = rows[i - 10] >> 1; break;
                        case 2: next = rows[i + 1] >> 1; break;
                        case 3: next = rows[i - 1] >> 1; break;
                        case 4: next = row >> 2; break;
                        default: next = row; break;
                        }
                        const std::uint32_t dBorder = object & ~next & 0xFF;
                        std::uint32_t found = 0;
                        if (curve) {
                            for (std::uint32_t m = dBorder; m; m &= m - 1) {
                                const int lx = __builtin_ctz(m);
                                const std::uint32_t config = set.neighbourhood(b, lx, ly, lz);
                                if (!isCurveEnd(config) && cache.simple(config)) found |= 1u << lx;
                            }
                        } else {
                            const std::uint32_t six = (row >> 2) & row & (rows[i + 10] >> 1) & (rows[i - 10] >> 1) &
                                                      (rows[i + 1] >> 1) & (rows[i - 1] >> 1);
                            std::uint64_t& anchor = anchored[b * 8 + lz];
                            const std::uint32_t border = object & ~six & ~std::uint32_t(anchor >> (8 * ly)) & 0xFF;
                            for (std::uint32_t m = border; m; m &= m - 1) {
                                const int lx = __builtin_ctz(m);
                                const std::uint32_t config = set.neighbourhood(b, lx, ly, lz);
                                if (isSurfaceIsthmus(config)) anchor |= std::uint64_t(1) << (8 * ly + lx);
                                else if (((dBorder >> lx) & 1) && cache.simple(config)) found |= 1u << lx;
                            }
                        }
                        cand[lz] |= std::uint64_t(found) << (8 * ly);
                    }
                }
            });
            withCandidates.clear();
            for (std::size_t b = 0; b < n; ++b) {
                const std::uint64_t* c = &candidates[b * 8];
                if (c[0] | c[1] | c[2] | c[3] | c[4] | c[5] | c[6] | c[7]) withCandidates.push_back(b);
            }
            // Deletion, sequential in (z, y, x) order: blocks are in (z, y, x) order, so for each
            // slab of blocks (one z) and each z in it, rows go by block row (y), y, then block (x).
            std::uint64_t deletedHere = 0;
            for (std::size_t i = 0; i < withCandidates.size();) {
                std::size_t slabEnd = i;
                while (slabEnd < withCandidates.size() && set.origin(withCandidates[slabEnd]).z() == set.origin(withCandidates[i]).z())
                    ++slabEnd;
                for (int lz = 0; lz < 8; ++lz)
                    for (std::size_t g = i; g < slabEnd;) {
                        std::size_t groupEnd = g;
                        while (groupEnd < slabEnd && set.origin(withCandidates[groupEnd]).y() == set.origin(withCandidates[g]).y())
                            ++groupEnd;
                        for (int ly = 0; ly < 8; ++ly)
                            for (std::size_t k = g; k < groupEnd; ++k) {
                                const std::size_t b = withCandidates[k];
                                for (std::uint32_t m = std::uint32_t(candidates[b * 8 + lz] >> (8 * ly)) & 0xFF; m; m &= m - 1) {
                                    const int lx = __builtin_ctz(m);
                                    const std::uint32_t config = set.neighbourhood(b, lx, ly, lz);
                                    if ((curve && isCurveEnd(config)) || !cache.simple(config)) continue;
                                    set.erase(b, lx, ly, lz);
                                    ++deletedHere;
                                }
                            }
                        g = groupEnd;
                    }
                i = slabEnd;
            }
            deleted += deletedHere;
        }
        if (!deleted) break;
    }
    return passes;
}

openvdb::BoolGrid::Ptr toGrid(const ThinningSet& set, const openvdb::BoolGrid& mask)
{
    auto grid = openvdb::BoolGrid::create(false);
    grid->setTransform(mask.transform().copy());
    for (auto it = mask.beginMeta(); it != mask.endMeta(); ++it) grid->insertMeta(it->first, *it->second);
    grid->setName("skeleton");
    grid->setGridClass(openvdb::GRID_UNKNOWN);
    set.fill(*grid);
    return grid;
}

} // namespace

openvdb::BoolGrid::Ptr skeletonize(const openvdb::BoolGrid& mask, const ThinningOptions& options, ThinningReport* report)
{
    ThinningSet object(mask);
    SimplePointCache cache;
    ThinningReport local;
    local.inputVoxels = object.count();
    local.passes += thinSet(object, options.mode, cache);
    auto skeleton = toGrid(object, mask);
    if (options.mode == ThinningMode::Curve && options.minSpurLengthNm > 0.0) {
        SkeletonGraphOptions graphOptions;
        graphOptions.longAxis = openvdb::Vec3d(1, 0, 0); // orientations are not needed here
        for (int round = 0; round < 1000; ++round) {
            const SkeletonGraph g = buildSkeletonGraph(*skeleton, graphOptions);
            int removed = 0;
            for (const auto& b : g.branches) {
                if (b.type != BranchType::TipJunction || b.lengthNm >= options.minSpurLengthNm) continue;
                // The tip voxel and the path voxels; the junction stays, so nothing disconnects.
                for (const Coord& c : g.nodes[b.node0].voxels) object.erase(c);
                for (const Coord& c : b.voxels) object.erase(c);
                ++removed;
            }
            if (!removed) break;
            local.prunedSpurs += removed;
            local.passes += thinSet(object, options.mode, cache);
            skeleton = toGrid(object, mask);
        }
    }
    local.skeletonVoxels = object.count();
    if (report) *report = local;
    return skeleton;
}

} // namespace myomesh
