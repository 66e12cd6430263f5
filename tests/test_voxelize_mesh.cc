// Voxelizing closed meshes (lib/mesh/voxelize_mesh) and re-meshing them through the chain
// voxelize -> packBoundary -> rasterizeDensity -> extractSurface -> improveMesh: exact
// inside tests on convex and lattice-aligned shapes, volume against the enclosed volume,
// genus through the chain, and the real GAMer T-tubule (single-TT.off) against its
// original by volume and symmetric Hausdorff distance.
#include "mesh/voxelize_mesh.h"

#include "core/error.h"
#include "core/volume.h"
#include "mesh/extract_surface.h"
#include "mesh/fade_density_near_mesh.h"
#include "mesh/improve_mesh.h"
#include "mesh/mesh_file.h"
#include "mesh/mesh_quality.h"
#include "mesh/mesh_topology.h"
#include "mesh/shape_meshes.h"
#include "model/pack.h"
#include "model/rasterize_density.h"
#include "test_support.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

namespace {

using namespace myomesh;
using openvdb::Coord;

double voxelVolume(const openvdb::BoolGrid& mask)
{
    const openvdb::Vec3d v = voxelSizeNm(mask);
    return double(mask.tree().activeVoxelCount()) * v.x() * v.y() * v.z();
}

// ---- distances between surfaces -----------------------------------------------------

/// The closest point of triangle abc to p (Ericson, Real-Time Collision Detection 5.1.5).
Vec3 closestPointOnTriangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c)
{
    const Vec3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = ab | ap, d2 = ac | ap;
    if (d1 <= 0 && d2 <= 0) return a;
    const Vec3 bp = p - b;
    const double d3 = ab | bp, d4 = ac | bp;
    if (d3 >= 0 && d4 <= d3) return b;
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
    const Vec3 cp = p - c;
    const double d5 = ab | cp, d6 = ac | cp;
    if (d6 >= 0 && d5 <= d6) return c;
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    const double denom = 1.0 / (va + vb + vc);
    return a + ab * (vb * denom) + ac * (vc * denom);
}

/// Distance from points to the nearest triangle of a mesh: triangles binned into a uniform
/// grid of cubic cells by their bounding boxes; a query searches rings of cells around its
/// cell until the best distance is below the ring's distance.
class TriangleGrid {
public:
    TriangleGrid(const TriangleMesh& mesh, Vec3 lo, Vec3 hi, double cell) : mesh_(mesh), lo_(lo), cell_(cell)
    {
        for (int a = 0; a < 3; ++a) n_[a] = std::max(1, int(std::ceil((hi[a] - lo[a]) / cell)) + 1);
        cells_.resize(std::size_t(n_[0]) * n_[1] * n_[2]);
        for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
            Vec3 tlo(std::numeric_limits<double>::infinity()), thi(-std::numeric_limits<double>::infinity());
            for (int v : mesh.triangles[t]) tlo.minimize(mesh.vertices[v]), thi.maximize(mesh.vertices[v]);
            const auto a = cellOf(tlo), b = cellOf(thi);
            for (int z = a[2]; z <= b[2]; ++z)
                for (int y = a[1]; y <= b[1]; ++y)
                    for (int x = a[0]; x <= b[0]; ++x) cells_[index(x, y, z)].push_back(int(t));
        }
    }

    double distance(const Vec3& p) const
    {
        const auto c = cellOf(p);
        double best2 = std::numeric_limits<double>::infinity();
        const int maxRing = std::max({n_[0], n_[1], n_[2]});
        for (int ring = 0; ring <= maxRing; ++ring) {
            for (int z = c[2] - ring; z <= c[2] + ring; ++z)
                for (int y = c[1] - ring; y <= c[1] + ring; ++y)
                    for (int x = c[0] - ring; x <= c[0] + ring; ++x) {
                        if (std::max({std::abs(x - c[0]), std::abs(y - c[1]), std::abs(z - c[2])}) != ring) continue;
                        if (x < 0 || y < 0 || z < 0 || x >= n_[0] || y >= n_[1] || z >= n_[2]) continue;
                        for (int t : cells_[index(x, y, z)]) {
                            const Triangle& tri = mesh_.triangles[t];
                            const Vec3 q = closestPointOnTriangle(p, mesh_.vertices[tri[0]], mesh_.vertices[tri[1]],
                                                                  mesh_.vertices[tri[2]]);
                            best2 = std::min(best2, (q - p).sqrnorm());
                        }
                    }
            // Cells beyond this ring are at least ring * cell away (p lies in the centre cell).
            if (best2 <= (ring * cell_) * (ring * cell_)) break;
        }
        return std::sqrt(best2);
    }

