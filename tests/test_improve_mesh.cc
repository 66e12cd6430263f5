// Quality improvement on hard inputs with known answers: voxel staircases, marching-
// tetrahedra slivers, jittered spheres, the real GAMer T-tubule; bad inputs; determinism.
#include "mesh/improve_mesh.h"

#include "core/error.h"
#include "mesh/mesh_quality.h"
#include "mesh/shape_meshes.h"
#include "mesh/surface_departure.h"
#include "test_support.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <set>
#include <unordered_map>

using namespace myomesh;

namespace {

constexpr double kPi = 3.14159265358979323846;

// ---- shapes --------------------------------------------------------------------------

/// The boundary faces of the voxels (i, j, k) whose centres satisfy \p inside, on an
/// n^3 grid of unit voxels, each face split into two right triangles.
TriangleMesh staircaseMesh(int n, const std::function<bool(const Vec3&)>& inside)
{
    auto in = [&](int i, int j, int k) {
        if (i < 0 || j < 0 || k < 0 || i >= n || j >= n || k >= n) return false;
        return inside(Vec3(i + 0.5, j + 0.5, k + 0.5));
    };
    TriangleMesh mesh;
    std::map<std::array<int, 3>, int> corner;
    auto vertex = [&](std::array<int, 3> c) {
        auto it = corner.find(c);
        if (it != corner.end()) return it->second;
        mesh.vertices.emplace_back(c[0], c[1], c[2]);
        return corner[c] = static_cast<int>(mesh.vertices.size()) - 1;
    };
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
            for (int k = 0; k < n; ++k) {
                if (!in(i, j, k)) continue;
                for (int a = 0; a < 3; ++a)
                    for (int s : {-1, 1}) {
                        std::array<int, 3> nb{i, j, k};
                        nb[a] += s;
                        if (in(nb[0], nb[1], nb[2])) continue;
                        const int b = (a + 1) % 3, c = (a + 2) % 3;
                        std::array<int, 3> base{i, j, k};
                        if (s > 0) base[a] += 1;
                        std::array<std::array<int, 3>, 4> q{base, base, base, base};
                        q[1][b] += 1, q[2][b] += 1, q[2][c] += 1, q[3][c] += 1; // CCW seen from +a
                        if (s < 0) std::swap(q[1], q[3]);
                        const int v0 = vertex(q[0]), v1 = vertex(q[1]), v2 = vertex(q[2]), v3 = vertex(q[3]);
                        mesh.triangles.push_back({v0, v1, v2});
                        mesh.triangles.push_back({v0, v2, v3});
                    }
            }
    return mesh;
}

/// Marching tetrahedra (6 Kuhn tetrahedra per cube) of f < 0 sampled on the grid points
/// (0..n)^3 * h: the slivers and needles typical of marching-cubes isosurfaces.
TriangleMesh marchingTetrahedra(int n, double h, const std::function<double(const Vec3&)>& f)
{
    const int m = n + 1;
    std::vector<double> value(static_cast<std::size_t>(m) * m * m);
    auto id = [&](int i, int j, int k) { return (static_cast<long>(k) * m + j) * m + i; };
    auto point = [&](long g) { return Vec3(g % m, (g / m) % m, g / (static_cast<long>(m) * m)) * h; };
    for (int k = 0; k < m; ++k)
        for (int j = 0; j < m; ++j)
            for (int i = 0; i < m; ++i) {
                double v = f(Vec3(i, j, k) * h);
                if (std::fabs(v) < 1e-9) v = 1e-9; // no vertex exactly on the surface
                value[id(i, j, k)] = v;
            }
    TriangleMesh mesh;
    std::map<std::pair<long, long>, int> crossing;
    auto edgeVertex = [&](long a, long b) {
        const auto key = std::make_pair(std::min(a, b), std::max(a, b));
        auto it = crossing.find(key);
        if (it != crossing.end()) return it->second;
        const double t = value[a] / (value[a] - value[b]);
        mesh.vertices.push_back(point(a) + t * (point(b) - point(a)));
        return crossing[key] = static_cast<int>(mesh.vertices.size()) - 1;
    };
    auto emit = [&](int a, int b, int c, const Vec3& outward) {
        const Vec3 nrm = OpenMesh::cross(mesh.vertices[b] - mesh.vertices[a], mesh.vertices[c] - mesh.vertices[a]);
        if (OpenMesh::dot(nrm, outward) < 0) std::swap(b, c);
        mesh.triangles.push_back({a, b, c});
    };
    static const int tets[6][4] = {{0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7}, {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7}};
    for (int k = 0; k < n; ++k)
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i)
                for (const auto& tet : tets) {
                    long g[4];
                    for (int c = 0; c < 4; ++c) g[c] = id(i + (tet[c] & 1), j + ((tet[c] >> 1) & 1), k + ((tet[c] >> 2) & 1));
                    std::vector<long> inside, outside;
                    for (long x : g) (value[x] < 0 ? inside : outside).push_back(x);
                    if (inside.empty() || outside.empty()) continue;
                    Vec3 cin(0, 0, 0), cout(0, 0, 0);
                    for (long x : inside) cin += point(x);
                    for (long x : outside) cout += point(x);
                    const Vec3 outward = cout / outside.size() - cin / inside.size();
                    if (inside.size() == 1 || outside.size() == 1) {
                        const long apex = inside.size() == 1 ? inside[0] : outside[0];
                        const auto& rest = inside.size() == 1 ? outside : inside;
                        emit(edgeVertex(apex, rest[0]), edgeVertex(apex, rest[1]), edgeVertex(apex, rest[2]), outward);
                    } else {
                        const int a = edgeVertex(inside[0], outside[0]), b = edgeVertex(inside[0], outside[1]);
                        const int c = edgeVertex(inside[1], outside[1]), d = edgeVertex(inside[1], outside[0]);
                        emit(a, b, c, outward);
                        emit(a, c, d, outward);
                    }
                }
    return mesh;
}

