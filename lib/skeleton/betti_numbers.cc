#include "skeleton/betti_numbers.h"

#include "skeleton/voxel_set.h"

#include <tbb/parallel_reduce.h>

#include <numeric>
#include <vector>

namespace myomesh {
namespace {

using skeleton_detail::VoxelSet;
using openvdb::Coord;

/// A voxel's share of chi: the cells of its closed cube (8 vertices, 12 edges, 6 faces,
/// the cube) that no object voxel earlier in (z, y, x) order also holds. Each cell is
/// then counted once, by the first voxel holding it; ownership depends on the 13 earlier
/// neighbours only (bits 0..12), so the share is a 2^13-entry table.
struct EulerTable {
    std::int8_t share[1 << 13];
    EulerTable()
    {
        // Cells by their centre offset e in {-1,0,1}^3 (half-voxel units); the voxels holding
        // a cell are the offsets d with d_a = 0 where e_a = 0, d_a in {0, e_a} elsewhere.
        std::vector<std::pair<std::uint32_t, int>> cells; // (earlier-holder mask, sign)
        for (int ez = -1; ez <= 1; ++ez)
            for (int ey = -1; ey <= 1; ++ey)
                for (int ex = -1; ex <= 1; ++ex) {
                    const int e[3] = {ex, ey, ez};
                    const int zeros = (ex == 0) + (ey == 0) + (ez == 0);
                    const int sign = zeros % 2 == 0 ? 1 : -1; // vertex +1, edge -1, face +1, cube -1
                    std::uint32_t mask = 0;
                    for (int dz = 0; dz <= (ez != 0); ++dz)
                        for (int dy = 0; dy <= (ey != 0); ++dy)
                            for (int dx = 0; dx <= (ex != 0); ++dx) {
                                const int bit = skeleton_detail::neighbourBit(dx * e[0], dy * e[1], dz * e[2]);
                                if (bit < 13) mask |= 1u << bit;
                            }
                    cells.push_back({mask, sign});
                }
        for (std::uint32_t config = 0; config < (1u << 13); ++config) {
            int s = 0;
            for (const auto& [mask, sign] : cells)
                if (!(config & mask)) s += sign;
            share[config] = std::int8_t(s);
        }
    }
};

const EulerTable& eulerTable()
{
    static const EulerTable table;
    return table;
}

std::int64_t eulerOf(const VoxelSet& set)
{
    const EulerTable& table = eulerTable();
    return tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, set.blockCount()), std::int64_t(0),
        [&](const tbb::blocked_range<std::size_t>& r, std::int64_t sum) {
            for (std::size_t i = r.begin(); i != r.end(); ++i)
                VoxelSet::forEachIn(set.block(i), [&](const Coord& c) {
                    sum += table.share[set.neighbourhood(c) & ((1u << 13) - 1)];
                });
            return sum;
        },
        std::plus<std::int64_t>()); // integer sums: the same for any split

}

