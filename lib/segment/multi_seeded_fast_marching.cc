#include "segment/multi_seeded_fast_marching.h"

#include "core/error.h"
#include "core/progress.h"
#include "core/volume.h"
#include "segment/block_arena.h"
#include "segment/segment_common.h"

#include <openvdb/tools/Count.h>
#include <openvdb/tools/Prune.h>
#include <tbb/parallel_for.h>


#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <new>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <type_traits>
#include <unordered_map>

namespace myomesh {

using namespace segment_detail;
using openvdb::Coord;
using openvdb::Vec3d;

namespace {

/// What the speed F = exp(-alpha |grad I|) of a voxel needs beside its neighbours: alpha, the
/// [0, 255] normalisation of the intensities and the voxel size.
struct SpeedParameters {
    double alpha = 0.0, scale = 0.0, hmin = 1.0;
    Vec3d h{1.0};
    template <typename GridT>
    SpeedParameters(const GridT& image, double alphaIn) : alpha(alphaIn)
    {
        if (!(alpha >= 0.0) || !std::isfinite(alpha)) throw Error("--alpha", "must be a finite number >= 0");
        h = voxelSizeNm(image);
        hmin = std::min({h.x(), h.y(), h.z()});
        if (image.tree().activeVoxelCount() == 0) return;
        const auto range = openvdb::tools::minMax(image.tree());
        const double span = double(range.max()) - double(range.min());
        scale = span > 0.0 ? 255.0 / span : 0.0;
    }
    template <typename ValueT, typename ProbeT>
    float operator()(ValueT value, ProbeT&& probe) const
    {
        return float(std::exp(-alpha * gradientFromNeighbours(value, probe, h, hmin, scale).length()));
    }
};

} // namespace

template <typename GridT>
openvdb::FloatGrid::Ptr fastMarchingSpeed(const GridT& image, double alpha)
{
    const SpeedParameters speedOf(image, alpha);
    auto speed = openvdb::FloatGrid::create(0.0f);
    speed->setTransform(image.transform().copy());
    speed->setName("speed");
    speed->tree().topologyUnion(image.tree());
    speed->tree().voxelizeActiveTiles(true);
    if (image.tree().activeVoxelCount() == 0) return speed;
    const auto leaves = mutableLeaves(speed->tree());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.size()), [&](const tbb::blocked_range<std::size_t>& r) {
        auto acc = image.getConstAccessor();
        using ValueT = typename GridT::ValueType;
        for (std::size_t l = r.begin(); l != r.end(); ++l)
            for (auto it = leaves[l]->beginValueOn(); it; ++it) {
                const Coord c = it.getCoord();
                auto probe = [&](int axis, int step, ValueT& value) {
                    Coord n = c;
                    n[axis] += step;
                    return acc.probeValue(n, value);
                };
                it.setValue(speedOf(acc.getValue(c), probe));
            }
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

constexpr float kUnset = std::numeric_limits<float>::infinity();

/// The march's state of one voxel (24 bytes: what an update of the voxel reads, in one or two
/// cache lines). time: the tentative or final arrival time, +inf while none was set. state:
/// 0 unreached; L > 0 a frozen class voxel of label L; -(i + 1) a voxel with a tentative time
/// set by the front of class i (i < 2^29); outsideState(i) a voxel that the front of class i
/// reached outside i's range and that no other class has reached yet (not frozen: a class
/// whose range admits it takes it; left so, it is a boundary voxel of class i); kInactive an
/// inactive voxel (frozen for the march, never written); contactBoundaryState(i) a frozen
/// boundary voxel of class i next to another class (ContactVoxels::Boundary). speed: the voxel's
/// speed. axisMin: per axis the smaller time of the two neighbours that are frozen class
/// voxels of the class in state (+inf: none), kept up to date as they freeze, so that the
/// Eikonal update reads no neighbour.
struct MarchCell {
    float time;
    std::int32_t state;
    float speed;
    float axisMin[3];
};
static_assert(sizeof(MarchCell) == 24, "24-byte cells");
constexpr std::int32_t kMaxClasses = std::int32_t(1) << 29;
constexpr std::int32_t kInactive = -2 * kMaxClasses - 1;
inline bool isContactBoundary(std::int32_t state) { return state < kInactive && state >= -3 * kMaxClasses - 1; }
inline bool isFrozen(std::int32_t state) { return state > 0 || state == kInactive || isContactBoundary(state); }
inline bool isTentative(std::int32_t state) { return state < 0 && state >= -kMaxClasses; }
inline bool isOutside(std::int32_t state) { return state < -kMaxClasses && state >= -2 * kMaxClasses; }
inline bool isReached(std::int32_t state) { return state > 0 || isOutside(state) || isContactBoundary(state); }
/// A frozen boundary voxel of class i next to another class (ContactVoxels::Boundary).
inline std::int32_t contactBoundaryState(std::uint32_t classIndex) { return kInactive - 1 - std::int32_t(classIndex); }
inline std::uint32_t contactBoundaryClass(std::int32_t state) { return std::uint32_t(kInactive - 1 - state); }
inline std::int32_t tentativeState(std::uint32_t classIndex) { return -std::int32_t(classIndex) - 1; }
inline std::int32_t outsideState(std::uint32_t classIndex) { return -kMaxClasses - std::int32_t(classIndex) - 1; }
inline std::uint32_t outsideClass(std::int32_t state) { return std::uint32_t(-kMaxClasses - 1 - state); }

/// The march's state in one leaf of the image, allocated when the front first reaches the
/// leaf and given back once all its active voxels are frozen (their labels and times are
/// then in the output grids). The header holds what a popped voxel needs of its leaf, so
/// that the march reads the leaf's record only when it allocates the block.
template <typename ValueT>
struct alignas(64) MarchBlock {
    std::int32_t neighbour[6]; // the face neighbours' leaf indices (-1: none)
    std::uint32_t remaining;   // active voxels not frozen yet
    std::uint32_t leaf;        // the leaf's index (the arena moves blocks: blockOf_[leaf] follows)
    const ValueT* value;       // the leaf's values
    double minValue, maxValue; // their range (NaN when a value is NaN)
    MarchCell cell[512];       // 64-byte aligned, so that a z-row of 8 voxels spans 3 lines
    /// Whether every value of the leaf is in [lo, hi] (false when unsure).
    bool inside(double lo, double hi) const { return minValue >= lo && maxValue <= hi; }
};

/// What the march needs of one leaf, in one record: its active mask, its values, the given
/// speed values (null: computed from the values when the block is allocated), its face
/// neighbours (-1: none) and, once its block is given back, its leaves in the output grids
/// (where the labels and times of its frozen voxels are read from then).
template <typename ValueT>
struct LeafRecord {
    openvdb::util::NodeMask<3> active;
    const ValueT* value = nullptr;
    const float* speed = nullptr;
    const std::int32_t* label = nullptr; // output labels, once the block is given back
    const float* time = nullptr;         // output times, likewise
    std::int32_t neighbour[6] = {-1, -1, -1, -1, -1, -1};
};

/// The image's leaves with their face neighbours, the given speed leaves in the same order
/// (or what computing the speed needs) and the march blocks: neighbour steps are offset
/// arithmetic inside a leaf and one table look-up across a leaf face, with no tree traversal.
template <typename GridT>
class MarchDomain {
public:
    using LeafT = typename GridT::TreeType::LeafNodeType;
    using ValueT = typename GridT::ValueType;
    using Block = MarchBlock<ValueT>;
    static_assert(LeafT::DIM == 8, "8^3 leaves expected");
    static_assert(std::is_trivially_destructible<Block>::value, "blocks are freed with their chunk");

    /// Speeds from \p speed, or when it is null computed from the image with \p speedOf as
    /// the blocks are allocated (no speed grid beside the blocks: 4 bytes a voxel less); one
    /// of the two is given.
    MarchDomain(const GridT& image, const openvdb::FloatGrid* speed, const SpeedParameters* speedOf,
                openvdb::Int32Grid& labels, openvdb::FloatGrid& times, const std::vector<int>& classLabels)
        : image_(image), speedOf_(speedOf), labels_(labels), times_(times), classLabels_(classLabels)
    {
        for (auto it = image.tree().cbeginLeaf(); it; ++it) leaves_.push_back(&*it);
        if (leaves_.size() >= (std::size_t(1) << 23))
            throw Error("(input)", "too many leaves for the march (at most 2^23 leaves of 8^3 voxels)");
        index_.reserve(leaves_.size() * 2);
        for (std::size_t l = 0; l < leaves_.size(); ++l) index_.emplace(leaves_[l], std::uint32_t(l));
        records_.resize(leaves_.size());
        blockOf_.assign(leaves_.size(), nullptr);
        auto acc = image.getConstAccessor();
        for (std::size_t l = 0; l < leaves_.size(); ++l) {
            LeafRecord<ValueT>& r = records_[l];
            const Coord origin = leaves_[l]->origin();
            for (int d = 0; d < 6; ++d) {
                Coord o = origin;
                o[d / 2] += (d & 1) ? 8 : -8;
                const LeafT* n = acc.probeConstLeaf(o);
                r.neighbour[d] = n ? std::int32_t(index_.at(n)) : -1;
            }
            const auto* speedLeaf = speed ? speed->tree().probeConstLeaf(origin) : nullptr;
            if (speed && !speedLeaf && !leaves_[l]->isEmpty())
                throw Error("(speed)", "the speed image does not cover the active voxels of the image");
            r.active = leaves_[l]->getValueMask();
            r.value = leaves_[l]->buffer().data();
            r.speed = speedLeaf ? speedLeaf->buffer().data() : nullptr;
        }
        for (MarchCell& c : done_.cell) c = {kUnset, kInactive, 0.0f, {kUnset, kUnset, kUnset}};
        for (int d = 0; d < 6; ++d) done_.neighbour[d] = -1;
        done_.remaining = 0;
        done_.value = nullptr;
        done_.minValue = done_.maxValue = std::numeric_limits<double>::quiet_NaN();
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

    /// The voxel at \p v + direction D (-x, +x, -y, +y, -z, +z) if its leaf exists (active or
    /// not); \p neighbour: the face neighbours of v's leaf.
    template <int D>
    static bool step(const VoxelRef& v, const std::int32_t* neighbour, VoxelRef& n)
    {
        constexpr int shift = 6 - 3 * (D >> 1); // offset = x << 6 | y << 3 | z
        constexpr bool plus = (D & 1) != 0;
        const std::uint32_t local = (v.offset >> shift) & 7u;
        if (plus ? local < 7u : local > 0u) {
            n.leaf = v.leaf;
            n.offset = plus ? v.offset + (1u << shift) : v.offset - (1u << shift);
            return true;
        }
        const std::int32_t l = neighbour[D];
        if (l < 0) return false;
        n.leaf = std::uint32_t(l);
        n.offset = plus ? v.offset - (7u << shift) : v.offset + (7u << shift);
        return true;
    }
    template <int D>
    bool step(const VoxelRef& v, VoxelRef& n) const
    {
        return step<D>(v, records_[v.leaf].neighbour, n);
    }

    /// Prefetches the block header and cell of \p v (the first stage of prefetching a popped
    /// voxel's neighbourhood: the second one reads the header).
    void prefetchCell(const VoxelRef& v) const
    {
        const Block* b = blockOf_[v.leaf];
        __builtin_prefetch(b);
        __builtin_prefetch(&b->cell[v.offset]);
    }
    /// Prefetches the cells of the 6 neighbours of \p v (those in allocated blocks).
    void prefetchNeighbourhood(const VoxelRef& v) const
    {
        const Block* b = blockOf_[v.leaf];
        auto one = [&](auto dir) {
            VoxelRef n;
            if (!step<decltype(dir)::value>(v, b->neighbour, n)) return;
            const Block* nb = n.leaf == v.leaf ? b : blockOf_[n.leaf];
            if (!nb) return;
            const char* p = reinterpret_cast<const char*>(&nb->cell[n.offset]);
            __builtin_prefetch(p);
            __builtin_prefetch(p + sizeof(MarchCell) - 1);
        };
        one(std::integral_constant<int, 0>{});
        one(std::integral_constant<int, 1>{});
        one(std::integral_constant<int, 2>{});
        one(std::integral_constant<int, 3>{});
        one(std::integral_constant<int, 4>{});
        one(std::integral_constant<int, 5>{});
    }

    /// The block of \p leaf (null: not reached yet; done(): given back, every active voxel frozen).
    Block* blockOf(std::uint32_t leaf) const { return blockOf_[leaf]; }
    const Block* done() const { return &done_; }
    const LeafRecord<ValueT>& record(std::uint32_t leaf) const { return records_[leaf]; }

    /// The block of \p leaf, allocated if there is none yet.
    Block& block(std::uint32_t leaf)
    {
        Block* b = blockOf_[leaf];
        if (!b) b = allocate(leaf);
        return *b;
    }

    /// The block of the leaf of \p v if \p v is active (allocated if needed), else null.
    Block* activeBlock(const VoxelRef& v)
    {
        Block* b = blockOf_[v.leaf];
        if (b) return b;
        if (!records_[v.leaf].active.isOn(v.offset)) return nullptr;
        return allocate(v.leaf);
    }

    /// The label of the frozen voxel \p v (0 when it is not frozen or not reached) and,
    /// through \p time, its time.
    std::int32_t frozenLabel(const VoxelRef& v, float& time) const
    {
        const Block* b = blockOf_[v.leaf];
        if (!b) return 0;
        if (b == &done_) {
            const LeafRecord<ValueT>& r = records_[v.leaf];
            time = r.time[v.offset];
            return r.label[v.offset];
        }
        const MarchCell& c = b->cell[v.offset];
        time = c.time;
        return c.state > 0 ? c.state : 0;
    }

    /// Called when the last active voxel of \p leaf's block froze: its labels and times into
    /// the output grids, the block back to the arena.
    void retire(std::uint32_t leaf)
    {
        Block* b = blockOf_[leaf];
        auto* labelLeaf = labels_.tree().touchLeaf(leaves_[leaf]->origin());
        auto* timeLeaf = times_.tree().touchLeaf(leaves_[leaf]->origin());
        writeLeaf(*b, *labelLeaf, *timeLeaf);
        records_[leaf].label = labelLeaf->buffer().data();
        records_[leaf].time = timeLeaf->buffer().data();
        blockOf_[leaf] = &done_;
        arena_.giveBack(b);
        if (arena_.wantsCompaction()) arena_.compact([this](Block* moved) { blockOf_[moved->leaf] = moved; });
    }

    /// Adds to \p count[i] the voxels left outside class i's range (boundary voxels of class i
    /// that no other class took) of the blocks still held (a retired block has none).
    void countOutside(std::vector<std::uint64_t>& count) const
    {
        for (const Block* b : blockOf_)
            if (b && b != &done_)
                for (const MarchCell& c : b->cell)
                    if (isOutside(c.state)) ++count[outsideClass(c.state)];
    }

    /// The frozen voxels of the blocks still held into the output grids.
    void writeFrozen()
    {
        struct Out {
            const Block* block;
            openvdb::Int32Tree::LeafNodeType* labels;
            openvdb::FloatTree::LeafNodeType* times;
        };
        std::vector<Out> out;
        for (std::size_t l = 0; l < leaves_.size(); ++l) {
            const Block* b = blockOf_[l];
            if (!b || b == &done_ ||
                std::none_of(b->cell, b->cell + 512, [](const MarchCell& c) { return isReached(c.state); }))
                continue;
            out.push_back({b, labels_.tree().touchLeaf(leaves_[l]->origin()), times_.tree().touchLeaf(leaves_[l]->origin())});
        }
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, out.size()), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) writeLeaf(*out[i].block, *out[i].labels, *out[i].times);
        });
    }