TriangleMesh jitteredSphere(int subdivisions, double radius, double relativeJitter, unsigned seed)
{
    TriangleMesh mesh = sphereMesh(Vec3(0, 0, 0), radius, subdivisions);
    const double edge = (mesh.vertices[mesh.triangles[0][0]] - mesh.vertices[mesh.triangles[0][1]]).norm();
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-1, 1);
    for (Vec3& p : mesh.vertices) p += relativeJitter * edge * Vec3(u(rng), u(rng), u(rng));
    return mesh;
}

// ---- measurements (independent of the library's quality report) -----------------------

struct Measure {
    double minAngle = 180, maxAngle = 0;
    std::size_t below15 = 0, boundaryEdges = 0, nonManifoldEdges = 0;
    long eulerCharacteristic = 0;
    double volume = 0, area = 0;
};

Measure measure(const TriangleMesh& m)
{
    Measure r;
    std::map<std::pair<int, int>, int> edges;
    for (const Triangle& t : m.triangles) {
        const Vec3 p[3] = {m.vertices[t[0]], m.vertices[t[1]], m.vertices[t[2]]};
        for (int k = 0; k < 3; ++k) {
            const Vec3 u = p[(k + 1) % 3] - p[k], v = p[(k + 2) % 3] - p[k];
            const double a = std::atan2(OpenMesh::cross(u, v).norm(), OpenMesh::dot(u, v)) * 180 / kPi;
            r.minAngle = std::min(r.minAngle, a);
            r.maxAngle = std::max(r.maxAngle, a);
            r.below15 += a < 15;
            ++edges[{std::min(t[k], t[(k + 1) % 3]), std::max(t[k], t[(k + 1) % 3])}];
        }
        r.volume += OpenMesh::dot(p[0], OpenMesh::cross(p[1], p[2])) / 6;
        r.area += OpenMesh::cross(p[1] - p[0], p[2] - p[0]).norm() / 2;
    }
    for (const auto& [e, uses] : edges) {
        r.boundaryEdges += uses == 1;
        r.nonManifoldEdges += uses > 2;
    }
    std::set<int> used;
    for (const Triangle& t : m.triangles) used.insert(t.begin(), t.end());
    r.eulerCharacteristic = static_cast<long>(used.size()) - static_cast<long>(edges.size()) +
                            static_cast<long>(m.triangles.size());
    return r;
}

/// Does segment pq cross triangle abc (proper crossing, with a small tolerance)?
bool segmentCrossesTriangle(const Vec3& p, const Vec3& q, const Vec3& a, const Vec3& b, const Vec3& c)
{
    const Vec3 n = OpenMesh::cross(b - a, c - a);
    const double dp = OpenMesh::dot(p - a, n), dq = OpenMesh::dot(q - a, n);
    if ((dp > 0 && dq > 0) || (dp < 0 && dq < 0) || dp == dq) return false;
    const Vec3 x = p + (dp / (dp - dq)) * (q - p);
    const double eps = -1e-12 * n.sqrnorm();
    return OpenMesh::dot(OpenMesh::cross(b - a, x - a), n) > eps && OpenMesh::dot(OpenMesh::cross(c - b, x - b), n) > eps &&
           OpenMesh::dot(OpenMesh::cross(a - c, x - c), n) > eps;
}

