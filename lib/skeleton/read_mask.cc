#include "skeleton/read_mask.h"

#include "core/error.h"
#include "core/volume.h"
#include "io/volume_file.h"
#include "skeleton/bit_ops.h"

#include <openvdb/tree/LeafManager.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <map>
#include <set>
#include <string>

namespace myomesh {
namespace {

constexpr std::size_t kMaxLabels = 64; // more distinct values than this: a grey-level image

/// Distinct active values (up to kMaxLabels + 1 of them) and whether all are integers:
/// leaves first, then tiles. A label volume's values come in runs, so only a change of
/// value costs a set look-up.
template <typename GridT>
std::set<double> distinctValues(const GridT& grid, bool& integers)
{
    std::set<double> values;
    integers = true;
    auto add = [&](double v) {
        if (v != std::floor(v)) integers = false;
        values.insert(v);
        return values.size() <= kMaxLabels;
    };
    for (auto leaf = grid.tree().cbeginLeaf(); leaf; ++leaf) {
        bool have = false;
        typename GridT::ValueType last{};
        for (auto v = leaf->getValueMask().beginOn(); v; ++v) {
            const auto x = leaf->getValue(v.pos());
            if (have && x == last) continue;
            have = true, last = x;
            if (!add(double(x))) return values;
        }
    }
    auto it = grid.tree().cbeginValueOn();
    it.setMaxDepth(it.getLeafDepth() - 1); // tiles only: the voxels were the leaves
    for (; it; ++it)
        if (!it.isVoxelValue() && !add(double(*it))) return values;
    return values;
}

} // namespace

openvdb::BoolGrid::Ptr maskFromVolume(const openvdb::GridBase& grid, const std::string& subject, int label)
{
    auto mask = openvdb::BoolGrid::create(false);
    mask->setTransform(grid.transform().copy());
    for (auto it = grid.beginMeta(); it != grid.endMeta(); ++it) mask->insertMeta(it->first, *it->second);
    mask->setName("mask");
    std::uint64_t foreground = 0, active = 0;
    visitVolume(grid, [&](const auto& g) {
        using GridT = std::decay_t<decltype(g)>;
        bool integers = true;
        const std::set<double> values = distinctValues(g, integers);
        double wanted = 0.0;
        bool byLabel = false;
        if (label >= 0) {
            if (!integers) throw Error(subject, "--label needs a label volume, but the values are not integers");
            if (!values.count(double(label)) && values.size() <= kMaxLabels) {
                std::string list;
                for (double v : values)
                    if (v != 0.0) list += (list.empty() ? "" : ", ") + std::to_string(std::int64_t(v));
                throw Error(subject, "no voxel has label " + std::to_string(label) + " (labels: " +
                                         (list.empty() ? "none" : list) + ")");
            }
            wanted = label;
            byLabel = true;
        } else if (values.size() > 2) {
            if (integers && values.size() <= kMaxLabels) {
                std::string list;
                for (double v : values)
                    if (v != 0.0) list += (list.empty() ? "" : ", ") + std::to_string(std::int64_t(v));
                throw Error(subject, "is a label volume with " + std::to_string(values.size() - values.count(0.0)) +
                                         " labels (" + list + "): pick one with --label");
            }
            throw Error(subject, "looks like a grey-level image (" +
                                     std::string(values.size() > kMaxLabels ? "more than " + std::to_string(kMaxLabels)
                                                                            : std::to_string(values.size())) +
                                     " distinct values); give a mask or a label volume with --label");
        }
        // Foreground voxels, leaf by leaf in parallel (each leaf of the mask is written by one task).
        openvdb::tree::LeafManager<const typename GridT::TreeType> leaves(g.tree());
        auto& tree = mask->tree();
        std::vector<std::unique_ptr<openvdb::BoolTree::LeafNodeType>> out(leaves.leafCount());
        std::vector<std::uint64_t> counts(leaves.leafCount(), 0), actives(leaves.leafCount(), 0);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.leafCount()), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                const auto& leaf = leaves.leaf(i);
                const auto& on = leaf.getValueMask();
                openvdb::util::NodeMask<3> fgMask;
                for (openvdb::Index w = 0; w < on.WORD_COUNT; ++w) {
                    const std::uint64_t word = on.template getWord<std::uint64_t>(w);
                    std::uint64_t out = 0;
                    for (std::uint64_t m = word; m; m &= m - 1) {
                        const int bit = __builtin_ctzll(m);
                        const double x = double(leaf.getValue(w * 64 + bit));
                        if (byLabel ? x == wanted : x != 0.0) out |= std::uint64_t(1) << bit;
                    }
                    fgMask.template getWord<std::uint64_t>(w) = out;
                    actives[i] += std::uint64_t(skeleton_detail::popcount64(word));
                    counts[i] += std::uint64_t(skeleton_detail::popcount64(out));
                }
                if (!counts[i]) continue;
                auto* m = new openvdb::BoolTree::LeafNodeType(leaf.origin(), false, false);
                m->setValueMask(fgMask);
                m->buffer() = openvdb::BoolTree::LeafNodeType::Buffer(fgMask);
                out[i].reset(m);
            }
        });
        for (std::size_t i = 0; i < out.size(); ++i) {
            foreground += counts[i], active += actives[i];
            if (out[i]) tree.addLeaf(out[i].release());
        }
        // Active tiles (uniform regions).
        auto it = g.tree().cbeginValueOn();
        it.setMaxDepth(it.getLeafDepth() - 1); // tiles only, not every voxel
        for (; it; ++it) {
            if (it.isVoxelValue()) continue;
            openvdb::CoordBBox box;
            it.getBoundingBox(box);
            active += box.volume();
            const double x = double(*it);
            if (byLabel ? x == wanted : x != 0.0) {
                mask->fill(box, true, true);
                foreground += box.volume();
            }
        }
    });
    if (foreground == 0) throw Error(subject, "the mask has no foreground voxels");
    const openvdb::CoordBBox box = volumeIndexBox(grid);
    // A bool grid without a recorded file box has no background to speak of but its inactive voxels.
    const bool knowsExtent = grid.getMetadata<openvdb::Vec3IMetadata>(meta::kFileMin) != nullptr ||
                             !dynamic_cast<const openvdb::BoolGrid*>(&grid);
    if (knowsExtent && !box.empty() && foreground >= box.volume() && active >= box.volume())
        throw Error(subject, "every voxel is foreground: a mask needs background");
    setVolumeIndexBox(*mask, box);
    return mask;
}

openvdb::BoolGrid::Ptr readMask(const std::string& path, int label, const std::optional<openvdb::Vec3d>& voxelSizeNm)
{
    ReadOptions options;
    options.voxelSizeNm = voxelSizeNm;
    // Float keeps VDB grids as they are; TIFF/MRC samples read exactly (integers up to 2^24),
    // so grey levels are told apart from labels.
    options.valueType = VolumeValueType::Float;
    const VolumePtr volume = readVolume(path, options);
    return maskFromVolume(*volume, path, label);
}

} // namespace myomesh
