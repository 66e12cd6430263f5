// Volumetric meshing with TetGen: region volumes against the analytic and the polyhedral
// values, marked faces on their surfaces, every writer read back, input errors, crashes
// and the time limit.
#include "core/error.h"
#include "mesh/mesh_quality.h"
#include "mesh/shape_meshes.h"
#include "tetmesh/tet_mesh_file.h"
#include "tetmesh/tetrahedralize.h"
#include "test_support.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>

namespace myomesh {
namespace {

using test::fileExists;
using test::ScratchDir;

TetSurface surface(TriangleMesh mesh, const std::string& name, SurfaceInterior interior = SurfaceInterior::Region)
{
    TetSurface s;
    s.mesh = std::move(mesh);
    s.name = name;
    s.interior = interior;
    return s;
}

double regionVolume(const TetMeshReport& r, int id)
{
    for (const TetRegionReport& g : r.regions)
        if (g.id == id) return g.volume;
    return 0;
}

std::size_t regionTets(const TetMeshReport& r, int id)
{
    for (const TetRegionReport& g : r.regions)
        if (g.id == id) return g.tetrahedra;
    return 0;
}

/// The marked faces with marker \p m as a triangle mesh (for area and enclosed volume).
TriangleMesh facesWithMarker(const TetMesh& mesh, int m)
{
    TriangleMesh out;
    out.vertices = mesh.points;
    for (std::size_t k = 0; k < mesh.faces.size(); ++k)
        if (mesh.faceMarkers[k] == m) out.triangles.push_back(mesh.faces[k]);
    return out;
}

double area(const TriangleMesh& m)
{
    double a = 0;
    for (const Triangle& t : m.triangles)
        a += 0.5 * OpenMesh::cross(m.vertices[t[1]] - m.vertices[t[0]], m.vertices[t[2]] - m.vertices[t[0]]).norm();
    return a;
}

/// The radius of the bounding sphere tetrahedralizeSurfaces builds for \p surfaces: factor x
/// the half-diagonal of their bounding box, centred on it.
double expectedBoundRadius(const std::vector<TetSurface>& surfaces, double factor, Vec3* center = nullptr)
{
    Vec3 lo(1e300, 1e300, 1e300), hi(-1e300, -1e300, -1e300);
    for (const TetSurface& s : surfaces)
        for (const Vec3& v : s.mesh.vertices) {
            lo.minimize(v);
            hi.maximize(v);
        }
    if (center) *center = (lo + hi) * 0.5;
    return factor * 0.5 * (hi - lo).norm();
}

TriangleMesh expectedBoundSphere(const std::vector<TetSurface>& surfaces, double factor, int subdivisions)
{
    Vec3 center;
    const double radius = expectedBoundRadius(surfaces, factor, &center);
    return sphereMesh(center, radius, subdivisions);
}

/// Checks that every face with marker \p m lies on \p input: all faces together enclose the
/// same signed volume and have the same area (Steiner points stay in the facets), and each
/// face vertex is in the radial band [rmin, rmax] about \p center when rmax > 0.
void expectFacesOn(const TetMesh& mesh, int m, const TriangleMesh& input)
{
    const TriangleMesh faces = facesWithMarker(mesh, m);
    ASSERT_FALSE(faces.triangles.empty()) << "marker " << m;
    const double v = enclosedVolume(input);
    EXPECT_NEAR(enclosedVolume(faces), v, 1e-9 * std::abs(v)) << "marker " << m << ": faces wound outward and cover the surface";
    EXPECT_NEAR(area(faces), area(input), 1e-9 * area(input)) << "marker " << m;
}

void expectRadialBand(const TetMesh& mesh, int m, const Vec3& center, double rmin, double rmax)
{
    for (std::size_t k = 0; k < mesh.faces.size(); ++k) {
        if (mesh.faceMarkers[k] != m) continue;
        for (int v : mesh.faces[k]) {
            const double r = (mesh.points[v] - center).norm();
            ASSERT_GE(r, rmin * (1 - 1e-12)) << "face " << k << " marker " << m;
            ASSERT_LE(r, rmax * (1 + 1e-12)) << "face " << k << " marker " << m;
        }
    }
}

TEST(Tetmesh, SphereInSphereRegionVolumes)
{
    const double r = 1000;
    TetrahedralizeOptions o;
    o.surfaces.push_back(surface(sphereMesh({0, 0, 0}, r, 4), "inner"));
    o.boundFactor = 2.0;
    o.boundSubdivisions = 4;
    TetMeshReport report;
    const TetMesh mesh = tetrahedralizeSurfaces(o, &report);

    const TriangleMesh bound = expectedBoundSphere(o.surfaces, 2.0, 4);
    const double R = expectedBoundRadius(o.surfaces, 2.0);
    const double inner = enclosedVolume(o.surfaces[0].mesh), outer = enclosedVolume(bound);
    ASSERT_EQ(report.regions.size(), 2u);
    EXPECT_GT(regionTets(report, 1), 0u);
    EXPECT_GT(regionTets(report, 2), 0u);
    // Polyhedral volumes to rounding; analytic within 1%.
    EXPECT_NEAR(regionVolume(report, 2), inner, 1e-9 * inner);
    EXPECT_NEAR(regionVolume(report, 1), outer - inner, 1e-9 * outer);
    EXPECT_NEAR(report.volume, outer, 1e-9 * outer);
    EXPECT_NEAR(regionVolume(report, 2), 4.0 / 3.0 * M_PI * r * r * r, 0.01 * 4.0 / 3.0 * M_PI * r * r * r);
    const double shell = 4.0 / 3.0 * M_PI * (R * R * R - r * r * r);
    EXPECT_NEAR(regionVolume(report, 1), shell, 0.01 * shell);

    // Marked faces: marker 2 on the inner sphere, marker 1 on the bound, no other.
    std::set<int> markers(mesh.faceMarkers.begin(), mesh.faceMarkers.end());
    EXPECT_EQ(markers, (std::set<int>{1, 2}));
    expectFacesOn(mesh, 2, o.surfaces[0].mesh);
    expectFacesOn(mesh, 1, bound);
    // Icosphere triangles lie between the inscribed radius of their flattest face and r.
    expectRadialBand(mesh, 2, {0, 0, 0}, 0.995 * r, r);
    expectRadialBand(mesh, 1, {0, 0, 0}, 0.995 * R, R);

    // Report consistency.
    EXPECT_EQ(report.tetrahedra, mesh.tetrahedra.size());
    std::size_t binned = 0;
    for (std::size_t b : report.dihedralHistogram) binned += b;
    EXPECT_EQ(binned, 6 * report.tetrahedra);
    EXPECT_GT(report.minDihedralDeg, 0.0);
    EXPECT_LT(report.maxDihedralDeg, 180.0);
    for (std::size_t t = 0; t < mesh.tetrahedra.size(); ++t) {
        const Tetrahedron& q = mesh.tetrahedra[t];
        ASSERT_GT(tetrahedronVolume(mesh.points[q[0]], mesh.points[q[1]], mesh.points[q[2]], mesh.points[q[3]]), 0.0);
    }
    const nlohmann::json j = tetMeshReportJson(report);
    EXPECT_EQ(j["tetrahedra"], report.tetrahedra);
    EXPECT_EQ(j["regions"].size(), 2u);
    EXPECT_EQ(j["regions"][1]["id"], 2);
    EXPECT_DOUBLE_EQ(j["regions"][1]["volume"].get<double>(), regionVolume(report, 2));
}

TEST(Tetmesh, TorusInSphereRegionVolumes)
{
    const double R = 1000, r = 300;
    TetrahedralizeOptions o;
    o.surfaces.push_back(surface(torusMesh({0, 0, 0}, R, r, 80, 40), "torus"));
    o.boundSubdivisions = 3;
    TetMeshReport report;
    const TetMesh mesh = tetrahedralizeSurfaces(o, &report);
    const double torus = enclosedVolume(o.surfaces[0].mesh);
    const double analytic = 2 * M_PI * M_PI * R * r * r;
    EXPECT_NEAR(regionVolume(report, 2), torus, 1e-9 * torus);
    EXPECT_NEAR(regionVolume(report, 2), analytic, 0.01 * analytic);
    const TriangleMesh bound = expectedBoundSphere(o.surfaces, 2.0, 3);
    const double outer = enclosedVolume(bound);
    EXPECT_NEAR(report.volume, outer, 1e-9 * outer);
    EXPECT_NEAR(regionVolume(report, 1), outer - torus, 1e-9 * outer);
    expectFacesOn(mesh, 2, o.surfaces[0].mesh);
    expectFacesOn(mesh, 1, bound);
    // The default quality: no dihedral angle below 5 degrees (TetGen -q2/5 -o/150, then smoothing;
    // TetGen's -q2 alone leaves about 2.8 degrees on the test below).
    EXPECT_GE(report.minDihedralDeg, 5.0);
    // Every torus face vertex is on the tube: distance r from the core circle (polygon
    // vertices exactly, Steiner points inside the flat facets a little less).
    for (std::size_t k = 0; k < mesh.faces.size(); ++k) {
        if (mesh.faceMarkers[k] != 2) continue;
        for (int v : mesh.faces[k]) {
            const Vec3& p = mesh.points[v];
            const double d = std::hypot(std::hypot(p[0], p[1]) - R, p[2]);
            ASSERT_LE(d, r * 1.005); // inner chords of the 80-gon lie a little farther out
            ASSERT_GE(d, r * 0.99);
        }
    }
}

TEST(Tetmesh, DefaultsReachFiveDegreeDihedrals)
{
    // Phantom-like: a thin tube (a T-tubule, left empty) beside a sphere (a jSR sheet) in
    // the bounding sphere, with the default switches and sliver smoothing.
    TetrahedralizeOptions o;
    o.surfaces.push_back(surface(torusMesh({0, 0, 0}, 1000, 250, 96, 24), "tubule", SurfaceInterior::Hole));
    o.surfaces.push_back(surface(sphereMesh({0, 0, 0}, 400, 3), "sheet"));
    const TetgenPlc plc = buildTetgenPlc(o);
    EXPECT_EQ(tetgenSwitches(o, plc), "pzAQq2/5o/150");
    TetMeshReport report;
    const TetMesh mesh = tetrahedralizeSurfaces(o, &report);
    EXPECT_GE(report.minDihedralDeg, 5.0);
    EXPECT_LT(report.maxDihedralDeg, 180.0);
    const double torus = enclosedVolume(o.surfaces[0].mesh), sheet = enclosedVolume(o.surfaces[1].mesh);
    const double outer = enclosedVolume(expectedBoundSphere(o.surfaces, 2.0, 3));
    EXPECT_NEAR(regionVolume(report, 3), sheet, 1e-9 * sheet);
    EXPECT_NEAR(report.volume, outer - torus, 1e-9 * outer);
    expectFacesOn(mesh, 2, o.surfaces[0].mesh);
    expectFacesOn(mesh, 3, o.surfaces[1].mesh);
    // The report is computed from the mesh returned.
    EXPECT_DOUBLE_EQ(computeTetMeshReport(mesh).minDihedralDeg, report.minDihedralDeg);

    // --min-dihedral 0 and no smoothing: TetGen's radius-edge refinement only.
    o.minDihedralDeg = 0;
    o.optMaxDihedralDeg = 0;
    EXPECT_EQ(tetgenSwitches(o, plc), "pzAQq2");
    o.minDihedralDeg = -1;
    EXPECT_THROW(tetgenSwitches(o, plc), Error);
    o.minDihedralDeg = 5;
    o.radiusEdgeRatio = 0;
    EXPECT_THROW(tetgenSwitches(o, plc), Error);
}

TEST(Tetmesh, SliverSmoothingMovesOnlyInteriorVertices)
{
    // An octahedron around a centre vertex pushed close to one face: flat tetrahedra there.
    TetMesh mesh;
    mesh.points = {{0.33, 0.33, 0.33}, {1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    for (int x : {1, 2})
        for (int y : {3, 4})
            for (int z : {5, 6}) {
                Tetrahedron t{0, x, y, z};
                if (tetrahedronVolume(mesh.points[0], mesh.points[x], mesh.points[y], mesh.points[z]) < 0) std::swap(t[2], t[3]);
                mesh.tetrahedra.push_back(t);
            }
    mesh.regions.assign(mesh.tetrahedra.size(), 1);
    const TetMeshReport before = computeTetMeshReport(mesh);
    ASSERT_LT(before.minDihedralDeg, 5.0);
    const std::vector<Vec3> outer(mesh.points.begin() + 1, mesh.points.end());
    const SliverSmoothing s = improveSmallDihedrals(mesh, 20.0);
    const TetMeshReport after = computeTetMeshReport(mesh);
    EXPECT_GT(s.below, 0u);
    EXPECT_GE(s.moved, 1u);
    EXPECT_EQ(s.remaining, 0u);
    EXPECT_GE(after.minDihedralDeg, 20.0);
    EXPECT_NEAR(after.volume, before.volume, 1e-12);
    EXPECT_EQ(std::vector<Vec3>(mesh.points.begin() + 1, mesh.points.end()), outer); // the hull vertices stay
    for (const Tetrahedron& t : mesh.tetrahedra)
        EXPECT_GT(tetrahedronVolume(mesh.points[t[0]], mesh.points[t[1]], mesh.points[t[2]], mesh.points[t[3]]), 0.0);
    // A tetrahedron alone has no interior vertex: nothing moves.
    TetMesh one;
    one.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.5, 0.5, 0.01}};
    one.tetrahedra = {{0, 1, 2, 3}};
    one.regions = {1};
    const SliverSmoothing none = improveSmallDihedrals(one, 5.0);
    EXPECT_EQ(none.below, 1u);
    EXPECT_EQ(none.moved, 0u);
    EXPECT_EQ(none.remaining, 1u);
    EXPECT_EQ(one.points[3], Vec3(0.5, 0.5, 0.01));
}

TEST(Tetmesh, ReportIsTheSameForAnyThreadCount)
{
    // 20^3 jittered cubes of 6 tetrahedra each (48000: several of the report's blocks), two regions.
    TetMesh mesh;
    const int n = 20;
    auto id = [&](int x, int y, int z) { return (z * (n + 1) + y) * (n + 1) + x; };
    std::uint32_t state = 12345;
    auto jitter = [&] { state = state * 1664525u + 1013904223u; return 0.3 * (double(state >> 8) / double(1u << 24) - 0.5); };
    for (int z = 0; z <= n; ++z)
        for (int y = 0; y <= n; ++y)
            for (int x = 0; x <= n; ++x) mesh.points.push_back(Vec3(x + jitter(), y + jitter(), z + jitter()));
    const int cube[6][4] = {{0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7}, {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7}};
    for (int z = 0; z < n; ++z)
        for (int y = 0; y < n; ++y)
            for (int x = 0; x < n; ++x) {
                int c[8];
                for (int k = 0; k < 8; ++k) c[k] = id(x + (k & 1), y + ((k >> 1) & 1), z + ((k >> 2) & 1));
                for (const auto& t : cube) {
                    Tetrahedron tet{c[t[0]], c[t[1]], c[t[2]], c[t[3]]};
                    if (tetrahedronVolume(mesh.points[tet[0]], mesh.points[tet[1]], mesh.points[tet[2]], mesh.points[tet[3]]) < 0)
                        std::swap(tet[2], tet[3]);
                    mesh.tetrahedra.push_back(tet);
                    mesh.regions.push_back(x < n / 2 ? 1 : 2);
                }
            }
    const TetMeshReport all = computeTetMeshReport(mesh);
    TetMeshReport one;
    {
        tbb::global_control single(tbb::global_control::max_allowed_parallelism, 1);
        one = computeTetMeshReport(mesh);
    }
    EXPECT_EQ(all.volume, one.volume);
    EXPECT_EQ(all.minDihedralDeg, one.minDihedralDeg);
    EXPECT_EQ(all.maxDihedralDeg, one.maxDihedralDeg);
    EXPECT_EQ(all.dihedralHistogram, one.dihedralHistogram);
    ASSERT_EQ(all.regions.size(), 2u);
    ASSERT_EQ(one.regions.size(), 2u);
    for (int r = 0; r < 2; ++r) {
        EXPECT_EQ(all.regions[r].tetrahedra, one.regions[r].tetrahedra);
        EXPECT_EQ(all.regions[r].volume, one.regions[r].volume);
    }
    // Against a direct pass: the jittered cube tiles its hull, half of it in each region.
    std::vector<std::size_t> histogram(180, 0);
    double lo = 180, hi = 0, volume = 0;
    for (const Tetrahedron& t : mesh.tetrahedra) {
        volume += tetrahedronVolume(mesh.points[t[0]], mesh.points[t[1]], mesh.points[t[2]], mesh.points[t[3]]);
        for (double a : dihedralAngles(mesh.points[t[0]], mesh.points[t[1]], mesh.points[t[2]], mesh.points[t[3]])) {
            const double deg = a * (180.0 / M_PI);
            lo = std::min(lo, deg);
            hi = std::max(hi, deg);
            ++histogram[std::min<std::size_t>(179, static_cast<std::size_t>(deg))];
        }
    }
    EXPECT_EQ(all.tetrahedra, 6u * n * n * n);
    EXPECT_EQ(all.regions[0].tetrahedra, all.regions[1].tetrahedra);
    EXPECT_EQ(all.minDihedralDeg, lo);
    EXPECT_EQ(all.maxDihedralDeg, hi);
    EXPECT_EQ(all.dihedralHistogram, histogram);
    EXPECT_NEAR(all.volume, volume, 1e-9 * volume);
    EXPECT_NEAR(all.regions[0].volume + all.regions[1].volume, volume, 1e-9 * volume);
    // The sliver scan finds the same tetrahedra either way.
    TetMesh a = mesh, b = mesh;
    const SliverSmoothing sa = improveSmallDihedrals(a, 25.0);
    SliverSmoothing sb;
    {
        tbb::global_control single(tbb::global_control::max_allowed_parallelism, 1);
        sb = improveSmallDihedrals(b, 25.0);
    }
    EXPECT_GT(sa.below, 0u);
    EXPECT_EQ(sa.below, sb.below);
    EXPECT_EQ(sa.moved, sb.moved);
    EXPECT_EQ(sa.remaining, sb.remaining);
    EXPECT_EQ(a.points, b.points);
}

TEST(Tetmesh, HoleVersusRegionAndNesting)
{
    // A cell (sphere) with a T-tubule (torus) inside, in the bound: the lumen meshed as its
    // own region, or left empty as a hole (Fig. 4H).
    const TriangleMesh cell = sphereMesh({0, 0, 0}, 3000, 3);
    const TriangleMesh tubule = torusMesh({0, 0, 0}, 1500, 400, 48, 24);
    for (SurfaceInterior lumen : {SurfaceInterior::Region, SurfaceInterior::Hole}) {
        TetrahedralizeOptions o;
        o.surfaces.push_back(surface(cell, "cell"));
        o.surfaces.push_back(surface(tubule, "tubule", lumen));
        o.surfaces[0].region = 10;
        o.surfaces[1].region = 20;
        o.surfaces[0].marker = 5;
        o.surfaces[1].marker = 6;
        const TetgenPlc plc = buildTetgenPlc(o);
        EXPECT_EQ(plc.parent, (std::vector<int>{-1, 0}));
        TetMeshReport report;
        const TetMesh mesh = tetrahedralizeSurfaces(o, &report);
        const double vc = enclosedVolume(cell), vt = enclosedVolume(tubule);
        const double outer = enclosedVolume(expectedBoundSphere(o.surfaces, 2.0, 3));
        EXPECT_NEAR(regionVolume(report, 10), vc - vt, 1e-9 * vc);
        EXPECT_NEAR(regionVolume(report, 1), outer - vc, 1e-9 * outer);
        if (lumen == SurfaceInterior::Region) {
            EXPECT_NEAR(regionVolume(report, 20), vt, 1e-9 * vt);
            EXPECT_EQ(report.regions.size(), 3u);
            EXPECT_NEAR(report.volume, outer, 1e-9 * outer);
        } else {
            EXPECT_EQ(regionTets(report, 20), 0u);
            EXPECT_EQ(report.regions.size(), 2u);
            EXPECT_NEAR(report.volume, outer - vt, 1e-9 * outer);
        }
        expectFacesOn(mesh, 5, cell);
        expectFacesOn(mesh, 6, tubule);
    }
}

TEST(Tetmesh, OneRegionIsLabelledWithoutTetgensFlood)
{
    // A hole in the bound: one region, so no A; the mesh and labels as TetGen's flood gives.
    const TriangleMesh tubule = torusMesh({0, 0, 0}, 1500, 400, 48, 24);
    TetrahedralizeOptions o;
    o.surfaces.push_back(surface(tubule, "tubule", SurfaceInterior::Hole));
    const TetgenPlc plc = buildTetgenPlc(o);
    EXPECT_EQ(tetgenSwitches(o, plc).find('A'), std::string::npos);
    // Each case beside TetGen's own flood (A among the extra switches).
    auto expectAsFlooded = [](const TetrahedralizeOptions& options, TetMeshReport& report) {
        const TetMesh mesh = tetrahedralizeSurfaces(options, &report);
        TetrahedralizeOptions flood = options;
        flood.extraSwitches = "A";
        TetMeshReport ignored;
        const TetMesh reference = tetrahedralizeSurfaces(flood, &ignored);
        ASSERT_EQ(mesh.tetrahedra, reference.tetrahedra);
        EXPECT_EQ(mesh.points, reference.points);
        EXPECT_EQ(mesh.regions, reference.regions);
    };
    TetMeshReport report;
    expectAsFlooded(o, report);
    TetgenRun run;
    runTetgen(plc, tetgenSwitches(o, plc), 60, "torus", ChildFault::None, &run);
    EXPECT_EQ(run.switches, tetgenSwitches(o, plc)); // one run: the volume matched
    ASSERT_EQ(report.regions.size(), 1u);
    EXPECT_EQ(report.regions[0].id, 1);
    const double outer = enclosedVolume(expectedBoundSphere(o.surfaces, 2.0, 3)), vt = enclosedVolume(tubule);
    EXPECT_NEAR(report.volume, outer - vt, 1e-9 * outer);

    // A hole surface of two spheres: its seed empties one, the other is a pocket no seed
    // reaches. The volume says so, and TetGen's flood (run again) labels the pocket as it
    // does any unmarked region: with the next free number.
    TriangleMesh two = sphereMesh({-1500, 0, 0}, 600, 2);
    const TriangleMesh second = sphereMesh({1500, 0, 0}, 500, 2);
    const int offset = static_cast<int>(two.vertices.size());
    two.vertices.insert(two.vertices.end(), second.vertices.begin(), second.vertices.end());
    for (Triangle t : second.triangles) two.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
    TetrahedralizeOptions p;
    p.surfaces.push_back(surface(two, "two", SurfaceInterior::Hole));
    TetMeshReport pocket;
    expectAsFlooded(p, pocket);
    // The run reports the switches TetGen last ran with: the second run's, with A.
    const TetgenPlc pocketPlc = buildTetgenPlc(p);
    const std::string requested = tetgenSwitches(p, pocketPlc);
    EXPECT_EQ(requested.find('A'), std::string::npos);
    TetgenRun pocketRun;
    runTetgen(pocketPlc, requested, 60, "pocket", ChildFault::None, &pocketRun);
    EXPECT_EQ(pocketRun.switches, "pzAQ" + requested.substr(3));
    EXPECT_GT(pocketRun.seconds, 0.0);
    ASSERT_EQ(pocket.regions.size(), 2u);
    EXPECT_EQ(pocket.regions[0].id, 1);
    const double v1 = enclosedVolume(sphereMesh({-1500, 0, 0}, 600, 2)), v2 = enclosedVolume(second);
    const double inPocket = pocket.regions[1].volume;
    EXPECT_TRUE(std::abs(inPocket - v1) < 1e-9 * v1 || std::abs(inPocket - v2) < 1e-9 * v2) << inPocket;
    const double pocketOuter = enclosedVolume(expectedBoundSphere(p.surfaces, 2.0, 3));
    EXPECT_NEAR(regionVolume(pocket, 1), pocketOuter - v1 - v2, 1e-9 * pocketOuter);
}

TEST(Tetmesh, NoBoundMeshesTheInside)
{
    TetrahedralizeOptions o;
    o.surfaces.push_back(surface(boxMesh({0, 0, 0}, {1000, 2000, 500}), "box"));
    o.bound = BoundingDomain::None;
    TetMeshReport report;
    const TetMesh mesh = tetrahedralizeSurfaces(o, &report);
    ASSERT_EQ(report.regions.size(), 1u);
    EXPECT_EQ(report.regions[0].id, 2);
    EXPECT_NEAR(report.volume, 1e9, 1e-3);
    expectFacesOn(mesh, 2, o.surfaces[0].mesh);
}

TEST(Tetmesh, BoxBoundAndSurfaceMarkers)
{
    TetrahedralizeOptions o;
    TriangleMesh s = sphereMesh({100, 200, 300}, 500, 2);
    s.markers.assign(s.triangles.size(), 7);
    for (std::size_t t = 0; t < s.triangles.size() / 2; ++t) s.markers[t] = 8; // two patches
    o.surfaces.push_back(surface(s, "patches"));
    o.bound = BoundingDomain::Box;
    o.boundBoxMin = {-2000, -2000, -2000};
    o.boundBoxMax = {2000, 2000, 3000};
    o.boundMarker = 3;
    TetMeshReport report;
    const TetMesh mesh = tetrahedralizeSurfaces(o, &report);
    EXPECT_NEAR(report.volume, 4000.0 * 4000.0 * 5000.0, 1e-9 * 8e10);
    const std::set<int> markers(mesh.faceMarkers.begin(), mesh.faceMarkers.end());
    EXPECT_EQ(markers, (std::set<int>{3, 7, 8}));
    TriangleMesh both = facesWithMarker(mesh, 7);
    const TriangleMesh eight = facesWithMarker(mesh, 8);
    both.triangles.insert(both.triangles.end(), eight.triangles.begin(), eight.triangles.end());
    EXPECT_NEAR(enclosedVolume(both), enclosedVolume(s), 1e-9 * enclosedVolume(s));
    for (std::size_t k = 0; k < mesh.faces.size(); ++k)
        if (mesh.faceMarkers[k] == 3)
            for (int v : mesh.faces[k]) {
                const Vec3& p = mesh.points[v];
                auto near = [](double a, double b) { return std::abs(a - b) <= 1e-9 * 3000; };
                const bool onBox = near(std::abs(p[0]), 2000) || near(std::abs(p[1]), 2000) || near(p[2], -2000) || near(p[2], 3000);
                ASSERT_TRUE(onBox) << "face " << k;
            }
}

TEST(Tetmesh, VolumeBoundsAndSurfacePreservation)
{
    TetrahedralizeOptions o;
    o.surfaces.push_back(surface(sphereMesh({0, 0, 0}, 1000, 2), "inner"));
    o.surfaces[0].maxVolume = 1e6; // region 2 only
    o.maxVolume = 5e8;             // everywhere
    o.radiusEdgeRatio = 1.5;
    o.minDihedralDeg = 10;
    const TetgenPlc plc = buildTetgenPlc(o);
    const std::string switches = tetgenSwitches(o, plc);
    EXPECT_NE(switches.find("q1.5/10"), std::string::npos) << switches;
    EXPECT_NE(switches.find("a500000000a"), std::string::npos) << switches;
    EXPECT_EQ(switches.find('Y'), std::string::npos) << switches;
    // TetGen's flips of -o/150 can break volume bounds: not used with them.
    EXPECT_EQ(switches.find("o/"), std::string::npos) << switches;
    const TetMesh mesh = tetrahedralizeSurfaces(o);
    std::size_t inRegion2 = 0;
    for (std::size_t t = 0; t < mesh.tetrahedra.size(); ++t) {
        const Tetrahedron& q = mesh.tetrahedra[t];
        const double v = tetrahedronVolume(mesh.points[q[0]], mesh.points[q[1]], mesh.points[q[2]], mesh.points[q[3]]);
        ASSERT_LE(v, (mesh.regions[t] == 2 ? 1e6 : 5e8) * (1 + 1e-9)) << "tet " << t << " region " << mesh.regions[t];
        inRegion2 += mesh.regions[t] == 2;
    }
    EXPECT_GE(inRegion2, static_cast<std::size_t>(enclosedVolume(o.surfaces[0].mesh) / 1e6));
    // Refinement splits the surface triangles ...
    EXPECT_GT(facesWithMarker(mesh, 2).triangles.size(), o.surfaces[0].mesh.triangles.size());
    // ... unless -Y keeps exactly the input triangles (volume bounds may then be missed
    // next to the surface: TetGen rejects Steiner points that would split it).
    o.preserveSurface = true;
    EXPECT_NE(tetgenSwitches(o, plc).find('Y'), std::string::npos);
    const TetMesh kept = tetrahedralizeSurfaces(o);
    EXPECT_EQ(facesWithMarker(kept, 2).triangles.size(), o.surfaces[0].mesh.triangles.size());
    expectFacesOn(kept, 2, o.surfaces[0].mesh);
}

TEST(Tetmesh, WindingNumber)
{
    const TriangleMesh s = sphereMesh({0, 0, 0}, 1, 2);
    EXPECT_NEAR(windingNumber(s, {0.1, 0.2, 0.3}), 1.0, 1e-9);
    EXPECT_NEAR(windingNumber(s, {2, 0, 0}), 0.0, 1e-9);
}

// ---------------------------------------------------------------------------------------
// Errors

void expectError(const TetrahedralizeOptions& o, const std::string& subject, const std::string& words)
{
    try {
        tetrahedralizeSurfaces(o);
        FAIL() << "expected an error about " << words;
    } catch (const Error& e) {
        EXPECT_EQ(e.subject(), subject) << e.what();
        EXPECT_NE(e.problem().find(words), std::string::npos) << e.problem();
    }
}

TEST(TetmeshErrors, SelfIntersectingSurface)
{
    TriangleMesh s = sphereMesh({0, 0, 0}, 1000, 2);
    // Push the vertex on +x through the sphere and out on the other side.
    std::size_t far = 0;
    for (std::size_t i = 0; i < s.vertices.size(); ++i)
        if (s.vertices[i][0] > s.vertices[far][0]) far = i;
    s.vertices[far] = Vec3(-1500, 0, 0);
    TetrahedralizeOptions o;
    o.surfaces.push_back(surface(s, "bad.off"));
    expectError(o, "bad.off", "intersects itself");
    try {
        tetrahedralizeSurfaces(o);
    } catch (const Error& e) {
        EXPECT_TRUE(std::regex_search(e.problem(), std::regex("\\(\\d+, \\d+\\)"))) << e.problem(); // offending triangles
    }
}

TEST(TetmeshErrors, OpenSurface)
{
    TriangleMesh s = sphereMesh({0, 0, 0}, 1000, 2);
    s.triangles.pop_back();
    TetrahedralizeOptions o;
    o.surfaces.push_back(surface(s, "open.off"));
    expectError(o, "open.off", "not closed: 3 boundary edges");
}

TEST(TetmeshErrors, InconsistentOrientation)
{
    TriangleMesh s = sphereMesh({0, 0, 0}, 1000, 2);
    std::swap(s.triangles[0][1], s.triangles[0][2]);
    TetrahedralizeOptions o;
    o.surfaces.push_back(surface(s, "flipped.off"));
    expectError(o, "flipped.off", "oriented inconsistently");
    // The pair named is the first a scan in triangle order meets: triangle 0 and its
    // neighbour of the smallest index.
    int neighbour = -1;
    for (std::size_t t = 1; t < s.triangles.size() && neighbour < 0; ++t) {
        int shared = 0;
        for (int a : s.triangles[0])
            for (int b : s.triangles[t]) shared += a == b;
        if (shared == 2) neighbour = static_cast<int>(t);
    }
    expectError(o, "flipped.off", "of triangles 0 and " + std::to_string(neighbour) + " is");
}

TEST(TetmeshErrors, CrossingSurfaces)
{
    TetrahedralizeOptions o;
    o.surfaces.push_back(surface(sphereMesh({0, 0, 0}, 1000, 2), "a.off"));
    o.surfaces.push_back(surface(sphereMesh({1200, 0, 0}, 1000, 2), "b.off"));
    expectError(o, "a.off", "crosses b.off");
}

TEST(TetmeshErrors, CrossingsFoundBesideTetgenStopIt)
{
    // The crossing test runs while TetGen does; its error ends TetGen (here one that would
    // never finish) and is the error reported.
    TetrahedralizeOptions o;
    o.surfaces.push_back(surface(sphereMesh({0, 0, 0}, 1000, 2), "a.off"));
    o.surfaces.push_back(surface(sphereMesh({1200, 0, 0}, 1000, 2), "b.off"));
    o.childFault = ChildFault::Hang;
    o.timeLimitSeconds = 30; // were TetGen left running, the error would be the time limit's
    expectError(o, "a.off", "crosses b.off");
    TetMeshReport report;
    o.surfaces[1] = surface(sphereMesh({3000, 0, 0}, 1000, 2), "b.off");
    o.childFault = ChildFault::None;
    o.timeLimitSeconds = 0;
    EXPECT_GT(tetrahedralizeSurfaces(o, &report).tetrahedra.size(), 0u);
}

TEST(TetmeshErrors, StepsSeeOnlyGoodInputAndTheSwitchesRun)
{
    // With a step before TetGen (the CLI's .poly) the crossings are checked first: a crossing
    // input never reaches it. Otherwise both steps get the PLC's switches and the mesh.
    TetrahedralizeOptions o;
    o.surfaces.push_back(surface(sphereMesh({0, 0, 0}, 1000, 2), "a.off"));
    o.surfaces.push_back(surface(sphereMesh({1200, 0, 0}, 1000, 2), "b.off"));
    int before = 0, beside = 0;
    std::string seenBefore, seenBeside;
    std::size_t tetrahedraBeside = 0;
    TetrahedralizeSteps steps;
    steps.beforeTetgen = [&](const TetgenPlc&, const std::string& switches) { ++before, seenBefore = switches; };
    steps.besideReport = [&](const TetMesh& mesh, const std::string& switches) {
        ++beside, seenBeside = switches, tetrahedraBeside = mesh.tetrahedra.size();
    };
    try {
        tetrahedralizeSurfaces(o, nullptr, nullptr, steps);
        ADD_FAILURE() << "crossing surfaces were meshed";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("crosses b.off"), std::string::npos) << e.what();
    }
    EXPECT_EQ(before, 0);
    EXPECT_EQ(beside, 0);
    o.surfaces[1] = surface(sphereMesh({3000, 0, 0}, 1000, 2), "b.off");
    TetMeshReport report;
    TetgenRun run;
    const TetMesh mesh = tetrahedralizeSurfaces(o, &report, &run, steps);
    EXPECT_EQ(before, 1);
    EXPECT_EQ(beside, 1);
    EXPECT_EQ(seenBefore, tetgenSwitches(o, buildTetgenPlc(o)));
    EXPECT_EQ(seenBeside, run.switches);
    EXPECT_EQ(tetrahedraBeside, mesh.tetrahedra.size());
    EXPECT_EQ(report.tetrahedra, mesh.tetrahedra.size());
    EXPECT_EQ(report.seconds, run.seconds);
}

TEST(TetmeshErrors, BoundTooSmall)
{
    TetrahedralizeOptions o;
    o.surfaces.push_back(surface(boxMesh({0, 0, 0}, {1000, 1000, 1000}), "box.off"));
    o.boundFactor = 1.01; // the icosphere's flat faces cut the box corners
    o.boundSubdivisions = 1;
    // The corners outside fail the nesting first; the crossing is what is reported.
    expectError(o, "box.off", "crosses the bounding sphere");
    o.boundFactor = 0.5;
    expectError(o, "--bound-sphere", "greater than 1");
}

TEST(TetmeshErrors, TimeLimitKillsTetgenAndLeavesNoOutput)
{
    ScratchDir dir;
    const std::string out = dir.file("big.vtu");
    TetrahedralizeOptions o;
    o.surfaces.push_back(surface(sphereMesh({0, 0, 0}, 1000, 3), "inner"));
    o.maxVolume = 10; // millions of tetrahedra: far longer than the limit
    o.timeLimitSeconds = 0.3;
    o.subject = out;
    const auto start = std::chrono::steady_clock::now();
    try {
        writeTetMesh(out, tetrahedralizeSurfaces(o));
        FAIL() << "expected the time limit";
    } catch (const Error& e) {
        EXPECT_EQ(e.subject(), out);
        EXPECT_NE(e.problem().find("time limit of 0.3 s"), std::string::npos) << e.problem();
    }
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 5.0);
    EXPECT_FALSE(fileExists(out));
}