/// Pairs of triangles that intersect other than in their shared vertices (a uniform grid
/// of triangle boxes; edges against triangles).
std::size_t countSelfIntersections(const TriangleMesh& m)
{
    Vec3 lo(1e300, 1e300, 1e300), hi(-1e300, -1e300, -1e300);
    double edgeSum = 0;
    for (const Triangle& t : m.triangles) {
        edgeSum += (m.vertices[t[0]] - m.vertices[t[1]]).norm();
        for (int v : t) lo.minimize(m.vertices[v]), hi.maximize(m.vertices[v]);
    }
    const double cell = 2 * edgeSum / m.triangles.size();
    auto key = [&](int i, int j, int k) { return (static_cast<long>(i) * 73856093) ^ (static_cast<long>(j) * 19349663) ^ (static_cast<long>(k) * 83492791); };
    std::unordered_map<long, std::vector<int>> grid;
    auto cellRange = [&](int t, int r[6]) {
        Vec3 a = m.vertices[m.triangles[t][0]], b = a;
        for (int v : m.triangles[t]) a.minimize(m.vertices[v]), b.maximize(m.vertices[v]);
        for (int k = 0; k < 3; ++k) r[k] = static_cast<int>(std::floor((a[k] - lo[k]) / cell)), r[3 + k] = static_cast<int>(std::floor((b[k] - lo[k]) / cell));
    };
    for (int t = 0; t < static_cast<int>(m.triangles.size()); ++t) {
        int r[6];
        cellRange(t, r);
        for (int i = r[0]; i <= r[3]; ++i)
            for (int j = r[1]; j <= r[4]; ++j)
                for (int k = r[2]; k <= r[5]; ++k) grid[key(i, j, k)].push_back(t);
    }
    std::set<std::pair<int, int>> hits;
    for (const auto& [k, list] : grid)
        for (std::size_t x = 0; x < list.size(); ++x)
            for (std::size_t y = x + 1; y < list.size(); ++y) {
                const Triangle &s = m.triangles[list[x]], &t = m.triangles[list[y]];
                int shared = 0;
                for (int a : s)
                    for (int b : t) shared += a == b;
                if (shared >= 2) continue; // neighbours across an edge: folds are caught by the angle checks
                bool hit = false;
                auto test = [&](const Triangle& e, const Triangle& f) {
                    for (int i = 0; i < 3 && !hit; ++i) {
                        const int p = e[i], q = e[(i + 1) % 3];
                        if (std::count(f.begin(), f.end(), p) || std::count(f.begin(), f.end(), q)) continue;
                        hit = segmentCrossesTriangle(m.vertices[p], m.vertices[q], m.vertices[f[0]], m.vertices[f[1]], m.vertices[f[2]]);
                    }
                };
                test(s, t);
                test(t, s);
                if (hit) hits.insert({std::min(list[x], list[y]), std::max(list[x], list[y])});
            }
    return hits.size();
}

/// Distance from \p p to triangle abc (closest point by regions, Ericson 5.1.5).
double pointTriangleDistance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c)
{
    const Vec3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = OpenMesh::dot(ab, ap), d2 = OpenMesh::dot(ac, ap);
    if (d1 <= 0 && d2 <= 0) return (p - a).norm();
    const Vec3 bp = p - b;
    const double d3 = OpenMesh::dot(ab, bp), d4 = OpenMesh::dot(ac, bp);
    if (d3 >= 0 && d4 <= d3) return (p - b).norm();
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return (p - (a + (d1 / (d1 - d3)) * ab)).norm();
    const Vec3 cp = p - c;
    const double d5 = OpenMesh::dot(ab, cp), d6 = OpenMesh::dot(ac, cp);
    if (d6 >= 0 && d5 <= d6) return (p - c).norm();
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return (p - (a + (d2 / (d2 - d6)) * ac)).norm();
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return (p - (b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b))).norm();
    const double denom = 1 / (va + vb + vc);
    return (p - (a + ab * (vb * denom) + ac * (vc * denom))).norm();
}

/// Largest distance from a vertex of \p a to the surface \p b (one-sided Hausdorff over
/// vertices); triangles of b binned in cells of \p cell, distances capped at \p cell.
double surfaceDistance(const TriangleMesh& a, const TriangleMesh& b, double cell, double* mean = nullptr)
{
    auto key = [](long i, long j, long k) { return (i * 73856093) ^ (j * 19349663) ^ (k * 83492791); };
    std::unordered_map<long, std::vector<int>> grid;
    for (int t = 0; t < static_cast<int>(b.triangles.size()); ++t) {
        Vec3 lo = b.vertices[b.triangles[t][0]], hi = lo;
        for (int v : b.triangles[t]) lo.minimize(b.vertices[v]), hi.maximize(b.vertices[v]);
        for (long i = std::floor(lo[0] / cell); i <= std::floor(hi[0] / cell); ++i)
            for (long j = std::floor(lo[1] / cell); j <= std::floor(hi[1] / cell); ++j)
                for (long k = std::floor(lo[2] / cell); k <= std::floor(hi[2] / cell); ++k) grid[key(i, j, k)].push_back(t);
    }
    double worst = 0, sum = 0;
    for (const Vec3& p : a.vertices) {
        double best = cell;
        const long i0 = std::floor(p[0] / cell), j0 = std::floor(p[1] / cell), k0 = std::floor(p[2] / cell);
        for (long i = i0 - 1; i <= i0 + 1; ++i)
            for (long j = j0 - 1; j <= j0 + 1; ++j)
                for (long k = k0 - 1; k <= k0 + 1; ++k) {
                    auto it = grid.find(key(i, j, k));
                    if (it == grid.end()) continue;
                    for (int t : it->second) {
                        const Triangle& tri = b.triangles[t];
                        best = std::min(best, pointTriangleDistance(p, b.vertices[tri[0]], b.vertices[tri[1]], b.vertices[tri[2]]));
                    }
                }
        worst = std::max(worst, best);
        sum += best;
    }
    if (mean) *mean = sum / a.vertices.size();
    return worst;
}

