// The departure of one mesh's vertices from another's surface, against analytic answers:
// concentric icospheres, points on the surface, points at known distances from a box;
// the tree's nearest point against brute force; determinism over thread counts.
#include "mesh/surface_departure.h"

#include "core/error.h"
#include "mesh/shape_meshes.h"
#include "mesh/triangle_bvh.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

using namespace myomesh;

namespace {

/// The smallest distance from \p center to the plane of a triangle of \p mesh: an
/// icosphere's faces lie between it and the radius.
double innerRadius(const TriangleMesh& mesh, const Vec3& center)
{
    double h = std::numeric_limits<double>::infinity();
    for (const Triangle& t : mesh.triangles) {
        const Vec3 &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]], &c = mesh.vertices[t[2]];
        const Vec3 n = OpenMesh::cross(b - a, c - a).normalized();
        h = std::min(h, OpenMesh::dot(a - center, n));
    }
    return h;
}

TriangleMesh pointSet(const std::vector<Vec3>& points)
{
    TriangleMesh m;
    m.vertices = points;
    return m;
}

/// Squared distance from \p p to triangle (a, b, c) by sampling barycentric coordinates on
/// a fine grid and the three edges densely: an upper bound close to the exact value.
double sampledDistance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c)
{
    double best = std::numeric_limits<double>::infinity();
    const int n = 100;
    for (int i = 0; i <= n; ++i)
        for (int j = 0; i + j <= n; ++j) {
            const double u = double(i) / n, v = double(j) / n;
            best = std::min(best, (p - (a + u * (b - a) + v * (c - a))).norm());
        }
    return best;
}

} // namespace

TEST(SurfaceDeparture, ConcentricSpheresDepartByTheirRadiiDifference)
{
    // Icospheres of radius R and R + d about one centre, the same subdivision: each vertex
    // of the outer one is exactly d from the inner surface (its nearest point is the inner
    // vertex on the same ray; the inner polyhedron lies in the ball of radius R). An inner
    // vertex lies on the planes of its faces, at h from the centre, so it is h d / R from
    // the outer faces' planes: between d h_min / R and d (the chord error, 1.1e-3 of d here).
    const Vec3 c(300, -200, 50);
    const double R = 1000, d = 5;
    const TriangleMesh inner = sphereMesh(c, R, 4), outer = sphereMesh(c, R + d, 4);
    const double low = d * innerRadius(inner, c) / R;
    ASSERT_GT(low, 0.998 * d);
    ASSERT_LT(low, d);

    const SurfaceDeparture out = surfaceDeparture(outer, inner);
    EXPECT_EQ(out.vertices, outer.vertices.size());
    EXPECT_NEAR(out.mean, d, 1e-9);
    EXPECT_NEAR(out.p99, d, 1e-9);
    EXPECT_NEAR(out.max, d, 1e-9);

    const SurfaceDeparture in = surfaceDeparture(inner, outer);
    EXPECT_EQ(in.vertices, inner.vertices.size());
    for (double x : {in.mean, in.p99, in.max}) {
        EXPECT_GE(x, low - 1e-9);
        EXPECT_LE(x, d + 1e-9);
    }
    // Below d: measured to the faces, not to the outer vertices (which are all d away).
    EXPECT_LT(in.mean, d - 0.1 * (d - low));
    EXPECT_LE(in.mean, in.p99);
    EXPECT_LE(in.p99, in.max);
}

TEST(SurfaceDeparture, PointsOnTheSurfaceDepartByNothing)
{
    // Face centres, edge midpoints and corners of a coarse torus: none is a vertex away
    // from a vertex of it, all lie on its surface.
    const TriangleMesh torus = torusMesh(Vec3(10, 20, 30), 100, 30, 24, 12);
    std::vector<Vec3> points;
    for (const Triangle& t : torus.triangles) {
        const Vec3 &a = torus.vertices[t[0]], &b = torus.vertices[t[1]], &c = torus.vertices[t[2]];
        points.push_back((a + b + c) / 3);
        points.push_back(0.5 * (a + b));
        points.push_back(0.2 * a + 0.7 * b + 0.1 * c);
    }
    const SurfaceDeparture s = surfaceDeparture(pointSet(points), torus);
    EXPECT_EQ(s.vertices, points.size());
    EXPECT_LT(s.max, 1e-9);
    EXPECT_LT(s.mean, 1e-10);
    const SurfaceDeparture self = surfaceDeparture(torus, torus);
    EXPECT_EQ(self.max, 0.0);
}

TEST(SurfaceDeparture, KnownDistancesFromABoxGiveMeanPercentileAndMax)
{
    // Points straight above the top face at heights 0, 1, ..., 99 nm: mean 49.5, the 99th
    // percentile between ranks 98 and 99 at 98.01 (linear, as numpy's default), max 99.
    const TriangleMesh box = boxMesh(Vec3(0, 0, 0), Vec3(400, 300, 200));
    std::vector<Vec3> points;
    for (int k = 0; k < 100; ++k) points.emplace_back(130, 170, 200 + k);
    std::shuffle(points.begin(), points.end(), std::mt19937(5)); // the order does not matter
    SurfaceDeparture s = surfaceDeparture(pointSet(points), box);
    EXPECT_NEAR(s.mean, 49.5, 1e-12);
    EXPECT_NEAR(s.p99, 98.01, 1e-12);
    EXPECT_NEAR(s.max, 99.0, 1e-12);

    // Beyond an edge and a corner the nearest point is on that edge or corner, not in a
    // face's plane: 5 from the edge (3, 4 off its two faces), 3 from the corner (1, 2, 2),
    // 2 inside, below the bottom face's centre.
    s = surfaceDeparture(pointSet({Vec3(403, 150, 204), Vec3(401, 302, 202)}), box);
    EXPECT_NEAR(s.max, 5.0, 1e-12);
    EXPECT_NEAR(s.mean, 4.0, 1e-12);
    s = surfaceDeparture(pointSet({Vec3(200, 150, 2)}), box);
    EXPECT_NEAR(s.max, 2.0, 1e-12);
}