TEST(TetmeshErrors, ChildCrashAndAbortBecomeErrors)
{
    TetrahedralizeOptions o;
    o.surfaces.push_back(surface(sphereMesh({0, 0, 0}, 1000, 1), "inner"));
    o.subject = "out.vtu";
    o.childFault = ChildFault::Crash;
    expectError(o, "out.vtu", "TetGen crashed (signal 11");
    o.childFault = ChildFault::Abort;
    expectError(o, "out.vtu", "TetGen crashed (signal 6");
    // And the same call without the fault works.
    o.childFault = ChildFault::None;
    EXPECT_GT(tetrahedralizeSurfaces(o).tetrahedra.size(), 0u);
}

TEST(TetmeshErrors, TetgenErrorCodeBecomesError)
{
    // Bypass our checks: two crossing boxes straight into TetGen, which throws its
    // self-intersection code.
    TetgenPlc plc;
    for (const TriangleMesh& m : {boxMesh({0, 0, 0}, {2, 2, 2}), boxMesh({1, 1, 1}, {3, 3, 3})}) {
        const int offset = static_cast<int>(plc.points.size());
        plc.points.insert(plc.points.end(), m.vertices.begin(), m.vertices.end());
        for (const Triangle& t : m.triangles) {
            plc.facets.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
            plc.facetMarkers.push_back(1);
            plc.facetSurface.push_back(0);
        }
    }
    try {
        runTetgen(plc, "pzQ", 10, "crossing");
        FAIL() << "TetGen accepted crossing facets";
    } catch (const Error& e) {
        EXPECT_EQ(e.subject(), "crossing");
        EXPECT_NE(e.problem().find("intersecting input facets"), std::string::npos) << e.problem();
    }
}