private:
    std::array<int, 3> cellOf(const Vec3& p) const
    {
        std::array<int, 3> c{};
        for (int a = 0; a < 3; ++a) c[a] = std::clamp(int(std::floor((p[a] - lo_[a]) / cell_)), 0, n_[a] - 1);
        return c;
    }
    std::size_t index(int x, int y, int z) const { return (std::size_t(z) * n_[1] + y) * n_[0] + x; }

    const TriangleMesh& mesh_;
    Vec3 lo_;
    double cell_;
    int n_[3];
    std::vector<std::vector<int>> cells_;
};

void bounds(const TriangleMesh& mesh, Vec3& lo, Vec3& hi)
{
    for (const Vec3& p : mesh.vertices) lo.minimize(p), hi.maximize(p);
}

double minAngleDeg(const Vec3& a, const Vec3& b, const Vec3& c)
{
    auto angle = [](const Vec3& u, const Vec3& v) { return std::acos(std::clamp((u | v) / (u.norm() * v.norm()), -1.0, 1.0)); };
    return std::min({angle(b - a, c - a), angle(a - b, c - b), angle(a - c, b - c)}) * 180.0 / M_PI;
}

/// Largest distance from points sampled on the triangles of \p from (a barycentric lattice
/// with spacing at most \p spacing, vertices included) to the surface of \p to; triangles
/// of \p from with an angle below \p skipBelowDeg are left out (needles thinner than a voxel).
double directedHausdorff(const TriangleMesh& from, const TriangleMesh& to, double spacing, double skipBelowDeg = 0)
{
    Vec3 lo(std::numeric_limits<double>::infinity()), hi(-std::numeric_limits<double>::infinity());
    bounds(from, lo, hi);
    bounds(to, lo, hi);
    double meanEdge = 0;
    for (const Triangle& t : to.triangles) meanEdge += (to.vertices[t[0]] - to.vertices[t[1]]).norm();
    meanEdge /= double(to.triangles.size());
    const TriangleGrid grid(to, lo, hi, 2.0 * meanEdge);
    double worst = 0;
    for (const Triangle& t : from.triangles) {
        const Vec3 &a = from.vertices[t[0]], &b = from.vertices[t[1]], &c = from.vertices[t[2]];
        if (skipBelowDeg > 0 && minAngleDeg(a, b, c) < skipBelowDeg) continue;
        const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
        const int n = std::max(1, int(std::ceil(longest / spacing)));
        for (int i = 0; i <= n; ++i)
            for (int j = 0; i + j <= n; ++j) {
                const Vec3 p = a + (b - a) * (double(i) / n) + (c - a) * (double(j) / n);
                worst = std::max(worst, grid.distance(p));
            }
    }
    return worst;
}

double hausdorff(const TriangleMesh& a, const TriangleMesh& b, double spacing)
{
    return std::max(directedHausdorff(a, b, spacing), directedHausdorff(b, a, spacing));
}

// ---- the chain ------------------------------------------------------------------------

struct Remeshed {
    TriangleMesh surface, improved;
    double voxelVolume = 0;
    std::size_t spheres = 0;
    ImproveReport improve;
};

