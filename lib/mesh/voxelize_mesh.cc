#include "mesh/voxelize_mesh.h"

#include "core/error.h"
#include "core/volume.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>
#include <utility>
#include <vector>

namespace myomesh {

namespace {

/// Every directed edge (a, b) must be matched by (b, a) as often: then the mesh is a closed
/// 2-cycle and the winding number is well defined. Returns the unmatched edges.
std::size_t unmatchedEdges(const TriangleMesh& mesh)
{
    std::unordered_map<std::uint64_t, long> balance; // key (min, max): +1 for min->max, -1 for max->min
    balance.reserve(mesh.triangles.size() * 2);
    for (const Triangle& t : mesh.triangles)
        for (int k = 0; k < 3; ++k) {
            const int a = t[k], b = t[(k + 1) % 3];
            const std::uint64_t key = (std::uint64_t(std::uint32_t(std::min(a, b))) << 32) | std::uint32_t(std::max(a, b));
            balance[key] += a < b ? 1 : -1;
        }
    std::size_t open = 0;
    for (const auto& [key, b] : balance) open += std::size_t(std::labs(b));
    return open;
}

/// Signed area of (p, a, b) in the plane, computed the same way for (a, b) and (b, a) (with
/// the sign flipped), plus the sign of the symbolic perturbation p + (eps, eps^2) when it is
/// zero: both triangles of an edge then agree on which side p is.
double edgeFunction(double px, double py, const Vec3& a, const Vec3& b)
{
    const bool swap = b[0] < a[0] || (b[0] == a[0] && b[1] < a[1]);
    const Vec3& u = swap ? b : a;
    const Vec3& v = swap ? a : b;
    double w = (v[0] - u[0]) * (py - u[1]) - (v[1] - u[1]) * (px - u[0]);
    if (w == 0.0) {
        // d/d eps of w at p + (eps, eps^2): -(v.y - u.y), else the eps^2 term (v.x - u.x).
        const double dy = v[1] - u[1], dx = v[0] - u[0];
        const double side = dy != 0.0 ? -dy : dx;
        w = side > 0.0 ? 1e-300 : -1e-300; // only the sign matters; too small to move z
    }
    return swap ? -w : w;
}

struct Crossing {
    double z;
    int sign; ///< +1 entering (triangle faces -z), -1 leaving
    bool operator<(const Crossing& o) const { return z < o.z || (z == o.z && sign < o.sign); }
};

} // namespace

openvdb::BoolGrid::Ptr voxelizeMesh(const TriangleMesh& mesh, double voxelSizeNm, const std::string& subject)
{
    if (mesh.triangles.empty()) throw Error(subject, "the mesh has no triangles: nothing to voxelize");
    if (!(voxelSizeNm > 0.0) || !std::isfinite(voxelSizeNm)) throw Error("--voxel-size", "must be > 0");
    const int nv = int(mesh.vertices.size());
    for (const Triangle& t : mesh.triangles)
        for (int v : t)
            if (v < 0 || v >= nv) throw Error(subject, "triangle vertex index " + std::to_string(v) + " out of range");
    for (const Vec3& p : mesh.vertices)
        if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
            throw Error(subject, "non-finite vertex coordinates");
    if (const std::size_t open = unmatchedEdges(mesh))
        throw Error(subject, "the mesh is not closed: " + std::to_string(open) +
                                 " edges have no opposite edge (holes or inconsistent windings); repair it first");

    // Index coordinates: voxel centres on the integer lattice.
    const double inv = 1.0 / voxelSizeNm;
    std::vector<Vec3> p(mesh.vertices.size());
    Vec3 lo(std::numeric_limits<double>::infinity()), hi(-std::numeric_limits<double>::infinity());
    for (std::size_t i = 0; i < p.size(); ++i) {
        p[i] = mesh.vertices[i] * inv;
        lo.minimize(p[i]);
        hi.maximize(p[i]);
    }
    const double limit = 1e9;
    if (std::max({std::abs(lo[0]), std::abs(lo[1]), std::abs(lo[2]), hi[0], hi[1], hi[2]}) > limit)
        throw Error(subject, "the mesh is too far from the origin, or too big, for this voxel size");
    const int i0 = int(std::ceil(lo[0])), i1 = int(std::floor(hi[0]));
    const int j0 = int(std::ceil(lo[1])), j1 = int(std::floor(hi[1]));
    auto grid = openvdb::BoolGrid::create(false);
    grid->setName("mask");
    grid->setGridClass(openvdb::GRID_UNKNOWN);
    grid->setTransform(makeTransformNm(openvdb::Vec3d(voxelSizeNm)));
    grid->insertMeta(meta::kUnits, openvdb::StringMetadata("nm"));
    if (i1 < i0 || j1 < j0) return grid; // thinner than a voxel: no centre inside
    const int nx = i1 - i0 + 1, ny = j1 - j0 + 1;

    // Triangles binned by the rows (j) of columns their projections cover, so rows are
    // scanned in parallel without sharing crossings.
    std::vector<std::vector<int>> rowTriangles(static_cast<std::size_t>(ny));
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        const Triangle& tri = mesh.triangles[t];
        const double ylo = std::min({p[tri[0]][1], p[tri[1]][1], p[tri[2]][1]});
        const double yhi = std::max({p[tri[0]][1], p[tri[1]][1], p[tri[2]][1]});
        const int a = std::max(j0, int(std::ceil(ylo))), b = std::min(j1, int(std::floor(yhi)));
        for (int j = a; j <= b; ++j) rowTriangles[std::size_t(j - j0)].push_back(int(t));
    }

