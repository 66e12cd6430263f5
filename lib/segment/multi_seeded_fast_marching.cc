#include "segment/multi_seeded_fast_marching.h"

#include "core/error.h"
#include "core/progress.h"
#include "core/volume.h"
#include "segment/segment_common.h"

#include <openvdb/tools/Count.h>
#include <openvdb/tools/Prune.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <queue>
#include <memory>
#include <set>
#include <unordered_map>

namespace myomesh {

using namespace segment_detail;
using openvdb::Coord;
using openvdb::Vec3d;

template <typename GridT>
openvdb::FloatGrid::Ptr fastMarchingSpeed(const GridT& image, double alpha)
{
    if (!(alpha >= 0.0) || !std::isfinite(alpha)) throw Error("--alpha", "must be a finite number >= 0");
    auto speed = openvdb::FloatGrid::create(0.0f);
    speed->setTransform(image.transform().copy());
    speed->setName("speed");
    speed->tree().topologyUnion(image.tree());
    speed->tree().voxelizeActiveTiles(true);
    if (image.tree().activeVoxelCount() == 0) return speed;
    const auto range = openvdb::tools::minMax(image.tree());
    const double span = double(range.max()) - double(range.min());
    const double scale = span > 0.0 ? 255.0 / span : 0.0; // the [0, 255] normalisation
    const Vec3d h = voxelSizeNm(image);
    const double hmin = std::min({h.x(), h.y(), h.z()});
    const auto leaves = mutableLeaves(speed->tree());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.size()), [&](const tbb::blocked_range<std::size_t>& r) {
        auto acc = image.getConstAccessor();
        for (std::size_t l = r.begin(); l != r.end(); ++l)
            for (auto it = leaves[l]->beginValueOn(); it; ++it)
                it.setValue(float(std::exp(-alpha * gradientAt(acc, it.getCoord(), h, hmin, scale).length())));
    });
    return speed;
}

template openvdb::FloatGrid::Ptr fastMarchingSpeed<openvdb::FloatGrid>(const openvdb::FloatGrid&, double);

namespace {

/// A voxel of the march: the index of its leaf in the image's leaf list and its offset
/// in that leaf.
struct VoxelRef {
    std::uint32_t leaf = 0, offset = 0;
};

/// The march's state in one leaf of the image, allocated when the front first reaches it.
struct MarchBlock {
    float time[512];
    std::int32_t label[512];
    openvdb::util::NodeMask<3> timed, frozen; // all off
};

/// The image's leaves with their face neighbours, the speed leaves in the same order and
/// the march blocks: neighbour steps are offset arithmetic inside a leaf and one table
/// look-up across a leaf face, with no tree traversal.
template <typename GridT>
class MarchDomain {
public:
    using LeafT = typename GridT::TreeType::LeafNodeType;
    static_assert(LeafT::DIM == 8, "8^3 leaves expected");

    MarchDomain(const GridT& image, const openvdb::FloatGrid& speed)
        : image_(image)
    {
        for (auto it = image.tree().cbeginLeaf(); it; ++it) leaves_.push_back(&*it);
        if (leaves_.size() >= (std::size_t(1) << 23))
            throw Error("(input)", "too many leaves for the march (at most 2^23 leaves of 8^3 voxels)");
        index_.reserve(leaves_.size() * 2);
        for (std::size_t l = 0; l < leaves_.size(); ++l) index_.emplace(leaves_[l], std::uint32_t(l));
        neighbours_.resize(leaves_.size());
        speedLeaves_.resize(leaves_.size());
        blocks_.resize(leaves_.size());
        auto acc = image.getConstAccessor();
        auto speedAcc = speed.getConstAccessor();
        for (std::size_t l = 0; l < leaves_.size(); ++l) {
            const Coord origin = leaves_[l]->origin();
            for (int d = 0; d < 6; ++d) {
                Coord o = origin;
                o[d / 2] += (d & 1) ? 8 : -8;
                const LeafT* n = acc.probeConstLeaf(o);
                neighbours_[l][d] = n ? std::int32_t(index_.at(n)) : -1;
            }
            speedLeaves_[l] = speedAcc.probeConstLeaf(origin);
            if (!speedLeaves_[l] && !leaves_[l]->isEmpty())
                throw Error("(speed)", "the speed image does not cover the active voxels of the image");
        }
    }

