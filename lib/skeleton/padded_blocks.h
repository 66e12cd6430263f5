#pragma once
/// \file padded_blocks.h
/// Private to lib/skeleton: a voxel set as its 8^3 blocks in (z, y, x) order of their
/// origins, each stored with a one-voxel apron copied from its neighbour blocks: 10 x 10 rows
/// (z, y = -1..8) of 10 bits (x = -1..8), 208 bytes a block. The 3x3x3 neighbourhood of any
/// voxel is three unaligned 64-bit loads from its own block, with no block lookup, and the
/// 6-neighbours of a whole row are rows. Deleting a voxel clears it in its block and in the
/// aprons that hold it (one block for 42% of the voxels, at most eight).
///
/// Only blocks holding voxels are stored; a table of block slots spans their bounding box
/// padded by one block, and each block lists its 26 neighbours' slots (-1: no voxels there).
/// The 3x3x3 neighbourhood word: bit (dx+1) + 3 (dy+1) + 9 (dz+1), the centre is bit 13.
#include "skeleton/active_tiles.h"
#include "skeleton/bit_ops.h"

#include <openvdb/openvdb.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

namespace myomesh::skeleton_detail {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "neighbourhoods are gathered by little-endian row loads");

class PaddedBlocks {
public:
    static constexpr int kStride = 104; // 100 rows + slack: a 64-bit load at the last row reads 3 more
    using Coord = openvdb::Coord;