/// The targets for a closed input of Euler characteristic \p chi.
void expectTargets(const TriangleMesh& before, const TriangleMesh& after, const ImproveReport& report)
{
    const Measure m0 = measure(before), m1 = measure(after);
    EXPECT_GE(m1.minAngle, 20.0);
    EXPECT_LE(m1.maxAngle, 140.0);
    EXPECT_EQ(m1.below15, 0u);
    EXPECT_EQ(m1.boundaryEdges, 0u);
    EXPECT_EQ(m1.nonManifoldEdges, 0u);
    EXPECT_EQ(m1.eulerCharacteristic, m0.eulerCharacteristic); // genus unchanged
    EXPECT_NEAR(m1.volume, m0.volume, 0.005 * std::fabs(m0.volume));
    EXPECT_EQ(countSelfIntersections(after), 0u);
    EXPECT_EQ(findSelfIntersections(after).size(), 0u); // the library's exact test as well
    EXPECT_TRUE(report.targetMet);
    EXPECT_EQ(report.selfIntersections, 0u);
    const MeshQuality q0 = computeMeshQuality(before, {false}), q1 = computeMeshQuality(after);
    EXPECT_EQ(q1.boundaryEdges + q1.nonmanifoldEdges + q1.selfIntersections + q1.degenerateTriangles, 0u);
    EXPECT_EQ(q1.genus, q0.genus);
    EXPECT_EQ(q1.components, q0.components);
    EXPECT_NEAR(report.minAngleAfter, m1.minAngle, 1e-6);
    EXPECT_NEAR(report.volumeBefore, m0.volume, 1e-9 * std::fabs(m0.volume));
}

double maxRadialError(const TriangleMesh& m, const Vec3& c, double radius)
{
    double e = 0;
    for (const Vec3& p : m.vertices) e = std::max(e, std::fabs((p - c).norm() - radius));
    return e;
}

TriangleMesh readOff(const std::string& path)
{
    std::ifstream in(path);
    std::string magic;
    std::size_t nv = 0, nf = 0, ne = 0;
    in >> magic >> nv >> nf >> ne;
    TriangleMesh m;
    m.vertices.resize(nv);
    for (Vec3& p : m.vertices) in >> p[0] >> p[1] >> p[2];
    for (std::size_t i = 0; i < nf; ++i) {
        int k;
        Triangle t;
        in >> k >> t[0] >> t[1] >> t[2];
        m.triangles.push_back(t);
    }
    return m;
}

} // namespace

// ---- tests -----------------------------------------------------------------------------

TEST(ImproveMesh, InputBuildersAreClosedAndOutward)
{
    const TriangleMesh stair = staircaseMesh(24, [](const Vec3& p) { return (p - Vec3(12, 12, 12)).norm() < 10; });
    const Measure s = measure(stair);
    EXPECT_EQ(s.boundaryEdges + s.nonManifoldEdges, 0u);
    EXPECT_EQ(s.eulerCharacteristic, 2);
    EXPECT_GT(s.volume, 0.9 * 4.0 / 3 * kPi * 1000); // the voxel count, ~ the ball's volume
    const TriangleMesh mt = marchingTetrahedra(20, 1.0, [](const Vec3& p) { return (p - Vec3(10, 10, 10)).norm() - 7.3; });
    const Measure t = measure(mt);
    EXPECT_EQ(t.boundaryEdges + t.nonManifoldEdges, 0u);
    EXPECT_EQ(t.eulerCharacteristic, 2);
    EXPECT_NEAR(t.volume, 4.0 / 3 * kPi * 7.3 * 7.3 * 7.3, 0.03 * 4.0 / 3 * kPi * 7.3 * 7.3 * 7.3);
    EXPECT_LT(t.minAngle, 5.0); // slivers: the hard case
}

TEST(ImproveMesh, StaircaseSphere)
{
    const Vec3 c(12, 12, 12);
    const TriangleMesh input = staircaseMesh(24, [&](const Vec3& p) { return (p - c).norm() < 10; });
    TriangleMesh mesh = input;
    ImproveOptions options;
    options.minIterations = 5; // the right triangles meet the target already; smooth anyway
    const ImproveReport report = improveMesh(mesh, options);
    expectTargets(input, mesh, report);
    EXPECT_GE(report.iterations, 5);
    EXPECT_LT(surfaceDistance(mesh, input, 2.0), 0.9);
    EXPECT_LT(maxRadialError(mesh, c, 10), 1.5);
}

TEST(ImproveMesh, MarchingTetrahedraSlivers)
{
    const Vec3 c(10, 10, 10);
    const TriangleMesh input = marchingTetrahedra(20, 1.0, [&](const Vec3& p) { return (p - c).norm() - 7.3; });
    TriangleMesh mesh = input;
    const ImproveReport report = improveMesh(mesh);
    expectTargets(input, mesh, report);
    EXPECT_GT(report.collapses + report.flips, 0u);
    EXPECT_LT(maxRadialError(mesh, c, 7.3), 0.15); // stays on the sphere (grid spacing 1)
}

