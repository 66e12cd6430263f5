// orientMesh: consistent and outward orientation on meshes with flipped triangles made here
// (spheres, nested spheres, an open cap, a Moebius band, a non-manifold fan) and on the real
// T-tubule mesh of ../shared/data/mesh; and the quality report's volume, which is given only
// when it means something.
#include "core/error.h"
#include "mesh/mesh_file.h"
#include "mesh/mesh_quality.h"
#include "mesh/orient_mesh.h"
#include "mesh/shape_meshes.h"
#include "test_support.h"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <cstdint>
#include <iostream>

namespace {

using namespace myomesh;

const Vec3 kOrigin(0, 0, 0);

/// Flips every triangle whose hashed index falls below \p fraction (deterministic).
std::size_t flipSome(TriangleMesh& mesh, double fraction, std::uint64_t seed = 7)
{
    std::size_t flipped = 0;
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        std::uint64_t x = (t + 1) * 0x9E3779B97F4A7C15ull ^ seed;
        x ^= x >> 31;
        x *= 0xBF58476D1CE4E5B9ull;
        x ^= x >> 29;
        if (double(x >> 11) / 9007199254740992.0 < fraction) {
            std::swap(mesh.triangles[t][1], mesh.triangles[t][2]);
            ++flipped;
        }
    }
    return flipped;
}

MeshQuality qualityOf(const TriangleMesh& mesh)
{
    MeshQualityOptions o;
    o.selfIntersections = false;
    return computeMeshQuality(mesh, o);
}

TEST(OrientMesh, FlippedTrianglesOfASphereAreTurnedBack)
{
    const TriangleMesh sphere = sphereMesh(kOrigin, 100, 3);
    TriangleMesh mesh = sphere;
    const std::size_t scrambled = flipSome(mesh, 0.3);
    ASSERT_GT(scrambled, 300u);
    ASSERT_GT(qualityOf(mesh).inconsistentEdges, 0u);
    const OrientReport r = orientMesh(mesh, "sphere");
    EXPECT_EQ(r.flippedTriangles, scrambled);
    EXPECT_EQ(r.components, 1u);
    EXPECT_EQ(r.openComponents + r.nonOrientableComponents + r.nonManifoldEdges, 0u);
    EXPECT_EQ(mesh.triangles, sphere.triangles); // each flip undone exactly
    EXPECT_TRUE(orientWarnings(r, "sphere").empty());
    // More than half flipped: the walk follows the first triangle, the volume turns it outward.
    TriangleMesh most = sphere;
    flipSome(most, 0.8, 3);
    orientMesh(most, "sphere");
    EXPECT_EQ(most.triangles, sphere.triangles);
}

TEST(OrientMesh, InsideOutComponentsTurnOutwardAndVoidsInward)
{
    // An outer sphere, a void inside it, and a separate sphere beside them; each scrambled,
    // the separate one also inside out as a whole.
    TriangleMesh outer = sphereMesh(kOrigin, 100, 3), cavity = sphereMesh(Vec3(10, 0, 0), 40, 2),
                 beside = sphereMesh(Vec3(300, 0, 0), 50, 2);
    for (Triangle& t : cavity.triangles) std::swap(t[1], t[2]); // a void's wall faces into the void
    TriangleMesh expected = outer;
    appendMesh(expected, cavity);
    appendMesh(expected, beside);
    const MeshQuality want = qualityOf(expected);
    ASSERT_TRUE(volumeUnavailableReason(want).empty());

    for (Triangle& t : beside.triangles) std::swap(t[1], t[2]);
    TriangleMesh mesh = outer;
    for (Triangle& t : mesh.triangles) std::swap(t[1], t[2]); // the outer one inside out too
    appendMesh(mesh, cavity);
    appendMesh(mesh, beside);
    flipSome(mesh, 0.25);
    const OrientReport r = orientMesh(mesh, "nested");
    EXPECT_EQ(r.components, 3u);
    EXPECT_EQ(r.voidComponents, 1u);
    EXPECT_EQ(mesh.triangles, expected.triangles);
    const MeshQuality q = qualityOf(mesh);
    EXPECT_EQ(q.inconsistentEdges, 0u);
    EXPECT_DOUBLE_EQ(q.volume, want.volume);
    EXPECT_GT(q.volume, 0.0);
}

