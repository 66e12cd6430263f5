// Plausibility warnings of the surface stages: inconsistently oriented, open and
// non-manifold surfaces in the quality report, and an improvement that loses membrane area,
// misses its angle targets, intersects itself or changes the topology.
#include "mesh/improve_mesh.h"
#include "mesh/improve_warnings.h"
#include "mesh/mesh_file.h"
#include "mesh/mesh_quality.h"
#include "mesh/shape_meshes.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <map>
#include <random>
#include <utility>

using namespace myomesh;

namespace {

const Vec3 kOrigin(0, 0, 0);

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

/// Edges used by exactly two triangles that both run through them in the same direction,
/// counted the plain way (a map of directed uses).
std::size_t plainInconsistentEdges(const TriangleMesh& mesh)
{
    std::map<std::pair<int, int>, std::pair<int, int>> uses; // {lo, hi} -> (lo->hi, hi->lo)
    for (const Triangle& t : mesh.triangles)
        for (int k = 0; k < 3; ++k) {
            const int a = t[k], b = t[(k + 1) % 3];
            if (a == b) continue;
            auto& u = uses[{std::min(a, b), std::max(a, b)}];
            (a < b ? u.first : u.second) += 1;
        }
    std::size_t n = 0;
    for (const auto& [edge, u] : uses) n += u.first + u.second == 2 && u.first != 1;
    return n;
}

// ---- quality ----------------------------------------------------------------------------

TEST(MeshQualityWarnings, ClosedOrientedSurfaceHasNone)
{
    const MeshQuality q = computeMeshQuality(sphereMesh(kOrigin, 100, 3));
    EXPECT_EQ(q.inconsistentEdges, 0u);
    EXPECT_TRUE(meshQualityWarnings(q, "sphere.off").empty());
    EXPECT_EQ(qualityJson(q)["inconsistent_edges"], 0u);
    // Inside out is consistent (every edge once each way): a negative volume, no warning.
    TriangleMesh inside = sphereMesh(kOrigin, 100, 3);
    for (Triangle& t : inside.triangles) std::swap(t[1], t[2]);
    const MeshQuality qi = computeMeshQuality(inside);
    EXPECT_EQ(qi.inconsistentEdges, 0u);
    EXPECT_LT(qi.volume, 0.0);
}

TEST(MeshQualityWarnings, FlippedTrianglesAreInconsistentEdges)
{
    TriangleMesh mesh = sphereMesh(kOrigin, 100, 3); // 1280 triangles
    std::swap(mesh.triangles[17][1], mesh.triangles[17][2]);
    MeshQuality q = computeMeshQuality(mesh);
    EXPECT_EQ(q.inconsistentEdges, 3u);
    EXPECT_EQ(q.boundaryEdges, 0u);
    EXPECT_EQ(q.nonmanifoldEdges, 0u);
    EXPECT_EQ(qualityJson(q)["inconsistent_edges"], 3u);
    const Warnings w = meshQualityWarnings(q, "flipped.off");
    ASSERT_EQ(w.size(), 1u);
    EXPECT_EQ(w[0].subject, "flipped.off");
    EXPECT_TRUE(contains(w[0].message, "3 inconsistently oriented edges")) << w[0].message;
    EXPECT_TRUE(contains(w[0].message, "the volume (")) << w[0].message;
    EXPECT_TRUE(contains(w[0].message, "not meaningful")) << w[0].message;
    // Random flips against the plain count.
    std::mt19937 random(7);
    for (int trial = 0; trial < 5; ++trial) {
        TriangleMesh m = sphereMesh(kOrigin, 100, 3);
        for (Triangle& t : m.triangles)
            if (random() % 4 == 0) std::swap(t[0], t[1]);
        const MeshQuality qm = computeMeshQuality(m, MeshQualityOptions{false});
        EXPECT_GT(qm.inconsistentEdges, 0u);
        EXPECT_EQ(qm.inconsistentEdges, plainInconsistentEdges(m));
    }
}

TEST(MeshQualityWarnings, OpenAndNonManifoldSurfaces)
{
    TriangleMesh open = sphereMesh(kOrigin, 100, 2);
    open.triangles.erase(open.triangles.begin() + 17);
    const Warnings wo = meshQualityWarnings(computeMeshQuality(open), "open.off");
    ASSERT_EQ(wo.size(), 1u);
    EXPECT_TRUE(contains(wo[0].message, "open surface: 3 boundary edges (holes), so the volume is not meaningful"))
        << wo[0].message;

    TriangleMesh fan;
    fan.vertices = {{0, 0, 0}, {1, 0, 0}, {0.5, 1, 0}, {0.5, -1, 0.2}, {0.5, 0.1, 1}};
    fan.triangles = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
    const MeshQuality qf = computeMeshQuality(fan);
    EXPECT_EQ(qf.inconsistentEdges, 0u); // an edge of three triangles is non-manifold, not misoriented
    const Warnings wf = meshQualityWarnings(qf, "fan.off");
    ASSERT_EQ(wf.size(), 2u);
    EXPECT_TRUE(contains(wf[0].message, "6 boundary edges")) << wf[0].message;
    EXPECT_TRUE(contains(wf[1].message, "1 non-manifold edges (used by more than two triangles)")) << wf[1].message;
}

// ---- improve ----------------------------------------------------------------------------

MeshQuality goodQuality()
{
    MeshQuality q;
    q.vertices = 1000;
    q.triangles = 2000;
    q.minAngleDeg = 25;
    q.maxAngleDeg = 120;
    q.components = 1;
    q.genus = 0;
    q.area = 10000;
    q.volume = 50000;
    return q;
}

TEST(ImproveWarnings, NoneWithinTheLimits)
{
    const MeshQuality before = goodQuality();
    MeshQuality after = before;
    after.area = 10000 * 1.0099;
    EXPECT_TRUE(improveWarnings(before, after, ImproveOptions()).empty());
    after.area = 10000 * 0.9901;
    after.minAngleDeg = 20; // the target exactly
    after.maxAngleDeg = 140;
    EXPECT_TRUE(improveWarnings(before, after, ImproveOptions()).empty());
}

TEST(ImproveWarnings, EachCheck)
{
    ImproveOptions options;
    options.subject = "in.off";
    const MeshQuality before = goodQuality();
    MeshQuality after = before;
    after.area = 9500;
    after.triangles = 1500;
    Warnings w = improveWarnings(before, after, options);
    ASSERT_EQ(w.size(), 1u);
    EXPECT_EQ(w[0].subject, "in.off");
    EXPECT_EQ(w[0].message.rfind("membrane area changed by -5.00 % (10000 -> 9500 nm^2, 2000 -> 1500 triangles), more than "
                                 "the 1 % it should keep; try fewer --iterations",
                                 0),
              0u)
        << w[0].message;
    EXPECT_FALSE(contains(w[0].message, "--coarsen"));
    options.coarsen = true;
    ImproveReport report;
    report.collapses = 12;
    report.verticesRemoved = 30;
    report.iterations = 20;
    report.inputToResult.max = 2.5;
    report.resultToInput.max = 3.25;
    w = improveWarnings(before, after, options, &report);
    ASSERT_EQ(w.size(), 1u);
    EXPECT_TRUE(contains(w[0].message, "(12 needle edges collapsed, 30 vertices removed by coarsening)")) << w[0].message;
    EXPECT_TRUE(contains(w[0].message, "departs from the input by up to 3.25 nm (Hausdorff)")) << w[0].message;
    EXPECT_TRUE(contains(w[0].message, "a lower --coarsen")) << w[0].message;

    after = before;
    after.minAngleDeg = 12.5;
    after.maxAngleDeg = 150.5;
    after.anglesBelow15 = 4;
    after.anglesAbove150 = 1;
    w = improveWarnings(before, after, options, &report);
    ASSERT_EQ(w.size(), 1u);
    EXPECT_EQ(w[0].message, "angles 12.50 to 150.50 deg miss the target 20 to 140 deg (4 corners below 15, 1 above 150) "
                            "after 20 of 20 iterations; try more --iterations");

    after = before;
    after.selfIntersections = 2;
    w = improveWarnings(before, after, options);
    ASSERT_EQ(w.size(), 1u);
    EXPECT_TRUE(contains(w[0].message, "the result has 2 self-intersecting triangle pairs (the input had 0)")) << w[0].message;

    after = before;
    after.genus = 1;
    after.components = 2;
    w = improveWarnings(before, after, options);
    ASSERT_EQ(w.size(), 1u);
    EXPECT_TRUE(contains(w[0].message, "the topology changed: genus 0 -> 1, components 1 -> 2")) << w[0].message;
}

TEST(ImproveWarnings, TorusKeepsItsArea)
{
    // A well-shaped torus: the improvement keeps area, angles and topology, so no warning.
    const TriangleMesh input = torusMesh(kOrigin, 1000, 250, 96, 24);
    TriangleMesh mesh = input;
    const ImproveReport report = improveMesh(mesh);
    MeshQuality before = computeMeshQuality(input), after = computeMeshQuality(mesh);
    const Warnings w = improveWarnings(before, after, ImproveOptions(), &report);
    for (const Warning& x : w) ADD_FAILURE() << x.message;
}

/// A capsule (a tube of \p radius and \p length with hemispherical ends) as a contour stack
/// makes it, the model of ../shared/data/mesh/single-TT.off: slices \p dz apart along z,
/// a polygon of \p sides per slice, neighbouring polygons joined by needle triangles (dz tall,
/// a side wide), a fan at each pole. With \p turned, each slice's polygon is turned by a
/// random fraction of a side (contours traced independently); each point's radius is the
/// slice's times 1 + \p wobble x a uniform number in [-1, 1] (tracing noise).
TriangleMesh contourStackCapsule(double radius, double length, double dz, int sides, bool turned, double wobble, unsigned seed)
{
    const double pi = 3.14159265358979323846;
    std::mt19937 random(seed);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    const int slices = static_cast<int>(std::lround((length + 2 * radius) / dz)) - 1; // poles apart
    TriangleMesh m;
    for (int k = 1; k <= slices; ++k) {
        const double z = -radius + k * dz;
        const double beyond = z < 0 ? -z : (z > length ? z - length : 0.0);
        const double rho = std::sqrt(std::max(0.0, radius * radius - beyond * beyond));
        const double turn = turned ? 0.5 * unit(random) : 0.0;
        for (int j = 0; j < sides; ++j) {
            const double angle = 2 * pi * (j + turn) / sides;
            const double r = rho * (1 + wobble * unit(random));
            m.vertices.emplace_back(r * std::cos(angle), r * std::sin(angle), z);
        }
    }
    auto at = [&](int k, int j) { return k * sides + (j % sides); };
    for (int k = 0; k + 1 < slices; ++k)
        for (int j = 0; j < sides; ++j) {
            m.triangles.push_back({at(k, j), at(k, j + 1), at(k + 1, j + 1)});
            m.triangles.push_back({at(k, j), at(k + 1, j + 1), at(k + 1, j)});
        }
    const int south = static_cast<int>(m.vertices.size());
    m.vertices.emplace_back(0, 0, -radius);
    m.vertices.emplace_back(0, 0, length + radius);
    for (int j = 0; j < sides; ++j) {
        m.triangles.push_back({south, at(0, j + 1), at(0, j)});
        m.triangles.push_back({south + 1, at(slices - 1, j), at(slices - 1, j + 1)});
    }
    return m;
}

TEST(ImproveWarnings, ContourStacksKeepTheirAreaUnlessWrinkled)
{
    // Needles 1 nm tall and 10 nm wide, as a contour stack makes them (34 nm radius, 21
    // sides). Contours aligned slice to slice: the strips between them are flat, the result
    // keeps its area within 1 %. Contours turned at
    // random (and traced with noise): a polygon's sides dip 0.4 nm inside its corners, so
    // neighbouring slices 1 nm apart wrinkle the surface and inflate its area by a sixth;
    // the improved surface is within 2.5 % of the capsule's true area, and the warning says
    // the wrinkles are why the area changed.
    const double radius = 34, length = 300, pi = 3.14159265358979323846;
    const double polygon = 21 * std::sin(pi / 21) / pi; // an inscribed polygon's share of a circle
    const double trueArea = polygon * (2 * pi * radius * length + 4 * pi * radius * radius);
    for (unsigned seed : {1u, 2u, 3u}) {
        for (const auto& [turned, wobble] : {std::pair{false, 0.0}, std::pair{true, 0.0}, std::pair{true, 0.02}}) {
            const TriangleMesh input = contourStackCapsule(radius, length, 1.0, 21, turned, wobble, seed);
            TriangleMesh mesh = input;
            ImproveOptions options;
            options.subject = "capsule.off";
            const ImproveReport report = improveMesh(mesh, options);
            const MeshQuality before = computeMeshQuality(input), after = computeMeshQuality(mesh);
            const std::string label = "seed " + std::to_string(seed) + (turned ? ", turned" : "") + ", wobble " + std::to_string(wobble);
            ASSERT_GT(before.volume, 0.0) << label;
            ASSERT_LT(before.minAngleDeg, 10.0) << label;
            const double change = after.area / before.area - 1.0;
            const Warnings w = improveWarnings(before, after, options, &report);
            EXPECT_TRUE(report.targetMet) << label;
            EXPECT_EQ(after.genus, 0) << label;
            ASSERT_TRUE(report.inputWrinkles) << label;
            std::printf("%s: input area %+.2f %% of the truth, result %+.2f %%, wrinkles %.2f %%\n", label.c_str(),
                        100 * (before.area / trueArea - 1), 100 * (after.area / trueArea - 1), 100 * report.inputWrinkles->share);
            if (!turned) {
                EXPECT_LT(std::fabs(change), kImproveAreaTolerance) << label;
                EXPECT_LT(report.inputWrinkles->share, 0.01) << label;
                for (const Warning& x : w) ADD_FAILURE() << label << ": " << x.message;
            } else {
                EXPECT_GT(before.area, 1.1 * trueArea) << label;
                EXPECT_NEAR(after.area, trueArea, 0.025 * trueArea) << label;
                // The wrinkles hold the area that went (within a third of it).
                EXPECT_NEAR(report.inputWrinkles->share, -change, -change / 3) << label;
                for (const Warning& x : w) std::printf("  %s\n", x.message.c_str());
                ASSERT_EQ(w.size(), 1u) << label;
                EXPECT_TRUE(contains(w[0].message, "the input is wrinkled finer than")) << w[0].message;
            }
        }
    }
}

TEST(ImproveWarnings, StayingOnTheInputDepartsLess)
{
    // ImproveOptions::stayOnInput: the moves and collapses put their vertices on the input,
    // so the result departs less from it than the free moves do; on a flat-stripped contour
    // stack both keep the area within 1 %.
    for (bool turned : {false, true}) {
        const TriangleMesh input = contourStackCapsule(34, 300, 1.0, 21, turned, 0.0, 4);
        TriangleMesh free = input, staying = input;
        ImproveOptions options;
        const ImproveReport freeReport = improveMesh(free, options);
        options.stayOnInput = true;
        const ImproveReport stayReport = improveMesh(staying, options);
        EXPECT_LT(stayReport.resultToInput.max, 0.8 * freeReport.resultToInput.max) << turned;
        if (!turned) {
            const double area = computeMeshQuality(input).area;
            EXPECT_NEAR(computeMeshQuality(staying).area, area, kImproveAreaTolerance * area);
            EXPECT_TRUE(stayReport.targetMet);
        }
    }
}

TEST(ImproveWarnings, RealTTubuleLosesArea)
{
    // Issue 26: the defaults cut the area of the GAMer T-tubule by 9.4 %: it is a contour
    // stack (slices 1 nm apart) whose contours wobble, and the warning says so.
    const std::string dir = test::sharedDataDir();
    if (dir.empty() || !test::fileExists(dir + "/mesh/single-TT.off")) GTEST_SKIP() << "no shared data";
    const TriangleMesh input = readMesh(dir + "/mesh/single-TT.off");
    TriangleMesh mesh = input;
    ImproveOptions options;
    options.subject = "single-TT.off";
    const ImproveReport report = improveMesh(mesh, options);
    MeshQuality before = computeMeshQuality(input), after = computeMeshQuality(mesh);
    const Warnings w = improveWarnings(before, after, options, &report);
    ASSERT_EQ(w.size(), 1u); // the area only: targets met, no intersections, genus 0 kept
    EXPECT_NEAR(after.area / before.area - 1.0, -0.094, 0.005);
    EXPECT_TRUE(contains(w[0].message, "membrane area changed by -9.")) << w[0].message;
    EXPECT_TRUE(contains(w[0].message, "9956 -> ")) << w[0].message;
    EXPECT_TRUE(contains(w[0].message, "needle edges collapsed")) << w[0].message;
    EXPECT_TRUE(contains(w[0].message, "the input is wrinkled finer than")) << w[0].message;
    ASSERT_TRUE(report.inputWrinkles);
    EXPECT_GT(report.inputWrinkles->share, 0.05);
    std::printf("%s: %s\n", w[0].subject.c_str(), w[0].message.c_str());
}

} // namespace