/// voxelize -> boundary packing -> density -> surface (isovalue fitted to the mask,
/// volume refined to the voxel volume) -> improve.
Remeshed remesh(const TriangleMesh& mesh, double voxel, double densityVoxel)
{
    DensityOptions density;
    density.voxelSizeNm = densityVoxel;
    Remeshed r;
    const auto mask = voxelizeMesh(mesh, voxel);
    r.voxelVolume = voxelVolume(*mask);
    const PseudoMolecule molecule = packBoundary(*mask, BoundaryPackingOptions{});
    r.spheres = molecule.spheres.size();
    const auto grid = rasterizeDensity(molecule, density);
    SurfaceOptions surface;
    surface.isovalue = boundaryIsovalue(*grid, *mask);
    surface.targetVolume = r.voxelVolume;
    r.surface = extractSurface(*grid, surface);
    r.improved = r.surface;
    ImproveOptions improve;
    improve.minIterations = 3; // smooth the staircase even where its angles already meet the target
    r.improve = improveMesh(r.improved, improve);
    return r;
}

void expectClosedManifoldGenus(const MeshQuality& q, long genus, const char* what)
{
    EXPECT_EQ(q.boundaryEdges, 0u) << what;
    EXPECT_EQ(q.nonmanifoldEdges, 0u) << what;
    EXPECT_EQ(q.components, 1u) << what;
    EXPECT_EQ(q.genus, genus) << what;
}

void expectAngleTargets(const MeshQuality& q, const char* what)
{
    EXPECT_EQ(q.selfIntersections, 0u) << what;
    EXPECT_EQ(q.degenerateTriangles, 0u) << what;
    EXPECT_GE(q.minAngleDeg, 20.0) << what;
    EXPECT_LE(q.maxAngleDeg, 140.0) << what;
}

// ---- voxelization -----------------------------------------------------------------------

TEST(VoxelizeMesh, ConvexMeshInsideTestIsExact)
{
    // An icosphere is convex: a centre is inside iff it is below every face's plane.
    const Vec3 c(0.2, 0.4, 0.1);
    const TriangleMesh mesh = sphereMesh(c, 12.0, 5);
    const auto mask = voxelizeMesh(mesh, 1.0);
    EXPECT_EQ(mask->getName(), "mask");
    EXPECT_DOUBLE_EQ(voxelSizeNm(*mask).x(), 1.0);
    std::size_t inside = 0, wrong = 0;
    auto acc = mask->getConstAccessor();
    for (int z = -15; z < 15; ++z)
        for (int y = -15; y < 15; ++y)
            for (int x = -15; x < 15; ++x) {
                const Vec3 p(x, y, z);
                bool in = true;
                for (const Triangle& t : mesh.triangles) {
                    const Vec3 &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]], &d = mesh.vertices[t[2]];
                    if ((((b - a) % (d - a)) | (p - a)) >= 0) { in = false; break; }
                }
                inside += in;
                wrong += in != acc.isValueOn(Coord(x, y, z));
            }
    EXPECT_GT(inside, 4000u);
    EXPECT_EQ(wrong, 0u);
    EXPECT_EQ(mask->tree().activeVoxelCount(), inside);
}

TEST(VoxelizeMesh, LatticeAlignedEdgesAndVerticesAreCountedOnce)
{
    // Corners on voxel centres: columns run exactly through the top and bottom faces'
    // edges and vertices (the diagonal of each square face too). Columns on the low x and
    // y sides count as inside, on the high sides outside, centres on the faces as outside:
    // 10 x 10 columns of 9 voxels. A leak or double count at an edge would break a column.
    const TriangleMesh box = boxMesh(Vec3(0, 0, 0), Vec3(10, 10, 10));
    EXPECT_EQ(voxelizeMesh(box, 1.0)->tree().activeVoxelCount(), 900u);
    // Half-voxel offsets: every centre strictly inside or outside.
    const TriangleMesh shifted = boxMesh(Vec3(-3.5, 0.5, 2.5), Vec3(6.5, 8.5, 7.5));
    EXPECT_EQ(voxelizeMesh(shifted, 1.0)->tree().activeVoxelCount(), 10u * 8u * 5u);
    // Either orientation gives the same voxels; the voxel size scales the lattice.
    TriangleMesh flipped = shifted;
    flipOrientation(flipped);
    EXPECT_EQ(voxelizeMesh(flipped, 1.0)->tree().activeVoxelCount(), 400u);
    EXPECT_EQ(voxelizeMesh(boxMesh(Vec3(-1, -1, -1), Vec3(11, 7, 5)), 2.0)->tree().activeVoxelCount(), 6u * 4u * 3u);
}