TEST(OrientMesh, OpenSurfaceBecomesConsistentAndKeepsItsMajority)
{
    TriangleMesh cap = sphereMesh(kOrigin, 100, 3);
    cap.triangles.resize(cap.triangles.size() / 2); // an open piece (boundary edges)
    const TriangleMesh original = cap;
    flipSome(cap, 0.2);
    const OrientReport r = orientMesh(cap, "cap");
    EXPECT_EQ(r.openComponents, r.components);
    EXPECT_EQ(qualityOf(cap).inconsistentEdges, 0u);
    // The components of the walk keep the winding most of their triangles had: the original.
    EXPECT_EQ(cap.triangles, original.triangles);
    const Warnings w = orientWarnings(r, "cap.off");
    ASSERT_EQ(w.size(), 1u);
    EXPECT_NE(w[0].message.find("open"), std::string::npos) << w[0].message;
}

TEST(OrientMesh, MoebiusBandIsReportedNotOrientable)
{
    TriangleMesh band;
    const int n = 24;
    for (int i = 0; i < n; ++i) {
        const double a = 2.0 * M_PI * i / n, twist = 0.5 * a;
        const Vec3 centre(100 * std::cos(a), 100 * std::sin(a), 0.0);
        const Vec3 across(std::cos(twist) * std::cos(a), std::cos(twist) * std::sin(a), std::sin(twist));
        band.vertices.push_back(centre + 20.0 * across);
        band.vertices.push_back(centre - 20.0 * across);
    }
    for (int i = 0; i < n; ++i) {
        const int top = 2 * i, bottom = 2 * i + 1;
        // The last quad joins the first with its rows swapped: the half twist.
        const int nextTop = i + 1 < n ? 2 * (i + 1) : 1, nextBottom = i + 1 < n ? 2 * (i + 1) + 1 : 0;
        band.triangles.push_back({top, bottom, nextTop});
        band.triangles.push_back({bottom, nextBottom, nextTop});
    }
    const OrientReport r = orientMesh(band, "moebius");
    EXPECT_EQ(r.components, 1u);
    EXPECT_EQ(r.nonOrientableComponents, 1u);
    EXPECT_GE(qualityOf(band).inconsistentEdges, 1u); // one seam stays
    const Warnings w = orientWarnings(r, "moebius.off");
    ASSERT_FALSE(w.empty());
    EXPECT_NE(w[0].message.find("cannot be oriented"), std::string::npos) << w[0].message;
}

TEST(OrientMesh, NonManifoldEdgesAreNotWalkedThrough)
{
    TriangleMesh fan;
    fan.vertices = {Vec3(0, 0, 0), Vec3(0, 0, 1), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(-1, -1, 0)};
    fan.triangles = {{0, 1, 2}, {0, 1, 3}, {1, 0, 4}};
    const OrientReport r = orientMesh(fan, "fan");
    EXPECT_EQ(r.nonManifoldEdges, 1u);
    EXPECT_EQ(r.components, 3u);
    EXPECT_EQ(r.flippedTriangles, 0u);
    EXPECT_EQ(orientWarnings(r, "fan").size(), 2u); // open, non-manifold
}

TEST(OrientMesh, BadIndexNamesTheMesh)
{
    TriangleMesh bad;
    bad.vertices = {Vec3(0, 0, 0)};
    bad.triangles = {{0, 0, 5}};
    try {
        orientMesh(bad, "bad.off");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("bad.off"), std::string::npos) << e.what();
    }
    TriangleMesh empty;
    EXPECT_EQ(orientMesh(empty).triangles, 0u);
}

