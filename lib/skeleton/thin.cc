#include "skeleton/thin.h"

#include "skeleton/simple_point.h"
#include "skeleton/skeleton_graph.h"
#include "skeleton/voxel_set.h"

#include <tbb/parallel_for.h>

#include <algorithm>

namespace myomesh {
namespace {

using openvdb::Coord;
using skeleton_detail::neighbourBit;
using skeleton_detail::VoxelSet;

constexpr std::uint32_t kSix = (1u << 4) | (1u << 10) | (1u << 12) | (1u << 14) | (1u << 16) | (1u << 22);

bool zyxLess(const Coord& a, const Coord& b)
{
    if (a.z() != b.z()) return a.z() < b.z();
    if (a.y() != b.y()) return a.y() < b.y();
    return a.x() < b.x();
}

/// Thins \p object in place; returns the number of passes.
int thinSet(VoxelSet& object, ThinningMode mode)
{
    const bool curve = mode == ThinningMode::Curve;
    VoxelSet inBorder = VoxelSet::sameBlocks(object);
    VoxelSet anchored = VoxelSet::sameBlocks(object); // surface mode: points kept for good
    std::vector<Coord> border;
    object.forEach([&](const Coord& c) {
        if ((object.neighbourhood(c) & kSix) != kSix) border.push_back(c), inBorder.set(c);
    });
    const Coord directions[6] = {Coord(0, 0, 1), Coord(0, 0, -1), Coord(0, 1, 0),
                                 Coord(0, -1, 0), Coord(1, 0, 0), Coord(-1, 0, 0)};
    const Coord six[6] = {Coord(1, 0, 0), Coord(-1, 0, 0), Coord(0, 1, 0), Coord(0, -1, 0), Coord(0, 0, 1), Coord(0, 0, -1)};
    std::vector<char> flag;
    std::vector<Coord> candidates;
    int passes = 0;
    for (;;) {
        ++passes;
        std::uint64_t deleted = 0;
        for (const Coord& dir : directions) {
            const std::uint32_t dirBit = 1u << neighbourBit(dir.x(), dir.y(), dir.z());
            flag.assign(border.size(), 0);
            tbb::parallel_for(tbb::blocked_range<std::size_t>(0, border.size(), 1024), [&](const tbb::blocked_range<std::size_t>& r) {
                for (std::size_t i = r.begin(); i != r.end(); ++i) {
                    const std::uint32_t config = object.neighbourhood(border[i]);
                    if (curve) {
                        flag[i] = !(config & dirBit) && !isCurveEndPoint(config) && isSimplePoint(config);
                    } else if (!anchored.test(border[i])) {
                        flag[i] = isSurfaceIsthmus(config) ? 2 : !(config & dirBit) && isSimplePoint(config);
                    }
                }
            });
            candidates.clear();
            for (std::size_t i = 0; i < border.size(); ++i) {
                if (flag[i] == 1) candidates.push_back(border[i]);
                else if (flag[i] == 2) anchored.set(border[i]); // sequential: bits share words
            }
            if (candidates.empty()) continue;
            std::sort(candidates.begin(), candidates.end(), zyxLess);
            std::uint64_t deletedHere = 0;
            for (const Coord& c : candidates) {
                const std::uint32_t config = object.neighbourhood(c);
                if ((curve && isCurveEndPoint(config)) || !isSimplePoint(config)) continue;
                object.reset(c);
                ++deletedHere;
                for (const Coord& d : six) {
                    const Coord n = c + d;
                    if (object.test(n) && !inBorder.test(n)) inBorder.set(n), border.push_back(n);
                }
            }
            deleted += deletedHere;
            if (deletedHere)
                border.erase(std::remove_if(border.begin(), border.end(), [&](const Coord& c) { return !object.test(c); }),
                             border.end());
        }
        if (!deleted) break;
    }
    return passes;
}

openvdb::BoolGrid::Ptr toGrid(const VoxelSet& set, const openvdb::BoolGrid& mask)
{
    auto grid = openvdb::BoolGrid::create(false);
    grid->setTransform(mask.transform().copy());
    for (auto it = mask.beginMeta(); it != mask.endMeta(); ++it) grid->insertMeta(it->first, *it->second);
    grid->setName("skeleton");
    grid->setGridClass(openvdb::GRID_UNKNOWN);
    auto acc = grid->getAccessor();
    set.forEach([&](const Coord& c) { acc.setValueOn(c, true); });
    return grid;
}

} // namespace

openvdb::BoolGrid::Ptr skeletonize(const openvdb::BoolGrid& mask, const ThinningOptions& options, ThinningReport* report)
{
    VoxelSet object(mask);
    ThinningReport local;
    local.inputVoxels = object.count();
    local.passes += thinSet(object, options.mode);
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
                for (const Coord& c : g.nodes[b.node0].voxels) object.reset(c);
                for (const Coord& c : b.voxels) object.reset(c);
                ++removed;
            }
            if (!removed) break;
            local.prunedSpurs += removed;
            local.passes += thinSet(object, options.mode);
            skeleton = toGrid(object, mask);
        }
    }
    local.skeletonVoxels = object.count();
    if (report) *report = local;
    return skeleton;
}

} // namespace myomesh