private:
    Block* allocate(std::uint32_t leaf)
    {
        const LeafRecord<ValueT>& r = records_[leaf];
        Block* b = blockOf_[leaf] = arena_.make();
        std::copy(r.neighbour, r.neighbour + 6, b->neighbour);
        b->remaining = r.active.countOn();
        b->leaf = leaf;
        b->value = r.value;
        for (int n = 0; n < 512; ++n)
            b->cell[n] = {kUnset, r.active.isOn(n) ? 0 : kInactive, r.speed ? r.speed[n] : 0.0f, {kUnset, kUnset, kUnset}};
        if (!r.speed) // computed here, not kept in a grid beside the blocks: 4 bytes a voxel less
            for (auto it = r.active.beginOn(); it; ++it) b->cell[it.pos()].speed = speedAt(r, it.pos());
        double lo = std::numeric_limits<double>::infinity(), hi = -lo;
        bool nan = false;
        for (int n = 0; n < 512; ++n) {
            const double v = double(r.value[n]);
            nan |= std::isnan(v);
            lo = std::min(lo, v), hi = std::max(hi, v);
        }
        b->minValue = nan ? std::numeric_limits<double>::quiet_NaN() : lo;
        b->maxValue = nan ? std::numeric_limits<double>::quiet_NaN() : hi;
        return b;
    }

    /// fastMarchingSpeed's value at offset \p n of the leaf of \p r, from the leaf and its face
    /// neighbours' records.
    float speedAt(const LeafRecord<ValueT>& r, openvdb::Index n) const
    {
        auto probe = [&](int axis, int step, ValueT& value) {
            const openvdb::Index shift = openvdb::Index(6 - 3 * axis), stride = openvdb::Index(1) << shift;
            const openvdb::Index local = (n >> shift) & 7u;
            if (step < 0 ? local > 0u : local < 7u) {
                const openvdb::Index m = step < 0 ? n - stride : n + stride;
                value = r.value[m];
                return r.active.isOn(m);
            }
            const std::int32_t l = r.neighbour[2 * axis + (step > 0 ? 1 : 0)];
            if (l < 0) return false;
            const LeafRecord<ValueT>& q = records_[std::size_t(l)];
            const openvdb::Index m = step < 0 ? n + 7u * stride : n - 7u * stride;
            value = q.value[m];
            return q.active.isOn(m);
        };
        return (*speedOf_)(r.value[n], probe);
    }

    void writeLeaf(const Block& b, openvdb::Int32Tree::LeafNodeType& labels, openvdb::FloatTree::LeafNodeType& times) const
    {
        std::int32_t* label = labels.buffer().data();
        float* time = times.buffer().data();
        openvdb::util::NodeMask<3> frozen;
        for (openvdb::Index n = 0; n < 512; ++n) {
            const std::int32_t state = b.cell[n].state;
            if (!isReached(state)) continue;
            frozen.setOn(n);
            label[n] = state > 0 ? state
                                 : -classLabels_[isContactBoundary(state) ? contactBoundaryClass(state) : outsideClass(state)];
            time[n] = b.cell[n].time;
        }
        labels.setValueMask(frozen);
        times.setValueMask(frozen);
    }

    const GridT& image_;
    const SpeedParameters* speedOf_; // null when the speed is given
    openvdb::Int32Grid& labels_;
    openvdb::FloatGrid& times_;
    const std::vector<int>& classLabels_;
    std::vector<const LeafT*> leaves_;
    std::unordered_map<const void*, std::uint32_t> index_;
    std::vector<LeafRecord<ValueT>> records_;
    BlockArena<Block> arena_;
    std::vector<Block*> blockOf_; // null until the front reaches the leaf, &done_ once given back
    Block done_;                  // every voxel frozen and inactive: what a given-back block reads as
};