TEST(SurfaceDeparture, NearestPointMatchesBruteForce)
{
    // Random points around a small jittered sphere (degenerate-free, every region of a
    // triangle: faces, edges, corners) against the nearest of all triangles.
    TriangleMesh mesh = sphereMesh(Vec3(0, 0, 0), 10, 1);
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-1, 1);
    for (Vec3& p : mesh.vertices) p += 0.8 * Vec3(u(rng), u(rng), u(rng));
    const TriangleBvh bvh(mesh);
    for (int i = 0; i < 100; ++i) {
        const Vec3 p = 16.0 * Vec3(u(rng), u(rng), u(rng));
        const TriangleBvh::Nearest n = bvh.nearest(p);
        ASSERT_GE(n.triangle, 0);
        double best = std::numeric_limits<double>::infinity();
        for (const Triangle& t : mesh.triangles)
            best = std::min(best, sampledDistance(p, mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]]));
        // The samples are less than 0.1 apart on these 6-unit triangles.
        EXPECT_LE(n.distance, best + 1e-12);
        EXPECT_GT(n.distance, best - 0.1);
        EXPECT_NEAR((n.point - p).norm(), n.distance, 1e-9);
        const Triangle& t = mesh.triangles[std::size_t(n.triangle)];
        EXPECT_NEAR(sampledDistance(n.point, mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]]), 0.0, 0.1);
    }
}

TEST(SurfaceDeparture, DegenerateTrianglesCountAsTheirEdges)
{
    TriangleMesh sliver;
    sliver.vertices = {Vec3(0, 0, 0), Vec3(10, 0, 0), Vec3(4, 0, 0)}; // collinear
    sliver.triangles = {{0, 1, 2}};
    const SurfaceDeparture s = surfaceDeparture(pointSet({Vec3(5, 3, 4), Vec3(-3, 0, 4)}), sliver);
    EXPECT_NEAR(s.max, 5.0, 1e-12);
    EXPECT_NEAR(s.mean, 5.0, 1e-12);
}

TEST(SurfaceDeparture, SameResultForOneAndTwoThreads)
{
    // Enough vertices for many parallel ranges; irregular, so that the sums round.
    TriangleMesh from = sphereMesh(Vec3(1, 2, 3), 1000, 6);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-3, 3);
    for (Vec3& p : from.vertices) p += Vec3(u(rng), u(rng), u(rng));
    const TriangleMesh to = sphereMesh(Vec3(1, 2, 3), 1000, 5);
    SurfaceDeparture one, two;
    {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
        one = surfaceDeparture(from, to);
    }
    {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
        two = surfaceDeparture(from, to);
    }
    EXPECT_GT(one.mean, 1.0);
    EXPECT_EQ(one.mean, two.mean);
    EXPECT_EQ(one.p99, two.p99);
    EXPECT_EQ(one.max, two.max);
}

TEST(SurfaceDeparture, RejectsAnEmptySurfaceAndBadInput)
{
    const TriangleMesh sphere = sphereMesh(Vec3(0, 0, 0), 1, 1);
    EXPECT_EQ(surfaceDeparture(TriangleMesh{}, sphere).vertices, 0u);
    EXPECT_THROW(surfaceDeparture(sphere, TriangleMesh{}), Error);
    TriangleMesh bad = sphere;
    bad.triangles[0][1] = 1000;
    EXPECT_THROW(surfaceDeparture(sphere, bad), Error);
    TriangleMesh nan = sphere;
    nan.vertices[0][2] = std::nan("");
    EXPECT_THROW(surfaceDeparture(nan, sphere), Error);
}

TEST(SurfaceDeparture, InSlabsIsExactlyTheWholeSurfaces)
{
    // A torus and a jittered copy, measured both ways with slabs across x: the same values
    // as with one tree, also when the reach is too short for the farthest points (they are
    // measured again against the whole surface) and when a slab of \p to is empty.
    const TriangleMesh torus = torusMesh(Vec3(0, 0, 0), 40, 8, 96, 24);
    TriangleMesh jittered = torus;
    std::mt19937 rng(4);
    std::uniform_real_distribution<double> u(-1.5, 1.5);
    for (Vec3& p : jittered.vertices) p += Vec3(u(rng), u(rng), u(rng));
    jittered.vertices.emplace_back(300, 0, 0); // far beyond every slab's reach
    const std::vector<double> cuts = {-30, -5, 12, 35, 200};
    for (double reach : {10.0, 0.5}) {
        using Pair = std::pair<const TriangleMesh*, const TriangleMesh*>;
        for (const auto& [from, to] : {Pair(&torus, &jittered), Pair(&jittered, &torus)}) {
            const SurfaceDeparture whole = surfaceDeparture(*from, *to);
            const SurfaceDeparture slabs = surfaceDepartureInSlabs(*from, *to, 0, cuts, reach);
            EXPECT_EQ(slabs.vertices, whole.vertices);
            EXPECT_EQ(slabs.mean, whole.mean);
            EXPECT_EQ(slabs.p99, whole.p99);
            EXPECT_EQ(slabs.max, whole.max);
        }
    }
    EXPECT_NEAR(surfaceDepartureInSlabs(jittered, torus, 0, cuts, 10.0).max, 300 - 48, 1e-9);
}