TEST(ImproveMesh, MarchingTetrahedraTorusKeepsGenus)
{
    const Vec3 c(14, 14, 7);
    auto torus = [&](const Vec3& p) {
        const Vec3 d = p - c;
        const double ring = std::hypot(d[0], d[1]) - 9;
        return std::hypot(ring, d[2]) - 3.4;
    };
    const TriangleMesh input = marchingTetrahedra(28, 1.0, [&](const Vec3& p) { return torus(p * 1.0); });
    ASSERT_EQ(measure(input).eulerCharacteristic, 0);
    TriangleMesh mesh = input;
    const ImproveReport report = improveMesh(mesh);
    expectTargets(input, mesh, report);
    double worst = 0;
    for (const Vec3& p : mesh.vertices) worst = std::max(worst, std::fabs(torus(p)));
    EXPECT_LT(worst, 0.15);
}

TEST(ImproveMesh, BinaryMaskIsosurface)
{
    // Marching tetrahedra of a voxel mask (values +-1: crossings at edge midpoints).
    const Vec3 c(11, 11, 11);
    const TriangleMesh input = marchingTetrahedra(22, 1.0, [&](const Vec3& p) { return (p - c).norm() < 8.2 ? -1.0 : 1.0; });
    TriangleMesh mesh = input;
    const ImproveReport report = improveMesh(mesh);
    expectTargets(input, mesh, report);
    EXPECT_LT(surfaceDistance(mesh, input, 2.0), 0.5);
}

TEST(ImproveMesh, JitteredSphere)
{
    const TriangleMesh input = jitteredSphere(4, 50, 0.45, 7);
    ASSERT_LT(measure(input).minAngle, 10.0);
    TriangleMesh mesh = input;
    const ImproveReport report = improveMesh(mesh);
    expectTargets(input, mesh, report);
    const double edge = 50 * 0.06; // ~ the subdivision-4 edge length
    EXPECT_LT(maxRadialError(mesh, Vec3(0, 0, 0), 50), maxRadialError(input, Vec3(0, 0, 0), 50) + 0.25 * edge);
}

TEST(ImproveMesh, MarkersStayWithTheirTriangles)
{
    TriangleMesh input = jitteredSphere(3, 10, 0.25, 3);
    input.markers.resize(input.triangles.size());
    for (std::size_t i = 0; i < input.triangles.size(); ++i) {
        const Vec3 p = input.vertices[input.triangles[i][0]];
        input.markers[i] = p[2] > 0 ? 7 : 9; // two regions
    }
    TriangleMesh mesh = input;
    improveMesh(mesh);
    ASSERT_EQ(mesh.markers.size(), mesh.triangles.size());
    std::size_t sevens = 0, nines = 0;
    for (int m : mesh.markers) sevens += m == 7, nines += m == 9;
    EXPECT_EQ(sevens + nines, mesh.markers.size());
    EXPECT_GT(sevens, mesh.markers.size() / 3);
    EXPECT_GT(nines, mesh.markers.size() / 3);
}

TEST(ImproveMesh, SameResultForOneAndTwoThreads)
{
    const TriangleMesh input = marchingTetrahedra(20, 1.0, [](const Vec3& p) { return (p - Vec3(10, 10, 10)).norm() - 7.3; });
    TriangleMesh one = input, two = input;
    {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
        improveMesh(one);
    }
    {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
        improveMesh(two);
    }
    ASSERT_EQ(one.vertices.size(), two.vertices.size());
    ASSERT_EQ(one.triangles, two.triangles);
    EXPECT_EQ(std::memcmp(one.vertices.data(), two.vertices.data(), one.vertices.size() * sizeof(Vec3)), 0);
}