TEST(VoxelizeMesh, SphereAndTorusVoxelVolumesMatchTheEnclosedVolume)
{
    // 24 voxels across, several placements against the lattice. (Centred on a voxel centre,
    // whole shells of centres lie on the sphere, outside the inscribed polyhedron: -1.5%.)
    for (const Vec3& c : {Vec3(0.5, 0.5, 0.5), Vec3(13.27, -4.61, 8.03), Vec3(-7.7, 2.2, 0.35)}) {
        const TriangleMesh sphere = sphereMesh(c, 12.0, 5);
        const double enclosed = enclosedVolume(sphere);
        const double voxels = voxelVolume(*voxelizeMesh(sphere, 1.0));
        std::printf("sphere at (%g, %g, %g): voxel volume %.0f, enclosed %.1f (%+.3f%%)\n", c[0], c[1], c[2], voxels,
                    enclosed, 100.0 * (voxels / enclosed - 1.0));
        EXPECT_NEAR(voxels / enclosed, 1.0, 0.005);
    }
    // The same sphere in nm with 0.5 nm voxels (48 across).
    const TriangleMesh sphere = sphereMesh(Vec3(3.1, 2.2, 1.3), 12.0, 5);
    EXPECT_NEAR(voxelVolume(*voxelizeMesh(sphere, 0.5)) / enclosedVolume(sphere), 1.0, 0.002);
    const TriangleMesh torus = torusMesh(Vec3(0.3, 0.1, 0.2), 16.0, 7.0, 128, 64);
    const double enclosed = enclosedVolume(torus), voxels = voxelVolume(*voxelizeMesh(torus, 1.0));
    std::printf("torus: voxel volume %.0f, enclosed %.1f (%+.3f%%)\n", voxels, enclosed, 100.0 * (voxels / enclosed - 1.0));
    EXPECT_NEAR(voxels / enclosed, 1.0, 0.005);
}

TEST(VoxelizeMesh, BadMeshesAreClearErrors)
{
    EXPECT_THROW(voxelizeMesh(TriangleMesh{}, 1.0, "empty.off"), Error);
    TriangleMesh open = sphereMesh(Vec3(0, 0, 0), 5.0, 2);
    open.triangles.pop_back();
    try {
        voxelizeMesh(open, 1.0, "open.off");
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.subject(), "open.off");
        EXPECT_NE(e.problem().find("not closed: 3 edges"), std::string::npos) << e.problem();
    }
    TriangleMesh inconsistent = sphereMesh(Vec3(0, 0, 0), 5.0, 2);
    std::swap(inconsistent.triangles[0][1], inconsistent.triangles[0][2]);
    EXPECT_THROW(voxelizeMesh(inconsistent, 1.0), Error);
    EXPECT_THROW(voxelizeMesh(sphereMesh(Vec3(0, 0, 0), 5.0, 1), 0.0), Error);
    TriangleMesh bad = sphereMesh(Vec3(0, 0, 0), 5.0, 1);
    bad.triangles[0][0] = 1000;
    EXPECT_THROW(voxelizeMesh(bad, 1.0), Error);
}

TEST(VoxelizeMesh, SameVoxelsForAnyThreadCount)
{
    const TriangleMesh torus = torusMesh(Vec3(0.3, 0.1, 0.2), 16.0, 7.0, 96, 48);
    openvdb::BoolGrid::Ptr one, two;
    {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
        one = voxelizeMesh(torus, 0.7);
    }
    {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
        two = voxelizeMesh(torus, 0.7);
    }
    EXPECT_EQ(one->tree().activeVoxelCount(), two->tree().activeVoxelCount());
    EXPECT_TRUE(one->tree().hasSameTopology(two->tree()));
}