/// The front: a 4-ary min-heap of 8-byte keys (time bits << 32 | voxel), voxel = leaf index
/// << 9 | offset. Times are >= 0, so their IEEE bits order like the times and one integer
/// comparison orders by (time, voxel), a total order: ties are resolved the same way on every
/// run. Entries made stale by a smaller time stay in the heap and are skipped when popped.
/// The children of node k are 4k + 1 ... 4k + 4, stored 32-byte aligned (one cache line).
class FrontHeap {
public:
    FrontHeap() { grow(1024); }
    bool empty() const { return size_ == 0; }
    std::size_t size() const { return size_; }
    std::uint64_t top() const { return node_[0]; }
    static std::uint64_t key(float time, std::uint32_t voxel)
    {
        std::uint32_t bits;
        std::memcpy(&bits, &time, 4);
        return (std::uint64_t(bits) << 32) | voxel;
    }
    static float time(std::uint64_t key)
    {
        const std::uint32_t bits = std::uint32_t(key >> 32);
        float t;
        std::memcpy(&t, &bits, 4);
        return t;
    }
    void push(std::uint64_t k)
    {
        if (size_ == capacity_) grow(capacity_ * 2);
        std::uint64_t* a = node_;
        std::size_t i = size_++;
        while (i > 0) {
            const std::size_t parent = (i - 1) >> 2;
            if (a[parent] <= k) break;
            a[i] = a[parent];
            i = parent;
        }
        a[i] = k;
    }
    std::uint64_t pop()
    {
        std::uint64_t* a = node_;
        const std::uint64_t top = a[0];
        const std::uint64_t last = a[--size_];
        const std::size_t n = size_;
        std::size_t i = 0;
        for (;;) {
            const std::size_t c = 4 * i + 1;
            if (c + 3 < n) { // all four children
                std::size_t m = c;
                std::uint64_t mk = a[c];
                if (a[c + 1] < mk) m = c + 1, mk = a[c + 1];
                if (a[c + 2] < mk) m = c + 2, mk = a[c + 2];
                if (a[c + 3] < mk) m = c + 3, mk = a[c + 3];
                if (last <= mk) break;
                a[i] = mk;
                i = m;
            } else {
                if (c >= n) break;
                std::size_t m = c;
                std::uint64_t mk = a[c];
                for (std::size_t j = c + 1; j < n; ++j)
                    if (a[j] < mk) m = j, mk = a[j];
                if (last <= mk) break;
                a[i] = mk;
                i = m;
                break;
            }
        }
        a[i] = last;
        return top;
    }

private:
    void grow(std::size_t capacity)
    {
        // node k at storage[k + 3]: the children 4k + 1 ... 4k + 4 at 4(k + 1) ... 4(k + 1) + 3.
        auto storage = std::unique_ptr<std::uint64_t[], Free>(
            static_cast<std::uint64_t*>(std::aligned_alloc(64, ((capacity + 3) * 8 + 63) / 64 * 64)));
        if (!storage) throw std::bad_alloc();
        if (size_) std::memcpy(storage.get() + 3, node_, size_ * 8);
        storage_ = std::move(storage);
        node_ = storage_.get() + 3;
        capacity_ = capacity;
    }
    struct Free {
        void operator()(std::uint64_t* p) const { std::free(p); }
    };
    std::unique_ptr<std::uint64_t[], Free> storage_;
    std::uint64_t* node_ = nullptr;
    std::size_t size_ = 0, capacity_ = 0;
};

