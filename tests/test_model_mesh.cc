// Tests of lib/model (PQR files, boundary and skeleton packing, Gaussian density) and
// lib/mesh's isosurface extraction: analytic shapes (sphere, capsule, torus) made from
// voxel masks go through the whole chain (mask -> spheres -> density -> surface) and are
// checked against their analytic volume, distance and genus.
#include "mesh/extract_surface.h"
#include "mesh/mesh_topology.h"
#include "model/pack.h"
#include "model/pqr.h"
#include "model/rasterize_density.h"

#include "core/error.h"
#include "core/volume.h"
#include "test_support.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <map>

namespace {

using namespace myomesh;
using openvdb::Coord;
using openvdb::Vec3d;

/// A mask of the voxels of [0, n)^3 whose centres satisfy inside (index = nm coordinates times 1/voxel).
openvdb::BoolGrid::Ptr makeMask(const Coord& n, double voxel, const std::function<bool(const Vec3d&)>& inside)
{
    auto grid = openvdb::BoolGrid::create(false);
    grid->setTransform(makeTransformNm(Vec3d(voxel)));
    auto acc = grid->getAccessor();
    for (int z = 0; z < n.z(); ++z)
        for (int y = 0; y < n.y(); ++y)
            for (int x = 0; x < n.x(); ++x)
                if (inside(Vec3d(x, y, z) * voxel)) acc.setValueOn(Coord(x, y, z), true);
    return grid;
}

/// Euler characteristic and edge checks of a mesh (independent of the quality module).
struct Topology {
    std::size_t boundaryEdges = 0, nonmanifoldEdges = 0, inconsistentEdges = 0;
    long genus = 0;
};

Topology topologyOf(const TriangleMesh& mesh)
{
    std::map<std::pair<int, int>, int> directed;
    for (const Triangle& t : mesh.triangles)
        for (int k = 0; k < 3; ++k) ++directed[{t[k], t[(k + 1) % 3]}];
    Topology topo;
    std::map<std::pair<int, int>, int> undirected;
    for (const auto& [e, n] : directed) {
        undirected[{std::min(e.first, e.second), std::max(e.first, e.second)}] += n;
        if (n > 1) ++topo.inconsistentEdges; // the same directed edge twice: windings disagree
    }
    for (const auto& [e, n] : undirected) {
        if (n == 1) ++topo.boundaryEdges;
        if (n > 2) ++topo.nonmanifoldEdges;
    }
    int components = 0;
    triangleComponents(mesh, &components);
    const long chi = long(mesh.vertices.size()) - long(undirected.size()) + long(mesh.triangles.size());
    topo.genus = (2L * components - chi) / 2;
    return topo;
}

double volumeOf(const TriangleMesh& mesh)
{
    double v = 0.0;
    for (const Triangle& t : mesh.triangles) v += (mesh.vertices[t[0]] | (mesh.vertices[t[1]] % mesh.vertices[t[2]])) / 6.0;
    return v;
}

struct ChainResult {
    TriangleMesh mesh;
    double maskVolume = 0.0;
    std::size_t spheres = 0;
};

/// Mask -> boundary packing -> density -> surface; \p fitIsovalue: the isovalue fitted to
/// the mask's boundary, else the lattice isovalue of the packing.
ChainResult meshMask(const openvdb::BoolGrid& mask, bool fitIsovalue = true)
{
    ChainResult r;
    const Vec3d voxel = voxelSizeNm(mask);
    r.maskVolume = double(mask.tree().activeVoxelCount()) * voxel.x() * voxel.y() * voxel.z();
    const PseudoMolecule molecule = packBoundary(mask, BoundaryPackingOptions{});
    r.spheres = molecule.spheres.size();
    const auto density = rasterizeDensity(molecule, DensityOptions{});
    SurfaceOptions options;
    if (fitIsovalue) {
        options.isovalue = boundaryIsovalue(*density, mask);
        options.targetVolume = r.maskVolume;
    }
    r.mesh = extractSurface(*density, options);
    return r;
}

TEST(Pqr, RoundTripKeepsSpheresAndPackingParameters)
{
    test::ScratchDir dir;
    PseudoMolecule m;
    m.spheres = {{Vec3d(1.5, -2.25, 3.0), 0.75}, {Vec3d(100.0, 200.0, -300.125), 3.5}};
    IsovalueParams p;
    p.shape = BlobShape::Line;
    p.offset = 8.4;
    m.isovalueParams = p;
    writePqr(dir.file("a.pqr"), m, Provenance{"test", "myomesh pack", {}});
    const PseudoMolecule back = readPqr(dir.file("a.pqr"));
    ASSERT_EQ(back.spheres.size(), 2u);
    for (int i = 0; i < 2; ++i) {
        EXPECT_NEAR((back.spheres[i].centerNm - m.spheres[i].centerNm).length(), 0.0, 1e-5);
        EXPECT_NEAR(back.spheres[i].radiusNm, m.spheres[i].radiusNm, 1e-5);
    }
    ASSERT_TRUE(back.isovalueParams.has_value());
    EXPECT_EQ(back.isovalueParams->shape, BlobShape::Line);
    EXPECT_DOUBLE_EQ(back.isovalueParams->offset, 8.4);
}

TEST(Pqr, MalformedRecordsNameTheFileAndLine)
{
    test::ScratchDir dir;
    const std::string path = dir.file("bad.pqr");
    {
        std::ofstream f(path);
        f << "REMARK x\nATOM 1 C PSM 1 1.0 2.0 abc 0.0 1.0\n";
    }
    try {
        readPqr(path);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.subject(), path);
        EXPECT_NE(e.problem().find("line 2"), std::string::npos) << e.problem();
    }
    {
        std::ofstream f(path);
        f << "REMARK only remarks\n";
    }
    EXPECT_THROW(readPqr(path), Error);
    EXPECT_THROW(readPqr(dir.file("missing.pqr")), Error);
}