struct UnionFind {
    std::vector<std::uint32_t> parent;
    explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
    std::uint32_t find(std::uint32_t x)
    {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
    }
    void unite(std::uint32_t a, std::uint32_t b)
    {
        a = find(a), b = find(b);
        if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
};

std::int64_t componentsOf(VoxelSet& set)
{
    const std::uint64_t n = set.computeRanks();
    UnionFind uf(n);
    set.forEach([&](const Coord& c) {
        const std::uint32_t config = set.neighbourhood(c);
        const std::uint32_t self = set.rank(c);
        for (int b = 0; b < 13; ++b)
            if (config & (1u << b))
                uf.unite(self, set.rank(c + Coord(b % 3 - 1, b / 3 % 3 - 1, b / 9 - 1)));
    });
    std::int64_t roots = 0;
    for (std::uint64_t i = 0; i < n; ++i) roots += uf.find(std::uint32_t(i)) == i;
    return roots;
}

/// 6-components of the background inside the padded box that do not reach its boundary.
std::int64_t cavitiesOf(const VoxelSet& set)
{
    const std::size_t blocks = set.blockCount(), table = set.tableSize();
    const int* nb = set.paddedBlocks();
    const std::size_t voxelNodes = blocks * 512;
    const std::uint32_t outside = std::uint32_t(voxelNodes + table);
    UnionFind uf(voxelNodes + table + 1);
    auto blockCoord = [&](std::size_t t) {
        return Coord(int(t % nb[0]), int(t / nb[0] % nb[1]), int(t / (std::size_t(nb[0]) * nb[1])));
    };
    // Node of a background voxel: its local index in a stored block, or its empty block.
    auto nodeOf = [&](const Coord& c) -> std::uint32_t {
        const std::size_t t = set.tableIndex(c);
        const int s = set.tableSlot(t);
        if (s < 0) return std::uint32_t(voxelNodes + t);
        return std::uint32_t(std::size_t(s) * 512 + ((c.z() & 7) << 6) + ((c.y() & 7) << 3) + (c.x() & 7));
    };
    // Empty blocks: with each other, and the boundary ones with the outside.
    for (std::size_t t = 0; t < table; ++t) {
        if (set.tableSlot(t) >= 0) continue;
        const Coord b = blockCoord(t);
        const std::uint32_t self = std::uint32_t(voxelNodes + t);
        if (b.x() == 0 || b.y() == 0 || b.z() == 0 || b.x() == nb[0] - 1 || b.y() == nb[1] - 1 || b.z() == nb[2] - 1)
            uf.unite(self, outside);
        const Coord step[3] = {Coord(1, 0, 0), Coord(0, 1, 0), Coord(0, 0, 1)};
        for (int a = 0; a < 3; ++a) {
            const Coord nbc = b + step[a];
            if (nbc[a] >= nb[a]) continue;
            const std::size_t u = (std::size_t(nbc.z()) * nb[1] + nbc.y()) * nb[0] + nbc.x();
            if (set.tableSlot(u) < 0) uf.unite(self, std::uint32_t(voxelNodes + u));
        }
    }
    // Background voxels of stored blocks, with their 6-neighbours (all inside the padded box,
    // since stored blocks are never on its boundary).
    const Coord six[6] = {Coord(1, 0, 0), Coord(-1, 0, 0), Coord(0, 1, 0), Coord(0, -1, 0), Coord(0, 0, 1), Coord(0, 0, -1)};
    for (std::size_t s = 0; s < blocks; ++s) {
        const auto& block = set.block(s);
        for (int z = 0; z < 8; ++z)
            for (int y = 0; y < 8; ++y)
                for (int x = 0; x < 8; ++x) {
                    if ((block.word[z] >> (y * 8 + x)) & 1) continue;
                    const Coord c = block.origin + Coord(x, y, z);
                    const std::uint32_t self = std::uint32_t(s * 512 + (z << 6) + (y << 3) + x);
                    for (const Coord& d : six) {
                        const Coord n = c + d;
                        if (!set.test(n)) uf.unite(self, nodeOf(n));
                    }
                }
    }
    std::int64_t components = 0;
    for (std::size_t s = 0; s < blocks; ++s) {
        const auto& block = set.block(s);
        for (int i = 0; i < 512; ++i) {
            if ((block.word[i >> 6] >> (i & 63)) & 1) continue;
            const std::uint32_t node = std::uint32_t(s * 512 + i);
            components += uf.find(node) == node;
        }
    }
    for (std::size_t t = 0; t < table; ++t)
        if (set.tableSlot(t) < 0) components += uf.find(std::uint32_t(voxelNodes + t)) == voxelNodes + t;
    // The outside node itself is never a root (it has the largest index and is united with
    // the boundary blocks), so every root counted here is one background component; one of
    // them holds the outside.
    return components - 1;
}

} // namespace

std::int64_t eulerCharacteristic(const openvdb::BoolGrid& object)
{
    return eulerOf(VoxelSet(object));
}

BettiNumbers computeBettiNumbers(const openvdb::BoolGrid& object)
{
    VoxelSet set(object);
    BettiNumbers b;
    if (set.count() == 0) return b;
    b.eulerCharacteristic = eulerOf(set);
    b.b0 = componentsOf(set);
    b.b2 = cavitiesOf(set);
    b.b1 = b.b0 + b.b2 - b.eulerCharacteristic;
    return b;
}

} // namespace myomesh