// ---------------------------------------------------------------------------------------
// Writers, read back

TetMesh smallMesh(TetMeshReport* report)
{
    TetrahedralizeOptions o;
    o.surfaces.push_back(surface(sphereMesh({0, 0, 0}, 1000, 2), "inner"));
    o.surfaces.push_back(surface(sphereMesh({0, 0, 0}, 400, 1), "core", SurfaceInterior::Hole));
    o.boundSubdivisions = 2;
    return tetrahedralizeSurfaces(o, report);
}

std::string slurp(const std::string& path)
{
    std::ifstream in(path);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

/// Data lines of a TetGen file (comments and blank lines dropped), split into numbers.
std::vector<std::vector<double>> tetgenRows(const std::string& path)
{
    std::vector<std::vector<double>> rows;
    std::ifstream in(path);
    std::string line;
    while (std::getline(in, line)) {
        const auto hash = line.find('#');
        if (hash != std::string::npos) line.resize(hash);
        std::istringstream s(line);
        std::vector<double> row;
        double v;
        while (s >> v) row.push_back(v);
        if (!row.empty()) rows.push_back(row);
    }
    return rows;
}

std::map<int, std::size_t> countBy(const std::vector<int>& v)
{
    std::map<int, std::size_t> c;
    for (int x : v) ++c[x];
    return c;
}

TEST(TetmeshFiles, TetgenSetReadBack)
{
    TetMeshReport report;
    const TetMesh mesh = smallMesh(&report);
    ScratchDir dir;
    Provenance p;
    p.version = "test";
    p.commandLine = "myomesh tetmesh --json";
    TetMeshWriteOptions options;
    options.provenance = p;
    writeTetMesh(dir.file("m.node"), mesh, options);
    EXPECT_NE(slurp(dir.file("m.node")).find("# myomesh test: myomesh tetmesh --json"), std::string::npos);
    const auto nodes = tetgenRows(dir.file("m.node"));
    const auto eles = tetgenRows(dir.file("m.ele"));
    const auto faces = tetgenRows(dir.file("m.face"));
    ASSERT_EQ(nodes[0][0], mesh.points.size());
    ASSERT_EQ(nodes.size(), mesh.points.size() + 1);
    for (std::size_t i = 0; i < mesh.points.size(); ++i)
        ASSERT_EQ(Vec3(nodes[i + 1][1], nodes[i + 1][2], nodes[i + 1][3]), mesh.points[i]); // %.17g round-trips
    ASSERT_EQ(eles[0][0], mesh.tetrahedra.size());
    ASSERT_EQ(eles.size(), mesh.tetrahedra.size() + 1);
    std::vector<int> regions;
    for (std::size_t t = 1; t < eles.size(); ++t) regions.push_back(static_cast<int>(eles[t][5]));
    EXPECT_EQ(regions, mesh.regions);
    ASSERT_EQ(faces[0][0], mesh.faces.size());
    std::vector<int> markers;
    for (std::size_t f = 1; f < faces.size(); ++f) markers.push_back(static_cast<int>(faces[f][4]));
    EXPECT_EQ(markers, mesh.faceMarkers);
}

TEST(TetmeshFiles, DolfinXmlMcsfMdlReadBack)
{
    TetMeshReport report;
    const TetMesh mesh = smallMesh(&report);
    ScratchDir dir;
    writeTetMesh(dir.file("m.xml"), mesh);
    writeTetMesh(dir.file("m.mcsf"), mesh);
    writeTetMesh(dir.file("m.mdl"), mesh);
    EXPECT_TRUE(fileExists(dir.file("m_region.xml")));

    // DOLFIN: cells and domains; each face value names a cell whose local facet (opposite
    // v_k) has the face's vertices.
    const std::string xml = slurp(dir.file("m.xml"));
    std::vector<Tetrahedron> cells;
    const std::regex cellRe("<tetrahedron index=\"(\\d+)\" v0=\"(\\d+)\" v1=\"(\\d+)\" v2=\"(\\d+)\" v3=\"(\\d+)\"/>");
    for (std::sregex_iterator it(xml.begin(), xml.end(), cellRe), end; it != end; ++it)
        cells.push_back({std::stoi((*it)[2]), std::stoi((*it)[3]), std::stoi((*it)[4]), std::stoi((*it)[5])});
    ASSERT_EQ(cells.size(), mesh.tetrahedra.size());
    const auto dim2 = xml.find("dim=\"2\"");
    ASSERT_NE(dim2, std::string::npos);
    const std::regex valueRe("<value cell_index=\"(\\d+)\" local_entity=\"(\\d+)\" value=\"(\\d+)\"/>");
    std::vector<int> regions, markers;
    std::set<std::set<int>> xmlFaces;
    for (std::sregex_iterator it(xml.begin(), xml.end(), valueRe), end; it != end; ++it) {
        const int cell = std::stoi((*it)[1]), local = std::stoi((*it)[2]), value = std::stoi((*it)[3]);
        if (static_cast<std::size_t>(it->position()) < dim2) {
            regions.push_back(value);
        } else {
            markers.push_back(value);
            std::set<int> f;
            for (int k = 0; k < 4; ++k)
                if (k != local) f.insert(cells[cell][k]);
            xmlFaces.insert(f);
        }
    }
    EXPECT_EQ(regions, mesh.regions);
    EXPECT_EQ(countBy(markers), countBy(mesh.faceMarkers));
    std::set<std::set<int>> meshFaces;
    for (const Triangle& t : mesh.faces) meshFaces.insert({t[0], t[1], t[2]});
    EXPECT_EQ(xmlFaces, meshFaces);

    // MCSF: counts from the header, materials, face types = markers of opposite faces.
    const std::string mcsf = slurp(dir.file("m.mcsf"));
    EXPECT_EQ(mcsf.find("mcsf_begin=1;") != std::string::npos, true);
    std::smatch m;
    ASSERT_TRUE(std::regex_search(mcsf, m, std::regex("\\n vertices=(\\d+);")));
    EXPECT_EQ(std::stoul(m[1]), mesh.points.size());
    ASSERT_TRUE(std::regex_search(mcsf, m, std::regex("\\nsimplices=(\\d+);")));
    EXPECT_EQ(std::stoul(m[1]), mesh.tetrahedra.size());
    std::istringstream in(mcsf.substr(mcsf.find("simp=[")));
    std::string line;
    std::vector<int> materials, faceTypes;
    std::getline(in, line);
    while (std::getline(in, line) && line != "];") {
        if (line.empty() || line[0] == '%') continue;
        std::istringstream s(line);
        int id, group, material, ft[4], v[4];
        s >> id >> group >> material >> ft[0] >> ft[1] >> ft[2] >> ft[3] >> v[0] >> v[1] >> v[2] >> v[3];
        ASSERT_TRUE(s) << line;
        ASSERT_EQ(Tetrahedron({v[0], v[1], v[2], v[3]}), mesh.tetrahedra[id]);
        materials.push_back(material);
        for (int k : ft)
            if (k) faceTypes.push_back(k);
    }
    EXPECT_EQ(materials, mesh.regions);
    // FETK takes any nonzero face type for a boundary condition: the inner sphere's faces lie
    // between two regions (two tetrahedra each) and get 0; the hole's and the bound's keep
    // their markers.
    std::map<std::set<int>, int> tetSides;
    for (const Tetrahedron& t : mesh.tetrahedra)
        for (int k = 0; k < 4; ++k) {
            std::set<int> side;
            for (int j = 0; j < 4; ++j)
                if (j != k) side.insert(t[j]);
            ++tetSides[side];
        }
    std::vector<int> boundaryMarkers;
    std::size_t interior = 0;
    for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
        const int uses = tetSides[{mesh.faces[f][0], mesh.faces[f][1], mesh.faces[f][2]}];
        if (uses == 1) boundaryMarkers.push_back(mesh.faceMarkers[f]);
        else ++interior;
    }
    EXPECT_GT(interior, 0u);
    EXPECT_EQ(countBy(faceTypes), countBy(boundaryMarkers));

    // MDL: one object per marker, element counts, coordinates in um.
    const std::string mdl = slurp(dir.file("m.mdl"));
    for (const auto& [marker, count] : countBy(mesh.faceMarkers)) {
        const std::string name = "surface_" + std::to_string(marker) + " POLYGON_LIST";
        const auto at = mdl.find(name);
        ASSERT_NE(at, std::string::npos) << name;
        const auto conn = mdl.find("ELEMENT_CONNECTIONS", at), regions = mdl.find("DEFINE_SURFACE_REGIONS", at);
        const std::string block = mdl.substr(conn, regions - conn);
        EXPECT_EQ(static_cast<std::size_t>(std::count(block.begin(), block.end(), '[')), count);
    }
    ASSERT_TRUE(std::regex_search(mdl, m, std::regex("VERTEX_LIST\\s*\\{\\s*\\[([-0-9.e+]+), ([-0-9.e+]+), ([-0-9.e+]+)\\]")));
    const Vec3 first(std::stod(m[1]), std::stod(m[2]), std::stod(m[3]));
    double bestR = 1e300;
    for (const Vec3& p : mesh.points) bestR = std::min(bestR, (p * 1e-3 - first).norm());
    EXPECT_LT(bestR, 1e-12);
}