TEST(Density, SingleBlobHasTheFormulaValues)
{
    PseudoMolecule m;
    m.spheres = {{Vec3d(0.0), 2.0}};
    DensityOptions options;
    options.voxelSizeNm = 0.5;
    DensityReport report;
    const auto grid = rasterizeDensity(m, options, &report);
    auto acc = grid->getConstAccessor();
    EXPECT_NEAR(acc.getValue(Coord(0, 0, 0)), std::exp(0.5), 1e-6);
    // At distance 1.5 nm (3 voxels along x): exp(B (d^2 / r^2 - 1)).
    EXPECT_NEAR(acc.getValue(Coord(3, 0, 0)), std::exp(-0.5 * (2.25 / 4.0 - 1.0)), 1e-6);
    // Active voxels are the ones within the cutoff ball.
    const double rc = report.cutoffRadii * 2.0 / 0.5;
    std::uint64_t expected = 0;
    const int n = int(rc) + 1;
    for (int x = -n; x <= n; ++x)
        for (int y = -n; y <= n; ++y)
            for (int z = -n; z <= n; ++z) expected += (x * x + y * y + z * z <= rc * rc);
    EXPECT_EQ(grid->tree().activeVoxelCount(), expected);
}

TEST(Density, CutoffKeepsTheFieldAtTheIsosurfaceWithinTolerance)
{
    IsovalueParams sheet; // r0 = d = 3.5, h = 7, B = -0.5
    EXPECT_NEAR(blobCutoffRadii(sheet, 1e-3), 4.22, 0.01);
    IsovalueParams line = sheet;
    line.shape = BlobShape::Line;
    line.offset = 8.4;
    EXPECT_NEAR(blobCutoffRadii(line, 1e-3), 4.08, 0.01);
    // A rasterized sheet lattice at the cutoff reproduces the lattice isovalue to the tolerance.
    PseudoMolecule m;
    for (int i = -12; i <= 12; ++i)
        for (int j = -12; j <= 12; ++j) m.spheres.push_back({Vec3d(3.5 * i, 3.5 * j, 0.0), 3.5});
    m.isovalueParams = sheet;
    DensityOptions options;
    options.voxelSizeNm = 0.875; // h = 7 nm is 8 voxels
    DensityReport report;
    const auto grid = rasterizeDensity(m, options, &report);
    const double value = grid->getConstAccessor().getValue(Coord(0, 0, 8));
    EXPECT_NEAR(value / report.isovalue, 1.0, 1.1e-3);
    EXPECT_LT(value, report.isovalue);
    EXPECT_NEAR(report.isovalue, 1.402, 5e-4);
}

