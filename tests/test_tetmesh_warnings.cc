// The tetrahedral mesh's plausibility: the count below the dihedral bound in the report,
// its warning, and a sliver smoothing that never leaves more tetrahedra below its target.
#include "mesh/shape_meshes.h"
#include "tetmesh/tet_mesh_warnings.h"
#include "tetmesh/tetrahedralize.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace myomesh {
namespace {

/// Tetrahedra of \p mesh whose smallest dihedral angle is below \p deg (counted directly).
std::size_t countBelow(const TetMesh& mesh, double deg)
{
    std::size_t n = 0;
    for (const Tetrahedron& t : mesh.tetrahedra) {
        const auto a = dihedralAngles(mesh.points[t[0]], mesh.points[t[1]], mesh.points[t[2]], mesh.points[t[3]]);
        n += *std::min_element(a.begin(), a.end()) * (180.0 / M_PI) < deg;
    }
    return n;
}

/// n^3 cubes of 6 tetrahedra each, their corners jittered by up to +-jitter/2 (one region).
TetMesh jitteredCubes(int n, double jitter, std::uint32_t seed)
{
    TetMesh mesh;
    auto id = [&](int x, int y, int z) { return (z * (n + 1) + y) * (n + 1) + x; };
    std::uint32_t state = seed;
    auto random = [&] { state = state * 1664525u + 1013904223u; return jitter * (double(state >> 8) / double(1u << 24) - 0.5); };
    for (int z = 0; z <= n; ++z)
        for (int y = 0; y <= n; ++y)
            for (int x = 0; x <= n; ++x) mesh.points.push_back(Vec3(x + random(), y + random(), z + random()));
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
                    mesh.regions.push_back(1);
                }
            }
    return mesh;
}

TEST(TetmeshWarnings, SmoothingNeverLeavesMoreBelowTheTarget)
{
    // Heavily jittered cubes at large targets: the rounds can trade slivers for new ones
    // (2596 -> 2611 at 45 degrees and 2840 -> 2847 at 50 before the rounds were taken back).
    for (double jitter : {0.3, 0.6, 0.9})
        for (double target : {15.0, 25.0, 35.0, 45.0, 50.0}) {
            TetMesh mesh = jitteredCubes(8, jitter, 777);
            const std::vector<Vec3> before = mesh.points;
            const SliverSmoothing s = improveSmallDihedrals(mesh, target);
            SCOPED_TRACE("jitter " + std::to_string(jitter) + ", target " + std::to_string(target));
            EXPECT_EQ(s.below, countBelow(jitteredCubes(8, jitter, 777), target));
            EXPECT_LE(s.remaining, s.below);
            EXPECT_EQ(s.remaining, countBelow(mesh, target)); // the count is the mesh's
            EXPECT_EQ(computeTetMeshReport(mesh, target).tetrahedraBelowBound, s.remaining);
            if (s.moved == 0) EXPECT_EQ(mesh.points, before); // undone rounds leave no trace
        }
    TetMesh mesh = jitteredCubes(8, 0.9, 777);
    const SliverSmoothing all = improveSmallDihedrals(mesh, 45.0);
    EXPECT_EQ(all.roundsUndone, 2u); // every round: back to TetGen's mesh
    EXPECT_EQ(all.remaining, all.below);
    EXPECT_EQ(all.moved, 0u);
    mesh = jitteredCubes(8, 0.9, 777);
    const SliverSmoothing last = improveSmallDihedrals(mesh, 50.0);
    EXPECT_EQ(last.roundsUndone, 1u); // the last round only: back to the best
    EXPECT_LT(last.remaining, last.below);
    EXPECT_GT(last.moved, 0u);
    // Where the rounds help nothing is undone.
    mesh = jitteredCubes(8, 0.6, 777);
    const SliverSmoothing helps = improveSmallDihedrals(mesh, 25.0);
    EXPECT_EQ(helps.roundsUndone, 0u);
    EXPECT_EQ(helps.below, 426u);
    EXPECT_EQ(helps.remaining, 88u);
}

