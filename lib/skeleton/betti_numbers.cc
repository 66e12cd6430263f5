#include "skeleton/betti_numbers.h"

#include "skeleton/padded_blocks.h"

#include <tbb/parallel_reduce.h>

#include <numeric>
#include <vector>

namespace myomesh {
namespace {

using skeleton_detail::PaddedBlocks;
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
                                const int bit = (dx * e[0] + 1) + 3 * (dy * e[1] + 1) + 9 * (dz * e[2] + 1);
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

std::int64_t eulerOf(const PaddedBlocks& set)
{
    const EulerTable& table = eulerTable();
    return tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, set.blockCount()), std::int64_t(0),
        [&](const tbb::blocked_range<std::size_t>& r, std::int64_t sum) {
            for (std::size_t b = r.begin(); b != r.end(); ++b)
                for (int lz = 0; lz < 8; ++lz)
                    for (int ly = 0; ly < 8; ++ly)
                        for (std::uint32_t m = set.row(b, ly, lz); m; m &= m - 1)
                            sum += table.share[set.neighbourhood(b, __builtin_ctz(m), ly, lz) & ((1u << 13) - 1)];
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
    std::int64_t roots()
    {
        std::int64_t n = 0;
        for (std::size_t i = 0; i < parent.size(); ++i) n += parent[i] == i;
        return n;
    }
};

/// Maximal runs of set bits of the rows (x runs within a block row): the nodes of the
/// component counts. A run is numbered by its row's first number plus the runs starting
/// before it in the row.
struct Runs {
    std::vector<std::uint32_t> first; // per block row (64 b + 8 z + y)
    std::uint32_t count = 0;
    template <typename RowF>
    Runs(std::size_t blocks, RowF&& rowOf) : first(blocks * 64)
    {
        for (std::size_t b = 0; b < blocks; ++b)
            for (int i = 0; i < 64; ++i) {
                first[b * 64 + i] = count;
                const std::uint32_t r = rowOf(b, i & 7, i >> 3);
                count += std::uint32_t(skeleton_detail::popcount64(r & ~(r << 1)));
            }
    }
    /// Number of the run holding bit x of row r (bits 0..7) of block row `at`.
    std::uint32_t id(std::size_t at, std::uint32_t r, int x) const
    {
        const std::uint32_t starts = r & ~(r << 1) & ((2u << x) - 1);
        return first[at] + std::uint32_t(skeleton_detail::popcount64(starts)) - 1;
    }
};

/// Calls f(x) with one bit x of each run of row \p r that meets \p m.
template <typename F>
void forEachRunMeeting(std::uint32_t r, std::uint32_t m, F&& f)
{
    m &= r;
    while (m) {
        const int x = __builtin_ctz(m);
        f(x);
        const int length = __builtin_ctz(~(r >> x)); // the run from x on
        m &= ~(((1u << length) - 1) << x);
    }
}

/// 26-components of the object: union-find over row runs. Each pair of 26-adjacent rows
/// (same or next y and z) is joined once, looking forward; a run meets the runs of the next
/// row that overlap it dilated by one in x, which may lie in the x-neighbour blocks.
std::int64_t componentsOf(const PaddedBlocks& set)
{
    const std::size_t blocks = set.blockCount();
    const Runs runs(blocks, [&](std::size_t b, int ly, int lz) { return set.row(b, ly, lz); });
    UnionFind uf(runs.count);
    static const int forward[4][2] = {{1, 0}, {-1, 1}, {0, 1}, {1, 1}}; // (dy, dz)
    for (std::size_t b = 0; b < blocks; ++b) {
        const std::uint16_t* rows = set.rows(b);
        for (int lz = 0; lz < 8; ++lz)
            for (int ly = 0; ly < 8; ++ly) {
                const std::uint32_t padded = rows[(lz + 1) * 10 + ly + 1], r = (padded >> 1) & 0xFF;
                if (!r) continue;
                const std::size_t at = b * 64 + lz * 8 + ly;
                // Same row, into the +x block.
                if ((r >> 7) & (padded >> 9)) {
                    const std::size_t s = std::size_t(set.neighbour(b, 1, 0, 0));
                    uf.unite(runs.id(at, r, 7), runs.id(s * 64 + lz * 8 + ly, set.row(s, ly, lz), 0));
                }
                for (const auto& [dy, dz] : forward) {
                    const std::uint32_t next = rows[(lz + 1 + dz) * 10 + ly + 1 + dy];
                    if (!next) continue;
                    const int oy = ly + dy > 7 ? 1 : ly + dy < 0 ? -1 : 0, oz = lz + dz > 7 ? 1 : 0;
                    const int ny = ly + dy - 8 * oy, nz = lz + dz - 8 * oz;
                    for (std::uint32_t m = r; m;) { // each run of r
                        const int x = __builtin_ctz(m), length = __builtin_ctz(~(r >> x));
                        m &= ~(((1u << length) - 1) << x);
                        const std::uint32_t reach = ((1u << (length + 2)) - 1) << x; // padded bits x .. x + length + 1
                        const std::uint32_t meet = next & reach;
                        if (!meet) continue;
                        const std::uint32_t self = runs.id(at, r, x);
                        for (int ox = -1; ox <= 1; ++ox) {
                            const std::uint32_t part = ox < 0 ? meet & 1u : ox > 0 ? (meet >> 9) & 1u : (meet >> 1) & 0xFF;
                            if (!part) continue;
                            const std::size_t s = std::size_t(set.neighbour(b, ox, oy, oz));
                            const std::uint32_t nr = set.row(s, ny, nz);
                            const std::size_t nat = s * 64 + nz * 8 + ny;
                            forEachRunMeeting(nr, ox < 0 ? 0x80u : ox > 0 ? 1u : part,
                                              [&](int nx) { uf.unite(self, runs.id(nat, nr, nx)); });
                        }
                    }
                }
            }
    }
    return uf.roots();
}

/// Bounded 6-components of the background (cavities): union-find over the background runs
/// of the stored blocks' rows, one node per empty block of the padded box, and one for the
/// outside (joined to the box's boundary blocks, which are all empty).
std::int64_t cavitiesOf(const PaddedBlocks& set)
{
    const std::size_t blocks = set.blockCount(), table = set.tableSize();
    const int* nb = set.paddedBlocks();
    const Runs runs(blocks, [&](std::size_t b, int ly, int lz) { return ~set.row(b, ly, lz) & 0xFFu; });
    const std::uint32_t emptyBase = runs.count, outside = std::uint32_t(runs.count + table);
    UnionFind uf(std::size_t(outside) + 1);
    auto blockCoord = [&](std::size_t t) {
        return Coord(int(t % nb[0]), int(t / nb[0] % nb[1]), int(t / (std::size_t(nb[0]) * nb[1])));
    };
    auto tableOf = [&](const Coord& c) { return (std::size_t(c.z()) * nb[1] + c.y()) * nb[0] + c.x(); };
    for (std::size_t t = 0; t < table; ++t) {
        if (set.tableSlot(t) >= 0) continue;
        const Coord c = blockCoord(t);
        const std::uint32_t self = std::uint32_t(emptyBase + t);
        if (c.x() == 0 || c.y() == 0 || c.z() == 0 || c.x() == nb[0] - 1 || c.y() == nb[1] - 1 || c.z() == nb[2] - 1)
            uf.unite(self, outside);
        for (int a = 0; a < 3; ++a) {
            Coord n = c;
            n[a] += 1;
            if (n[a] >= nb[a]) continue;
            const std::size_t u = tableOf(n);
            if (set.tableSlot(u) < 0) uf.unite(self, std::uint32_t(emptyBase + u));
        }
    }
    const Coord boxMin = set.paddedMin();
    auto emptyNode = [&](std::size_t b, int ox, int oy, int oz) {
        const Coord o = set.origin(b) + Coord(8 * ox, 8 * oy, 8 * oz) - boxMin;
        return std::uint32_t(emptyBase + tableOf(Coord(o.x() >> 3, o.y() >> 3, o.z() >> 3)));
    };
    for (std::size_t b = 0; b < blocks; ++b) {
        for (int lz = 0; lz < 8; ++lz)
            for (int ly = 0; ly < 8; ++ly) {
                const std::uint32_t r = ~set.row(b, ly, lz) & 0xFFu;
                if (!r) continue;
                const std::size_t at = b * 64 + lz * 8 + ly;
                // x: the last run meets the +x block's row, the first the -x block's (if empty).
                if (r & 0x80u) {
                    const int s = set.neighbour(b, 1, 0, 0);
                    const std::uint32_t self = runs.id(at, r, 7);
                    if (s < 0) uf.unite(self, emptyNode(b, 1, 0, 0));
                    else {
                        const std::uint32_t nr = ~set.row(std::size_t(s), ly, lz) & 0xFFu;
                        if (nr & 1u) uf.unite(self, runs.id(std::size_t(s) * 64 + lz * 8 + ly, nr, 0));
                    }
                }
                if ((r & 1u) && set.neighbour(b, -1, 0, 0) < 0) uf.unite(runs.id(at, r, 0), emptyNode(b, -1, 0, 0));
                // y and z: forward into stored rows; both ways into empty blocks.
                for (int a = 0; a < 2; ++a) {
                    const int l = a == 0 ? ly : lz;
                    for (int step = -1; step <= 1; step += 2) {
                        const int to = l + step, o = to > 7 ? 1 : to < 0 ? -1 : 0;
                        const int ox = 0, oy = a == 0 ? o : 0, oz = a == 1 ? o : 0;
                        const int s = o ? set.neighbour(b, ox, oy, oz) : int(b);
                        if (s < 0) {
                            const std::uint32_t node = emptyNode(b, ox, oy, oz);
                            forEachRunMeeting(r, r, [&](int x) { uf.unite(runs.id(at, r, x), node); });
                            continue;
                        }
                        if (step < 0) continue;
                        const int ny = a == 0 ? to - 8 * o : ly, nz = a == 1 ? to - 8 * o : lz;
                        const std::uint32_t nr = ~set.row(std::size_t(s), ny, nz) & 0xFFu;
                        const std::size_t nat = std::size_t(s) * 64 + nz * 8 + ny;
                        forEachRunMeeting(r, r & nr, [&](int x) {
                            const std::uint32_t self = runs.id(at, r, x);
                            const int length = __builtin_ctz(~(r >> x));
                            forEachRunMeeting(nr, ((1u << length) - 1) << x, [&](int nx) { uf.unite(self, runs.id(nat, nr, nx)); });
                        });
                    }
                }
            }
    }
    // Every root is one background component (a stored block's own table node is no node);
    // one of them holds the outside.
    std::int64_t roots = 0;
    for (std::uint32_t i = 0; i <= outside; ++i)
        roots += uf.parent[i] == i && (i < emptyBase || i == outside || set.tableSlot(i - emptyBase) < 0);
    return roots - 1;
}

} // namespace

std::int64_t eulerCharacteristic(const openvdb::BoolGrid& object)
{
    return eulerOf(PaddedBlocks(object));
}

BettiNumbers computeBettiNumbers(const openvdb::BoolGrid& object)
{
    const PaddedBlocks set(object);
    BettiNumbers b;
    if (set.count() == 0) return b;
    b.eulerCharacteristic = eulerOf(set);
    b.b0 = componentsOf(set);
    b.b2 = cavitiesOf(set);
    b.b1 = b.b0 + b.b2 - b.eulerCharacteristic;
    return b;
}

} // namespace myomesh