TEST(Density, BitwiseTheSameForAnyThreadCount)
{
    const auto mask = makeMask(Coord(30, 30, 30), 1.0, [](const Vec3d& p) { return (p - Vec3d(14.5)).length() < 11.0; });
    const PseudoMolecule m = packBoundary(*mask, BoundaryPackingOptions{});
    openvdb::FloatGrid::Ptr grids[2];
    for (int threads : {1, 2}) {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
        grids[threads - 1] = rasterizeDensity(m, DensityOptions{});
    }
    ASSERT_EQ(grids[0]->tree().activeVoxelCount(), grids[1]->tree().activeVoxelCount());
    auto acc = grids[1]->getConstAccessor();
    std::uint64_t differ = 0;
    for (auto it = grids[0]->cbeginValueOn(); it; ++it)
        if (acc.getValue(it.getCoord()) != *it || !acc.isValueOn(it.getCoord())) ++differ;
    EXPECT_EQ(differ, 0u);
}

TEST(Density, BadInputIsAClearError)
{
    EXPECT_THROW(rasterizeDensity(PseudoMolecule{}, DensityOptions{}), Error);
    PseudoMolecule far;
    far.spheres = {{Vec3d(1e9, 0.0, 0.0), 1.0}};
    EXPECT_THROW(rasterizeDensity(far, DensityOptions{}), Error);
}

TEST(Pack, BoundaryLayerSitsAtTheRequestedDepth)
{
    // A slab 20 voxels thick in z: the layer at depth 2 is the two planes z = 2 and z = 17
    // (their centres are 2 voxels from the nearest outside voxel centre, depth 1.5).
    const auto mask = makeMask(Coord(24, 24, 20), 2.0, [](const Vec3d&) { return true; });
    const PseudoMolecule m = packBoundary(*mask, BoundaryPackingOptions{});
    ASSERT_FALSE(m.spheres.empty());
    for (const Sphere& s : m.spheres) {
        const Vec3d i = s.centerNm / 2.0;
        const double depth = std::min({i.x(), 23 - i.x(), i.y(), 23 - i.y(), i.z(), 19 - i.z()}) + 0.5;
        EXPECT_GE(depth, 1.5) << i;
        EXPECT_LE(depth, 2.5) << i;
        EXPECT_DOUBLE_EQ(s.radiusNm, 2.0);
    }
    ASSERT_TRUE(m.isovalueParams.has_value());
    EXPECT_GT(m.isovalueParams->offset, 1.5 * 2.0 - 1e-9);
    EXPECT_LT(m.isovalueParams->offset, 2.5 * 2.0);
    // Too thin an object for the depth is an error, not an empty molecule.
    const auto thin = makeMask(Coord(10, 10, 2), 1.0, [](const Vec3d&) { return true; });
    EXPECT_THROW(packBoundary(*thin, BoundaryPackingOptions{}), Error);
}

TEST(Chain, SphereVolumeDistanceAndGenus)
{
    const double voxel = 1.0, R = 12.0;
    const Vec3d c(15.5, 15.0, 14.75);
    const auto mask = makeMask(Coord(32, 32, 32), voxel, [&](const Vec3d& p) { return (p - c).length() < R; });
    const ChainResult r = meshMask(*mask);
    const double exact = 4.0 / 3.0 * M_PI * R * R * R;
    const double v = volumeOf(r.mesh);
    std::printf("sphere R=%g: mesh volume %.1f, voxels %.1f, exact %.1f (mesh/exact - 1 = %+.3f%%)\n", R, v,
                r.maskVolume, exact, 100.0 * (v / exact - 1.0));
    EXPECT_NEAR(v / exact, 1.0, 0.01);
    double worst = 0.0;
    for (const Vec3& p : r.mesh.vertices) worst = std::max(worst, std::abs((Vec3d(p[0], p[1], p[2]) - c).length() - R));
    EXPECT_LT(worst, voxel);
    // The paper's flat-sheet isovalue (eq. 4 / lattice) at the layer's depth: the convex shell of
    // blobs has less field outside it than a flat sheet, so its surface shrinks by a few percent.
    const double formula = volumeOf(meshMask(*mask, false).mesh);
    std::printf("  with the lattice isovalue: %+.3f%%\n", 100.0 * (formula / exact - 1.0));
    EXPECT_LT(formula, v);
    EXPECT_NEAR(formula / exact, 1.0, 0.06);
    const Topology topo = topologyOf(r.mesh);
    EXPECT_EQ(topo.boundaryEdges, 0u);
    EXPECT_EQ(topo.nonmanifoldEdges, 0u);
    EXPECT_EQ(topo.inconsistentEdges, 0u);
    EXPECT_EQ(topo.genus, 0);
    int components = 0;
    triangleComponents(r.mesh, &components);
    EXPECT_EQ(components, 1);
}