TEST(TetmeshWarnings, NoWarningWhenTheBoundIsMetOrNone)
{
    TetMesh mesh = jitteredCubes(4, 0.3, 5);
    const TetMeshReport met = computeTetMeshReport(mesh, 5.0);
    ASSERT_GE(met.minDihedralDeg, 5.0);
    EXPECT_EQ(met.minDihedralBoundDeg, 5.0);
    EXPECT_EQ(met.tetrahedraBelowBound, 0u);
    EXPECT_TRUE(tetMeshWarnings(met, "out.vtu").empty());
    const TetMeshReport none = computeTetMeshReport(mesh);
    EXPECT_EQ(none.tetrahedraBelowBound, 0u);
    EXPECT_TRUE(tetMeshWarnings(none, "out.vtu").empty());
    const nlohmann::json j = tetMeshReportJson(met);
    EXPECT_EQ(j["below_min_dihedral"]["bound_deg"], 5.0);
    EXPECT_EQ(j["below_min_dihedral"]["tetrahedra"], 0u);
    EXPECT_EQ(j["smoothing"]["rounds_undone"], 0u);
}

TEST(TetmeshWarnings, UnreachableBoundWarns)
{
    // A tetrahedron alone has no interior vertex: the smoothing cannot reach any bound.
    TetMesh one;
    one.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.5, 0.5, 0.01}};
    one.tetrahedra = {{0, 1, 2, 3}};
    one.regions = {1};
    const SliverSmoothing s = improveSmallDihedrals(one, 5.0);
    TetMeshReport r = computeTetMeshReport(one, 5.0);
    recordSliverSmoothing(r, s, 5.0);
    EXPECT_EQ(r.tetrahedraBelowBound, 1u);
    const Warnings w = tetMeshWarnings(r, "out.vtu");
    ASSERT_EQ(w.size(), 1u);
    EXPECT_EQ(w[0].subject, "out.vtu");
    EXPECT_NE(w[0].message.find("1 of 1 tetrahedra have dihedral angles below the bound of 5 deg (the smallest "), std::string::npos)
        << w[0].message;
    EXPECT_NE(w[0].message.find("the sliver smoothing took the count from 1 to 1"), std::string::npos) << w[0].message;
    // Without the smoothing the warning says so.
    TetMeshReport off = computeTetMeshReport(one, 5.0);
    recordSliverSmoothing(off, SliverSmoothing(), 0.0);
    ASSERT_EQ(tetMeshWarnings(off, "out.vtu").size(), 1u);
    EXPECT_NE(tetMeshWarnings(off, "out.vtu")[0].message.find("the sliver smoothing was off"), std::string::npos);
}

TEST(TetmeshWarnings, TetgenMissesAnEighteenDegreeBound)
{
    // A sphere in the bounding sphere with -q2/18: TetGen and the smoothing leave slivers
    // next to the surface (28 of about 81,000 here), and the report and warning count them.
    TetrahedralizeOptions o;
    TetSurface s;
    s.mesh = sphereMesh({0, 0, 0}, 400, 3);
    s.name = "sphere";
    o.surfaces.push_back(s);
    o.minDihedralDeg = 18;
    o.timeLimitSeconds = 120;
    o.subject = "sphere.vtu";
    TetMeshReport r;
    const TetMesh mesh = tetrahedralizeSurfaces(o, &r);
    EXPECT_EQ(r.minDihedralBoundDeg, 18.0);
    EXPECT_EQ(r.tetrahedraBelowBound, countBelow(mesh, 18.0));
    EXPECT_EQ(r.tetrahedraBelowBound, r.smoothedRemaining);
    EXPECT_LE(r.smoothedRemaining, r.smoothedBelow);
    ASSERT_GT(r.tetrahedraBelowBound, 0u);
    ASSERT_LT(r.minDihedralDeg, 18.0);
    const Warnings w = tetMeshWarnings(r, o.subject);
    ASSERT_EQ(w.size(), 1u);
    EXPECT_EQ(w[0].message.rfind(std::to_string(r.tetrahedraBelowBound) + " of " + std::to_string(r.tetrahedra) +
                                     " tetrahedra have dihedral angles below the bound of 18 deg",
                                 0),
              0u)
        << w[0].message;
    std::printf("%s: %s\n", w[0].subject.c_str(), w[0].message.c_str());
}

} // namespace
} // namespace myomesh
