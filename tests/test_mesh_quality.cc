// The mesh quality report against analytic shapes, hand-made defects and real data; the
// exact triangle-triangle test against an independent separating-axis test.
#include "core/error.h"
#include "mesh/mesh_file.h"
#include "mesh/mesh_quality.h"
#include "mesh/mesh_topology.h"
#include "mesh/shape_meshes.h"
#include "mesh/triangle_intersection.h"
#include "test_support.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
#include <set>
#include <sstream>

using namespace myomesh;

namespace {

const Vec3 kOrigin(0, 0, 0);

std::string slurp(const std::string& path)
{
    std::ifstream in(path);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

void expectClosedManifold(const MeshQuality& q)
{
    EXPECT_EQ(q.boundaryEdges, 0u);
    EXPECT_EQ(q.nonmanifoldEdges, 0u);
    EXPECT_EQ(q.selfIntersections, 0u);
    EXPECT_EQ(q.components, 1u);
    EXPECT_EQ(q.degenerateTriangles, 0u);
}

std::size_t histogramTotal(const MeshQuality& q)
{
    std::size_t n = 0;
    for (std::size_t c : q.angleHistogram) n += c;
    return n;
}

/// The counts of computeMeshQuality's topology the plain way: the edges (pairs of distinct
/// indices, a use per appearance in a triangle) in a map, components by flood fill over
/// the triangles that share an edge.
struct ReferenceTopology {
    std::size_t boundary = 0, nonmanifold = 0, components = 0;
    long genus = 0;
};

ReferenceTopology referenceTopology(const TriangleMesh& mesh)
{
    std::map<std::pair<int, int>, std::vector<int>> uses;
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
        for (int k = 0; k < 3; ++k) {
            const int a = mesh.triangles[t][k], b = mesh.triangles[t][(k + 1) % 3];
            if (a != b) uses[{std::min(a, b), std::max(a, b)}].push_back(int(t));
        }
    ReferenceTopology r;
    std::vector<std::vector<int>> neighbours(mesh.triangles.size());
    for (const auto& [edge, ts] : uses) {
        r.boundary += ts.size() == 1;
        r.nonmanifold += ts.size() > 2;
        for (int a : ts)
            for (int b : ts) neighbours[std::size_t(a)].push_back(b);
    }
    std::vector<int> component(mesh.triangles.size(), -1);
    for (std::size_t seed = 0; seed < mesh.triangles.size(); ++seed) {
        if (component[seed] >= 0) continue;
        const int c = int(r.components++);
        std::vector<int> stack = {int(seed)};
        component[seed] = c;
        while (!stack.empty()) {
            const int t = stack.back();
            stack.pop_back();
            for (int u : neighbours[std::size_t(t)])
                if (component[std::size_t(u)] < 0) component[std::size_t(u)] = c, stack.push_back(u);
        }
    }
    for (std::size_t c = 0; c < r.components; ++c) {
        std::set<int> vertices;
        long faces = 0, edges = 0, open = 0;
        for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
            if (component[t] == int(c)) {
                ++faces;
                vertices.insert(mesh.triangles[t].begin(), mesh.triangles[t].end());
            }
        for (const auto& [edge, ts] : uses)
            if (component[std::size_t(ts[0])] == int(c)) ++edges, open += ts.size() == 1;
        if (open == 0) r.genus += (2 - (long(vertices.size()) - edges + faces)) / 2;
    }
    return r;
}

/// A soup of random triangles on \p vertices points, with repeated indices (degenerate
/// triangles), edges of three or more triangles and components sharing vertices.
TriangleMesh randomSoup(std::mt19937& random, int vertices, int triangles)
{
    TriangleMesh mesh;
    std::uniform_real_distribution<double> coordinate(0.0, 1.0);
    for (int v = 0; v < vertices; ++v) mesh.vertices.emplace_back(coordinate(random), coordinate(random), coordinate(random));
    std::uniform_int_distribution<int> index(0, vertices - 1);
    for (int t = 0; t < triangles; ++t) mesh.triangles.push_back({index(random), index(random), index(random)});
    return mesh;
}

} // namespace

TEST(MeshQuality, TopologyAgreesWithAPlainCountOnRandomSoups)
{
    std::mt19937 random(7);
    for (int round = 0; round < 60; ++round) {
        TriangleMesh mesh = randomSoup(random, 4 + round, 1 + 2 * round);
        if (round % 3 == 0) appendMesh(mesh, torusMesh(kOrigin, 100, 30, 12, 6)); // closed, genus 1
        if (round % 4 == 0) appendMesh(mesh, sphereMesh(kOrigin, 50, 1));
        const ReferenceTopology r = referenceTopology(mesh);
        MeshQualityOptions noIntersections;
        noIntersections.selfIntersections = false;
        const MeshQuality q = computeMeshQuality(mesh, noIntersections);
        EXPECT_EQ(q.boundaryEdges, r.boundary) << round;
        EXPECT_EQ(q.nonmanifoldEdges, r.nonmanifold) << round;
        EXPECT_EQ(q.components, r.components) << round;
        EXPECT_EQ(q.genus, r.genus) << round;
    }
}

TEST(MeshTopology, ComponentsAgreeWithAFloodFillForAnyThreadCount)
{
    // triangleComponents's edges: pairs of indices, a repeated one (a, a) joining only
    // triangles that repeat it too.
    std::mt19937 random(11);
    for (int round = 0; round < 40; ++round) {
        TriangleMesh mesh = randomSoup(random, 6 + round, 1 + round);
        appendMesh(mesh, sphereMesh(Vec3(5, 0, 0), 1, 1 + round % 3));
        const std::size_t n = mesh.triangles.size();
        const auto hasEdge = [&](std::size_t t, int a, int b) {
            const Triangle& o = mesh.triangles[t];
            if (a == b) return std::count(o.begin(), o.end(), a) >= 2;
            return std::count(o.begin(), o.end(), b) > 0 && std::count(o.begin(), o.end(), a) > 0;
        };
        std::vector<int> expected(n, -1);
        int expectedCount = 0;
        for (std::size_t seed = 0; seed < n; ++seed) {
            if (expected[seed] >= 0) continue;
            std::vector<std::size_t> stack = {seed};
            expected[seed] = expectedCount;
            while (!stack.empty()) {
                const std::size_t t = stack.back();
                stack.pop_back();
                for (std::size_t u = 0; u < n; ++u) {
                    if (expected[u] >= 0) continue;
                    bool shares = false;
                    for (int k = 0; k < 3; ++k) {
                        const int a = mesh.triangles[t][k], b = mesh.triangles[t][(k + 1) % 3];
                        shares = shares || (hasEdge(u, a, b) && hasEdge(t, a, b));
                    }
                    if (shares) expected[u] = expectedCount, stack.push_back(u);
                }
            }
            ++expectedCount;
        }
        for (int threads : {1, 2}) {
            tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
            int count = 0;
            EXPECT_EQ(triangleComponents(mesh, &count), expected) << round << ", " << threads << " threads";
            EXPECT_EQ(count, expectedCount) << round;
        }
    }
}

TEST(MeshQuality, SphereConvergesToAnalyticAreaAndVolume)
{
    const double r = 250.0;
    const double area = 4 * M_PI * r * r, volume = 4.0 / 3.0 * M_PI * r * r * r;
    double lastAreaError = 1e9, lastVolumeError = 1e9;
    for (int s = 1; s <= 5; ++s) {
        const TriangleMesh mesh = sphereMesh(Vec3(10, -20, 30), r, s);
        const MeshQuality q = computeMeshQuality(mesh);
        expectClosedManifold(q);
        EXPECT_EQ(q.genus, 0);
        EXPECT_EQ(q.vertices, mesh.vertices.size());
        EXPECT_EQ(q.triangles, 20u << (2 * s));
        EXPECT_EQ(histogramTotal(q), 3 * q.triangles);
        const double areaError = std::fabs(q.area - area) / area, volumeError = std::fabs(q.volume - volume) / volume;
        EXPECT_LT(areaError, lastAreaError) << "subdivisions " << s;
        EXPECT_LT(volumeError, lastVolumeError) << "subdivisions " << s;
        EXPECT_LT(q.area, area); // inscribed polyhedron
        EXPECT_LT(q.volume, volume);
        lastAreaError = areaError;
        lastVolumeError = volumeError;
    }
    EXPECT_LT(lastAreaError, 2e-3);
    EXPECT_LT(lastVolumeError, 3e-3);
}

TEST(MeshQuality, TorusHasGenusOne)
{
    const double R = 300, r = 80;
    const double area = 4 * M_PI * M_PI * R * r, volume = 2 * M_PI * M_PI * R * r * r;
    double lastAreaError = 1e9, lastVolumeError = 1e9;
    for (int n : {24, 48, 96}) {
        const TriangleMesh mesh = torusMesh(Vec3(0, 0, 50), R, r, 2 * n, n);
        const MeshQuality q = computeMeshQuality(mesh);
        expectClosedManifold(q);
        EXPECT_EQ(q.genus, 1);
        const double areaError = std::fabs(q.area - area) / area, volumeError = std::fabs(q.volume - volume) / volume;
        EXPECT_LT(areaError, lastAreaError) << n;
        EXPECT_LT(volumeError, lastVolumeError) << n;
        lastAreaError = areaError;
        lastVolumeError = volumeError;
        EXPECT_NEAR(q.volume, enclosedVolume(mesh), 1e-9 * q.volume);
    }
    EXPECT_LT(lastAreaError, 2e-3);
    EXPECT_LT(lastVolumeError, 2e-3);
}

TEST(MeshQuality, CubeAnglesAreExactly45And90)
{
    const TriangleMesh mesh = boxMesh(Vec3(-5, 0, 2), Vec3(5, 10, 12));
    const MeshQuality q = computeMeshQuality(mesh);
    expectClosedManifold(q);
    EXPECT_EQ(q.genus, 0);
    EXPECT_EQ(q.minAngleDeg, 45.0);
    EXPECT_EQ(q.maxAngleDeg, 90.0);
    EXPECT_EQ(q.angleHistogram.size(), 180u);
    EXPECT_EQ(q.angleHistogram[45], 24u);
    EXPECT_EQ(q.angleHistogram[90], 12u);
    EXPECT_EQ(histogramTotal(q), 36u);
    EXPECT_EQ(q.anglesBelow15, 0u);
    EXPECT_EQ(q.anglesAbove150, 0u);
    EXPECT_DOUBLE_EQ(q.area, 600.0);
    EXPECT_DOUBLE_EQ(q.volume, 1000.0);

    const MeshQuality box = computeMeshQuality(boxMesh(Vec3(0, 0, 0), Vec3(2, 3, 4)));
    EXPECT_DOUBLE_EQ(box.area, 2 * (6 + 8 + 12));
    EXPECT_DOUBLE_EQ(box.volume, 24.0);
}

TEST(MeshQuality, InsideOutMeshHasNegativeVolume)
{
    TriangleMesh mesh = boxMesh(Vec3(0, 0, 0), Vec3(1, 2, 3));
    for (Triangle& t : mesh.triangles) std::swap(t[1], t[2]);
    EXPECT_DOUBLE_EQ(computeMeshQuality(mesh).volume, -6.0);
}

TEST(MeshQuality, RemovedTriangleLeavesThreeBoundaryEdges)
{
    TriangleMesh mesh = sphereMesh(kOrigin, 100, 2);
    mesh.triangles.erase(mesh.triangles.begin() + 17);
    const MeshQuality q = computeMeshQuality(mesh);
    EXPECT_EQ(q.boundaryEdges, 3u);
    EXPECT_EQ(q.nonmanifoldEdges, 0u);
    EXPECT_EQ(q.components, 1u);
    EXPECT_EQ(q.genus, 0); // open components do not count
    EXPECT_EQ(q.selfIntersections, 0u);
}

TEST(MeshQuality, ThreeTrianglesOnOneEdgeAreNonManifold)
{
    TriangleMesh mesh;
    mesh.vertices = {{0, 0, 0}, {1, 0, 0}, {0.5, 1, 0}, {0.5, -1, 0.2}, {0.5, 0.1, 1}};
    mesh.triangles = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
    const MeshQuality q = computeMeshQuality(mesh);
    EXPECT_EQ(q.nonmanifoldEdges, 1u);
    EXPECT_EQ(q.boundaryEdges, 6u);
    EXPECT_EQ(q.components, 1u);
    EXPECT_EQ(q.selfIntersections, 0u);
}

TEST(MeshQuality, ComponentsAndGenusAddUp)
{
    TriangleMesh mesh = torusMesh(kOrigin, 100, 30, 32, 16);
    appendMesh(mesh, torusMesh(Vec3(1000, 0, 0), 100, 30, 32, 16));
    appendMesh(mesh, sphereMesh(Vec3(0, 1000, 0), 50, 2));
    const MeshQuality q = computeMeshQuality(mesh);
    EXPECT_EQ(q.components, 3u);
    EXPECT_EQ(q.genus, 2);
    EXPECT_EQ(q.selfIntersections, 0u);
}

TEST(MeshQuality, OverlappingSpheresIntersect)
{
    TriangleMesh mesh = sphereMesh(kOrigin, 100, 3);
    const std::size_t first = mesh.triangles.size();
    appendMesh(mesh, sphereMesh(Vec3(120, 10, 5), 100, 3));
    const MeshQuality q = computeMeshQuality(mesh);
    EXPECT_GT(q.selfIntersections, 20u);
    EXPECT_EQ(q.components, 2u);
    const auto pairs = findSelfIntersections(mesh);
    EXPECT_EQ(pairs.size(), q.selfIntersections);
    EXPECT_TRUE(std::is_sorted(pairs.begin(), pairs.end()));
    for (const auto& [i, j] : pairs) {
        EXPECT_LT(i, j);
        EXPECT_LT(std::size_t(i), first); // each sphere alone is clean
        EXPECT_GE(std::size_t(j), first);
    }
    // Far apart: none.
    TriangleMesh apart = sphereMesh(kOrigin, 100, 3);
    appendMesh(apart, sphereMesh(Vec3(201, 0, 0), 100, 3));
    EXPECT_EQ(computeMeshQuality(apart).selfIntersections, 0u);
}

TEST(MeshQuality, VertexPushedThroughTheOppositeSide)
{
    TriangleMesh mesh = sphereMesh(kOrigin, 100, 3);
    mesh.vertices[0] = -1.3 * mesh.vertices[0];
    const MeshQuality q = computeMeshQuality(mesh);
    EXPECT_GT(q.selfIntersections, 0u);
    EXPECT_EQ(q.boundaryEdges, 0u); // topology is unchanged
    EXPECT_EQ(q.genus, 0);
}

TEST(MeshQuality, NeighboursCountOnlyWhenTheyReallyOverlap)
{
    auto count = [](const std::vector<Vec3>& v, const std::vector<Triangle>& t) {
        TriangleMesh m;
        m.vertices = v;
        m.triangles = t;
        return computeMeshQuality(m).selfIntersections;
    };
    const std::vector<Vec3> v = {{0, 0, 0}, {2, 0, 0}, {0, 2, 0}, {1, -1, 0}, {0.5, 0.5, 0},
                                 {0.5, 0.5, -1}, {0.5, 0.5, 1}, {0, 0, 1}, {-1, 0, 1}, {1, 1, 0}};
    // Shared edge, coplanar, opposite sides: a flat pair.
    EXPECT_EQ(count(v, {{0, 1, 2}, {1, 0, 3}}), 0u);
    // Shared edge, folded onto the same side.
    EXPECT_EQ(count(v, {{0, 1, 2}, {0, 1, 4}}), 1u);
    // Shared edge, not coplanar.
    EXPECT_EQ(count(v, {{0, 1, 2}, {0, 1, 6}}), 0u);
    // Shared vertex; the opposite edge pierces the other triangle.
    EXPECT_EQ(count(v, {{0, 1, 2}, {0, 5, 6}}), 1u);
    // Shared vertex, touching there only.
    EXPECT_EQ(count(v, {{0, 1, 2}, {0, 7, 8}}), 0u);
    // Shared vertex, coplanar, one inside the other's angle.
    EXPECT_EQ(count(v, {{0, 1, 2}, {0, 3, 9}}), 1u);
    // Shared vertex, coplanar, the wedges apart.
    EXPECT_EQ(count(v, {{0, 1, 9}, {0, 2, 8}}), 0u);
    // The same triangle twice.
    EXPECT_EQ(count(v, {{0, 1, 2}, {2, 1, 0}}), 1u);
    // A closed box has coplanar neighbours on each face: none count.
    EXPECT_EQ(computeMeshQuality(boxMesh(kOrigin, Vec3(1, 1, 1))).selfIntersections, 0u);
}

TEST(MeshQuality, DegenerateTrianglesAreCounted)
{
    TriangleMesh mesh = boxMesh(kOrigin, Vec3(1, 1, 1));
    mesh.vertices.push_back(Vec3(0.1, 0.2, 0.3));
    mesh.vertices.push_back(Vec3(0.2, 0.4, 0.6)); // exactly twice the previous point
    const int n = int(mesh.vertices.size());
    mesh.triangles.push_back({0, n - 2, n - 1});
    const MeshQuality q = computeMeshQuality(mesh);
    EXPECT_EQ(q.degenerateTriangles, 1u);
    EXPECT_DOUBLE_EQ(q.maxAngleDeg, 180.0);
}

TEST(MeshQuality, SelfIntersectionCountDoesNotDependOnThreads)
{
    TriangleMesh mesh = sphereMesh(kOrigin, 100, 6);
    appendMesh(mesh, sphereMesh(Vec3(60, 30, 10), 90, 6));
    appendMesh(mesh, torusMesh(Vec3(0, 0, 20), 90, 30, 200, 100));
    MeshQuality q1, q2;
    double t1, t2;
    {
        tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
        const auto start = std::chrono::steady_clock::now();
        q1 = computeMeshQuality(mesh);
        t1 = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    }
    {
        tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
        const auto start = std::chrono::steady_clock::now();
        q2 = computeMeshQuality(mesh);
        t2 = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    }
    std::cout << mesh.triangles.size() << " triangles, " << q1.selfIntersections << " intersecting pairs: " << t1
              << " s on 1 thread, " << t2 << " s on 2\n";
    EXPECT_GT(q1.selfIntersections, 1000u);
    EXPECT_EQ(q1.selfIntersections, q2.selfIntersections);
    EXPECT_EQ(q1.area, q2.area); // bitwise: deterministic reduction
    EXPECT_EQ(q1.volume, q2.volume);
    EXPECT_EQ(q1.angleHistogram, q2.angleHistogram);
}

TEST(MeshQuality, JsonHasTheCliFields)
{
    const MeshQuality q = computeMeshQuality(boxMesh(kOrigin, Vec3(1, 1, 1)));
    const nlohmann::json j = qualityJson(q);
    for (const char* key : {"vertices", "triangles", "min_angle_deg", "max_angle_deg", "angles_below_15",
                            "angles_above_150", "boundary_edges", "nonmanifold_edges", "self_intersections",
                            "components", "genus", "area", "volume", "degenerate_triangles"})
        EXPECT_TRUE(j.contains(key)) << key;
    EXPECT_EQ(j["triangles"].get<int>(), 12);
    EXPECT_EQ(j["genus"].get<int>(), 0);
    EXPECT_DOUBLE_EQ(j["volume"].get<double>(), 1.0);
    EXPECT_FALSE(j.contains("angle_histogram"));
}

TEST(MeshQuality, EmptyMesh)
{
    const MeshQuality q = computeMeshQuality(TriangleMesh());
    EXPECT_EQ(q.triangles, 0u);
    EXPECT_EQ(q.components, 0u);
    EXPECT_EQ(q.minAngleDeg, 0.0);
    EXPECT_EQ(q.area, 0.0);
}

TEST(MeshQuality, BadIndexThrows)
{
    TriangleMesh mesh = boxMesh(kOrigin, Vec3(1, 1, 1));
    mesh.triangles[3][1] = 8;
    EXPECT_THROW(computeMeshQuality(mesh), Error);
}

TEST(MeshQuality, HistogramCsvAndSvg)
{
    test::ScratchDir dir;
    const MeshQuality q = computeMeshQuality(boxMesh(kOrigin, Vec3(1, 1, 1)));
    Provenance prov{"1.2.3", "myomesh quality box.off", {{"k", 1}}};
    writeAngleHistogramCsv(dir.file("angles.csv"), q, prov);
    std::istringstream csv(slurp(dir.file("angles.csv")));
    std::string line;
    std::getline(csv, line);
    EXPECT_EQ(line.rfind("# myomesh 1.2.3: myomesh quality box.off", 0), 0u) << line;
    std::getline(csv, line);
    EXPECT_EQ(line, "angle_deg_low,angle_deg_high,count");
    std::size_t rows = 0, total = 0;
    while (std::getline(csv, line)) {
        int lo, hi;
        std::size_t count;
        ASSERT_EQ(std::sscanf(line.c_str(), "%d,%d,%zu", &lo, &hi, &count), 3) << line;
        EXPECT_EQ(lo, int(rows));
        EXPECT_EQ(hi, int(rows) + 1);
        if (lo == 45) {
            EXPECT_EQ(count, 24u);
        }
        total += count;
        ++rows;
    }
    EXPECT_EQ(rows, 180u);
    EXPECT_EQ(total, 36u);

    writeAngleHistogramSvg(dir.file("angles.svg"), q, "box <angles>");
    const std::string svg = slurp(dir.file("angles.svg"));
    EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
    EXPECT_NE(svg.find("<svg"), std::string::npos);
    EXPECT_NE(svg.find("</svg>"), std::string::npos);
    EXPECT_NE(svg.find("box &lt;angles&gt;"), std::string::npos);
    EXPECT_NE(svg.find("corner angle (degrees)"), std::string::npos);
    EXPECT_NE(svg.find(">24<"), std::string::npos); // the y axis goes up to the tallest bar

    EXPECT_THROW(writeAngleHistogramCsv(dir.file("missing/angles.csv"), q, prov), Error);
    EXPECT_FALSE(test::fileExists(dir.file("missing/angles.csv")));
}

// ---------------------------------------------------------------------------------------
// The exact triangle test against a separating-axis test in exact integer arithmetic.

namespace {

using I3 = std::array<std::int64_t, 3>;

I3 sub(const I3& a, const I3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
I3 cross(const I3& a, const I3& b)
{
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
std::int64_t dot(const I3& a, const I3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/// Closed triangles are disjoint iff some axis separates their projections strictly. For
/// triangles the candidate axes are both normals, the nine edge-edge cross products and,
/// for coplanar pairs, normal x edge.
bool satIntersect(const std::array<I3, 3>& s, const std::array<I3, 3>& t)
{
    std::vector<I3> axes;
    const I3 ns = cross(sub(s[1], s[0]), sub(s[2], s[0])), nt = cross(sub(t[1], t[0]), sub(t[2], t[0]));
    axes.push_back(ns);
    axes.push_back(nt);
    for (int i = 0; i < 3; ++i) {
        const I3 es = sub(s[(i + 1) % 3], s[i]), et = sub(t[(i + 1) % 3], t[i]);
        axes.push_back(cross(ns, es));
        axes.push_back(cross(nt, et));
        for (int j = 0; j < 3; ++j) axes.push_back(cross(es, sub(t[(j + 1) % 3], t[j])));
    }
    for (const I3& a : axes) {
        if (a == I3{0, 0, 0}) continue;
        std::int64_t smin = INT64_MAX, smax = INT64_MIN, tmin = INT64_MAX, tmax = INT64_MIN;
        for (int k = 0; k < 3; ++k) {
            smin = std::min(smin, dot(a, s[k]));
            smax = std::max(smax, dot(a, s[k]));
            tmin = std::min(tmin, dot(a, t[k]));
            tmax = std::max(tmax, dot(a, t[k]));
        }
        if (smax < tmin || tmax < smin) return false;
    }
    return true;
}

Vec3 toVec(const I3& p) { return Vec3(double(p[0]), double(p[1]), double(p[2])); }

} // namespace

TEST(TriangleIntersection, Orient3dSignConvention)
{
    // Positive when d lies below the plane of a, b, c (counter-clockwise from above).
    EXPECT_EQ(orient3dSign(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, -1)), 1);
    EXPECT_EQ(orient3dSign(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)), -1);
    EXPECT_EQ(orient3dSign(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(5, 7, 0)), 0);
    // Exactly coplanar in floating point although naive evaluation rounds: 0.1 * 2^k.
    EXPECT_EQ(orient3dSign(Vec3(0.1, 0.1, 0.1), Vec3(0.2, 0.2, 0.2), Vec3(0.4, 0.8, 0.4), Vec3(0.8, 1.6, 0.8)), 0);
    EXPECT_TRUE(isDegenerateTriangle(Vec3(0, 0, 0), Vec3(0.1, 0.2, 0.3), Vec3(0.2, 0.4, 0.6)));
    EXPECT_FALSE(isDegenerateTriangle(Vec3(0, 0, 0), Vec3(0.1, 0.2, 0.3), Vec3(0.2, 0.4, 0.6000000000000002)));
}

TEST(TriangleIntersection, AgreesWithSeparatingAxisTest)
{
    std::mt19937 rng(12345);
    // Small integer coordinates make touching, coplanar and collinear cases frequent.
    std::uniform_int_distribution<int> coord(-3, 3);
    std::size_t tested = 0, hits = 0, coplanar = 0;
    for (int trial = 0; trial < 200000; ++trial) {
        std::array<I3, 3> s, t;
        const bool flat = trial % 4 == 0; // both in the plane z = 0
        for (auto* tri : {&s, &t})
            for (I3& p : *tri) p = {coord(rng), coord(rng), flat ? 0 : coord(rng)};
        if (cross(sub(s[1], s[0]), sub(s[2], s[0])) == I3{0, 0, 0}) continue;
        if (cross(sub(t[1], t[0]), sub(t[2], t[0])) == I3{0, 0, 0}) continue;
        const bool expected = satIntersect(s, t);
        const bool got = trianglesIntersect(toVec(s[0]), toVec(s[1]), toVec(s[2]), toVec(t[0]), toVec(t[1]),
                                            toVec(t[2]));
        ASSERT_EQ(got, expected) << "trial " << trial << ": (" << s[0][0] << "," << s[0][1] << "," << s[0][2]
                                 << ") (" << s[1][0] << "," << s[1][1] << "," << s[1][2] << ") (" << s[2][0] << ","
                                 << s[2][1] << "," << s[2][2] << ") vs (" << t[0][0] << "," << t[0][1] << ","
                                 << t[0][2] << ") (" << t[1][0] << "," << t[1][1] << "," << t[1][2] << ") ("
                                 << t[2][0] << "," << t[2][1] << "," << t[2][2] << ")";
        // The argument order must not matter either.
        ASSERT_EQ(trianglesIntersect(toVec(t[1]), toVec(t[2]), toVec(t[0]), toVec(s[2]), toVec(s[0]), toVec(s[1])),
                  expected);
        ++tested;
        hits += expected;
        coplanar += flat;
    }
    EXPECT_GT(tested, 100000u);
    EXPECT_GT(hits, tested / 10); // both answers well represented
    EXPECT_LT(hits, tested - tested / 10);
    EXPECT_GT(coplanar, 20000u);
}

TEST(TriangleIntersection, SegmentAgainstTriangle)
{
    const Vec3 a(0, 0, 0), b(2, 0, 0), c(0, 2, 0);
    EXPECT_TRUE(segmentIntersectsTriangle(Vec3(0.5, 0.5, -1), Vec3(0.5, 0.5, 1), a, b, c));
    EXPECT_TRUE(segmentIntersectsTriangle(Vec3(1, 1, -1), Vec3(1, 1, 1), a, b, c)); // through the edge
    EXPECT_FALSE(segmentIntersectsTriangle(Vec3(1.1, 1, -1), Vec3(1.1, 1, 1), a, b, c));
    EXPECT_FALSE(segmentIntersectsTriangle(Vec3(0.5, 0.5, 0.1), Vec3(0.5, 0.5, 1), a, b, c));
    EXPECT_TRUE(segmentIntersectsTriangle(Vec3(-1, 0.5, 0), Vec3(3, 0.5, 0), a, b, c)); // coplanar, crossing
    EXPECT_FALSE(segmentIntersectsTriangle(Vec3(-1, 3, 0), Vec3(3, 3, 0), a, b, c));    // coplanar, apart
}

// ---------------------------------------------------------------------------------------

TEST(MeshQuality, RealTTubuleMesh)
{
    const std::string data = test::sharedDataDir();
    if (data.empty() || !test::fileExists(data + "/mesh/single-TT.off")) GTEST_SKIP() << "no ../shared/data";
    const TriangleMesh mesh = readMesh(data + "/mesh/single-TT.off");
    const MeshQuality q = computeMeshQuality(mesh);
    std::cout << "single-TT.off quality: " << qualityJson(q).dump() << "\n";
    EXPECT_EQ(q.vertices, 4980u);
    EXPECT_EQ(q.triangles, 9956u);
    EXPECT_EQ(q.boundaryEdges, 0u);
    EXPECT_EQ(q.nonmanifoldEdges, 0u);
    EXPECT_EQ(q.components, 1u);
    EXPECT_EQ(q.genus, 0);
    EXPECT_EQ(histogramTotal(q), 3 * q.triangles);
    EXPECT_GT(q.area, 0);
    EXPECT_GT(std::fabs(q.volume), 0);
    EXPECT_NEAR(q.volume, enclosedVolume(mesh), 1e-9 * std::fabs(q.volume));
    // Euler: V - E + F = 2 for a closed genus-0 surface, E = 3F/2.
    EXPECT_EQ(long(q.vertices) - long(3 * q.triangles / 2) + long(q.triangles), 2);
}