    /// The voxel at \p c (which must be an active voxel of a leaf).
    VoxelRef find(const Coord& c) const
    {
        auto acc = image_.getConstAccessor();
        const LeafT* leaf = acc.probeConstLeaf(c);
        const auto found = index_.find(leaf);
        if (found == index_.end()) throw Error("(input)", "internal: voxel without a leaf");
        return {found->second, std::uint32_t(LeafT::coordToOffset(c))};
    }

    /// The active neighbour of \p v along direction d (-x, +x, -y, +y, -z, +z).
    bool step(const VoxelRef& v, int d, VoxelRef& n) const
    {
        const int shift = 6 - 3 * (d >> 1); // offset = x << 6 | y << 3 | z
        const std::uint32_t local = (v.offset >> shift) & 7u;
        if ((d & 1) ? local < 7u : local > 0u) {
            n.leaf = v.leaf;
            n.offset = (d & 1) ? v.offset + (1u << shift) : v.offset - (1u << shift);
        } else {
            const std::int32_t l = neighbours_[v.leaf][d];
            if (l < 0) return false;
            n.leaf = std::uint32_t(l);
            n.offset = (d & 1) ? v.offset - (7u << shift) : v.offset + (7u << shift);
        }
        return leaves_[n.leaf]->isValueOn(n.offset);
    }

    double intensity(const VoxelRef& v) const { return double(leaves_[v.leaf]->getValue(v.offset)); }
    float speed(const VoxelRef& v) const { return speedLeaves_[v.leaf]->getValue(v.offset); }

    MarchBlock& block(std::uint32_t leaf)
    {
        if (!blocks_[leaf]) blocks_[leaf] = std::make_unique<MarchBlock>();
        return *blocks_[leaf];
    }
    const MarchBlock* blockIfAny(std::uint32_t leaf) const { return blocks_[leaf].get(); }

    void writeFrozen(openvdb::Int32Grid& labels, openvdb::FloatGrid& times) const
    {
        for (std::size_t l = 0; l < leaves_.size(); ++l) {
            const MarchBlock* b = blocks_[l].get();
            if (!b || b->frozen.isOff()) continue;
            auto* labelLeaf = labels.tree().touchLeaf(leaves_[l]->origin());
            auto* timeLeaf = times.tree().touchLeaf(leaves_[l]->origin());
            for (auto it = b->frozen.beginOn(); it; ++it) {
                labelLeaf->setValueOn(it.pos(), b->label[it.pos()]);
                timeLeaf->setValueOn(it.pos(), b->time[it.pos()]);
            }
        }
    }

private:
    const GridT& image_;
    std::vector<const LeafT*> leaves_;
    std::unordered_map<const void*, std::uint32_t> index_;
    std::vector<const openvdb::FloatTree::LeafNodeType*> speedLeaves_;
    std::vector<std::array<std::int32_t, 6>> neighbours_;
    std::vector<std::unique_ptr<MarchBlock>> blocks_;
};

/// A front entry (12 bytes, so the heap stays small in cache): tentative time, voxel
/// (leaf index << 9 | offset) and class index. The heap pops the smallest (time, voxel,
/// class), a total order, so ties are resolved the same way on every run.
struct FrontEntry {
    float time;
    std::uint32_t voxel;
    std::uint32_t classIndex;
    VoxelRef ref() const { return {voxel >> 9, voxel & 511u}; }
    static std::uint32_t pack(const VoxelRef& v) { return (v.leaf << 9) | v.offset; }
    bool operator>(const FrontEntry& o) const
    {
        if (time != o.time) return time > o.time;
        if (voxel != o.voxel) return voxel > o.voxel;
        return classIndex > o.classIndex;
    }
};

std::string classList(const std::vector<SegmentClass>& classes)
{
    std::string s;
    for (const auto& c : classes) s += (s.empty() ? "" : ", ") + c.name;
    return s;
}

std::string rangeText(const SegmentClass& c)
{
    return "[" + formatNumber(c.minIntensity) + ", " + formatNumber(c.maxIntensity) + "]";
}

void checkClasses(const std::vector<SegmentClass>& classes)
{
    if (classes.empty()) throw Error("--classes", "no classes given");
    std::set<std::string> names;
    std::set<int> labels;
    for (const auto& c : classes) {
        if (c.name.empty()) throw Error("--classes", "a class has an empty name");
        if (!names.insert(c.name).second) throw Error("--classes", "class '" + c.name + "' is given twice");
        if (c.label <= 0) throw Error("--classes", "class '" + c.name + "': its label must be > 0, not " + std::to_string(c.label));
        if (!labels.insert(c.label).second)
            throw Error("--classes", "class '" + c.name + "': label " + std::to_string(c.label) + " is used twice");
        if (std::isnan(c.minIntensity) || std::isnan(c.maxIntensity) || !(c.minIntensity <= c.maxIntensity))
            throw Error("--classes", "class '" + c.name + "': its intensity range " + rangeText(c) + " is empty");
    }
}

} // namespace