/// Lists of queue entries in 8 KB pages from one pool (2 MB chunks, like the blocks): a
/// bucket grows a page at a time and gives its pages back when it is served, so the queue's
/// memory is its entries' (vectors that double kept a third more spare; a cell-wide stack's
/// queue holds 100 M entries). The chunks are unmapped at the end.
class EntryPages {
public:
    static constexpr std::size_t kEntries = 1023;
    struct Page {
        Page* next;
        std::uint64_t entry[kEntries];
    };
    static_assert(sizeof(Page) == 8192, "8 KB pages");
    /// A list of pages, entries appended at the tail's cursor (a push touches the list and
    /// the entry's slot only).
    struct List {
        Page* head = nullptr;
        Page* tail = nullptr;
        std::uint64_t* cursor = nullptr;
        std::uint64_t* end = nullptr; // the tail's end
        bool empty() const { return head == nullptr; }
    };
    EntryPages() = default;
    EntryPages(const EntryPages&) = delete;
    EntryPages& operator=(const EntryPages&) = delete;
    ~EntryPages()
    {
        for (void* c : chunks_) munmap(c, kHugeChunkBytes);
    }

    void push(List& list, std::uint64_t key)
    {
        if (list.cursor == list.end) {
            Page* p = take();
            if (list.tail) list.tail->next = p;
            else list.head = p;
            list.tail = p;
            list.cursor = p->entry;
            list.end = p->entry + kEntries;
        }
        *list.cursor++ = key;
    }
    /// Calls \p f(entries, count) for each page of \p list in the order filled, giving the
    /// pages back as it goes; the list is then empty.
    template <typename F>
    void drain(List& list, F&& f)
    {
        const List l = list;
        list = {};
        for (Page* p = l.head; p;) {
            f(static_cast<const std::uint64_t*>(p->entry), p == l.tail ? std::size_t(l.cursor - p->entry) : kEntries);
            Page* next = p->next;
            p->next = free_;
            free_ = p;
            p = next;
        }
    }
    template <typename F>
    static void forEach(const List& list, F&& f)
    {
        for (const Page* p = list.head; p; p = p->next) {
            const std::size_t count = p == list.tail ? std::size_t(list.cursor - p->entry) : kEntries;
            for (std::size_t i = 0; i < count; ++i) f(p->entry[i]);
        }
    }

private:
    Page* take()
    {
        if (!free_) {
            chunks_.push_back(mapHugeChunk());
            Page* pages = static_cast<Page*>(chunks_.back());
            for (std::size_t i = kHugeChunkBytes / sizeof(Page); i-- > 0;) {
                pages[i].next = free_;
                free_ = &pages[i];
            }
        }
        Page* p = free_;
        free_ = p->next;
        p->next = nullptr;
        return p;
    }
    std::vector<void*> chunks_;
    Page* free_ = nullptr;
};