    /// The active voxels of a bool grid (leaves and active tiles).
    explicit PaddedBlocks(const openvdb::BoolGrid& grid)
    {
        std::vector<Coord> origins;
        std::vector<const openvdb::BoolTree::LeafNodeType*> leaves;
        std::vector<openvdb::CoordBBox> tiles;
        for (auto leaf = grid.tree().cbeginLeaf(); leaf; ++leaf)
            if (!leaf->isEmpty()) origins.push_back(leaf->origin()), leaves.push_back(&*leaf);
        collectActiveTiles(grid.tree(), tiles, origins);
        std::sort(origins.begin(), origins.end(), [](const Coord& a, const Coord& b) {
            return a.z() != b.z() ? a.z() < b.z() : a.y() != b.y() ? a.y() < b.y() : a.x() < b.x();
        });
        origins.erase(std::unique(origins.begin(), origins.end()), origins.end());
        origins_.swap(origins);
        const std::size_t n = origins_.size();
        if (n) {
            Coord lo = origins_.front(), hi = origins_.front();
            for (const Coord& o : origins_) lo.minComponent(o), hi.maxComponent(o);
            boxMin_ = lo - Coord(8);
            for (int a = 0; a < 3; ++a) nb_[a] = (hi[a] - lo[a]) / 8 + 3;
        }
        slotTable_.assign(std::size_t(nb_[0]) * nb_[1] * nb_[2], -1);
        for (std::size_t i = 0; i < n; ++i) slotTable_[tableIndex(origins_[i])] = int(i);
        neighbours_.assign(n * 27, -1);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i)
                for (int k = 0; k < 27; ++k) // the padded box holds every neighbour
                    neighbours_[i * 27 + k] = slotOf(origins_[i] + Coord(8 * (k % 3 - 1), 8 * (k / 3 % 3 - 1), 8 * (k / 9 - 1)));
        });
        // Interior words (word z: bit 8 y + x); VDB leaf masks are x-major.
        std::vector<std::uint64_t> words(n * 8, 0);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.size()), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                std::uint64_t vdb[8];
                for (int x = 0; x < 8; ++x) vdb[x] = leaves[i]->getValueMask().getWord<std::uint64_t>(x);
                transposeXZ(vdb, &words[std::size_t(slotOf(leaves[i]->origin())) * 8]);
            }
        });
        for (const auto& box : tiles)
            forEachBlockOf(box, [&](const Coord& o) { std::fill_n(&words[std::size_t(slotOf(o)) * 8], 8, ~std::uint64_t(0)); });
        rows_.assign(n * kStride, 0);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t b = r.begin(); b != r.end(); ++b)
                for (int pz = 0; pz < 10; ++pz)
                    for (int py = 0; py < 10; ++py) {
                        const int oz = pz == 0 ? -1 : pz == 9 ? 1 : 0, oy = py == 0 ? -1 : py == 9 ? 1 : 0;
                        const int lz = pz - 1 - 8 * oz, ly = py - 1 - 8 * oy;
                        auto byteOf = [&](int ox) -> std::uint32_t {
                            const int s = neighbour(b, ox, oy, oz);
                            return s < 0 ? 0u : std::uint32_t(words[std::size_t(s) * 8 + lz] >> (8 * ly)) & 0xFF;
                        };
                        rows_[b * kStride + pz * 10 + py] =
                            std::uint16_t((byteOf(0) << 1) | (byteOf(-1) >> 7) | ((byteOf(1) & 1) << 9));
                    }
        });
    }

    std::size_t blockCount() const { return origins_.size(); }
    const Coord& origin(std::size_t b) const { return origins_[b]; }
    /// Slot of the neighbour block at offset (ox, oy, oz) in {-1, 0, 1}^3 of block b, or -1.
    int neighbour(std::size_t b, int ox, int oy, int oz) const { return neighbours_[b * 27 + (ox + 1) + 3 * (oy + 1) + 9 * (oz + 1)]; }
    /// The padded rows of block b: row (pz, py) at pz * 10 + py, bit px; p = local + 1.
    const std::uint16_t* rows(std::size_t b) const { return rows_.data() + b * kStride; }
    /// Row (ly, lz) of block b without its apron: bit x = 0..7.
    std::uint32_t row(std::size_t b, int ly, int lz) const { return (rows(b)[(lz + 1) * 10 + ly + 1] >> 1) & 0xFF; }
    /// Interior word lz of block b: bit 8 y + x.
    std::uint64_t word(std::size_t b, int lz) const
    {
        std::uint64_t w = 0;
        for (int ly = 0; ly < 8; ++ly) w |= std::uint64_t(row(b, ly, lz)) << (8 * ly);
        return w;
    }

    /// The 27-bit neighbourhood of voxel (lx, ly, lz) of block b.
    std::uint32_t neighbourhood(std::size_t b, int lx, int ly, int lz) const
    {
        const std::uint16_t* r = rows(b) + lz * 10 + ly;
        std::uint32_t config = 0;
        for (int dz = 0; dz < 3; ++dz) {
            std::uint64_t w;
            std::memcpy(&w, r + dz * 10, 8); // rows y-1, y, y+1 (and one more) of plane z + dz - 1
            w = (w >> lx) & 0x0000000700070007ULL;
            config |= std::uint32_t((w | (w >> 13) | (w >> 26)) & 0x1FF) << (9 * dz);
        }
        return config;
    }

    /// Deletes voxel (lx, ly, lz) of block b, calling touched(slot, px, py, pz) for each block
    /// whose padded rows hold it (b itself first) with its padded coordinates there.
    template <typename F>
    void erase(std::size_t b, int lx, int ly, int lz, F&& touched)
    {
        const int x0 = lx == 0 ? -1 : 0, x1 = lx == 7 ? 1 : 0, y0 = ly == 0 ? -1 : 0, y1 = ly == 7 ? 1 : 0;
        const int z0 = lz == 0 ? -1 : 0, z1 = lz == 7 ? 1 : 0;
        for (int oz = z0; oz <= z1; ++oz)
            for (int oy = y0; oy <= y1; ++oy)
                for (int ox = x0; ox <= x1; ++ox) {
                    const int s = neighbour(b, ox, oy, oz);
                    if (s < 0) continue;
                    const int px = lx + 1 - 8 * ox, py = ly + 1 - 8 * oy, pz = lz + 1 - 8 * oz;
                    rows_[std::size_t(s) * kStride + pz * 10 + py] &= std::uint16_t(~(1u << px));
                    touched(std::size_t(s), px, py, pz);
                }
    }

    /// Slot of the block holding \p c, or -1 (also outside the padded box).
    int slotOf(const Coord& c) const
    {
        const Coord rel = c - boxMin_;
        if (rel.x() < 0 || rel.y() < 0 || rel.z() < 0 || rel.x() >= 8 * nb_[0] || rel.y() >= 8 * nb_[1] || rel.z() >= 8 * nb_[2])
            return -1;
        return slotTable_[tableIndex(c)];
    }
    /// Padded box in blocks: origin (voxels) and counts per axis; its boundary blocks are empty.
    const Coord& paddedMin() const { return boxMin_; }
    const int* paddedBlocks() const { return nb_; }
    std::size_t tableSize() const { return slotTable_.size(); }
    int tableSlot(std::size_t t) const { return slotTable_[t]; }

    std::uint64_t count() const
    {
        std::uint64_t total = 0;
        for (std::size_t b = 0; b < blockCount(); ++b)
            for (int lz = 0; lz < 8; ++lz) total += popcount64(word(b, lz));
        return total;
    }

    /// Adds the voxels to \p grid, whole leaves built in parallel.
    void fill(openvdb::BoolGrid& grid) const
    {
        using LeafT = openvdb::BoolTree::LeafNodeType;
        std::vector<LeafT*> leaves(blockCount(), nullptr);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blockCount()), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t b = r.begin(); b != r.end(); ++b) {
                std::uint64_t words[8], vdb[8], any = 0;
                for (int lz = 0; lz < 8; ++lz) any |= words[lz] = word(b, lz);
                if (!any) continue;
                transposeXZ(words, vdb);
                auto* leaf = new LeafT(origins_[b], false, false);
                for (int x = 0; x < 8; ++x) leaf->getValueMask().getWord<std::uint64_t>(x) = vdb[x];
                leaf->buffer() = LeafT::Buffer(leaf->getValueMask());
                leaves[b] = leaf;
            }
        });
        for (LeafT* leaf : leaves)
            if (leaf) grid.tree().addLeaf(leaf);
    }

private:
    std::size_t tableIndex(const Coord& c) const
    {
        const int bx = (c.x() - boxMin_.x()) >> 3, by = (c.y() - boxMin_.y()) >> 3, bz = (c.z() - boxMin_.z()) >> 3;
        return (std::size_t(bz) * nb_[1] + by) * nb_[0] + bx;
    }

    std::vector<Coord> origins_;
    std::vector<int> slotTable_, neighbours_;
    std::vector<std::uint16_t> rows_;
    Coord boxMin_{-8};
    int nb_[3] = {3, 3, 3};
};

} // namespace myomesh::skeleton_detail