template <typename GridT>
SegmentationResult multiSeededFastMarching(const GridT& image, const std::vector<Seed>& seeds,
                                           const std::vector<SegmentClass>& classes, const FastMarchingOptions& options,
                                           const openvdb::FloatGrid* speedIn)
{
    if (image.tree().activeTileCount() > 0) { // the march works on leaf voxels
        typename GridT::Ptr voxelized = image.deepCopy();
        voxelized->tree().voxelizeActiveTiles(true);
        return multiSeededFastMarching(*voxelized, seeds, classes, options, speedIn);
    }
    const auto start = std::chrono::steady_clock::now();
    const std::string& subject = options.seedsSubject;
    checkClasses(classes);
    if (seeds.empty()) throw Error(subject, "no seeds: give at least one seed");
    if (image.tree().activeVoxelCount() == 0) throw Error("(input)", "the volume has no active voxels");

    // Seeds: their voxels, classes, and that every class's range admits one of its seeds.
    std::map<std::string, std::size_t> classIndex;
    for (std::size_t c = 0; c < classes.size(); ++c) classIndex[classes[c].name] = c;
    auto imageAcc = image.getConstAccessor();
    struct SeedVoxel {
        Coord c;
        std::uint32_t classIndex;
    };
    std::vector<SeedVoxel> seedVoxels;
    std::vector<std::uint64_t> seedCount(classes.size(), 0), admitted(classes.size(), 0);
    for (std::size_t n = 0; n < seeds.size(); ++n) {
        const Coord c = seedVoxel(image, seeds[n]);
        typename GridT::ValueType value;
        if (!imageAcc.probeValue(c, value))
            throw Error(subject, "seed " + std::to_string(n + 1) + " at " + formatPoint(seeds[n].positionNm) +
                                     " nm is outside the volume");
        const auto found = classIndex.find(seeds[n].className);
        if (found == classIndex.end())
            throw Error(subject, "seed " + std::to_string(n + 1) + ": unknown class '" + seeds[n].className +
                                     "' (classes: " + classList(classes) + ")");
        const SegmentClass& k = classes[found->second];
        ++seedCount[found->second];
        if (double(value) >= k.minIntensity && double(value) <= k.maxIntensity) ++admitted[found->second];
        seedVoxels.push_back({c, std::uint32_t(found->second)});
    }
    for (std::size_t c = 0; c < classes.size(); ++c)
        if (seedCount[c] > 0 && admitted[c] == 0)
            throw Error(subject, "class '" + classes[c].name + "': its intensity range " + rangeText(classes[c]) +
                                     " admits none of its seeds");

    openvdb::FloatGrid::Ptr ownSpeed;
    if (!speedIn) ownSpeed = fastMarchingSpeed(image, options.alpha);
    const openvdb::FloatGrid& speed = speedIn ? *speedIn : *ownSpeed;
    if (speedIn && speedIn->tree().activeVoxelCount() < image.tree().activeVoxelCount())
        throw Error("(speed)", "the speed image does not cover the active voxels of the image");

    SegmentationResult result;
    result.labels = openvdb::Int32Grid::create(0);
    result.labels->setName("labels");
    result.labels->setTransform(image.transform().copy());
    setVolumeIndexBox(*result.labels, volumeIndexBox(image));
    result.labels->insertMeta(meta::kUnits, openvdb::StringMetadata("nm"));
    for (const auto& c : classes)
        result.labels->insertMeta("class_" + std::to_string(c.label), openvdb::StringMetadata(c.name));
    result.arrivalTime = openvdb::FloatGrid::create(0.0f);
    result.arrivalTime->setName("arrival_time");
    result.arrivalTime->setTransform(image.transform().copy());
    setVolumeIndexBox(*result.arrivalTime, volumeIndexBox(image));
    result.arrivalTime->insertMeta(meta::kUnits, openvdb::StringMetadata("nm"));

    MarchDomain<GridT> domain(image, speed);
    const Vec3d h = voxelSizeNm(image);

    std::priority_queue<FrontEntry, std::vector<FrontEntry>, std::greater<FrontEntry>> heap;
    std::set<std::pair<std::uint32_t, std::uint32_t>> distinctSeeds;
    for (const SeedVoxel& s : seedVoxels) {
        const VoxelRef v = domain.find(s.c);
        MarchBlock& block = domain.block(v.leaf);
        block.time[v.offset] = 0.0f;
        block.timed.setOn(v.offset);
        if (distinctSeeds.insert({FrontEntry::pack(v), s.classIndex}).second) heap.push({0.0f, FrontEntry::pack(v), s.classIndex});
    }
    std::vector<std::uint64_t> distinctSeedCount(classes.size(), 0);
    for (const auto& s : distinctSeeds) ++distinctSeedCount[s.second];

    // The frozen class voxel of label L at v + direction d, if any: its time.
    auto frozenTime = [&](const VoxelRef& v, int d, int L, double& t) {
        VoxelRef n;
        if (!domain.step(v, d, n)) return false;
        const MarchBlock* b = domain.blockIfAny(n.leaf);
        if (!b || !b->frozen.isOn(n.offset) || b->label[n.offset] != L) return false;
        t = double(b->time[n.offset]);
        return true;
    };
    // The Eikonal update from the frozen class voxels of label L: per axis the smaller
    // neighbour time, then sum_i ((T - a_i) / h_i)^2 = 1 / F^2 over the axes with a_i < T.
    auto eikonal = [&](const VoxelRef& w, int L, double f) {
        std::pair<double, double> a[3]; // (neighbour time, spacing)
        int m = 0;
        for (int axis = 0; axis < 3; ++axis) {
            double best = std::numeric_limits<double>::infinity(), t;
            if (frozenTime(w, 2 * axis, L, t)) best = t;
            if (frozenTime(w, 2 * axis + 1, L, t)) best = std::min(best, t);
            if (best < std::numeric_limits<double>::infinity()) a[m++] = {best, h[axis]};
        }
        for (int i = 1; i < m; ++i) // insertion sort of at most 3
            for (int j = i; j > 0 && a[j] < a[j - 1]; --j) std::swap(a[j], a[j - 1]);
        const double invF2 = 1.0 / (f * f);
        double t = a[0].first + a[0].second / f;
        double sa = 0.0, sb = 0.0, sc = 0.0;
        for (int k = 0; k < m; ++k) {
            if (k > 0 && t <= a[k].first) break;
            const double w2 = 1.0 / (a[k].second * a[k].second);
            sa += w2, sb += a[k].first * w2, sc += a[k].first * a[k].first * w2;
            if (k == 0) continue;
            const double disc = sb * sb - sa * (sc - invF2);
            if (disc < 0.0) break;
            t = (sb + std::sqrt(disc)) / sa;
        }
        return t;
    };

    constexpr float kMinSpeed = 1e-30f;
    Progress progress("fast marching", std::size_t(image.tree().activeVoxelCount()));
    std::size_t sinceProgress = 0;
    std::vector<std::uint64_t> voxels(classes.size(), 0), boundary(classes.size(), 0);
    while (!heap.empty()) {
        const FrontEntry e = heap.top();
        heap.pop();
        if (double(e.time) > options.maxArrivalTime) break;
        const VoxelRef ev = e.ref();
        MarchBlock& block = domain.block(ev.leaf);
        const std::uint32_t o = ev.offset;
        if (block.frozen.isOn(o)) continue;   // frozen already
        if (block.time[o] != e.time) continue; // stale: a smaller time is queued
        const SegmentClass& k = classes[e.classIndex];
        const double value = domain.intensity(ev);
        bool isBoundary = !(value >= k.minIntensity && value <= k.maxIntensity);
        for (int d = 0; d < 6 && !isBoundary; ++d) {
            VoxelRef n;
            if (!domain.step(ev, d, n)) continue;
            const MarchBlock* b = domain.blockIfAny(n.leaf);
            if (b && b->frozen.isOn(n.offset) && b->label[n.offset] > 0 && b->label[n.offset] != k.label) isBoundary = true;
        }
        block.frozen.setOn(o);
        block.label[o] = isBoundary ? -k.label : k.label;
        if (++sinceProgress == 4096) progress.advance(sinceProgress), sinceProgress = 0;
        if (isBoundary) {
            ++boundary[e.classIndex];
            continue;
        }
        ++voxels[e.classIndex];
        const double fc = std::max(domain.speed(ev), kMinSpeed);
        for (int d = 0; d < 6; ++d) {
            VoxelRef w;
            if (!domain.step(ev, d, w)) continue;
            MarchBlock& wb = domain.block(w.leaf);
            if (wb.frozen.isOn(w.offset)) continue;
            const double t = options.update == ArrivalUpdate::Eikonal
                ? eikonal(w, k.label, std::max(domain.speed(w), kMinSpeed))
                : double(e.time) + h[d / 2] / fc;
            const float tf = float(std::min(t, double(std::numeric_limits<float>::max())));
            if (wb.timed.isOn(w.offset) && !(tf < wb.time[w.offset])) continue;
            wb.time[w.offset] = tf;
            wb.timed.setOn(w.offset);
            heap.push({tf, FrontEntry::pack(w), e.classIndex});
        }
    }
    progress.advance(sinceProgress);

    // The frozen voxels into the output grids (voxels left in the heap after
    // maxArrivalTime are dropped).
    domain.writeFrozen(*result.labels, *result.arrivalTime);

    const double voxelVolume = h.x() * h.y() * h.z();
    for (std::size_t c = 0; c < classes.size(); ++c) {
        SegmentClassStats s;
        s.name = classes[c].name;
        s.label = classes[c].label;
        s.voxels = voxels[c];
        s.volumeNm3 = double(voxels[c]) * voxelVolume;
        s.boundaryVoxels = boundary[c];
        s.seeds = distinctSeedCount[c];
        result.boundaryVoxels += boundary[c];
        result.reachedVoxels += voxels[c] + boundary[c];
        result.classes.push_back(s);
    }
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return result;
}