/// python3 with meshio (Debian's python3-meshio may sit beside another python3), or "".
std::string pythonWithMeshio()
{
    for (const char* py : {"/usr/bin/python3", "python3"})
        if (std::system((std::string(py) + " -c 'import meshio' >/dev/null 2>&1").c_str()) == 0) return py;
    return "";
}

TEST(TetmeshFiles, MeshioReadsVtuMshTetgenDolfin)
{
    const std::string py = pythonWithMeshio();
    if (py.empty()) GTEST_SKIP() << "python3 with meshio not found";
    TetMeshReport report;
    const TetMesh mesh = smallMesh(&report);
    ScratchDir dir;
    TetMeshWriteOptions options;
    options.provenance.commandLine = "myomesh tetmesh a.off --json -o m.vtu";
    options.regionNames[2] = "cytosol";
    for (const char* name : {"m.vtu", "m.msh", "m.node", "m.xml"}) writeTetMesh(dir.file(name), mesh, options);
    // The VTU's base64 arrays end in every padding case: one and two tetrahedra fewer.
    for (std::size_t drop : {1, 2}) {
        TetMesh fewer = mesh;
        fewer.tetrahedra.resize(mesh.tetrahedra.size() - drop);
        fewer.regions.resize(fewer.tetrahedra.size());
        writeTetMesh(dir.file("m" + std::to_string(drop) + ".vtu"), fewer, options);
    }
    const std::string script = dir.file("read.py");
    std::ofstream(script) << R"(import json, sys, warnings
import numpy as np
import meshio
warnings.simplefilter("ignore")
out = {}
for name in sys.argv[2:]:
    m = meshio.read(sys.argv[1] + "/" + name)
    r = {"points": len(m.points)}
    if name.endswith(".vtu"):
        # Each binary array: strict base64 of a UInt64 byte count and exactly that many bytes.
        import base64, re
        bodies = re.findall(r'format="binary">\s*(\S+)\s*</DataArray>', open(sys.argv[1] + "/" + name).read())
        raws = [base64.b64decode(b, validate=True) for b in bodies]
        r["binary_arrays_exact"] = len(raws) == 5 and all(int.from_bytes(x[:8], "little") == len(x) - 8 for x in raws)
    for block in m.cells:
        r[block.type] = r.get(block.type, 0) + len(block.data)
    tet = np.concatenate([b.data for b in m.cells if b.type == "tetra"])
    p = m.points[tet]
    vol = np.abs(np.einsum("ij,ij->i", p[:, 1] - p[:, 0], np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 0]))) / 6
    r["volume"] = float(vol.sum())
    for key, blocks in m.cell_data.items():
        values = [int(v) for b, data in zip(m.cells, blocks) for v in data] if len(blocks) == len(m.cells) else [int(v) for v in blocks[0]]
        counts = {}
        for v in values: counts[str(v)] = counts.get(str(v), 0) + 1
        r["data:" + key] = counts
    if m.field_data:
        r["names"] = {k: [int(x) for x in v] for k, v in m.field_data.items()}
    out[name] = r