/// The front queue: the entries (FrontHeap keys) by bucket, a bucket being the time's IEEE
/// bits >> kShift (2^(23 - kShift) buckets per octave, monotone in the key). The bucket being
/// served is a sorted run; an entry pushed into it or an earlier bucket goes to a small
/// FrontHeap beside it; the entries of the next kWindow buckets are appended, unordered, to
/// their bucket; those beyond go to a far list that is redistributed when the window is used
/// up (buckets and far list in EntryPages). The run and the heap hold the smallest entries,
/// so pop() returns the smallest key, exactly as one heap over all entries would, while most
/// entries are only appended and sorted in small batches. When a bucket becomes the run, its
/// stale entries (Probe::live false: the voxel is frozen or has a smaller time now) are
/// dropped, their state fetched kAhead entries ahead; while the run is popped,
/// Probe::prefetchCell fetches the block header and cell of the voxel 2 kAhead places ahead
/// and Probe::prefetch the neighbourhood of the one kAhead places ahead (it reads the header).
template <typename Probe>
class FrontQueue {
public:
    static constexpr int kShift = 12;
    static constexpr std::uint32_t kWindow = 4096;
    static constexpr std::size_t kAhead = 32;

    explicit FrontQueue(Probe probe) : window_(kWindow), probe_(probe) {}
    bool empty() const { return size_ == 0; }
    std::size_t size() const { return size_; }

    void push(std::uint64_t key)
    {
        ++size_;
        const std::uint32_t b = bucketOf(key);
        if (b <= current_) heap_.push(key);
        else if (b < limit_) pages_.push(window_[b & (kWindow - 1)], key);
        else pages_.push(far_, key);
    }