template SegmentationResult multiSeededFastMarching<openvdb::FloatGrid>(const openvdb::FloatGrid&, const std::vector<Seed>&,
                                                                        const std::vector<SegmentClass>&,
                                                                        const FastMarchingOptions&, const openvdb::FloatGrid*);

openvdb::BoolGrid::Ptr classMask(const openvdb::Int32Grid& labels, int label, bool includeBoundary)
{
    auto mask = openvdb::BoolGrid::create(false);
    mask->setName("mask");
    mask->setTransform(labels.transform().copy());
    for (auto it = labels.beginMeta(); it != labels.endMeta(); ++it)
        if (it->first != openvdb::GridBase::META_GRID_NAME && it->first != openvdb::GridBase::META_GRID_CLASS)
            mask->insertMeta(it->first, *it->second);
    mask->tree().topologyUnion(labels.tree());
    mask->tree().voxelizeActiveTiles(true);
    const auto leaves = mutableLeaves(mask->tree());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.size()), [&](const tbb::blocked_range<std::size_t>& r) {
        auto acc = labels.getConstAccessor();
        for (std::size_t l = r.begin(); l != r.end(); ++l)
            for (openvdb::Index n = 0; n < openvdb::BoolTree::LeafNodeType::SIZE; ++n) {
                if (!leaves[l]->isValueOn(n)) continue;
                const int v = acc.getValue(leaves[l]->offsetToGlobalCoord(n));
                const bool in = v == label || (includeBoundary && v == -label);
                if (in) leaves[l]->setValueOn(n, true);
                else leaves[l]->setValueOff(n, false);
            }
    });
    openvdb::tools::pruneInactive(mask->tree());
    return mask;
}

} // namespace myomesh