// ---- through the chain ------------------------------------------------------------------

TEST(VoxelizeChain, SphereAndTorusKeepVolumeAndGenus)
{
    struct Case { const char* name; TriangleMesh mesh; long genus; };
    const Case cases[] = {{"sphere", sphereMesh(Vec3(0.2, 0.4, 0.1), 12.0, 5), 0},
                          {"torus", torusMesh(Vec3(0.3, 0.1, 0.2), 16.0, 7.0, 128, 64), 1}};
    for (const Case& c : cases) {
        const Remeshed r = remesh(c.mesh, 1.0, 0.5);
        const double enclosed = enclosedVolume(c.mesh);
        const MeshQuality before = computeMeshQuality(r.surface), after = computeMeshQuality(r.improved);
        const double h = hausdorff(r.improved, c.mesh, 0.25);
        std::printf("%s: %zu spheres, surface %zu vertices (angles %.1f-%.1f) -> improved %zu (%.1f-%.1f), volume "
                    "%+.3f%% of enclosed, Hausdorff %.3f voxels\n",
                    c.name, r.spheres, before.vertices, before.minAngleDeg, before.maxAngleDeg, after.vertices,
                    after.minAngleDeg, after.maxAngleDeg, 100.0 * (after.volume / enclosed - 1.0), h);
        expectClosedManifoldGenus(before, c.genus, c.name);
        expectClosedManifoldGenus(after, c.genus, c.name);
        expectAngleTargets(after, c.name);
        EXPECT_NEAR(after.volume / enclosed, 1.0, 0.01) << c.name;
        EXPECT_LE(h, 1.0) << c.name;
    }
}

// ---- the GAMer T-tubule ---------------------------------------------------------------

std::string singleTT()
{
    const std::string dir = test::sharedDataDir();
    if (dir.empty() || !test::fileExists(dir + "/mesh/single-TT.off")) return {};
    return dir + "/mesh/single-TT.off";
}

TEST(VoxelizeChain, SingleTTRemeshedAtTwoNanometres)
{
    const std::string path = singleTT();
    if (path.empty()) GTEST_SKIP() << "no shared data (single-TT.off)";
    const TriangleMesh input = readMesh(path);
    ASSERT_EQ(input.vertices.size(), 4980u);
    const MeshQuality original = computeMeshQuality(input);
    const double voxel = 2.0;
    const auto t0 = std::chrono::steady_clock::now();
    const Remeshed r = remesh(input, voxel, voxel);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const MeshQuality before = computeMeshQuality(r.surface), after = computeMeshQuality(r.improved);
    const double hOut = directedHausdorff(r.improved, input, voxel), hIn = directedHausdorff(input, r.improved, voxel);
    const double h = std::max(hOut, hIn);
    std::printf("single-TT original: %zu vertices, angles %.2f-%.2f, volume %.0f nm^3, genus %ld\n", original.vertices,
                original.minAngleDeg, original.maxAngleDeg, original.volume, original.genus);
    std::printf("  voxelized at %g nm: voxel volume %+.3f%%, %zu spheres; surface %zu vertices, angles %.2f-%.2f, "
                "%zu self-intersections\n",
                voxel, 100.0 * (r.voxelVolume / original.volume - 1.0), r.spheres, before.vertices, before.minAngleDeg,
                before.maxAngleDeg, before.selfIntersections);
    std::printf("  improved (%d iterations): %zu vertices, angles %.2f-%.2f, %zu self-intersections, volume %+.3f%% of "
                "the original, Hausdorff %.2f nm = %.2f voxels (remesh->original %.2f, original->remesh %.2f); %.1f s\n",
                r.improve.iterations, after.vertices, after.minAngleDeg, after.maxAngleDeg, after.selfIntersections,
                100.0 * (after.volume / original.volume - 1.0), h, h / voxel, hOut, hIn, seconds);
    expectClosedManifoldGenus(after, 0, "remeshed single-TT");
    expectAngleTargets(after, "remeshed single-TT");
    EXPECT_NEAR(after.volume / original.volume, 1.0, 0.01);
    // Measured 2.5 voxels (4.9 nm), against about 0.6 on the analytic shapes: the original
    // has thin flanges and needle-sharp features that a blob surface 2 voxels outside its
    // sphere layer rounds off. Bounded here so a regression shows.
    EXPECT_LE(h, 3.0 * voxel);
}