TEST(ImproveMesh, RejectsHolesNonManifoldAndEmpty)
{
    auto expectError = [](TriangleMesh mesh, const std::string& words) {
        ImproveOptions options;
        options.subject = "cell.off";
        try {
            improveMesh(mesh, options);
            ADD_FAILURE() << "no error for " << words;
        } catch (const Error& e) {
            EXPECT_EQ(e.subject(), "cell.off");
            EXPECT_NE(e.problem().find(words), std::string::npos) << e.problem();
        }
    };
    TriangleMesh holed = sphereMesh(Vec3(0, 0, 0), 1, 2);
    holed.triangles.pop_back();
    expectError(holed, "3 boundary edges");

    TriangleMesh fin = sphereMesh(Vec3(0, 0, 0), 1, 2); // a third triangle on an edge
    fin.vertices.emplace_back(0, 0, 5);
    fin.triangles.push_back({fin.triangles[0][0], fin.triangles[0][1], static_cast<int>(fin.vertices.size()) - 1});
    expectError(fin, "1 non-manifold edges");

    TriangleMesh pinched = sphereMesh(Vec3(0, 0, 0), 1, 1); // two spheres sharing one vertex
    TriangleMesh other = sphereMesh(Vec3(2, 0, 0), 1, 1);
    int touchA = 0, touchB = 0;
    for (int i = 0; i < static_cast<int>(pinched.vertices.size()); ++i)
        if (pinched.vertices[i][0] > pinched.vertices[touchA][0]) touchA = i;
    for (int i = 0; i < static_cast<int>(other.vertices.size()); ++i)
        if (other.vertices[i][0] < other.vertices[touchB][0]) touchB = i;
    const int offset = static_cast<int>(pinched.vertices.size());
    appendMesh(pinched, other);
    for (Triangle& t : pinched.triangles)
        for (int& v : t)
            if (v == offset + touchB) v = touchA;
    expectError(pinched, "1 non-manifold vertices");

    TriangleMesh flipped = sphereMesh(Vec3(0, 0, 0), 1, 1);
    std::swap(flipped.triangles[0][1], flipped.triangles[0][2]);
    expectError(flipped, "inconsistently oriented");

    expectError(TriangleMesh{}, "empty");
    TriangleMesh badIndex = sphereMesh(Vec3(0, 0, 0), 1, 1);
    badIndex.triangles[0][0] = 10000;
    expectError(badIndex, "out of range");
}

TEST(ImproveMesh, CoarseningRemovesDenseFlatVertices)
{
    // A big sphere finely meshed: locally flat and dense.
    const TriangleMesh input = jitteredSphere(5, 100, 0.1, 11);
    TriangleMesh mesh = input;
    ImproveOptions options;
    options.coarsen = true;
    const ImproveReport report = improveMesh(mesh, options);
    EXPECT_GT(report.verticesRemoved, input.vertices.size() / 3);
    EXPECT_EQ(mesh.vertices.size() + report.verticesRemoved + report.collapses, input.vertices.size() + report.capSplits);
    expectTargets(input, mesh, report);
    EXPECT_LT(maxRadialError(mesh, Vec3(0, 0, 0), 100), maxRadialError(input, Vec3(0, 0, 0), 100) + 0.1);
}

TEST(ImproveMesh, CoarseningBySlabsIsTheSameForAnyThreadCount)
{
    // 164 k vertices: coarsened by two slabs in parallel, then a serial sweep near their
    // faces. The collapses in one slab must never touch another's, whatever the threads.
    const TriangleMesh input = jitteredSphere(7, 1000, 0.1, 3);
    ASSERT_GE(input.vertices.size(), 2u * 65536u);
    ImproveOptions options;
    options.coarsen = true;
    options.maxIterations = 2;
    options.minIterations = 2;
    options.measureDeparture = false;
    std::vector<TriangleMesh> results;
    std::vector<ImproveReport> reports;
    for (int threads : {1, 4}) {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
        tbb::task_arena arena(threads);
        results.push_back(input);
        arena.execute([&] { reports.push_back(improveMesh(results.back(), options)); });
    }
    for (std::size_t k = 1; k < results.size(); ++k) {
        ASSERT_EQ(results[k].vertices.size(), results[0].vertices.size());
        ASSERT_EQ(results[k].triangles, results[0].triangles);
        EXPECT_EQ(std::memcmp(results[k].vertices.data(), results[0].vertices.data(), results[0].vertices.size() * sizeof(Vec3)), 0);
        EXPECT_EQ(reports[k].verticesRemoved, reports[0].verticesRemoved);
    }
    EXPECT_GT(reports[0].verticesRemoved, input.vertices.size() / 4);
    EXPECT_EQ(results[0].vertices.size() + reports[0].verticesRemoved + reports[0].collapses,
              input.vertices.size() + reports[0].capSplits);
    expectTargets(input, results[0], reports[0]);
    EXPECT_LT(maxRadialError(results[0], Vec3(0, 0, 0), 1000), maxRadialError(input, Vec3(0, 0, 0), 1000) + 1.0);
}