    /// The smallest key into \p key; false when no live entry is left.
    bool pop(std::uint64_t& key)
    {
        if (next_ == run_.size() && heap_.empty() && !refill()) return false;
        --size_;
        if (next_ < run_.size() && (heap_.empty() || run_[next_] < heap_.top())) {
            if (next_ + 2 * kAhead < run_.size()) probe_.prefetchCell(run_[next_ + 2 * kAhead]);
            if (next_ + kAhead < run_.size()) probe_.prefetch(run_[next_ + kAhead]);
            key = run_[next_++];
        } else {
            key = heap_.pop();
        }
        return true;
    }

private:
    static std::uint32_t bucketOf(std::uint64_t key) { return std::uint32_t(key >> (32 + kShift)); }

    /// Moves the live entries of \p bucket into the run (false: none).
    bool take(EntryPages::List& bucket)
    {
        run_.clear();
        std::size_t n = 0;
        pages_.drain(bucket, [&](const std::uint64_t* entry, std::size_t count) {
            for (std::size_t i = 0; i < count && i < kAhead; ++i) probe_.prefetchState(entry[i]);
            for (std::size_t i = 0; i < count; ++i) {
                if (i + kAhead < count) probe_.prefetchState(entry[i + kAhead]);
                if (probe_.live(entry[i])) run_.push_back(entry[i]);
            }
            n += count;
        });
        size_ -= n - run_.size();
        std::sort(run_.begin(), run_.end());
        next_ = 0;
        for (std::size_t i = 0; i < 2 * kAhead && i < run_.size(); ++i) probe_.prefetchCell(run_[i]);
        for (std::size_t i = 0; i < kAhead && i < run_.size(); ++i) probe_.prefetch(run_[i]);
        return !run_.empty();
    }

    /// Makes the next bucket with a live entry the run (false: none left).
    bool refill()
    {
        run_.clear();
        next_ = 0;
        for (;;) {
            while (current_ + 1 < limit_) {
                if (size_ == 0) return false;
                ++current_;
                auto& bucket = window_[current_ & (kWindow - 1)];
                if (!bucket.empty() && take(bucket)) return true;
            }
            if (far_.empty()) return false;
            // The window is used up: start a new one at the far list's smallest bucket
            // (the queue is not empty, so the far list is not).
            std::uint32_t base = std::numeric_limits<std::uint32_t>::max();
            EntryPages::forEach(far_, [&](std::uint64_t k) { base = std::min(base, bucketOf(k)); });
            current_ = base - 1; // base > the old limit > 0
            limit_ = std::uint32_t(std::min<std::uint64_t>(std::uint64_t(base) + kWindow, std::numeric_limits<std::uint32_t>::max()));
            EntryPages::List later;
            pages_.drain(far_, [&](const std::uint64_t* entry, std::size_t count) {
                for (std::size_t i = 0; i < count; ++i) {
                    const std::uint32_t b = bucketOf(entry[i]);
                    pages_.push(b < limit_ ? window_[b & (kWindow - 1)] : later, entry[i]);
                }
            });
            far_ = later;
        }
    }

    EntryPages pages_;
    FrontHeap heap_;
    std::vector<std::uint64_t> run_;
    std::size_t next_ = 0;
    std::vector<EntryPages::List> window_;
    Probe probe_;
    EntryPages::List far_;
    // run_ and heap_: buckets <= current_; window_: buckets in (current_, limit_); far_: the rest
    std::uint32_t current_ = 0, limit_ = kWindow;
    std::size_t size_ = 0;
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
    if (classes.size() >= std::size_t(kMaxClasses)) throw Error("--classes", "too many classes");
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

    std::optional<SpeedParameters> speedOf; // what computing the speed needs, when it is not given
    if (!speedIn) speedOf.emplace(image, options.alpha);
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

    std::vector<int> classLabels;
    for (const auto& c : classes) classLabels.push_back(c.label);
    MarchDomain<GridT> domain(image, speedIn, speedOf ? &*speedOf : nullptr, *result.labels, *result.arrivalTime, classLabels);
    using Block = typename MarchDomain<GridT>::Block;
    const Vec3d h = voxelSizeNm(image);

    // The heap holds one live entry per timed voxel (the one whose time is the voxel's time;
    // the class is the one in the voxel's label slot), so popping by (time, voxel) pops the
    // same sequence as a heap of (time, voxel, class) entries would.
    struct Probe {
        MarchDomain<GridT>* domain;
        static VoxelRef voxel(std::uint64_t key) { return {std::uint32_t(key) >> 9, std::uint32_t(key) & 511u}; }
        void prefetchState(std::uint64_t key) const
        {
            __builtin_prefetch(&domain->blockOf(std::uint32_t(key) >> 9)->cell[key & 511u]);
        }
        bool live(std::uint64_t key) const
        {
            const MarchCell& c = domain->blockOf(std::uint32_t(key) >> 9)->cell[key & 511u];
            return !isFrozen(c.state) && std::uint32_t(key >> 32) == FrontHeap::key(c.time, 0) >> 32;
        }
        void prefetchCell(std::uint64_t key) const { domain->prefetchCell(voxel(key)); }
        void prefetch(std::uint64_t key) const { domain->prefetchNeighbourhood(voxel(key)); }
    };
    FrontQueue<Probe> heap(Probe{&domain});
    std::set<std::pair<std::uint32_t, std::uint32_t>> distinctSeeds;
    for (const SeedVoxel& s : seedVoxels) {
        const VoxelRef v = domain.find(s.c);
        Block& block = domain.block(v.leaf);
        const std::uint32_t packed = (v.leaf << 9) | v.offset;
        if (!distinctSeeds.insert({packed, s.classIndex}).second) continue;
        const std::int32_t tag = tentativeState(s.classIndex);
        MarchCell& cell = block.cell[v.offset];
        if (cell.state != 0) { // another class's seed: the smallest class index first
            cell.state = std::max(cell.state, tag);
            continue;
        }
        cell.time = 0.0f, cell.state = tag;
        heap.push(FrontHeap::key(0.0f, packed));
    }
    std::vector<std::uint64_t> distinctSeedCount(classes.size(), 0);
    for (const auto& s : distinctSeeds) ++distinctSeedCount[s.second];
    // With the seeds of one class only, no voxel can have a frozen neighbour of another class.
    const bool severalFronts = std::count_if(distinctSeedCount.begin(), distinctSeedCount.end(), [](std::uint64_t n) { return n > 0; }) > 1;