print(json.dumps(out))
)";
    const std::string result = dir.file("result.json");
    const std::string cmd = py + " " + script + " " + dir.path() + " m.vtu m.msh m.node m.xml m1.vtu m2.vtu >" + result + " 2>" + dir.file("err");
    ASSERT_EQ(std::system(cmd.c_str()), 0) << slurp(dir.file("err"));
    const nlohmann::json j = nlohmann::json::parse(slurp(result));

    using Counts = std::map<std::string, std::size_t>;
    Counts regionCounts, markerCounts;
    for (const auto& [id, n] : countBy(mesh.regions)) regionCounts[std::to_string(id)] = n;
    for (const auto& [id, n] : countBy(mesh.faceMarkers)) markerCounts[std::to_string(id)] = n;
    for (const char* name : {"m.vtu", "m.msh", "m.node", "m.xml"}) {
        SCOPED_TRACE(name);
        const nlohmann::json& r = j[name];
        EXPECT_EQ(r["points"], mesh.points.size());
        EXPECT_EQ(r["tetra"], mesh.tetrahedra.size());
        EXPECT_NEAR(r["volume"].get<double>(), report.volume, 1e-9 * report.volume);
    }
    EXPECT_EQ(j["m.vtu"]["data:region"].get<Counts>(), regionCounts);
    for (std::size_t drop : {1, 2}) {
        const nlohmann::json& r = j["m" + std::to_string(drop) + ".vtu"];
        EXPECT_EQ(r["points"], mesh.points.size());
        EXPECT_EQ(r["tetra"], mesh.tetrahedra.size() - drop);
    }
    for (const char* name : {"m.vtu", "m1.vtu", "m2.vtu"}) EXPECT_EQ(j[name]["binary_arrays_exact"], true) << name;
    EXPECT_EQ(j["m.node"]["data:tetgen:ref"].get<Counts>(), regionCounts);
    EXPECT_EQ(j["m.xml"]["data:region"].get<Counts>(), regionCounts);
    // Gmsh: physical tags over triangles and tetrahedra together, and their names.
    const nlohmann::json& msh = j["m.msh"];
    EXPECT_EQ(msh["triangle"], mesh.faces.size());
    Counts physical = regionCounts;
    for (const auto& [k, n] : markerCounts) physical[k] += n;
    EXPECT_EQ(msh["data:gmsh:physical"].get<Counts>(), physical);
    EXPECT_EQ(msh["names"]["cytosol"], (std::vector<int>{2, 3}));
    EXPECT_EQ(msh["names"]["region_1"], (std::vector<int>{1, 3}));
    for (const auto& [k, n] : markerCounts) EXPECT_EQ(msh["names"]["surface_" + k], (std::vector<int>{std::stoi(k), 2}));
}