TEST(OrientMesh, RealTtubuleMeshWithFlippedTriangles)
{
    const std::string data = test::sharedDataDir();
    if (data.empty()) GTEST_SKIP() << "../shared/data is absent";
    const std::string path = data + "/mesh/single-TT.off";
    const TriangleMesh original = readMesh(path);
    const MeshQuality before = qualityOf(original);
    std::printf("[ orient ] %s: %zu triangles, %zu components, %zu inconsistent edges, volume %s\n", path.c_str(),
                before.triangles, before.components, before.inconsistentEdges,
                volumeUnavailableReason(before).empty() ? std::to_string(before.volume).c_str() : "n/a");
    ASSERT_TRUE(volumeUnavailableReason(before).empty()) << volumeUnavailableReason(before);

    // The file as it is: nothing to do.
    TriangleMesh same = original;
    EXPECT_EQ(orientMesh(same, path).flippedTriangles, 0u);
    EXPECT_EQ(same.triangles, original.triangles);

    // 30% flipped, then the whole mesh inside out: the quality report gives no volume, and
    // orientMesh gives the file back, the same for one thread and for all.
    TriangleMesh scrambled = original;
    const std::size_t flipped = flipSome(scrambled, 0.3);
    for (Triangle& t : scrambled.triangles) std::swap(t[1], t[2]);
    const MeshQuality broken = qualityOf(scrambled);
    EXPECT_GT(broken.inconsistentEdges, 1000u);
    EXPECT_FALSE(volumeUnavailableReason(broken).empty());
    EXPECT_TRUE(qualityJson(broken)["volume"].is_null());
    TriangleMesh serial = scrambled;
    const OrientReport r = orientMesh(scrambled, path);
    tbb::task_arena(1).execute([&] { orientMesh(serial, path); });
    EXPECT_EQ(serial.triangles, scrambled.triangles);
    EXPECT_EQ(r.flippedTriangles, original.triangles.size() - flipped);
    EXPECT_EQ(scrambled.triangles, original.triangles);
    const MeshQuality after = qualityOf(scrambled);
    EXPECT_EQ(after.inconsistentEdges, 0u);
    EXPECT_DOUBLE_EQ(after.volume, before.volume);
    std::printf("[ orient ] %zu of %zu triangles flipped back (%zu inconsistent edges before)\n", r.flippedTriangles,
                r.triangles, broken.inconsistentEdges);
}

TEST(MeshQualityVolume, GivenOnlyWhenItMeansSomething)
{
    const MeshQuality closed = qualityOf(sphereMesh(kOrigin, 100, 3));
    EXPECT_TRUE(volumeUnavailableReason(closed).empty());
    EXPECT_TRUE(qualityJson(closed)["volume"].is_number());
    EXPECT_FALSE(qualityJson(closed).contains("volume_unavailable"));

    TriangleMesh flipped = sphereMesh(kOrigin, 100, 3);
    std::swap(flipped.triangles[17][1], flipped.triangles[17][2]);
    const nlohmann::json j = qualityJson(qualityOf(flipped));
    EXPECT_TRUE(j["volume"].is_null());
    EXPECT_NE(j["volume_unavailable"].get<std::string>().find("not consistently oriented"), std::string::npos);

    TriangleMesh open = sphereMesh(kOrigin, 100, 3);
    open.triangles.pop_back();
    EXPECT_NE(volumeUnavailableReason(qualityOf(open)).find("open surface (3 boundary edges)"), std::string::npos);
    EXPECT_EQ(volumeUnavailableReason(qualityOf(TriangleMesh())), "no triangles");

    // Inside out: consistent and closed, so a (negative) volume, and a warning that says so.
    TriangleMesh inside = sphereMesh(kOrigin, 100, 3);
    for (Triangle& t : inside.triangles) std::swap(t[1], t[2]);
    const MeshQuality qi = qualityOf(inside);
    EXPECT_LT(qualityJson(qi)["volume"].get<double>(), 0.0);
    const Warnings w = meshQualityWarnings(qi, "inside.off");
    ASSERT_EQ(w.size(), 1u);
    EXPECT_NE(w[0].message.find("inward"), std::string::npos) << w[0].message;
}

} // namespace
