#pragma once
/// \file preprocess_common.h
/// Internal helpers of the pre-processing filters (not part of the public interface):
/// the leaf list, the dense padded neighbourhood of a leaf, the mask test, the active
/// intensity range and the checks every filter makes on its input.
#include "core/error.h"

#include "core/leaf_list.h"

#include <openvdb/openvdb.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>
#include <vector>

namespace myomesh::preprocess_detail {

using myomesh::constLeaves;
using myomesh::mutableLeaves;

/// The output grid of a filter: a deep copy of the input (same transform, name and
/// metadata, file_min/file_max included) with active tiles turned into leaf voxels, so
/// the filters only ever deal with leaves. The active voxel set is unchanged.
template <typename GridT>
typename GridT::Ptr makeOutputGrid(const GridT& input)
{
    typename GridT::Ptr out = input.deepCopy();
    out->tree().voxelizeActiveTiles(true);
    return out;
}

/// Throws the "no active voxels" error for an empty input.
template <typename GridT>
void requireActiveVoxels(const GridT& input)
{
    if (input.tree().activeVoxelCount() == 0)
        throw Error("(input)", "the volume has no active voxels");
}

struct ValueRange {
    double min = 0.0, max = 0.0;
    bool constant() const { return !(max > min); }
};

/// Minimum and maximum of the active voxels (of a voxelized tree). Min and max do not
/// depend on the order of combination, so this is deterministic.
template <typename TreeT>
ValueRange activeValueRange(const TreeT& tree)
{
    const auto leaves = constLeaves(tree);
    std::vector<ValueRange> partial(leaves.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size()), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i != r.end(); ++i) {
            double lo = std::numeric_limits<double>::infinity(), hi = -lo;
            for (auto v = leaves[i]->cbeginValueOn(); v; ++v) {
                lo = std::min(lo, double(*v));
                hi = std::max(hi, double(*v));
            }
            partial[i] = {lo, hi};
        }
    });
    ValueRange r{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
    for (const auto& p : partial) {
        r.min = std::min(r.min, p.min);
        r.max = std::max(r.max, p.max);
    }
    // Active tiles (not voxelized yet) count too.
    auto tile = tree.cbeginValueOn();
    tile.setMaxDepth(TreeT::ValueOnCIter::LEAF_DEPTH - 1);
    for (; tile; ++tile) {
        r.min = std::min(r.min, double(*tile));
        r.max = std::max(r.max, double(*tile));
    }
    return r;
}

/// Which voxels of the leaf at \p origin a filter may change: all of them without a mask,
/// else those active in the mask. Returns a 512-bit mask in leaf offset order.
using LeafMask = openvdb::util::NodeMask<3>;
inline LeafMask writableVoxels(const openvdb::BoolGrid::ConstAccessor* mask, const openvdb::Coord& origin)
{
    if (!mask) return LeafMask(true);
    if (const auto* leaf = mask->probeConstLeaf(origin)) return leaf->getValueMask();
    return LeafMask(mask->isValueOn(origin));
}

/// A dense copy of a leaf (or of a box of leaves) and its surroundings: values and active
/// flags of the (8 lx + 2 pad) x (8 ly + 2 pad) x (8 lz + 2 pad) voxels around the box of
/// lx x ly x lz leaves whose lowest corner is \p origin, index ((x * ny) + y) * nz + z with
/// x, y, z from 0 (= origin - pad); one leaf by default, a cube of edge n(). Gathered leaf
/// by leaf (one probe per neighbouring leaf, contiguous copies along z), so filters read
/// neighbours from cache, not the tree.
template <typename GridT>
class PaddedBlock {
public:
    using ValueT = typename GridT::ValueType;
    using LeafT = typename GridT::TreeType::LeafNodeType;

    explicit PaddedBlock(int pad, const openvdb::Coord& leaves = openvdb::Coord(1))
        : pad_(pad), core_(leaves.x() * 8, leaves.y() * 8, leaves.z() * 8),
          dims_(core_.offsetBy(2 * pad)), values_(size_t(dims_.x()) * dims_.y() * dims_.z()), active_(values_.size())
    {
    }

    int pad() const { return pad_; }
    /// The edge length of a cubic block (one leaf, or a cube of leaves).
    int n() const { return dims_.x(); }
    /// Voxels along x, y, z.
    const openvdb::Coord& dims() const { return dims_; }
    size_t index(int x, int y, int z) const { return (size_t(x) * dims_.y() + size_t(y)) * dims_.z() + size_t(z); }
    float* values() { return values_.data(); }
    const float* values() const { return values_.data(); }
    std::uint8_t* active() { return active_.data(); }
    const std::uint8_t* active() const { return active_.data(); }
    /// True when every voxel of the block is active (the common case inside a dense volume).
    bool allActive() const { return allActive_; }

