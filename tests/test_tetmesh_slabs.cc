// TetGen in slabs: the slabs' tetrahedra meet face to face across the cuts, fill the domain
// the whole run fills (less only the nudges at the cuts), keep the surfaces' faces and
// markers, leave every lumen empty, and are the same for any concurrency.
#include "core/error.h"
#include "mesh/mesh_quality.h"
#include "mesh/shape_meshes.h"
#include "tetmesh/tetrahedralize.h"
#include "tetmesh/tetrahedralize_in_slabs.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <map>
#include <string>

namespace myomesh {
namespace {

TetSurface hole(TriangleMesh mesh, const std::string& name)
{
    TetSurface s;
    s.mesh = std::move(mesh);
    s.name = name;
    s.interior = SurfaceInterior::Hole;
    return s;
}

/// A ring of tubule in the z = 0 plane and, in its middle, a small vesicle that no cut
/// of three slabs reaches (a closed lumen inside one slab); the lm-network settings.
TetrahedralizeOptions ringAndVesicle()
{
    TetrahedralizeOptions o;
    o.surfaces.push_back(hole(torusMesh({0, 0, 0}, 1500, 250, 96, 24), "ring"));
    o.surfaces.push_back(hole(sphereMesh({0, 0, 0}, 300, 3), "vesicle"));
    o.boundFactor = 1.5;
    o.preserveSurface = true;
    o.minDihedralDeg = 10;
    return o;
}

std::array<int, 3> sorted(const Triangle& t)
{
    std::array<int, 3> s{t[0], t[1], t[2]};
    std::sort(s.begin(), s.end());
    return s;
}

/// The volume that the mesh's faces of \p marker enclose.
double enclosedByFaces(const TetMesh& mesh, int marker)
{
    TriangleMesh faces;
    faces.vertices = mesh.points;
    for (std::size_t f = 0; f < mesh.faces.size(); ++f)
        if (mesh.faceMarkers[f] == marker) faces.triangles.push_back(mesh.faces[f]);
    return std::abs(enclosedVolume(faces));
}

TEST(TetmeshSlabs, SlabsMeetFaceToFaceAndFillTheDomain)
{
    const TetrahedralizeOptions o = ringAndVesicle();
    TetMeshReport whole;
    tetrahedralizeSurfaces(o, &whole);

    SlabOptions slabs;
    slabs.slabs = 3;
    TetMeshReport report;
    SlabReport cut;
    TetgenRun run;
    const TetMesh mesh = tetrahedralizeInSlabs(o, slabs, &report, &run, {}, &cut);
    ASSERT_EQ(cut.cuts.size(), 2u);
    ASSERT_TRUE(cut.axis == 0 || cut.axis == 1); // the ring's extent, not its thickness
    EXPECT_LT(cut.cuts[0], -300.0); // both cuts miss the vesicle
    EXPECT_GT(cut.cuts[1], 300.0);
    ASSERT_EQ(cut.tetrahedra.size(), 3u);
    std::size_t sum = 0;
    for (std::size_t n : cut.tetrahedra) {
        EXPECT_GT(n, 1000u);
        sum += n;
    }
    EXPECT_EQ(sum, mesh.tetrahedra.size());
    EXPECT_EQ(report.tetrahedra, mesh.tetrahedra.size());
    EXPECT_EQ(run.switches.find('A'), std::string::npos);
    EXPECT_NE(run.switches.find('Y'), std::string::npos);

    // Face to face: every face of a tetrahedron is shared by two of them or is a boundary
    // face, and the boundary faces are exactly the mesh's faces, none on a cut.
    std::map<std::array<int, 3>, int> count;
    for (const Tetrahedron& t : mesh.tetrahedra)
        for (int k = 0; k < 4; ++k) ++count[sorted({t[(k + 1) % 4], t[(k + 2) % 4], t[(k + 3) % 4]})];
    std::map<std::array<int, 3>, int> boundary;
    for (const auto& [face, n] : count) {
        ASSERT_LE(n, 2);
        if (n == 1) boundary[face] = 0;
    }
    ASSERT_EQ(boundary.size(), mesh.faces.size());
    std::map<int, std::size_t> perMarker;
    for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
        ASSERT_TRUE(boundary.count(sorted(mesh.faces[f]))) << "face " << f << " is not on the boundary";
        ++perMarker[mesh.faceMarkers[f]];
        bool onCut = true;
        for (int v : mesh.faces[f]) onCut = onCut && std::binary_search(cut.cuts.begin(), cut.cuts.end(), mesh.points[v][cut.axis]);
        EXPECT_FALSE(onCut) << "face " << f;
    }
    EXPECT_EQ(perMarker.size(), 3u); // the bound 1, the ring 2, the vesicle 3
    for (int marker : {1, 2, 3}) EXPECT_GT(perMarker[marker], 0u) << marker;