    // Each row fills its own tree; trees are merged in row order (the result is the same
    // for any thread count: a voxel belongs to exactly one row).
    std::vector<std::unique_ptr<openvdb::BoolTree>> rowTrees(static_cast<std::size_t>(ny));
    tbb::parallel_for(tbb::blocked_range<int>(0, ny, 4), [&](const tbb::blocked_range<int>& r) {
        std::vector<std::vector<Crossing>> columns(static_cast<std::size_t>(nx));
        for (int row = r.begin(); row != r.end(); ++row) {
            const int j = j0 + row;
            const double py = j;
            for (auto& c : columns) c.clear();
            for (int t : rowTriangles[std::size_t(row)]) {
                const Triangle& tri = mesh.triangles[std::size_t(t)];
                const Vec3 &a = p[tri[0]], &b = p[tri[1]], &c = p[tri[2]];
                const double area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
                if (area == 0.0) continue; // edge-on to the rays: never crossed
                const double xlo = std::min({a[0], b[0], c[0]}), xhi = std::max({a[0], b[0], c[0]});
                const int ia = std::max(i0, int(std::ceil(xlo))), ib = std::min(i1, int(std::floor(xhi)));
                for (int i = ia; i <= ib; ++i) {
                    const double px = i;
                    const double wa = edgeFunction(px, py, b, c); // opposite a
                    const double wb = edgeFunction(px, py, c, a);
                    const double wc = edgeFunction(px, py, a, b);
                    const bool inside = area > 0 ? (wa > 0 && wb > 0 && wc > 0) : (wa < 0 && wb < 0 && wc < 0);
                    if (!inside) continue;
                    const double z = (wa * a[2] + wb * b[2] + wc * c[2]) / (wa + wb + wc);
                    // Counter-clockwise seen from +z: the normal points up, the ray leaves.
                    columns[std::size_t(i - i0)].push_back({z, area > 0 ? -1 : 1});
                }
            }
            auto tree = std::make_unique<openvdb::BoolTree>(false);
            openvdb::tree::ValueAccessor<openvdb::BoolTree> acc(*tree);
            bool any = false;
            for (int col = 0; col < nx; ++col) {
                auto& cs = columns[std::size_t(col)];
                if (cs.empty()) continue;
                std::sort(cs.begin(), cs.end());
                int winding = 0;
                for (std::size_t k = 0; k + 1 < cs.size(); ++k) {
                    winding += cs[k].sign;
                    if (winding == 0) continue;
                    // Centres strictly between the two crossings.
                    const int k0 = int(std::floor(cs[k].z)) + 1, k1 = int(std::ceil(cs[k + 1].z)) - 1;
                    for (int kz = k0; kz <= k1; ++kz) acc.setValueOn(openvdb::Coord(i0 + col, j, kz), true);
                    any = any || k0 <= k1;
                }
            }
            if (any) rowTrees[std::size_t(row)] = std::move(tree);
        }
    });
    for (auto& tree : rowTrees)
        if (tree) grid->tree().merge(*tree, openvdb::MERGE_ACTIVE_STATES);
    // No prune(): active tiles would stand for interior leaves, and the packing's erosion
    // ignores tiles (the segmentation's masks have none either).
    return grid;
}

} // namespace myomesh