    void gather(const typename GridT::ConstAccessor& acc, const openvdb::Coord& origin)
    {
        const openvdb::Coord lo = origin.offsetBy(-pad_), hi = origin + core_.offsetBy(pad_ - 1);
        const auto floor8 = [](int v) { return v & ~7; };
        // First the leaves (or tiles) the block overlaps: when all are fully active, the
        // active flags are one fill and the values whole rows.
        sources_.clear();
        bool allOn = true;
        for (int lx = floor8(lo.x()); lx <= hi.x(); lx += 8)
            for (int ly = floor8(lo.y()); ly <= hi.y(); ly += 8)
                for (int lz = floor8(lo.z()); lz <= hi.z(); lz += 8) {
                    const openvdb::Coord leafOrigin(lx, ly, lz);
                    Source src{leafOrigin, acc.probeConstLeaf(leafOrigin), 0.0f, false};
                    if (src.leaf) allOn = allOn && src.leaf->getValueMask().isOn();
                    else {
                        src.tileValue = float(acc.getValue(leafOrigin));
                        src.tileOn = acc.isValueOn(leafOrigin);
                        allOn = allOn && src.tileOn;
                    }
                    sources_.push_back(src);
                }
        if (allOn) std::fill(active_.begin(), active_.end(), std::uint8_t(1));
        allActive_ = true;
        for (const Source& src : sources_) {
            const int lx = src.origin.x(), ly = src.origin.y(), lz = src.origin.z();
            const int x0 = std::max(lx, lo.x()), x1 = std::min(lx + 7, hi.x());
            const int y0 = std::max(ly, lo.y()), y1 = std::min(ly + 7, hi.y());
            const int z0 = std::max(lz, lo.z()), z1 = std::min(lz + 7, hi.z());
            const int nz = z1 - z0 + 1;
            if (const LeafT* leaf = src.leaf) {
                const ValueT* data = leaf->buffer().data();
                const auto& vm = leaf->getValueMask();
                if (vm.isOn()) { // the common case in dense data: rows, no mask tests
                    for (int x = x0; x <= x1; ++x)
                        for (int y = y0; y <= y1; ++y) {
                            const openvdb::Index off = ((x - lx) << 6) | ((y - ly) << 3) | (z0 - lz);
                            const size_t b = index(x - lo.x(), y - lo.y(), z0 - lo.z());
                            copyRow(data + off, values_.data() + b, nz);
                            if (!allOn) std::fill_n(active_.begin() + std::ptrdiff_t(b), nz, std::uint8_t(1));
                        }
                    continue;
                }
                for (int x = x0; x <= x1; ++x)
                    for (int y = y0; y <= y1; ++y) {
                        const openvdb::Index off = ((x - lx) << 6) | ((y - ly) << 3) | (z0 - lz);
                        const size_t b = index(x - lo.x(), y - lo.y(), z0 - lo.z());
                        for (int k = 0; k < nz; ++k) {
                            values_[b + k] = float(data[off + k]);
                            const bool on = vm.isOn(off + k);
                            active_[b + k] = on;
                            allActive_ = allActive_ && on;
                        }
                    }
            } else {
                // A tile (or background) covers the whole leaf-sized region.
                allActive_ = allActive_ && src.tileOn;
                for (int x = x0; x <= x1; ++x)
                    for (int y = y0; y <= y1; ++y) {
                        const size_t b = index(x - lo.x(), y - lo.y(), z0 - lo.z());
                        std::fill_n(values_.begin() + std::ptrdiff_t(b), nz, src.tileValue);
                        if (!allOn) std::fill_n(active_.begin() + std::ptrdiff_t(b), nz, std::uint8_t(src.tileOn));
                    }
            }
        }
    }

private:
    // A row of n <= 8 values; whole rows of float grids as one fixed-size copy.
    static void copyRow(const ValueT* from, float* to, int n)
    {
        if constexpr (std::is_same<ValueT, float>::value) {
            if (n == 8) {
                std::memcpy(to, from, 8 * sizeof(float));
                return;
            }
        }
        for (int k = 0; k < n; ++k) to[k] = float(from[k]);
    }
    struct Source { // a leaf, or the tile (or background) at origin when leaf is null
        openvdb::Coord origin;
        const LeafT* leaf;
        float tileValue;
        bool tileOn;
    };
    int pad_;
    openvdb::Coord core_, dims_;
    std::vector<Source> sources_;
    std::vector<float> values_;
    std::vector<std::uint8_t> active_;
    bool allActive_ = false;
};

} // namespace myomesh::preprocess_detail