    // The same domain as the whole run, but for the vertices nudged off the cuts; each
    // lumen is left empty: its faces enclose its volume, and the volumes add up.
    EXPECT_NEAR(report.volume, whole.volume, 1e-3 * whole.volume);
    auto enclosedBy = [&](int marker) { return enclosedByFaces(mesh, marker); };
    const double ring = enclosedVolume(o.surfaces[0].mesh), vesicle = enclosedVolume(o.surfaces[1].mesh);
    EXPECT_NEAR(enclosedBy(2), ring, 2e-3 * ring);
    EXPECT_NEAR(enclosedBy(3), vesicle, 1e-9 * vesicle); // no cut: not nudged
    EXPECT_NEAR(report.volume, enclosedBy(1) - enclosedBy(2) - enclosedBy(3), 1e-9 * report.volume);
    ASSERT_EQ(report.regions.size(), 1u);
    EXPECT_EQ(report.regions[0].id, 1);
    EXPECT_GT(report.minDihedralDeg, 1.0);
    EXPECT_LT(report.maxDihedralDeg, 179.0);
}

TEST(TetmeshSlabs, CoarseBoundAcrossManyCuts)
{
    // The bound's edges (an icosphere of 80 triangles) span several slabs: its vertices near
    // a cut move off it by at most a quarter of the cuts' spacing, never onto the next cut
    // (they were moved from cut to cut and folded the bound, which a cell-wide network's 26
    // slabs met as "cut 6 crosses the bound twice").
    TetrahedralizeOptions o = ringAndVesicle();
    o.boundSubdivisions = 1;
    SlabOptions slabs;
    slabs.slabs = 8;
    TetMeshReport report;
    SlabReport cut;
    const TetMesh mesh = tetrahedralizeInSlabs(o, slabs, &report, nullptr, {}, &cut);
    ASSERT_EQ(cut.cuts.size(), 7u);
    EXPECT_GT(cut.nudged, 0u);
    auto enclosedBy = [&](int marker) { return enclosedByFaces(mesh, marker); };
    EXPECT_NEAR(report.volume, enclosedBy(1) - enclosedBy(2) - enclosedBy(3), 1e-9 * report.volume);
    TetMeshReport whole;
    tetrahedralizeSurfaces(o, &whole);
    EXPECT_NEAR(report.volume, whole.volume, 0.02 * whole.volume);
}

TEST(TetmeshSlabs, SameMeshOneOrTwoAtATime)
{
    const TetrahedralizeOptions o = ringAndVesicle();
    SlabOptions two;
    two.slabs = 4;
    SlabOptions one = two;
    one.concurrent = 1;
    const TetMesh a = tetrahedralizeInSlabs(o, two), b = tetrahedralizeInSlabs(o, one);
    EXPECT_EQ(a.tetrahedra, b.tetrahedra);
    EXPECT_EQ(a.points, b.points);
    EXPECT_EQ(a.faces, b.faces);
    EXPECT_EQ(a.faceMarkers, b.faceMarkers);
}

TEST(TetmeshSlabs, AFailedSlabIsAClearError)
{
    // Every TetGen child crashes: the even slabs fail, the odd ones (which need their cut
    // faces) are never started, and the first failure comes back naming the output.
    TetrahedralizeOptions o = ringAndVesicle();
    o.subject = "ring.vtu";
    o.childFault = ChildFault::Crash;
    SlabOptions four;
    four.slabs = 4;
    try {
        tetrahedralizeInSlabs(o, four);
        FAIL() << "a crashed slab must be an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("ring.vtu"), std::string::npos) << e.what();
        EXPECT_NE(e.problem().find("TetGen crashed (signal 11"), std::string::npos) << e.problem();
    }
}

TEST(TetmeshSlabs, AutomaticCountIsOneRunForSmallSurfaces)
{
    // Small: the whole run, the same mesh as tetrahedralizeSurfaces.
    const TetrahedralizeOptions o = ringAndVesicle();
    EXPECT_EQ(automaticSlabCount(o), 1);
    SlabOptions automatic;
    automatic.slabs = 0;
    SlabReport report;
    const TetMesh mesh = tetrahedralizeInSlabs(o, automatic, nullptr, nullptr, {}, &report);
    EXPECT_EQ(mesh.tetrahedra, tetrahedralizeSurfaces(o).tetrahedra);
    EXPECT_TRUE(report.cuts.empty());
    ASSERT_EQ(report.tetrahedra.size(), 1u);
    EXPECT_EQ(report.tetrahedra[0], mesh.tetrahedra.size());

    // Large: a slab per 500 k triangles above 1 M (the count only looks at the sizes).
    TetrahedralizeOptions large = o;
    large.surfaces[0].mesh.triangles.resize(700000);
    large.surfaces[1].mesh.triangles.resize(300000);
    EXPECT_EQ(automaticSlabCount(large), 1);
    large.surfaces[1].mesh.triangles.resize(300001);
    EXPECT_EQ(automaticSlabCount(large), 3);
    large.preserveSurface = false; // not one slabs take
    EXPECT_EQ(automaticSlabCount(large), 1);
}

TEST(TetmeshSlabs, InputsItDoesNotHandleAreNamed)
{
    auto expectError = [](const TetrahedralizeOptions& o, int slabs, const std::string& says) {
        SlabOptions s;
        s.slabs = slabs;
        try {
            tetrahedralizeInSlabs(o, s);
            FAIL() << "no error for: " << says;
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("--slabs"), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
        }
    };
    TetrahedralizeOptions o = ringAndVesicle();
    expectError(o, 1, "at least 2");
    TetrahedralizeOptions loose = o;
    loose.preserveSurface = false;
    expectError(loose, 3, "--preserve-surface");
    TetrahedralizeOptions region = o;
    region.surfaces[1].interior = SurfaceInterior::Region;
    expectError(region, 3, "hole");
    TetrahedralizeOptions unbounded = o;
    unbounded.bound = BoundingDomain::None;
    expectError(unbounded, 3, "bound");
    TetrahedralizeOptions nested = o;
    nested.surfaces[1].mesh = sphereMesh({1500, 0, 0}, 100, 2); // inside the ring's tube
    expectError(nested, 3, "nested");
}

} // namespace
} // namespace myomesh