    using D0 = std::integral_constant<int, 0>;
    using D1 = std::integral_constant<int, 1>;
    using D2 = std::integral_constant<int, 2>;
    using D3 = std::integral_constant<int, 3>;
    using D4 = std::integral_constant<int, 4>;
    using D5 = std::integral_constant<int, 5>;
    const double inverseH2[3] = {1.0 / (h[0] * h[0]), 1.0 / (h[1] * h[1]), 1.0 / (h[2] * h[2])};
    // The Eikonal update from the per-axis smaller times of the frozen neighbours of one class
    // (+inf: none): sum_i ((T - a_i) / h_i)^2 = 1 / F^2 over the axes with a_i < T, taking the
    // axes by increasing (a_i, h_i) and stopping at the first one with T <= a_i. Unrolled (an
    // axis without a time sorts last and stops the sum), with the same operations in the same
    // order as the loop over the axes it replaces, so the times are the same to the bit.
    struct Axis {
        double a, h, w2; // neighbour time, spacing, 1 / spacing^2
    };
    auto eikonal = [&](const float* axisMin, double f) {
        Axis x[3] = {{double(axisMin[0]), h[0], inverseH2[0]},
                     {double(axisMin[1]), h[1], inverseH2[1]},
                     {double(axisMin[2]), h[2], inverseH2[2]}};
        auto order = [](Axis& p, Axis& q) { // the insertion sort's compare-and-swap (stable)
            if (q.a < p.a || (q.a == p.a && q.h < p.h)) std::swap(p, q);
        };
        order(x[0], x[1]);
        order(x[1], x[2]);
        order(x[0], x[1]);
        double t = x[0].a + x[0].h / f;
        if (t <= x[1].a) return t;
        const double invF2 = 1.0 / (f * f);
        double sa = x[0].w2, sb = x[0].a * x[0].w2, sc = x[0].a * x[0].a * x[0].w2;
        sa += x[1].w2, sb += x[1].a * x[1].w2, sc += x[1].a * x[1].a * x[1].w2;
        double disc = sb * sb - sa * (sc - invF2);
        if (disc < 0.0) return t;
        t = (sb + std::sqrt(disc)) / sa;
        if (t <= x[2].a) return t;
        sa += x[2].w2, sb += x[2].a * x[2].w2, sc += x[2].a * x[2].a * x[2].w2;
        disc = sb * sb - sa * (sc - invF2);
        if (disc < 0.0) return t;
        return (sb + std::sqrt(disc)) / sa;
    };
    // The per-axis smaller times of the frozen class voxels of label L around w, read from
    // the neighbours: for a voxel whose cell holds another class's (rare: where fronts of two
    // classes meet).
    auto classAxisMin = [&](const VoxelRef& w, int L, float* axisMin) {
        auto one = [&](auto dir) {
            constexpr int D = decltype(dir)::value;
            VoxelRef n;
            float t;
            if (domain.template step<D>(w, n) && domain.frozenLabel(n, t) == L) axisMin[D / 2] = std::min(axisMin[D / 2], t);
        };
        axisMin[0] = axisMin[1] = axisMin[2] = kUnset;
        one(D0{}), one(D1{}), one(D2{}), one(D3{}), one(D4{}), one(D5{});
    };

