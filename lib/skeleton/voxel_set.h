#pragma once
/// \file voxel_set.h
/// Private to lib/skeleton: a sparse bit set of voxels in 8^3 blocks, the working copy
/// of a mask during thinning and topology counts. Only blocks holding voxels are stored
/// (64 bytes each); a dense table of block slots spans the blocks' bounding box padded by
/// one block, so every 26-neighbour of a stored voxel can be looked up without a range
/// check. The cost follows the object (about 1 bit per voxel of its blocks plus 4 bytes per
/// 512 voxels of its padded bounding box).
///
/// The 3x3x3 neighbourhood of a voxel is a 27-bit word: bit (dx+1) + 3 (dy+1) + 9 (dz+1).
#include "skeleton/active_tiles.h"
#include "skeleton/bit_ops.h"

#include <openvdb/openvdb.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstdint>
#include <vector>

namespace myomesh::skeleton_detail {

using openvdb::Coord;

constexpr int neighbourBit(int dx, int dy, int dz) { return (dx + 1) + 3 * (dy + 1) + 9 * (dz + 1); }
constexpr std::uint32_t kCentreBit = 1u << 13;

class VoxelSet {
public:
    struct Block {
        Coord origin;          // multiple of 8
        std::uint64_t word[8]; // word[z]: bit y * 8 + x
        std::uint32_t base;    // rank of the block's first voxel (after computeRanks)
    };

    VoxelSet() = default;