TEST(TetmeshFiles, PolyForTheTetgenProgram)
{
    TetrahedralizeOptions o;
    o.surfaces.push_back(surface(sphereMesh({0, 0, 0}, 1000, 2), "inner"));
    o.boundSubdivisions = 2;
    const TetgenPlc plc = buildTetgenPlc(o);
    ScratchDir dir;
    writeTetgenPoly(dir.file("plc.poly"), plc);
    const auto rows = tetgenRows(dir.file("plc.poly"));
    ASSERT_EQ(rows[0][0], plc.points.size());
    const std::size_t facetHeader = 1 + plc.points.size();
    ASSERT_EQ(rows[facetHeader][0], plc.facets.size());
    const std::size_t holeHeader = facetHeader + 1 + 2 * plc.facets.size();
    EXPECT_EQ(rows[holeHeader][0], 0);
    EXPECT_EQ(rows[holeHeader + 1][0], plc.regions.size());
    EXPECT_EQ(rows[holeHeader + 2][4], plc.regions[0].id);
}

TEST(TetmeshFiles, UnknownExtensionAndAtomicity)
{
    TetMeshReport report;
    const TetMesh mesh = smallMesh(&report);
    ScratchDir dir;
    EXPECT_THROW(writeTetMesh(dir.file("m.stl"), mesh), Error);
    EXPECT_FALSE(fileExists(dir.file("m.stl")));
    EXPECT_THROW(writeTetMesh(dir.file("missing/m.vtu"), mesh), Error);
    EXPECT_EQ(tetMeshOutputPaths(dir.file("m.node")).size(), 3u);
}

} // namespace
} // namespace myomesh