TEST(VoxelizeChain, SingleTTImprovedDirectly)
{
    const std::string path = singleTT();
    if (path.empty()) GTEST_SKIP() << "no shared data (single-TT.off)";
    const TriangleMesh input = readMesh(path);
    const MeshQuality original = computeMeshQuality(input);
    TriangleMesh mesh = input;
    ImproveOptions options;
    options.subject = "single-TT.off";
    const ImproveReport report = improveMesh(mesh, options);
    const MeshQuality after = computeMeshQuality(mesh);
    const double hOut = directedHausdorff(mesh, input, 2.0), hIn = directedHausdorff(input, mesh, 2.0);
    std::printf("single-TT improved directly (%d iterations): %zu -> %zu vertices, angles %.2f-%.2f -> %.2f-%.2f, "
                "%zu self-intersections, volume %+.4f%%, Hausdorff %.2f nm (improved->original %.2f, original->improved %.2f)\n",
                report.iterations, original.vertices, after.vertices, original.minAngleDeg, original.maxAngleDeg,
                after.minAngleDeg, after.maxAngleDeg, after.selfIntersections,
                100.0 * (after.volume / original.volume - 1.0), std::max(hOut, hIn), hOut, hIn);
    expectClosedManifoldGenus(after, 0, "improved single-TT");
    expectAngleTargets(after, "improved single-TT");
    EXPECT_NEAR(after.volume / original.volume, 1.0, 0.005);
}

} // namespace

// fadeDensityNearMesh against the analytic distance to a sphere: 0 inside and within the
// inner margin, unchanged beyond the outer one, linear between (to the mesh's chord error).
TEST(FadeDensityNearMesh, FollowsTheDistanceToASphere)
{
    const double voxel = 1.0, radius = 10.0;
    auto density = openvdb::FloatGrid::create(0.0f);
    density->setTransform(myomesh::makeTransformNm(openvdb::Vec3d(voxel)));
    density->tree().fill(openvdb::CoordBBox(openvdb::Coord(-20), openvdb::Coord(20)), 2.0f, true);
    density->tree().voxelizeActiveTiles();
    const myomesh::TriangleMesh sphere = myomesh::sphereMesh(myomesh::Vec3(0, 0, 0), radius, 5);
    const myomesh::FadeNearMeshReport report = myomesh::fadeDensityNearMesh(*density, sphere);
    EXPECT_GT(report.zeroedVoxels, 4000u); // the ball of radius 11.5: 6371 voxels
    std::uint64_t checked = 0;
    for (auto it = density->cbeginValueOn(); it; ++it) {
        const double d = it.getCoord().asVec3d().length() - radius; // signed distance, voxels
        const double expected = 2.0 * std::clamp((d - 1.5) / (2.5 - 1.5), 0.0, 1.0);
        if (std::abs(d - 1.5) < 0.1 || std::abs(d - 2.5) < 0.1) continue; // the kinks, within chord error
        ASSERT_NEAR(*it, expected, 0.1) << it.getCoord();
        ++checked;
    }
    EXPECT_GT(checked, 60000u);
    // Bad margins are errors.
    EXPECT_THROW(myomesh::fadeDensityNearMesh(*density, sphere, {2.0, 1.0}), myomesh::Error);
    EXPECT_THROW(myomesh::fadeDensityNearMesh(*density, myomesh::TriangleMesh{}), myomesh::Error);
}