    constexpr float kMinSpeed = 1e-30f;
    const bool eikonalUpdate = options.update == ArrivalUpdate::Eikonal;
    Progress progress("fast marching", std::size_t(image.tree().activeVoxelCount()));
    std::size_t sinceProgress = 0;
    std::vector<std::uint64_t> voxels(classes.size(), 0), boundary(classes.size(), 0);
    MarchCell none = {kUnset, kInactive, 0.0f, {kUnset, kUnset, kUnset}}; // what a missing neighbour reads as
    std::uint64_t key;
    while (heap.pop(key)) {
        const float time = FrontHeap::time(key);
        if (double(time) > options.maxArrivalTime) break;
        const VoxelRef ev = Probe::voxel(key);
        Block& block = *domain.blockOf(ev.leaf);
        const std::uint32_t o = ev.offset;
        MarchCell& cell = block.cell[o];
        if (!isTentative(cell.state)) continue;                                      // frozen already (or given back)
        if (std::uint32_t(key >> 32) != FrontHeap::key(cell.time, 0) >> 32) continue; // stale
        const std::uint32_t classIndex = std::uint32_t(-cell.state - 1);
        const SegmentClass& k = classes[classIndex];
        const int K = k.label;
        if (!block.inside(k.minIntensity, k.maxIntensity)) {
            // Only a seed (or a NaN value) can be outside its class's range here: fronts enter
            // no such voxel. It is left to the other classes, like any voxel a front reaches
            // outside its range.
            const double value = double(block.value[o]);
            if (!(value >= k.minIntensity && value <= k.maxIntensity)) {
                cell.state = outsideState(classIndex);
                continue;
            }
        }
        // A voxel next to a frozen voxel of another class does not expand (its front reaches no
        // new voxel from it, so that a front that meets another class stops there and does not
        // creep along that class's surface); it is a class voxel or a boundary voxel as
        // options.contact says.
        bool contact = false;
        if (severalFronts) {
            auto otherClass = [&](auto dir) {
                VoxelRef n;
                float t;
                if (!MarchDomain<GridT>::template step<decltype(dir)::value>(ev, block.neighbour, n)) return false;
                const std::int32_t label = domain.frozenLabel(n, t);
                return label > 0 && label != K;
            };
            contact = otherClass(D0{}) || otherClass(D1{}) || otherClass(D2{}) || otherClass(D3{}) ||
                      otherClass(D4{}) || otherClass(D5{});
        }
        const bool contactBoundary = contact && options.contact == ContactVoxels::Boundary;
        cell.state = contactBoundary ? contactBoundaryState(classIndex) : K;
        if (++sinceProgress == 4096) progress.advance(sinceProgress), sinceProgress = 0;
        const bool lastOfBlock = --block.remaining == 0;
        if (contactBoundary) {
            ++boundary[classIndex];
            if (lastOfBlock) domain.retire(ev.leaf);
            continue;
        }
        ++voxels[classIndex];
        const std::int32_t tag = tentativeState(classIndex);
        const std::int32_t outsideTag = outsideState(classIndex);
        const double speedHere = double(std::max(cell.speed, kMinSpeed)); // for the node-weighted update
        // First the 6 neighbours' cells and states: six independent loads, issued before any
        // branch on what they hold (a missing or inactive neighbour reads as a frozen cell).
        MarchCell* nc[6];
        Block* nb[6];
        std::uint32_t nkey[6];
        std::int32_t ns[6];
        auto gather = [&](auto dir) {
            constexpr int D = decltype(dir)::value;
            VoxelRef w;
            Block* wb = nullptr;
            if (MarchDomain<GridT>::template step<D>(ev, block.neighbour, w))
                wb = w.leaf == ev.leaf ? &block : domain.activeBlock(w);
            nb[D] = wb;
            nc[D] = wb ? &wb->cell[w.offset] : &none;
            nkey[D] = (w.leaf << 9) | w.offset;
            ns[D] = nc[D]->state;
        };
        gather(D0{}), gather(D1{}), gather(D2{}), gather(D3{}), gather(D4{}), gather(D5{});
        auto update = [&](auto dir) {
            constexpr int D = decltype(dir)::value;
            if (isFrozen(ns[D])) return; // frozen, inactive, missing, or in a given-back block
            if (contact && ns[D] != tag) return; // a contact voxel only updates its front's voxels
            MarchCell& wc = *nc[D];
            // A voxel outside this class's range is not entered: it is left to the other
            // classes, and recorded as this class's boundary voxel if it is still unreached.
            bool outside = false;
            if (!nb[D]->inside(k.minIntensity, k.maxIntensity)) {
                const double value = double(nb[D]->value[nkey[D] & 511u]);
                outside = !(value >= k.minIntensity && value <= k.maxIntensity);
            }
            const std::int32_t own = outside ? outsideTag : tag;
            double t;
            bool take = false; // an outside voxel of another class: this class takes it
            if (!eikonalUpdate) {
                if (outside && ns[D] != 0 && ns[D] != own) return;
                t = double(time) + h[D / 2] / speedHere;
                take = !outside && isOutside(ns[D]);
            } else if (ns[D] == own || ns[D] == 0) {
                // This class's times are in the cell (none yet when unreached). When this voxel
                // does not lower its axis's time (a voxel frozen earlier on the other side
                // did), the update is the one made when the times last changed: no new time.
                float& m = wc.axisMin[D / 2];
                if (!(time < m)) return;
                m = time;
                t = eikonal(wc.axisMin, std::max(wc.speed, kMinSpeed));
            } else if (outside) {
                return; // another class has a time for it, or has it as its boundary voxel
            } else { // the cell holds another class's times: this class's from the neighbours
                float axisMin[3];
                classAxisMin(Probe::voxel(nkey[D]), K, axisMin);
                t = eikonal(axisMin, std::max(wc.speed, kMinSpeed));
                const float tf = float(std::min(t, double(std::numeric_limits<float>::max())));
                take = isOutside(ns[D]);
                if (take || tf < wc.time) std::copy(axisMin, axisMin + 3, wc.axisMin); // this class takes the cell
            }
            const float tf = float(std::min(t, double(std::numeric_limits<float>::max())));
            if (!take && !(tf < wc.time)) return; // +inf while unset
            wc.time = tf, wc.state = own;
            if (!outside) heap.push(FrontHeap::key(tf, nkey[D]));
        };
        update(D0{});
        update(D1{});
        update(D2{});
        update(D3{});
        update(D4{});
        update(D5{});
        if (lastOfBlock) domain.retire(ev.leaf);
    }
    progress.advance(sinceProgress);

    // The frozen voxels of the blocks still held into the output grids (voxels left in the
    // heap after maxArrivalTime are dropped).
    domain.countOutside(boundary);
    domain.writeFrozen();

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
