// improveMesh in slabs (ImproveOptions::slabs): a long jittered ring tube improved in
// slabs meets the same targets as in one run, keeps its genus, volume and markers, does
// not depend on the thread count; a piece's frozen rim stays exactly; the slab count.
#include "mesh/improve_mesh.h"
#include "mesh/improve_mesh_piece.h"

#include "mesh/mesh_quality.h"
#include "mesh/shape_meshes.h"
#include "mesh/surface_departure.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

using namespace myomesh;

namespace {

constexpr double kPi = 3.14159265358979323846;

/// A tube of radius \p r along a stadium (two straight runs of length \p length joined by
/// half circles of radius \p bend) in the z = 0 plane: a long closed surface of genus 1,
/// \p along x \p around quads, its vertices jittered by \p jitter of an edge.
TriangleMesh stadiumTube(double length, double bend, double r, int along, int around, double jitter, unsigned seed)
{
    const double perimeter = 2 * length + 2 * kPi * bend;
    auto centre = [&](double s, Vec3& c, Vec3& normal) {
        s = std::fmod(s, perimeter);
        if (s < length) { // bottom run, +x
            c = Vec3(s, -bend, 0), normal = Vec3(0, -1, 0);
        } else if (s < length + kPi * bend) { // right half circle
            const double a = (s - length) / bend - kPi / 2;
            c = Vec3(length + bend * std::cos(a), bend * std::sin(a), 0), normal = Vec3(std::cos(a), std::sin(a), 0);
        } else if (s < 2 * length + kPi * bend) { // top run, -x
            c = Vec3(length - (s - length - kPi * bend), bend, 0), normal = Vec3(0, 1, 0);
        } else { // left half circle
            const double a = (s - 2 * length - kPi * bend) / bend + kPi / 2;
            c = Vec3(bend * std::cos(a), bend * std::sin(a), 0), normal = Vec3(std::cos(a), std::sin(a), 0);
        }
    };
    TriangleMesh mesh;
    const double edge = perimeter / along;
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-1, 1);
    for (int i = 0; i < along; ++i) {
        Vec3 c, n;
        centre(perimeter * i / along, c, n);
        for (int j = 0; j < around; ++j) {
            const double v = 2 * kPi * j / around;
            const Vec3 p = c + r * (std::cos(v) * n + std::sin(v) * Vec3(0, 0, 1));
            mesh.vertices.push_back(p + jitter * edge * Vec3(u(rng), u(rng), u(rng)));
        }
    }
    auto id = [&](int i, int j) { return (i % along) * around + (j % around); };
    for (int i = 0; i < along; ++i)
        for (int j = 0; j < around; ++j) {
            // Outward: the tube's parameters (along, around) turn counter-clockwise seen from outside.
            mesh.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
            mesh.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
        }
    if (enclosedVolume(mesh) < 0)
        for (Triangle& t : mesh.triangles) std::swap(t[1], t[2]);
    return mesh;
}

TriangleMesh longTube() { return stadiumTube(600, 20, 6, 800, 24, 0.3, 5); }

void expectGoodClosedSurface(const TriangleMesh& input, const TriangleMesh& result, const ImproveReport& report)
{
    const MeshQuality q0 = computeMeshQuality(input), q1 = computeMeshQuality(result);
    EXPECT_EQ(q1.boundaryEdges, 0u);
    EXPECT_EQ(q1.nonmanifoldEdges, 0u);
    EXPECT_EQ(q1.degenerateTriangles, 0u);
    EXPECT_EQ(q1.selfIntersections, 0u);
    EXPECT_EQ(q1.genus, q0.genus);
    EXPECT_EQ(q1.components, q0.components);
    EXPECT_NEAR(q1.volume, q0.volume, 2e-3 * q0.volume);
    EXPECT_NEAR(report.minAngleAfter, q1.minAngleDeg, 1e-9);
    EXPECT_NEAR(report.maxAngleAfter, q1.maxAngleDeg, 1e-9);
    EXPECT_NEAR(report.volumeBefore, q0.volume, 1e-6 * q0.volume);
    EXPECT_NEAR(report.volumeAfter, q1.volume, 1e-6 * q1.volume);
    EXPECT_EQ(report.selfIntersections, q1.selfIntersections);
    EXPECT_EQ(report.selfIntersectionsBefore, q0.selfIntersections);
}

} // namespace