TEST(ImproveMesh, ReportsTheDepartureFromTheInput)
{
    // Both directions, over the input's vertices and the result's, as surfaceDeparture
    // measures them on the two meshes; coarsening a jittered sphere moves the surface.
    TriangleMesh input = jitteredSphere(4, 100, 0.1, 5);
    input.vertices.emplace_back(500, 500, 500); // unused: not on the input's surface
    TriangleMesh mesh = input;
    ImproveOptions options;
    options.coarsen = true;
    const ImproveReport report = improveMesh(mesh, options);
    input.vertices.pop_back();
    const SurfaceDeparture in = surfaceDeparture(input, mesh), out = surfaceDeparture(mesh, input);
    EXPECT_EQ(report.inputToResult.vertices, input.vertices.size());
    EXPECT_EQ(report.resultToInput.vertices, mesh.vertices.size());
    EXPECT_EQ(report.inputToResult.mean, in.mean);
    EXPECT_EQ(report.inputToResult.p99, in.p99);
    EXPECT_EQ(report.inputToResult.max, in.max);
    EXPECT_EQ(report.resultToInput.mean, out.mean);
    EXPECT_EQ(report.resultToInput.max, out.max);
    EXPECT_GT(in.max, 0.05);
    EXPECT_GT(out.max, 0.05);
    EXPECT_LT(in.max, 5.0); // of a radius of 100 with edges of about 7
    EXPECT_LT(out.max, 5.0);

    // Without the guard (which otherwise lends its copy of the input) the same figures.
    TriangleMesh unguarded = input;
    unguarded.vertices.emplace_back(500, 500, 500);
    ImproveOptions noGuard = options;
    noGuard.repairSelfIntersections = false;
    const ImproveReport other = improveMesh(unguarded, noGuard);
    ASSERT_EQ(unguarded.triangles, mesh.triangles);
    EXPECT_EQ(other.inputToResult.vertices, input.vertices.size());
    EXPECT_EQ(other.inputToResult.mean, in.mean);
    EXPECT_EQ(other.inputToResult.max, in.max);
    EXPECT_EQ(other.resultToInput.mean, out.mean);

    TriangleMesh unmeasured = input;
    options.measureDeparture = false;
    const ImproveReport none = improveMesh(unmeasured, options);
    EXPECT_EQ(none.inputToResult.vertices, 0u);
    EXPECT_EQ(none.resultToInput.max, 0.0);
    EXPECT_EQ(unmeasured.triangles, mesh.triangles); // the measurement changes nothing
}

TEST(ImproveMesh, CoarseningKeepsCurvedRegions)
{
    // Flatness threshold below the angle between neighbouring faces: nothing is flat.
    const TriangleMesh input = sphereMesh(Vec3(0, 0, 0), 10, 2); // 20 degrees between face normals
    TriangleMesh mesh = input;
    ImproveOptions options;
    options.coarsen = true;
    options.coarsenFlatnessDeg = 5;
    const ImproveReport report = improveMesh(mesh, options);
    EXPECT_EQ(report.verticesRemoved, 0u);
    EXPECT_EQ(mesh.vertices.size(), input.vertices.size());
}

TEST(ImproveMesh, RefinementSplitsLongEdgesInRegion)
{
    const TriangleMesh input = sphereMesh(Vec3(0, 0, 0), 10, 2);
    ImproveOptions options;
    options.refine = true;
    options.refineEdgeLength = 1.0;
    options.refineInRegion = true;
    options.regionMin = Vec3(0, -20, -20); // the x > 0 half only
    options.regionMax = Vec3(20, 20, 20);
    TriangleMesh mesh = input;
    const ImproveReport report = improveMesh(mesh, options);
    EXPECT_GT(report.edgesSplit, 0u);
    EXPECT_EQ(mesh.vertices.size(), input.vertices.size() + report.edgesSplit + report.capSplits - report.collapses);
    expectTargets(input, mesh, report);
    // Fine in the region, untouched (coarse) far outside it.
    double longestInside = 0, longestOutside = 0;
    for (const Triangle& t : mesh.triangles)
        for (int k = 0; k < 3; ++k) {
            const Vec3 a = mesh.vertices[t[k]], b = mesh.vertices[t[(k + 1) % 3]];
            const double len = (a - b).norm(), x = 0.5 * (a[0] + b[0]);
            if (x > 2) longestInside = std::max(longestInside, len);
            if (x < -3) longestOutside = std::max(longestOutside, len);
        }
    EXPECT_LT(longestInside, 1.6); // split to <= 1, then smoothed
    EXPECT_GT(longestOutside, 2.0);
}

TEST(ImproveMesh, RealTTubule)
{
    const std::string dir = test::sharedDataDir();
    if (dir.empty() || !test::fileExists(dir + "/mesh/single-TT.off")) GTEST_SKIP() << "no shared data";
    const TriangleMesh input = readOff(dir + "/mesh/single-TT.off");
    ASSERT_EQ(input.vertices.size(), 4980u);
    TriangleMesh mesh = input;
    ImproveOptions options;
    options.subject = "single-TT.off";
    const ImproveReport report = improveMesh(mesh, options);
    expectTargets(input, mesh, report);
    // No iteration adds an intersection here: the guard checks the end result only, and
    // that result is exactly the unguarded one.
    EXPECT_FALSE(report.checkedEachIteration);
    TriangleMesh unguarded = input;
    unguarded.vertices.emplace_back(500, 500, 500);
    ImproveOptions off = options;
    off.repairSelfIntersections = false;
    improveMesh(unguarded, off);
    EXPECT_EQ(unguarded.vertices, mesh.vertices);
    EXPECT_EQ(unguarded.triangles, mesh.triangles);
    EXPECT_EQ(measure(mesh).eulerCharacteristic, 2);
    // nm; the input's median edge is 10 nm, its tube radius ~50 nm, its worst spikes are
    // needles of 0.2 degrees (smoothed away: the largest distances).
    double meanOut = 0, meanIn = 0;
    EXPECT_LT(surfaceDistance(mesh, input, 20.0, &meanOut), 6.0);
    EXPECT_LT(surfaceDistance(input, mesh, 20.0, &meanIn), 6.0);
    EXPECT_LT(meanOut, 1.0);
    EXPECT_LT(meanIn, 1.0);
    std::printf("single-TT: %zu -> %zu vertices, min angle %.1f -> %.1f, max %.1f -> %.1f, mean distance %.2f / %.2f nm\n",
                input.vertices.size(), mesh.vertices.size(), report.minAngleBefore, report.minAngleAfter,
                report.maxAngleBefore, report.maxAngleAfter, meanOut, meanIn);
}