TEST(Chain, CapsuleVolumeDistanceAndGenus)
{
    // A capsule along x: the segment from a to b, radius 10 voxels of 1.4 nm (a T-tubule in
    // EM is 15-20 voxels across).
    const double voxel = 1.4, R = 14.0;
    const Vec3d a(20.0, 21.0, 20.5), b(60.0, 21.0, 20.5);
    auto distance = [&](const Vec3d& p) {
        const double t = std::clamp((p - a).dot(b - a) / (b - a).lengthSqr(), 0.0, 1.0);
        return (p - (a + t * (b - a))).length();
    };
    const auto mask = makeMask(Coord(58, 32, 32), voxel, [&](const Vec3d& p) { return distance(p) < R; });
    const ChainResult r = meshMask(*mask);
    const double exact = M_PI * R * R * (b - a).length() + 4.0 / 3.0 * M_PI * R * R * R;
    const double v = volumeOf(r.mesh);
    std::printf("capsule: mesh volume %.1f, voxels %.1f, exact %.1f (mesh/exact - 1 = %+.3f%%)\n", v, r.maskVolume, exact,
                100.0 * (v / exact - 1.0));
    EXPECT_NEAR(v / exact, 1.0, 0.01);
    double worst = 0.0;
    for (const Vec3& p : r.mesh.vertices) worst = std::max(worst, std::abs(distance(Vec3d(p[0], p[1], p[2])) - R));
    EXPECT_LT(worst, voxel);
    const Topology topo = topologyOf(r.mesh);
    EXPECT_EQ(topo.boundaryEdges + topo.nonmanifoldEdges + topo.inconsistentEdges, 0u);
    EXPECT_EQ(topo.genus, 0);
}

TEST(Chain, TorusVolumeDistanceAndGenus)
{
    const double voxel = 1.0, R = 18.0, r0 = 9.0;
    const Vec3d c(28.25, 28.5, 10.5);
    auto distance = [&](const Vec3d& p) { const Vec3d d = p - c; return std::hypot(std::hypot(d.x(), d.y()) - R, d.z()); };
    const auto mask = makeMask(Coord(57, 57, 22), voxel, [&](const Vec3d& p) { return distance(p) < r0; });
    const ChainResult r = meshMask(*mask);
    const double exact = 2.0 * M_PI * M_PI * R * r0 * r0;
    const double v = volumeOf(r.mesh);
    std::printf("torus: mesh volume %.1f, voxels %.1f, exact %.1f (mesh/exact - 1 = %+.3f%%)\n", v, r.maskVolume, exact,
                100.0 * (v / exact - 1.0));
    EXPECT_NEAR(v / exact, 1.0, 0.01);
    double worst = 0.0;
    for (const Vec3& p : r.mesh.vertices) worst = std::max(worst, std::abs(distance(Vec3d(p[0], p[1], p[2])) - r0));
    EXPECT_LT(worst, voxel);
    const Topology topo = topologyOf(r.mesh);
    EXPECT_EQ(topo.boundaryEdges + topo.nonmanifoldEdges + topo.inconsistentEdges, 0u);
    EXPECT_EQ(topo.genus, 1);
}

TEST(Surface, IsovalueOutsideTheRangeIsAnError)
{
    PseudoMolecule m;
    m.spheres = {{Vec3d(0.0), 2.0}};
    DensityOptions density;
    density.voxelSizeNm = 0.25;
    const auto grid = rasterizeDensity(m, density);
    SurfaceOptions options;
    EXPECT_THROW(extractSurface(*grid, options), Error); // no isovalue recorded
    options.isovalue = 100.0;
    EXPECT_THROW(extractSurface(*grid, options), Error);
    options.isovalue = 1.0;
    const TriangleMesh mesh = extractSurface(*grid, options);
    // exp(B (d^2/r^2 - 1)) = 1 at d = r: a sphere of radius 2 nm.
    EXPECT_NEAR(volumeOf(mesh) / (4.0 / 3.0 * M_PI * 8.0), 1.0, 0.03);
    EXPECT_THROW(extractSurface(*openvdb::FloatGrid::create(0.0f), options), Error);
}

} // namespace