TEST(ImproveMeshSlabs, LongTubeMeetsTheTargetsLikeOneRun)
{
    const TriangleMesh input = longTube();
    ASSERT_LT(computeMeshQuality(input, {false}).minAngleDeg, 15.0);
    TriangleMesh whole = input, sliced = input;
    const ImproveReport one = improveMesh(whole);
    ImproveOptions options;
    options.slabs = 4;
    const ImproveReport four = improveMesh(sliced, options);
    EXPECT_EQ(one.slabs, 1);
    ASSERT_EQ(four.slabs, 4);
    EXPECT_EQ(four.slabAxis, 0);
    ASSERT_EQ(four.slabCuts.size(), 3u);
    EXPECT_GT(four.largestPieceTriangles, input.triangles.size() / 5);
    EXPECT_LT(four.largestPieceTriangles, input.triangles.size() / 2);
    // The phases in order, their seconds within the whole.
    std::vector<std::string> phases;
    double phaseTotal = 0.0;
    for (const auto& [name, seconds] : four.phaseSeconds) {
        phases.push_back(name);
        EXPECT_GE(seconds, 0.0) << name;
        phaseTotal += seconds;
    }
    EXPECT_EQ(phases, (std::vector<std::string>{"prepare", "pieces", "result", "self_intersections", "departure"}));
    EXPECT_LE(phaseTotal - four.phaseSeconds.back().second, four.seconds + 1e-9); // the departure is not in seconds
    EXPECT_TRUE(one.phaseSeconds.empty());
    EXPECT_TRUE(one.targetMet);
    EXPECT_TRUE(four.targetMet);
    EXPECT_GE(four.minAngleAfter, 20.0);
    EXPECT_LE(four.maxAngleAfter, 140.0);
    expectGoodClosedSurface(input, sliced, four);
    // No coarsening: the same resolution as one run.
    EXPECT_NEAR(double(sliced.triangles.size()), double(whole.triangles.size()), 0.02 * double(whole.triangles.size()));
    // The departure, measured slab by slab, is that of the whole surfaces.
    const SurfaceDeparture in = surfaceDeparture(input, sliced), out = surfaceDeparture(sliced, input);
    EXPECT_EQ(four.inputToResult.mean, in.mean);
    EXPECT_EQ(four.inputToResult.max, in.max);
    EXPECT_EQ(four.resultToInput.p99, out.p99);
    EXPECT_LT(in.max, 0.3 * 6); // well within the tube's radius
}

TEST(ImproveMeshSlabs, CoarseningWithMarkersIsTheSameForAnyThreadCount)
{
    TriangleMesh input = stadiumTube(600, 20, 6, 1200, 32, 0.1, 9);
    input.markers.resize(input.triangles.size());
    for (std::size_t i = 0; i < input.triangles.size(); ++i)
        input.markers[i] = input.vertices[std::size_t(input.triangles[i][0])][1] > 0 ? 3 : 4; // the two runs
    ImproveOptions options;
    options.slabs = 3;
    options.coarsen = true;
    options.coarsenEdgeLength = 3.0;
    options.coarsenFlatnessDeg = 25;
    std::vector<TriangleMesh> results;
    std::vector<ImproveReport> reports;
    for (int threads : {1, 2}) {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
        tbb::task_arena arena(threads);
        results.push_back(input);
        arena.execute([&] { reports.push_back(improveMesh(results.back(), options)); });
    }
    ASSERT_EQ(reports[0].slabs, 3);
    ASSERT_EQ(results[1].triangles, results[0].triangles);
    ASSERT_EQ(results[1].vertices.size(), results[0].vertices.size());
    EXPECT_EQ(std::memcmp(results[1].vertices.data(), results[0].vertices.data(), results[0].vertices.size() * sizeof(Vec3)), 0);
    EXPECT_EQ(results[1].markers, results[0].markers);
    const TriangleMesh& mesh = results[0];
    EXPECT_LT(mesh.triangles.size(), input.triangles.size() / 2); // coarsened in every slab and window
    expectGoodClosedSurface(input, mesh, reports[0]);
    // Markers stay with their triangles: each lies on its run.
    ASSERT_EQ(mesh.markers.size(), mesh.triangles.size());
    std::size_t misplaced = 0;
    for (std::size_t i = 0; i < mesh.triangles.size(); ++i) {
        const Triangle& t = mesh.triangles[i];
        const double y = (mesh.vertices[std::size_t(t[0])][1] + mesh.vertices[std::size_t(t[1])][1] + mesh.vertices[std::size_t(t[2])][1]) / 3;
        misplaced += (mesh.markers[i] == 3) != (y > 0) && std::fabs(y) > 2.0;
    }
    EXPECT_EQ(misplaced, 0u);
}