    /// The active voxels of a grid (any value type).
    template <typename GridT>
    explicit VoxelSet(const GridT& grid)
    {
        std::vector<Coord> origins;
        for (auto leaf = grid.tree().cbeginLeaf(); leaf; ++leaf)
            if (leaf->onVoxelCount()) origins.push_back(leaf->origin());
        // Active tiles: every voxel of the tile is on.
        std::vector<openvdb::CoordBBox> tiles;
        collectActiveTiles(grid.tree(), tiles, origins);
        allocate(origins);
        // Leaves fill their own blocks (one block per leaf: both are 8^3, aligned): parallel.
        std::vector<const typename GridT::TreeType::LeafNodeType*> leaves;
        for (auto leaf = grid.tree().cbeginLeaf(); leaf; ++leaf)
            if (leaf->onVoxelCount()) leaves.push_back(&*leaf);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.size()), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                Block& b = blocks_[slot(leaves[i]->origin())];
                for (auto v = leaves[i]->cbeginValueOn(); v; ++v) {
                    const Coord c = v.getCoord() - b.origin;
                    b.word[c.z()] |= std::uint64_t(1) << (c.y() * 8 + c.x());
                }
            }
        });
        for (const auto& box : tiles)
            for (auto it = box.begin(); it; ++it) set(*it);
    }

    /// An empty set with the same blocks as \p other.
    static VoxelSet sameBlocks(const VoxelSet& other)
    {
        VoxelSet s = other;
        for (auto& b : s.blocks_) std::fill(b.word, b.word + 8, 0);
        return s;
    }

    std::size_t blockCount() const { return blocks_.size(); }
    const std::vector<Block>& blocks() const { return blocks_; }
    const Block& block(std::size_t i) const { return blocks_[i]; }
    /// Slot of the block holding \p c, or -1 (c must lie in the padded box).
    int slotOf(const Coord& c) const { return slotTable_[tableIndex(c)]; }
    bool inPaddedBox(const Coord& c) const
    {
        return c.x() >= boxMin_.x() && c.y() >= boxMin_.y() && c.z() >= boxMin_.z() &&
               (c.x() - boxMin_.x()) < 8 * nb_[0] && (c.y() - boxMin_.y()) < 8 * nb_[1] && (c.z() - boxMin_.z()) < 8 * nb_[2];
    }
    /// Padded box in blocks: origin (voxels) and counts per axis.
    const Coord& paddedMin() const { return boxMin_; }
    const int* paddedBlocks() const { return nb_; }
    int tableSlot(std::size_t tableIdx) const { return slotTable_[tableIdx]; }
    std::size_t tableSize() const { return slotTable_.size(); }
    std::size_t tableIndex(const Coord& c) const
    {
        const int bx = (c.x() - boxMin_.x()) >> 3, by = (c.y() - boxMin_.y()) >> 3, bz = (c.z() - boxMin_.z()) >> 3;
        return (std::size_t(bz) * nb_[1] + by) * nb_[0] + bx;
    }

    bool test(const Coord& c) const
    {
        const int s = slotOf(c);
        if (s < 0) return false;
        const Block& b = blocks_[s];
        return (b.word[c.z() & 7] >> (((c.y() & 7) << 3) | (c.x() & 7))) & 1;
    }
    /// Sets a voxel; its block must exist.
    void set(const Coord& c)
    {
        Block& b = blocks_[slotOf(c)];
        b.word[c.z() & 7] |= std::uint64_t(1) << (((c.y() & 7) << 3) | (c.x() & 7));
    }
    void reset(const Coord& c)
    {
        const int s = slotOf(c);
        if (s < 0) return;
        blocks_[s].word[c.z() & 7] &= ~(std::uint64_t(1) << (((c.y() & 7) << 3) | (c.x() & 7)));
    }

    /// The 27-bit neighbourhood of \p c (c and its neighbours must lie in the padded box).
    std::uint32_t neighbourhood(const Coord& c) const
    {
        const int lx = c.x() & 7, ly = c.y() & 7, lz = c.z() & 7;
        std::uint32_t config = 0;
        if (lx >= 1 && lx <= 6 && ly >= 1 && ly <= 6 && lz >= 1 && lz <= 6) {
            const int s = slotOf(c);
            if (s < 0) return 0;
            const Block& b = blocks_[s];
            for (int dz = 0; dz < 3; ++dz) {
                const std::uint64_t w = b.word[lz - 1 + dz];
                for (int dy = 0; dy < 3; ++dy)
                    config |= std::uint32_t((w >> ((ly - 1 + dy) * 8 + lx - 1)) & 7) << (3 * dy + 9 * dz);
            }
            return config;
        }
        for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy) {
                const Coord r(c.x(), c.y() + dy, c.z() + dz);
                const int shift = 3 * (dy + 1) + 9 * (dz + 1);
                if (lx >= 1 && lx <= 6) {
                    const int s = slotOf(r);
                    if (s < 0) continue;
                    const std::uint64_t w = blocks_[s].word[r.z() & 7];
                    config |= std::uint32_t((w >> (((r.y() & 7) << 3) + lx - 1)) & 7) << shift;
                } else {
                    for (int dx = -1; dx <= 1; ++dx)
                        if (test(Coord(c.x() + dx, r.y(), r.z()))) config |= 1u << (shift + dx + 1);
                }
            }
        return config;
    }

    /// Voxels in block order, then z, y, x within a block.
    template <typename F>
    void forEach(F&& f) const
    {
        for (const Block& b : blocks_) forEachIn(b, f);
    }
    template <typename F>
    static void forEachIn(const Block& b, F&& f)
    {
        for (int z = 0; z < 8; ++z)
            for (std::uint64_t w = b.word[z]; w; w &= w - 1) {
                const int bit = __builtin_ctzll(w);
                f(Coord(b.origin.x() + (bit & 7), b.origin.y() + (bit >> 3), b.origin.z() + z));
            }
    }

    std::uint64_t count() const
    {
        std::uint64_t n = 0;
        for (const Block& b : blocks_)
            for (int z = 0; z < 8; ++z) n += popcount64(b.word[z]);
        return n;
    }

    /// Numbers the voxels 0..count()-1 in forEach order; rank() then maps a voxel to its number.
    std::uint64_t computeRanks()
    {
        std::uint64_t n = 0;
        for (Block& b : blocks_) {
            b.base = std::uint32_t(n);
            for (int z = 0; z < 8; ++z) n += popcount64(b.word[z]);
        }
        return n;
    }
    /// Rank of a voxel that is in the set (after computeRanks, with no change since).
    std::uint32_t rank(const Coord& c) const
    {
        const Block& b = blocks_[slotOf(c)];
        const int lz = c.z() & 7, bit = ((c.y() & 7) << 3) | (c.x() & 7);
        std::uint32_t r = b.base;
        for (int z = 0; z < lz; ++z) r += popcount64(b.word[z]);
        return r + popcount64(b.word[lz] & ((std::uint64_t(1) << bit) - 1));
    }

private:
    void allocate(std::vector<Coord>& origins)
    {
        std::sort(origins.begin(), origins.end());
        origins.erase(std::unique(origins.begin(), origins.end()), origins.end());
        if (origins.empty()) {
            boxMin_ = Coord(-8);
            nb_[0] = nb_[1] = nb_[2] = 3;
            slotTable_.assign(27, -1);
            return;
        }
        Coord lo = origins.front(), hi = origins.front();
        for (const Coord& o : origins) lo.minComponent(o), hi.maxComponent(o);
        boxMin_ = lo - Coord(8);
        for (int a = 0; a < 3; ++a) nb_[a] = (hi[a] - lo[a]) / 8 + 3;
        slotTable_.assign(std::size_t(nb_[0]) * nb_[1] * nb_[2], -1);
        blocks_.resize(origins.size());
        for (std::size_t i = 0; i < origins.size(); ++i) {
            blocks_[i].origin = origins[i];
            std::fill(blocks_[i].word, blocks_[i].word + 8, 0);
            blocks_[i].base = 0;
            slotTable_[tableIndex(origins[i])] = int(i);
        }
    }
    int slot(const Coord& origin) const { return slotTable_[tableIndex(origin)]; }

    std::vector<Block> blocks_;
    std::vector<int> slotTable_;
    Coord boxMin_{0};
    int nb_[3] = {0, 0, 0};
};

} // namespace myomesh::skeleton_detail