TEST(ImproveMesh, NearbySheetsDoNotIntersect)
{
    // Two staircase balls whose flat extreme patches face each other across a gap of 0.05
    // voxel: the smoothing shrinks the corners, the volume restore pushes the flat patches
    // outward, and the local normal-turn test cannot see the other ball.
    const Vec3 c(7, 7, 7);
    const TriangleMesh ball = staircaseMesh(14, [&](const Vec3& p) { return (p - c).norm() < 6; });
    TriangleMesh input = ball, other = ball;
    for (Vec3& p : other.vertices) p[0] += 12.05;
    appendMesh(input, other);
    ASSERT_EQ(findSelfIntersections(input).size(), 0u);
    ImproveOptions options;
    options.minIterations = 5;

    // Without the guard the two balls are pushed into each other (the bug).
    TriangleMesh unguarded = input;
    unguarded.vertices.emplace_back(500, 500, 500);
    ImproveOptions off = options;
    off.repairSelfIntersections = false;
    const ImproveReport bad = improveMesh(unguarded, off);
    EXPECT_GT(bad.selfIntersections, 0u);

    // By default the unchecked run's intersections are repaired where they are, at the end.
    TriangleMesh atTheEnd = input;
    const ImproveReport endReport = improveMesh(atTheEnd, options);
    EXPECT_TRUE(endReport.repairedAtTheEnd);
    EXPECT_FALSE(endReport.checkedEachIteration);
    EXPECT_EQ(endReport.selfIntersections, 0u);
    EXPECT_EQ(findSelfIntersections(atTheEnd).size(), 0u);
    EXPECT_GT(endReport.intersectionRepairs, 0u);
    EXPECT_GT(endReport.verticesReverted, 0u);
    EXPECT_TRUE(endReport.targetMet);
    EXPECT_GE(endReport.minAngleAfter, 20.0);
    EXPECT_NEAR(enclosedVolume(atTheEnd), enclosedVolume(input), 0.005 * enclosedVolume(input));

    // Or the iterations are redone, each one checked.
    options.repairAtTheEnd = false;
    TriangleMesh mesh = input;
    const ImproveReport report = improveMesh(mesh, options);
    EXPECT_EQ(report.selfIntersectionsBefore, 0u);
    EXPECT_EQ(report.selfIntersections, 0u);
    EXPECT_EQ(findSelfIntersections(mesh).size(), 0u);
    EXPECT_FALSE(report.repairedAtTheEnd);
    EXPECT_TRUE(report.checkedEachIteration); // the unchecked run ended with intersections
    EXPECT_GT(report.intersectionRepairs + report.intersectionRollbacks, 0u);
    EXPECT_GT(report.verticesReverted + report.intersectionRollbacks, 0u);
    EXPECT_TRUE(report.targetMet);
    EXPECT_GE(report.minAngleAfter, 20.0);
    EXPECT_NEAR(enclosedVolume(mesh), enclosedVolume(input), 0.005 * enclosedVolume(input));
    std::printf("nearby balls: %zu pairs unguarded; guarded %zu repaired, %zu vertices reverted, %zu rollbacks, "
                "min angle %.1f\n",
                bad.selfIntersections, report.intersectionRepairs, report.verticesReverted,
                report.intersectionRollbacks, report.minAngleAfter);

    // The redo starts from the input rebuilt; with refinement (here splitting nothing) from
    // a copy of the half-edge mesh: the same start, so the same result.
    TriangleMesh copied = input;
    ImproveOptions refineNothing = options;
    refineNothing.refine = true;
    refineNothing.refineEdgeLength = 1e9;
    const ImproveReport fromCopy = improveMesh(copied, refineNothing);
    EXPECT_TRUE(fromCopy.checkedEachIteration);
    EXPECT_EQ(fromCopy.edgesSplit, 0u);
    ASSERT_EQ(copied.triangles, mesh.triangles);
    EXPECT_EQ(copied.vertices, mesh.vertices);

    // Deterministic with the repairs as well.
    TriangleMesh one = input, two = input;
    {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
        improveMesh(one, options);
    }
    {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
        improveMesh(two, options);
    }
    ASSERT_EQ(one.triangles, two.triangles);
    ASSERT_EQ(one.vertices.size(), two.vertices.size());
    EXPECT_EQ(std::memcmp(one.vertices.data(), two.vertices.data(), one.vertices.size() * sizeof(Vec3)), 0);
}