TEST(ImproveMeshSlabs, FrozenRimStaysExactly)
{
    // The half of a jittered tube with x < 300, cut open: its vertices beyond x = 250 frozen.
    const TriangleMesh tube = longTube();
    ImproveMeshPiece piece;
    std::vector<int> local(tube.vertices.size(), -1);
    for (const Triangle& t : tube.triangles) {
        bool inside = false;
        for (int v : t) inside = inside || tube.vertices[std::size_t(v)][0] < 300;
        if (!inside) continue;
        Triangle l;
        for (int k = 0; k < 3; ++k) {
            int& at = local[std::size_t(t[k])];
            if (at < 0) {
                at = int(piece.mesh.vertices.size());
                piece.mesh.vertices.push_back(tube.vertices[std::size_t(t[k])]);
                piece.frozen.push_back(tube.vertices[std::size_t(t[k])][0] > 250);
            }
            l[k] = at;
        }
        piece.mesh.triangles.push_back(l);
    }
    const TriangleMesh before = piece.mesh;
    const std::vector<char> frozen = piece.frozen;
    ImproveOptions options;
    options.coarsen = true;
    options.coarsenEdgeLength = 3.0;
    piece.volumeSlack = 1.0;
    const ImproveReport report = improveMeshPiece(piece, options);
    ASSERT_EQ(piece.origin.size(), piece.mesh.vertices.size());
    std::vector<char> seen(before.vertices.size(), 0);
    for (std::size_t l = 0; l < piece.origin.size(); ++l) {
        const int o = piece.origin[l];
        if (o < 0) continue;
        seen[std::size_t(o)] = 1;
        if (frozen[std::size_t(o)]) {
            EXPECT_EQ(piece.mesh.vertices[l], before.vertices[std::size_t(o)]);
        }
    }
    for (std::size_t v = 0; v < frozen.size(); ++v)
        if (frozen[v]) {
            ASSERT_TRUE(seen[v]) << "frozen vertex " << v << " removed";
        }
    EXPECT_GT(report.verticesRemoved, 0u);
    // The free part meets the target; the open rim is the same boundary.
    const MeshQuality q0 = computeMeshQuality(before, {false}), q1 = computeMeshQuality(piece.mesh, {false});
    EXPECT_EQ(q1.boundaryEdges, q0.boundaryEdges);
    EXPECT_GT(q0.boundaryEdges, 0u);
    EXPECT_EQ(q1.nonmanifoldEdges, 0u);
    EXPECT_GE(report.minAngleAfter, 20.0); // over the triangles with a free vertex
    // The cone volume about the origin, which the rim fixes, is kept to the slack.
    auto coneVolume = [](const TriangleMesh& m) {
        double v = 0;
        for (const Triangle& t : m.triangles)
            v += OpenMesh::dot(m.vertices[std::size_t(t[0])], OpenMesh::cross(m.vertices[std::size_t(t[1])], m.vertices[std::size_t(t[2])])) / 6;
        return v;
    };
    EXPECT_NEAR(coneVolume(piece.mesh), coneVolume(before), 1.0);
}

TEST(ImproveMeshSlabs, SmallSurfacesAndTheAutomaticCount)
{
    EXPECT_EQ(automaticImproveSlabCount(1000), 1);
    EXPECT_EQ(automaticImproveSlabCount(8000000), 1);
    EXPECT_EQ(automaticImproveSlabCount(8000001), 3);
    EXPECT_EQ(automaticImproveSlabCount(55000000), 14);
    // A short tube has no room for the frozen bands: one run, the same result.
    const TriangleMesh input = stadiumTube(40, 10, 4, 120, 16, 0.3, 2);
    TriangleMesh whole = input, asked = input;
    improveMesh(whole);
    ImproveOptions options;
    options.slabs = 4;
    const ImproveReport report = improveMesh(asked, options);
    EXPECT_EQ(report.slabs, 1);
    EXPECT_EQ(asked.triangles, whole.triangles);
    EXPECT_EQ(asked.vertices, whole.vertices);
    options.slabs = -1;
    TriangleMesh bad = input;
    EXPECT_THROW(improveMesh(bad, options), std::exception);
}

TEST(ImproveMeshSlabs, CountsTheInputsIntersectionsOnce)
{
    // A ball through the tube's wall at the cut (x = 300, the median): the pairs lie in both
    // slabs' pieces, and are counted once.
    TriangleMesh input = longTube();
    appendMesh(input, sphereMesh(Vec3(300, -14, 0), 3, 3));
    const std::size_t pairs = findSelfIntersections(input).size();
    ASSERT_GT(pairs, 0u);
    ImproveOptions options;
    options.slabs = 2;
    TriangleMesh mesh = input;
    const ImproveReport report = improveMesh(mesh, options);
    ASSERT_EQ(report.slabs, 2);
    ASSERT_NEAR(report.slabCuts[0], 300, 0.5 * report.slabMargin);
    EXPECT_EQ(report.selfIntersectionsBefore, pairs);
    EXPECT_EQ(report.selfIntersections, findSelfIntersections(mesh).size());
    EXPECT_LE(report.selfIntersections, pairs);
    EXPECT_FALSE(report.targetMet); // the intersections remain
}
