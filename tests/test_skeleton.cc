// Tests of lib/skeleton: the simple-point test against a brute-force reference, Betti
// numbers of known objects, topology preservation and thinness of the skeletons of tori,
// linked rings, cubes with tunnels, random tube networks and both phantoms, the LM
// phantom's network against its truth graph, the EM phantom's jSR mid-surface, the graph
// writers and the mask reader's errors.
#include "skeleton/betti_numbers.h"
#include "skeleton/read_mask.h"
#include "skeleton/simple_point.h"
#include "skeleton/skeleton_graph.h"
#include "skeleton/skeleton_statistics.h"
#include "skeleton/thin.h"

#include "core/error.h"
#include "core/volume.h"
#include "io/volume_file.h"
#include "phantom/phantom.h"
#include "test_support.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <random>
#include <set>
#include <string>
#include <tuple>

namespace {

using namespace myomesh;
using openvdb::Coord;
using openvdb::Vec3d;

using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

/// A mask of the voxels of [0, n)^3 where inside(x, y, z) holds (index coordinates).
openvdb::BoolGrid::Ptr makeMask(const Coord& n, const std::function<bool(double, double, double)>& inside,
                                const Vec3d& voxelSize = Vec3d(1.0))
{
    auto grid = openvdb::BoolGrid::create(false);
    grid->setTransform(makeTransformNm(voxelSize));
    auto acc = grid->getAccessor();
    for (int z = 0; z < n.z(); ++z)
        for (int y = 0; y < n.y(); ++y)
            for (int x = 0; x < n.x(); ++x)
                if (inside(x, y, z)) acc.setValueOn(Coord(x, y, z), true);
    return grid;
}

double torusDistance(double x, double y, double z, double R) { return std::hypot(std::hypot(x, y) - R, z); }

openvdb::BoolGrid::Ptr solidTorus()
{
    return makeMask(Coord(40, 40, 14), [](double x, double y, double z) { return torusDistance(x - 19.5, y - 19.5, z - 6.5, 13) <= 4.5; });
}

openvdb::BoolGrid::Ptr linkedRings()
{
    // Ring A in the xy plane around c; ring B in the xz plane around c + (R, 0, 0): B passes
    // through A's hole and A through B's.
    const double R = 11, r = 3;
    return makeMask(Coord(48, 32, 32), [=](double x, double y, double z) {
        const double cx = 14, cy = 16, cz = 16;
        return torusDistance(x - cx, y - cy, z - cz, R) <= r || torusDistance(x - cx - R, z - cz, y - cy, R) <= r;
    });
}

openvdb::BoolGrid::Ptr cubeWithTunnels(int k)
{
    return makeMask(Coord(10 + 8 * k, 20, 20), [=](double x, double y, double z) {
        if (x < 2 || y < 2 || z < 2 || x > 7 + 8 * k || y > 17 || z > 17) return false;
        for (int t = 0; t < k; ++t) // square tunnels along z, 3 voxels wide
            if (x >= 5 + 8 * t && x <= 7 + 8 * t && y >= 8 && y <= 10) return false;
        return true;
    });
}

openvdb::BoolGrid::Ptr hollowSphere()
{
    return makeMask(Coord(26, 26, 26), [](double x, double y, double z) {
        const double d = std::sqrt((x - 12.5) * (x - 12.5) + (y - 12.5) * (y - 12.5) + (z - 12.5) * (z - 12.5));
        return d >= 6.0 && d <= 10.5;
    });
}

double segmentDistance(const Vec3d& p, const Vec3d& a, const Vec3d& b)
{
    const Vec3d ab = b - a;
    const double t = std::clamp((p - a).dot(ab) / std::max(1e-12, ab.lengthSqr()), 0.0, 1.0);
    return (p - (a + t * ab)).length();
}

/// Capsules of radius r between random points, each joined to one or two earlier ones.
openvdb::BoolGrid::Ptr randomTubes(std::uint32_t seed, int n, int tubes, double r)
{
    std::mt19937 rng(seed);
    auto uniform = [&](double lo, double hi) { return lo + (hi - lo) * (rng() / 4294967296.0); };
    std::vector<Vec3d> points;
    std::vector<std::pair<int, int>> segments;
    for (int i = 0; i < tubes; ++i) {
        points.push_back(Vec3d(uniform(r + 2, n - r - 3), uniform(r + 2, n - r - 3), uniform(r + 2, n - r - 3)));
        if (i > 0) segments.push_back({i, int(rng() % i)});
        if (i > 2 && rng() % 3 == 0) segments.push_back({i, int(rng() % i)});
    }
    auto grid = openvdb::BoolGrid::create(false);
    grid->setTransform(makeTransformNm(Vec3d(1.0)));
    auto acc = grid->getAccessor();
    for (const auto& [a, b] : segments) {
        const Vec3d lo = minComponent(points[a], points[b]) - Vec3d(r + 1), hi = maxComponent(points[a], points[b]) + Vec3d(r + 1);
        for (int z = int(lo.z()); z <= int(hi.z()); ++z)
            for (int y = int(lo.y()); y <= int(hi.y()); ++y)
                for (int x = int(lo.x()); x <= int(hi.x()); ++x)
                    if (segmentDistance(Vec3d(x, y, z), points[a], points[b]) <= r) acc.setValueOn(Coord(x, y, z), true);
    }
    return grid;
}

// ---------------------------------------------------------------- simple points

/// Reference simple-point test by explicit breadth-first search over coordinates.
bool referenceSimple(std::uint32_t config)
{
    auto on = [&](int dx, int dy, int dz) { return (config >> ((dx + 1) + 3 * (dy + 1) + 9 * (dz + 1))) & 1; };
    // 26-components of the object in N26.
    std::vector<Coord> object, background;
    for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
                if (!dx && !dy && !dz) continue;
                if (on(dx, dy, dz)) object.push_back(Coord(dx, dy, dz));
                else if (std::abs(dx) + std::abs(dy) + std::abs(dz) <= 2) background.push_back(Coord(dx, dy, dz));
            }
    auto components = [](const std::vector<Coord>& set, bool six, std::vector<int>& label) {
        label.assign(set.size(), -1);
        int count = 0;
        for (std::size_t s = 0; s < set.size(); ++s) {
            if (label[s] >= 0) continue;
            std::vector<std::size_t> stack{s};
            label[s] = count;
            while (!stack.empty()) {
                const Coord c = set[stack.back()];
                stack.pop_back();
                for (std::size_t t = 0; t < set.size(); ++t) {
                    const Coord d = set[t] - c;
                    const int cheb = std::max({std::abs(d.x()), std::abs(d.y()), std::abs(d.z())});
                    const int manhattan = std::abs(d.x()) + std::abs(d.y()) + std::abs(d.z());
                    const bool adjacent = six ? manhattan == 1 : cheb == 1;
                    if (adjacent && label[t] < 0) label[t] = count, stack.push_back(t);
                }
            }
            ++count;
        }
        return count;
    };
    std::vector<int> label;
    if (components(object, false, label) != 1) return false;
    components(background, true, label);
    std::set<int> touching;
    for (std::size_t i = 0; i < background.size(); ++i)
        if (std::abs(background[i].x()) + std::abs(background[i].y()) + std::abs(background[i].z()) == 1) touching.insert(label[i]);
    return touching.size() == 1;
}

TEST(SimplePoint, MatchesBreadthFirstReference)
{
    std::mt19937 rng(7);
    int simple = 0;
    for (int i = 0; i < 60000; ++i) {
        // Densities from sparse to dense, so every kind of configuration occurs.
        const double density = (i % 9 + 0.5) / 9.0;
        std::uint32_t config = 0;
        for (int b = 0; b < 27; ++b)
            if (rng() / 4294967296.0 < density) config |= 1u << b;
        const bool expected = referenceSimple(config);
        simple += expected;
        ASSERT_EQ(isSimplePoint(config), expected) << "configuration " << config;
    }
    EXPECT_GT(simple, 1000);
}

TEST(SimplePoint, KnownCases)
{
    const auto bit = [](int dx, int dy, int dz) { return 1u << ((dx + 1) + 3 * (dy + 1) + 9 * (dz + 1)); };
    EXPECT_FALSE(isSimplePoint(0));                                       // isolated
    EXPECT_TRUE(isSimplePoint(bit(1, 0, 0)));                             // end of a line
    EXPECT_FALSE(isSimplePoint(bit(1, 0, 0) | bit(-1, 0, 0)));            // middle of a line
    EXPECT_FALSE(isSimplePoint((1u << 27) - 1));                          // interior
    EXPECT_TRUE(isCurveEndPoint(bit(1, 1, 0)));
    EXPECT_FALSE(isCurveEndPoint(bit(1, 1, 0) | bit(-1, 0, 0)));
    std::uint32_t sheet = 0; // the z = 0 plane: an opposite pair along z is background
    for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) sheet |= bit(dx, dy, 0);
    EXPECT_TRUE(isThinAlongAnAxis(sheet));
    EXPECT_TRUE(isSurfaceIsthmus(sheet));
    EXPECT_FALSE(isSimplePoint(sheet)); // removing it would punch a hole
    EXPECT_FALSE(isThinAlongAnAxis(sheet | bit(0, 0, 1)));
    EXPECT_FALSE(isSurfaceIsthmus(sheet | bit(0, 0, 1) | bit(1, 0, 1) | bit(-1, 0, 1) | bit(0, 1, 1) | bit(0, -1, 1)));
    // A ridge one voxel wide on a face: thin along x, but not an isthmus (fins are not kept).
    const std::uint32_t ridge = bit(0, -1, 0) | bit(0, 0, 1) | bit(0, 0, -1) | bit(0, -1, 1) | bit(0, -1, -1) |
                                bit(1, -1, 0) | bit(-1, -1, 0) | bit(1, -1, 1) | bit(-1, -1, 1) | bit(1, -1, -1) | bit(-1, -1, -1);
    EXPECT_TRUE(isThinAlongAnAxis(ridge));
    EXPECT_FALSE(isSurfaceIsthmus(ridge));
}

// ---------------------------------------------------------------- Betti numbers

TEST(BettiNumbers, KnownObjects)
{
    const auto torus = computeBettiNumbers(*solidTorus());
    EXPECT_EQ(torus.asArray(), (std::array<std::int64_t, 3>{1, 1, 0}));
    const auto rings = computeBettiNumbers(*linkedRings());
    EXPECT_EQ(rings.asArray(), (std::array<std::int64_t, 3>{2, 2, 0}));
    for (int k = 1; k <= 3; ++k)
        EXPECT_EQ(computeBettiNumbers(*cubeWithTunnels(k)).asArray(), (std::array<std::int64_t, 3>{1, k, 0})) << k << " tunnels";
    const auto sphere = computeBettiNumbers(*hollowSphere());
    EXPECT_EQ(sphere.asArray(), (std::array<std::int64_t, 3>{1, 0, 1}));
    const auto ball = computeBettiNumbers(*makeMask(Coord(12, 12, 12), [](double x, double y, double z) {
        return std::hypot(x - 6, y - 6, z - 6) <= 4.5; }));
    EXPECT_EQ(ball.asArray(), (std::array<std::int64_t, 3>{1, 0, 0}));
    // Two voxels touching at a corner are one component (26-connectivity of the object).
    auto corner = makeMask(Coord(3, 3, 3), [](double x, double y, double z) { return (x == 0 && y == 0 && z == 0) || (x == 1 && y == 1 && z == 1); });
    EXPECT_EQ(computeBettiNumbers(*corner).asArray(), (std::array<std::int64_t, 3>{1, 0, 0}));
    // A 3x3x3 shell: one cavity.
    auto shell = makeMask(Coord(3, 3, 3), [](double x, double y, double z) { return !(x == 1 && y == 1 && z == 1); });
    EXPECT_EQ(computeBettiNumbers(*shell).asArray(), (std::array<std::int64_t, 3>{1, 0, 1}));
    // A cavity larger than a block, far from any object block's interior (empty blocks inside).
    auto big = makeMask(Coord(40, 40, 40), [](double x, double y, double z) {
        const double d = std::hypot(x - 20, y - 20, z - 20);
        return d >= 16 && d <= 18.5; });
    EXPECT_EQ(computeBettiNumbers(*big).asArray(), (std::array<std::int64_t, 3>{1, 0, 1}));
}

// ---------------------------------------------------------------- thinning

/// Skeleton voxels that are simple and not end points (curves), or simple and more than
/// one voxel thick along every axis (surfaces): none in a thin skeleton.
int removablePoints(const openvdb::BoolGrid& skeleton, ThinningMode mode)
{
    auto acc = skeleton.getConstAccessor();
    int removable = 0;
    for (auto it = skeleton.cbeginValueOn(); it; ++it) {
        const Coord c = it.getCoord();
        std::uint32_t config = 0;
        for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx)
                    if (acc.isValueOn(c + Coord(dx, dy, dz))) config |= 1u << ((dx + 1) + 3 * (dy + 1) + 9 * (dz + 1));
        const bool end = mode == ThinningMode::Curve ? isCurveEndPoint(config) : isThinAlongAnAxis(config);
        removable += isSimplePoint(config) && !end;
    }
    return removable;
}

void expectTopologyKept(const openvdb::BoolGrid& object, ThinningMode mode, const std::string& name)
{
    const auto t0 = Clock::now();
    const BettiNumbers before = computeBettiNumbers(object);
    ThinningReport report;
    ThinningOptions options;
    options.mode = mode;
    const auto skeleton = skeletonize(object, options, &report);
    const BettiNumbers after = computeBettiNumbers(*skeleton);
    EXPECT_EQ(before.asArray(), after.asArray()) << name;
    EXPECT_EQ(removablePoints(*skeleton, mode), 0) << name;
    EXPECT_LT(report.skeletonVoxels, report.inputVoxels) << name;
    std::printf("[ skeleton ] %-22s betti (%lld,%lld,%lld) -> (%lld,%lld,%lld); %llu -> %llu voxels, %d passes, %.3f s\n",
                name.c_str(), (long long)before.b0, (long long)before.b1, (long long)before.b2, (long long)after.b0,
                (long long)after.b1, (long long)after.b2, (unsigned long long)report.inputVoxels,
                (unsigned long long)report.skeletonVoxels, report.passes, secondsSince(t0));
}

TEST(Thinning, CurveSkeletonsKeepTopology)
{
    expectTopologyKept(*solidTorus(), ThinningMode::Curve, "solid torus");
    expectTopologyKept(*linkedRings(), ThinningMode::Curve, "linked rings");
    for (int k = 1; k <= 3; ++k) expectTopologyKept(*cubeWithTunnels(k), ThinningMode::Curve, "cube, " + std::to_string(k) + " tunnels");
    expectTopologyKept(*hollowSphere(), ThinningMode::Curve, "hollow sphere");
    for (std::uint32_t seed = 1; seed <= 4; ++seed)
        expectTopologyKept(*randomTubes(seed, 72, 14, 2.0 + seed * 0.5), ThinningMode::Curve, "random tubes " + std::to_string(seed));
}

TEST(Thinning, SurfaceSkeletonsKeepTopology)
{
    expectTopologyKept(*hollowSphere(), ThinningMode::Surface, "hollow sphere (surf)");
    expectTopologyKept(*cubeWithTunnels(2), ThinningMode::Surface, "cube, 2 tunnels (surf)");
    expectTopologyKept(*solidTorus(), ThinningMode::Surface, "solid torus (surf)");
}

TEST(Thinning, StraightTubesThinToOneVoxelLines)
{
    // Along an axis and obliquely, anisotropic voxels for the second.
    const std::vector<std::pair<Vec3d, Vec3d>> tubes = {{Vec3d(6, 10, 10), Vec3d(50, 10, 10)}, {Vec3d(6, 6, 8), Vec3d(54, 30, 16)}};
    for (const auto& [a, b] : tubes) {
        auto mask = makeMask(Coord(62, 38, 26), [&](double x, double y, double z) { return segmentDistance(Vec3d(x, y, z), a, b) <= 3.2; });
        const auto skeleton = skeletonize(*mask);
        auto acc = skeleton->getConstAccessor();
        int ends = 0;
        for (auto it = skeleton->cbeginValueOn(); it; ++it) {
            int neighbours = 0;
            for (int dz = -1; dz <= 1; ++dz)
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dx = -1; dx <= 1; ++dx)
                        if ((dx || dy || dz) && acc.isValueOn(it.getCoord() + Coord(dx, dy, dz))) ++neighbours;
            EXPECT_LE(neighbours, 2) << it.getCoord();
            ends += neighbours == 1;
        }
        EXPECT_EQ(ends, 2);
        const SkeletonGraph g = buildSkeletonGraph(*skeleton, {});
        ASSERT_EQ(g.branches.size(), 1u);
        EXPECT_EQ(g.branches[0].type, BranchType::TipTip);
        // The skeleton spans the tube's core (tips shorten by about a radius at most).
        const double trueLength = (b - a).length();
        EXPECT_NEAR(g.branches[0].lengthNm, trueLength, 3.5) << "true " << trueLength;
        // The smoothed length of a digital straight line is within 1% of its chord.
        EXPECT_NEAR(g.branches[0].lengthNm / g.branches[0].euclideanLengthNm, 1.0, 0.01);
        std::printf("[ skeleton ] tube of length %.2f: branch %.2f, raw voxel path %.2f, chord %.2f\n", trueLength,
                    g.branches[0].lengthNm, g.branches[0].voxelPathLengthNm, g.branches[0].euclideanLengthNm);
    }
}

/// The thinning of thin.h done the plain way: a dense copy, every object voxel re-tested in
/// every sub-iteration, candidates deleted in (z, y, x) order with the same re-check.
std::set<Coord> referenceSkeleton(const openvdb::BoolGrid& mask, ThinningMode mode)
{
    openvdb::CoordBBox box = mask.evalActiveVoxelBoundingBox();
    box.expand(1);
    const Coord dim = box.dim();
    std::vector<char> object(std::size_t(dim.x()) * dim.y() * dim.z(), 0), anchored(object.size(), 0);
    auto index = [&](const Coord& c) {
        const Coord r = c - box.min();
        return (std::size_t(r.z()) * dim.y() + r.y()) * dim.x() + r.x();
    };
    for (auto it = mask.cbeginValueOn(); it; ++it) object[index(it.getCoord())] = 1;
    auto config = [&](const Coord& c) {
        std::uint32_t m = 0;
        for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx)
                    if (object[index(c + Coord(dx, dy, dz))]) m |= 1u << ((dx + 1) + 3 * (dy + 1) + 9 * (dz + 1));
        return m;
    };
    const bool curve = mode == ThinningMode::Curve;
    const int dirBits[6] = {22, 4, 16, 10, 14, 12}; // U, D, N, S, E, W
    for (bool changed = true; changed;) {
        changed = false;
        for (int dirBit : dirBits) {
            std::vector<Coord> candidates;
            for (int z = box.min().z() + 1; z < box.max().z(); ++z)
                for (int y = box.min().y() + 1; y < box.max().y(); ++y)
                    for (int x = box.min().x() + 1; x < box.max().x(); ++x) {
                        const Coord c(x, y, z);
                        if (!object[index(c)] || anchored[index(c)]) continue;
                        const std::uint32_t m = config(c);
                        const bool border = (m & 0x415410u) != 0x415410u; // the six 6-neighbours
                        if (!border) continue;
                        if (curve) {
                            if (!(m & (1u << dirBit)) && !isCurveEndPoint(m) && isSimplePoint(m)) candidates.push_back(c);
                        } else if (isSurfaceIsthmus(m)) {
                            anchored[index(c)] = 1;
                        } else if (!(m & (1u << dirBit)) && isSimplePoint(m)) {
                            candidates.push_back(c);
                        }
                    }
            for (const Coord& c : candidates) {
                const std::uint32_t m = config(c);
                if ((curve && isCurveEndPoint(m)) || !isSimplePoint(m)) continue;
                object[index(c)] = 0;
                changed = true;
            }
        }
    }
    std::set<Coord> out;
    for (auto it = mask.cbeginValueOn(); it; ++it)
        if (object[index(it.getCoord())]) out.insert(it.getCoord());
    return out;
}

std::set<Coord> voxelsOf(const openvdb::BoolGrid& grid)
{
    std::set<Coord> out;
    for (auto it = grid.cbeginValueOn(); it; ++it) out.insert(it.getCoord());
    return out;
}

// The block-wise thinning (rows rescanned only near deletions, cached simple-point answers)
// deletes exactly what the plain algorithm deletes.
TEST(Thinning, SameSkeletonAsThePlainAlgorithm)
{
    for (std::uint32_t seed = 1; seed <= 3; ++seed) {
        const auto mask = randomTubes(seed, 60, 10, 2.0 + seed);
        EXPECT_EQ(voxelsOf(*skeletonize(*mask)), referenceSkeleton(*mask, ThinningMode::Curve)) << "tubes " << seed;
    }
    ThinningOptions surface;
    surface.mode = ThinningMode::Surface;
    for (const auto& mask : {hollowSphere(), cubeWithTunnels(2), solidTorus()})
        EXPECT_EQ(voxelsOf(*skeletonize(*mask, surface)), referenceSkeleton(*mask, ThinningMode::Surface));
}

TEST(Thinning, SameResultForAnyThreadCount)
{
    const auto mask = randomTubes(11, 96, 24, 3.0);
    openvdb::BoolGrid::Ptr one, many;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = skeletonize(*mask);
    }
    many = skeletonize(*mask);
    std::vector<Coord> a, b;
    for (auto it = one->cbeginValueOn(); it; ++it) a.push_back(it.getCoord());
    for (auto it = many->cbeginValueOn(); it; ++it) b.push_back(it.getCoord());
    EXPECT_EQ(a, b);
}

TEST(Thinning, PruningRemovesShortSpursOnly)
{
    // A long tube with a short bump: the bump's spur goes, the tube and its ends stay.
    auto mask = makeMask(Coord(64, 24, 24), [](double x, double y, double z) {
        return segmentDistance(Vec3d(x, y, z), Vec3d(6, 12, 12), Vec3d(58, 12, 12)) <= 3.0 ||
               segmentDistance(Vec3d(x, y, z), Vec3d(30, 12, 12), Vec3d(30, 18, 12)) <= 2.0 ||
               segmentDistance(Vec3d(x, y, z), Vec3d(44, 12, 12), Vec3d(44, 12, 22)) <= 2.0;
    });
    const auto unpruned = skeletonize(*mask);
    const SkeletonGraph g0 = buildSkeletonGraph(*unpruned, {});
    ThinningOptions options;
    options.minSpurLengthNm = 8.0;
    ThinningReport report;
    const auto pruned = skeletonize(*mask, options, &report);
    const SkeletonGraph g1 = buildSkeletonGraph(*pruned, {});
    int junctions0 = 0, junctions1 = 0;
    for (const auto& n : g0.nodes) junctions0 += n.kind == NodeKind::Junction;
    for (const auto& n : g1.nodes) junctions1 += n.kind == NodeKind::Junction;
    EXPECT_EQ(junctions0, 2);
    EXPECT_EQ(junctions1, 1) << "the short spur (about 6) goes, the long one (about 10) stays";
    EXPECT_EQ(report.prunedSpurs, 1);
    EXPECT_EQ(computeBettiNumbers(*pruned).asArray(), computeBettiNumbers(*mask).asArray());
    EXPECT_EQ(removablePoints(*pruned, ThinningMode::Curve), 0);
}

// ---------------------------------------------------------------- graph

TEST(SkeletonGraph, OrientationsAndResampling)
{
    // An L of two tubes: one along x (0 degrees to the x axis), one along y (90).
    auto mask = makeMask(Coord(60, 60, 16), [](double x, double y, double z) {
        return segmentDistance(Vec3d(x, y, z), Vec3d(5, 8, 8), Vec3d(50, 8, 8)) <= 2.5 ||
               segmentDistance(Vec3d(x, y, z), Vec3d(50, 8, 8), Vec3d(50, 52, 8)) <= 2.5;
    }, Vec3d(10.0, 10.0, 20.0));
    SkeletonGraphOptions options;
    options.longAxis = Vec3d(1, 0, 0);
    options.mask = mask;
    const SkeletonGraph g = buildSkeletonGraph(*skeletonize(*mask), options);
    ASSERT_EQ(g.branches.size(), 1u); // the corner is a degree-2 bend, not a junction
    const auto& b = g.branches[0];
    EXPECT_NEAR(b.meanOrientationDeg, 45.0 * 1.0, 6.0); // two equal legs at 0 and 90
    const SkeletonSummary s = summarizeSkeleton(g);
    EXPECT_GT(s.orientationHistogram[0], 35.0);
    EXPECT_GT(s.orientationHistogram[8], 35.0);
    EXPECT_NEAR(s.orientationFractions[0] + s.orientationFractions[1] + s.orientationFractions[2], 100.0, 1e-9);
    // Radii of the mask (2.5 voxels of 10 nm in x and y).
    EXPECT_NEAR(b.radiiNm[b.radiiNm.size() / 4], 25.0, 10.0);
    const auto points = resampleBranch(b, 40.0);
    ASSERT_GE(points.size(), 3u);
    EXPECT_EQ(points.front(), b.smoothedNm.front());
    EXPECT_EQ(points.back(), b.smoothedNm.back());
    const double spacing = b.lengthNm / double(points.size() - 1);
    EXPECT_NEAR(spacing, 40.0, 20.0);
    for (std::size_t i = 1; i < points.size(); ++i)
        EXPECT_LE((points[i] - points[i - 1]).length(), spacing + 1e-6); // chords never exceed the arc
    // The principal axis of a long bar along x.
    auto bar = makeMask(Coord(60, 12, 12), [](double x, double y, double z) { return x > 2 && x < 57 && y > 3 && y < 8 && z > 3 && z < 8; });
    EXPECT_GT(std::abs(principalAxis(*bar).x()), 0.99);
}

TEST(SkeletonGraph, CyclesJunctionsAndTypes)
{
    // A torus alone: one cycle. A torus with a tail: one junction, a tip-junction and a
    // junction-junction loop.
    {
        const SkeletonGraph g = buildSkeletonGraph(*skeletonize(*solidTorus()), {});
        const SkeletonSummary s = summarizeSkeleton(g);
        EXPECT_EQ(s.cycles, 1);
        EXPECT_EQ(s.branches, 1);
        EXPECT_EQ(s.junctions, 0);
        EXPECT_NEAR(s.totalLengthNm, 2 * M_PI * 13, 0.05 * 2 * M_PI * 13);
    }
    {
        auto mask = makeMask(Coord(60, 40, 14), [](double x, double y, double z) {
            return torusDistance(x - 19.5, y - 19.5, z - 6.5, 13) <= 3.5 ||
                   segmentDistance(Vec3d(x, y, z), Vec3d(32.5, 19.5, 6.5), Vec3d(56, 19.5, 6.5)) <= 3.0;
        });
        const SkeletonGraph g = buildSkeletonGraph(*skeletonize(*mask), {});
        const SkeletonSummary s = summarizeSkeleton(g);
        EXPECT_EQ(s.junctions, 1);
        EXPECT_EQ(s.endpoints, 1);
        EXPECT_EQ(s.branches, 2);
        EXPECT_EQ(s.cycles, 0);
        int tipJunction = 0, junctionLoop = 0;
        for (const auto& b : g.branches) {
            tipJunction += b.type == BranchType::TipJunction;
            junctionLoop += b.type == BranchType::JunctionJunction && b.node0 == b.node1;
        }
        EXPECT_EQ(tipJunction, 1);
        EXPECT_EQ(junctionLoop, 1);
    }
}

TEST(SkeletonGraph, LengthsOfDigitalTubesOfKnownLength)
{
    // Tubes 1.6-2.6 voxels in radius around curves of known length: two tori, a helix and
    // five oblique straight tubes. The thinned path steps and wobbles by up to a voxel about
    // the axis; the branch length must not count that. Douglas-Peucker within 0.75 voxel on
    // the voxel centres (the estimator before the l1 trend filter) gave +4.6 % on average
    // here and up to +12.3 % (the torus of radius 25); the raw voxel path +5 to +20 %.
    struct Case {
        std::string name;
        openvdb::BoolGrid::Ptr mask;
        std::function<double(const SkeletonBranch&)> truth; // true length between the branch's ends
    };
    std::vector<Case> cases;
    for (const auto& [R, c] : std::vector<std::pair<double, Vec3d>>{{10.0, Vec3d(15.37, 15.52, 6.81)}, {25.0, Vec3d(30.2, 30.7, 6.4)}}) {
        auto mask = makeMask(Coord(int(2 * c.x()), int(2 * c.y()), 14), [R = R, c = c](double x, double y, double z) {
            return torusDistance(x - c.x(), y - c.y(), z - c.z(), R) <= 2.1;
        });
        cases.push_back({"torus R " + std::to_string(int(R)), mask, [R = R](const SkeletonBranch&) { return 2 * M_PI * R; }});
    }
    {
        // Helix of radius 8 and pitch 20, two turns, as a polyline of 720 pieces.
        std::vector<Vec3d> h;
        for (int i = 0; i <= 720; ++i) {
            const double t = 4 * M_PI * i / 720;
            h.push_back(Vec3d(20.3 + 8 * std::cos(t), 20.6 + 8 * std::sin(t), 6.2 + 20 * t / (2 * M_PI)));
        }
        auto mask = makeMask(Coord(42, 42, 60), [h](double x, double y, double z) {
            double d = 1e9;
            for (std::size_t i = 1; i < h.size(); ++i) d = std::min(d, segmentDistance(Vec3d(x, y, z), h[i - 1], h[i]));
            return d <= 1.6;
        });
        auto arcOf = [h](const Vec3d& p) { // arc length at the point of the helix nearest p
            double best = 1e9, at = 0.0, walked = 0.0;
            for (std::size_t i = 1; i < h.size(); ++i) {
                const Vec3d ab = h[i] - h[i - 1];
                const double t = std::clamp((p - h[i - 1]).dot(ab) / ab.lengthSqr(), 0.0, 1.0);
                const double d = (p - h[i - 1] - t * ab).length();
                if (d < best) best = d, at = walked + t * ab.length();
                walked += ab.length();
            }
            return at;
        };
        cases.push_back({"helix", mask, [arcOf](const SkeletonBranch& b) { return std::abs(arcOf(b.pointsNm.back()) - arcOf(b.pointsNm.front())); }});
    }
    const std::vector<std::tuple<Vec3d, Vec3d, double>> lines = {
        {Vec3d(6.3, 6.1, 5.7), Vec3d(52.4, 25.2, 18.9), 2.1}, {Vec3d(5.6, 30.2, 6.4), Vec3d(50.1, 8.3, 24.8), 2.1},
        {Vec3d(6.2, 6.7, 22.3), Vec3d(53.8, 14.4, 8.1), 2.6}, {Vec3d(6.4, 6.2, 6.9), Vec3d(40.7, 30.6, 26.3), 1.6},
        {Vec3d(5.8, 10.4, 10.2), Vec3d(54.7, 14.5, 13.1), 2.1}};
    for (const auto& [a, b, r] : lines) {
        auto mask = makeMask(Coord(60, 38, 32), [a = a, b = b, r = r](double x, double y, double z) { return segmentDistance(Vec3d(x, y, z), a, b) <= r; });
        const Vec3d u = (b - a).unit();
        // The tips lie within a voxel of the tube's ends: the truth is their distance along the axis.
        cases.push_back({"line r " + std::to_string(r), mask, [u](const SkeletonBranch& br) { return std::abs((br.pointsNm.back() - br.pointsNm.front()).dot(u)); }});
    }
    double sumError = 0.0;
    for (const Case& c : cases) {
        const SkeletonGraph g = buildSkeletonGraph(*skeletonize(*c.mask), {});
        ASSERT_EQ(g.branches.size(), 1u) << c.name;
        const SkeletonBranch& b = g.branches[0];
        const double truth = c.truth(b), error = b.lengthNm / truth - 1.0;
        std::printf("[ skeleton ] %-12s true %7.3f: branch %7.3f (%+.2f%%), raw voxel path %7.3f (%+.2f%%)\n", c.name.c_str(), truth,
                    b.lengthNm, 100 * error, b.voxelPathLengthNm, 100 * (b.voxelPathLengthNm / truth - 1.0));
        EXPECT_NEAR(error, 0.0, 0.02) << c.name;
        sumError += error;
    }
    EXPECT_NEAR(sumError / double(cases.size()), 0.0, 0.01);
}

// ---------------------------------------------------------------- phantoms

const Phantom& lmPhantom()
{
    static const Phantom phantom = makeLmPhantom({1, 1.0, {}});
    return phantom;
}

const Phantom& emPhantom()
{
    static const Phantom phantom = makeEmPhantom({1, 1.0, {}});
    return phantom;
}

TEST(LmPhantom, NetworkMatchesTruth)
{
    const Phantom& p = lmPhantom();
    const auto mask = maskFromVolume(*p.labels, "lm labels", 1);
    auto t0 = Clock::now();
    ThinningOptions options;
    options.minSpurLengthNm = 250.0; // two tube radii: surface bumps, not T-tubule branches (>= 700 nm here)
    ThinningReport report;
    const auto skeleton = skeletonize(*mask, options, &report);
    const double thinSeconds = secondsSince(t0);
    t0 = Clock::now();
    SkeletonGraphOptions graphOptions;
    graphOptions.longAxis = Vec3d(1, 0, 0);
    graphOptions.mask = mask;
    // One crossing can thin to two junctions a voxel or two apart: merge junctions closer
    // than a tube diameter (true junction-junction branches here are >= 700 nm).
    graphOptions.mergeJunctionsWithinNm = 250.0;
    const SkeletonGraph g = buildSkeletonGraph(*skeleton, graphOptions);
    const SkeletonSummary s = summarizeSkeleton(g);
    const double graphSeconds = secondsSince(t0);

    const auto& truth = p.truth;
    const double trueTotal = truth["total_length_nm"].get<double>();
    const double trueMean = trueTotal / double(truth["branches"].size());
    std::printf("[ skeleton ] lm: %llu mask voxels -> %llu skeleton voxels in %.3f s (graph %.3f s), %d spurs pruned\n",
                (unsigned long long)report.inputVoxels, (unsigned long long)report.skeletonVoxels, thinSeconds, graphSeconds,
                report.prunedSpurs);
    std::printf("[ skeleton ] lm: total %.0f nm (truth %.0f, %+.2f%%), mean branch %.0f nm (truth %.0f, %+.2f%%), median %.0f\n",
                s.totalLengthNm, trueTotal, 100 * (s.totalLengthNm / trueTotal - 1), s.meanBranchLengthNm, trueMean,
                100 * (s.meanBranchLengthNm / trueMean - 1), s.medianBranchLengthNm);
    std::printf("[ skeleton ] lm: branches %d (truth %zu), junctions %d (truth %d), endpoints %d (truth %d), cycles %d (truth %d), "
                "components %d (truth %d)\n", s.branches, truth["branches"].size(), s.junctions, truth["junctions"].get<int>(),
                s.endpoints, truth["endpoints"].get<int>(), s.cycles, truth["cycles"].get<int>(), s.components,
                truth["components"].get<int>());
    std::printf("[ skeleton ] lm: orientation %% per 10 deg:");
    for (double v : s.orientationHistogram) std::printf(" %.1f", v);
    std::printf("; 0-30 %.1f%%, 30-60 %.1f%%, 60-90 %.1f%%\n", s.orientationFractions[0], s.orientationFractions[1],
                s.orientationFractions[2]);

    EXPECT_NEAR(s.totalLengthNm / trueTotal, 1.0, 0.03);
    EXPECT_NEAR(s.meanBranchLengthNm / trueMean, 1.0, 0.05);
    EXPECT_EQ(s.junctions, truth["junctions"].get<int>());
    EXPECT_EQ(s.endpoints, truth["endpoints"].get<int>());
    EXPECT_EQ(s.components, truth["components"].get<int>());
    // Peak in the transverse bins, as the truth's.
    const auto peak = std::max_element(s.orientationHistogram.begin(), s.orientationHistogram.end()) - s.orientationHistogram.begin();
    EXPECT_GE(peak, 7);
    EXPECT_GT(s.orientationFractions[2], 60.0);
    // Topology of the network (cycles of the tube union) is kept.
    EXPECT_EQ(computeBettiNumbers(*mask).asArray(), computeBettiNumbers(*skeleton).asArray());
    EXPECT_EQ(computeBettiNumbers(*skeleton).b1, truth["independent_cycles"].get<int>());
    EXPECT_EQ(removablePoints(*skeleton, ThinningMode::Curve), 0);
}

TEST(EmPhantom, JsrSurfaceSkeletonIsTheMidSurface)
{
    const Phantom& p = emPhantom();
    const auto mask = maskFromVolume(*p.labels, "em labels", 2);
    ThinningOptions options;
    options.mode = ThinningMode::Surface;
    const auto t0 = Clock::now();
    const auto skeleton = skeletonize(*mask, options);
    const double seconds = secondsSince(t0);
    openvdb::FloatGrid::Ptr sdf;
    for (const auto& g : p.signedDistances)
        if (g->getName() == "sdf_ttubule") sdf = g;
    ASSERT_TRUE(sdf);
    const double h = voxelSizeNm(*mask).x();
    const double mid = p.truth["jsr_mid_offset_nm"].get<double>();
    auto acc = sdf->getConstAccessor();
    std::size_t n = 0, within = 0;
    double sum = 0.0, sumDeviation = 0.0;
    for (auto it = skeleton->cbeginValueOn(); it; ++it) {
        const double d = acc.getValue(it.getCoord());
        ++n;
        sum += d;
        sumDeviation += std::abs(d - mid);
        within += std::abs(d - mid) <= h;
    }
    ASSERT_GT(n, 100u);
    // The mask's middle layer (voxels within half a voxel of the mid-surface): about one
    // voxel per voxel of mid-surface area, to compare the skeleton's extent with.
    std::size_t middle = 0;
    for (auto it = mask->cbeginValueOn(); it; ++it) middle += std::abs(acc.getValue(it.getCoord()) - mid) <= 0.5 * h;
    std::printf("[ skeleton ] em jSR: %zu skeleton voxels, %zu mask voxels within half a voxel of the mid-surface\n", n, middle);
    const BettiNumbers before = computeBettiNumbers(*mask), after = computeBettiNumbers(*skeleton);
    std::printf("[ skeleton ] em jSR: %zu skeleton voxels in %.3f s; %.1f%% within one voxel (%.1f nm) of the mid-surface "
                "(sdf_ttubule = %.1f), mean |deviation| %.2f nm; mean distance to the T-tubule surface %.2f nm (paper: 20.9)\n",
                n, seconds, 100.0 * within / n, h, mid, sumDeviation / n, sum / n);
    std::printf("[ skeleton ] em jSR: betti (%lld,%lld,%lld) -> (%lld,%lld,%lld)\n", (long long)before.b0, (long long)before.b1,
                (long long)before.b2, (long long)after.b0, (long long)after.b1, (long long)after.b2);
    EXPECT_GE(double(within) / n, 0.95);
    EXPECT_NEAR(sum / n, mid, 1.5);
    EXPECT_EQ(before.asArray(), after.asArray());
    EXPECT_EQ(removablePoints(*skeleton, ThinningMode::Surface), 0);
}

// ---------------------------------------------------------------- outputs

std::string readText(const std::string& path)
{
    std::ifstream f(path);
    return std::string(std::istreambuf_iterator<char>(f), {});
}

TEST(SkeletonOutputs, WritersProduceReadableFilesWithProvenance)
{
    test::ScratchDir dir;
    auto mask = makeMask(Coord(60, 40, 14), [](double x, double y, double z) {
        return torusDistance(x - 19.5, y - 19.5, z - 6.5, 13) <= 3.5 ||
               segmentDistance(Vec3d(x, y, z), Vec3d(32.5, 19.5, 6.5), Vec3d(56, 19.5, 6.5)) <= 3.0;
    }, Vec3d(5.0));
    SkeletonGraphOptions options;
    options.mask = mask;
    const SkeletonGraph g = buildSkeletonGraph(*skeletonize(*mask), options);
    const SkeletonSummary s = summarizeSkeleton(g);
    writeGraphJson(g, s, dir.file("graph.json"));
    writeSwc(g, dir.file("skeleton.swc"));
    writeBranchCsv(g, dir.file("branches.csv"));
    writeOrientationHistogramCsv(s, dir.file("orientation.csv"));
    writeLengthHistogramCsv(s, dir.file("lengths.csv"));
    writeOrientationHistogramSvg(s, dir.file("orientation.svg"));
    writeLengthHistogramSvg(s, dir.file("lengths.svg"));

    const auto json = nlohmann::json::parse(readText(dir.file("graph.json")));
    EXPECT_TRUE(json.contains("provenance"));
    EXPECT_EQ(json["branches"].size(), g.branches.size());
    EXPECT_EQ(json["summary"]["junctions"], 1);
    for (const char* name : {"skeleton.swc", "branches.csv", "orientation.csv", "lengths.csv"})
        EXPECT_EQ(readText(dir.file(name)).rfind("# myomesh ", 0), 0u) << name;
    // SWC: one root, every parent defined before its child, the loop broken and noted.
    std::istringstream swc(readText(dir.file("skeleton.swc")));
    std::string line;
    int roots = 0, points = 0;
    bool noted = false;
    while (std::getline(swc, line)) {
        if (line.rfind("# loop broken", 0) == 0) noted = true;
        if (line.empty() || line[0] == '#') continue;
        std::istringstream f(line);
        int id, type, parent;
        double x, y, z, r;
        ASSERT_TRUE(f >> id >> type >> x >> y >> z >> r >> parent) << line;
        ++points;
        EXPECT_EQ(id, points);
        EXPECT_LT(parent, id);
        EXPECT_GT(r, 0.0);
        roots += parent == -1;
    }
    EXPECT_EQ(roots, 1);
    EXPECT_TRUE(noted);
    // CSV: header plus one row per branch, 15 columns.
    std::istringstream csv(readText(dir.file("branches.csv")));
    std::getline(csv, line);
    std::getline(csv, line);
    EXPECT_EQ(line.rfind("skeleton_id,branch_id,node_src,node_dst", 0), 0u);
    int rows = 0;
    while (std::getline(csv, line)) {
        ++rows;
        EXPECT_EQ(std::count(line.begin(), line.end(), ','), 14) << line;
    }
    EXPECT_EQ(rows, int(g.branches.size()));
    const std::string svg = readText(dir.file("lengths.svg"));
    EXPECT_NE(svg.find("<metadata>myomesh"), std::string::npos);
    EXPECT_EQ(svg.find("<!--"), std::string::npos); // a command line's "--" would break a comment
    EXPECT_NE(svg.find("median"), std::string::npos);
    EXPECT_NE(svg.find("branch length (nm)"), std::string::npos);
    EXPECT_NE(readText(dir.file("orientation.svg")).find("angle to the long axis (degrees)"), std::string::npos);
}

// ---------------------------------------------------------------- masks

void expectMaskError(const std::string& path, int label, const std::string& words)
{
    try {
        readMask(path, label);
        ADD_FAILURE() << path << ": no error, expected '" << words << "'";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
        EXPECT_EQ(e.subject(), path);
    }
}

WriteOptions as(SampleType type)
{
    WriteOptions options;
    options.sampleType = type;
    return options;
}

TEST(ReadMask, FormatsLabelsAndErrors)
{
    test::ScratchDir dir;
    auto dense = [](const std::function<float(int, int, int)>& value) {
        auto grid = openvdb::FloatGrid::create(0.0f);
        grid->setTransform(makeTransformNm(Vec3d(2.0)));
        auto acc = grid->getAccessor();
        for (int z = 0; z < 10; ++z)
            for (int y = 0; y < 10; ++y)
                for (int x = 0; x < 10; ++x) acc.setValueOn(Coord(x, y, z), value(x, y, z));
        setVolumeIndexBox(*grid, openvdb::CoordBBox(Coord(0), Coord(9)));
        return grid;
    };
    auto cube = [](int x, int y, int z) { return x > 2 && x < 7 && y > 2 && y < 7 && z > 2 && z < 7; };
    // 0/255 TIFF, a label MRC, a bool VDB.
    writeVolume(*dense([&](int x, int y, int z) { return cube(x, y, z) ? 255.0f : 0.0f; }), dir.file("mask.tif"),
                as(SampleType::UInt8));
    auto m = readMask(dir.file("mask.tif"));
    EXPECT_EQ(m->activeVoxelCount(), 64u);
    EXPECT_NEAR(voxelSizeNm(*m).x(), 2.0, 1e-6);
    writeVolume(*dense([&](int x, int y, int z) { return cube(x, y, z) ? 2.0f : x < 2 ? 1.0f : 0.0f; }), dir.file("labels.mrc"),
                as(SampleType::Int16));
    EXPECT_EQ(readMask(dir.file("labels.mrc"), 2)->activeVoxelCount(), 64u);
    EXPECT_EQ(readMask(dir.file("labels.mrc"), 1)->activeVoxelCount(), 200u);
    expectMaskError(dir.file("labels.mrc"), -1, "pick one with --label");
    expectMaskError(dir.file("labels.mrc"), 5, "no voxel has label 5");
    writeVolume(*convertVolume(*dense([&](int x, int y, int z) { return float(cube(x, y, z)); }), VolumeValueType::Bool),
                dir.file("mask.vdb"));
    EXPECT_EQ(readMask(dir.file("mask.vdb"))->activeVoxelCount(), 64u);
    // Errors.
    writeVolume(*dense([](int, int, int) { return 0.0f; }), dir.file("empty.tif"), as(SampleType::UInt8));
    expectMaskError(dir.file("empty.tif"), -1, "the mask has no foreground voxels");
    writeVolume(*dense([](int, int, int) { return 1.0f; }), dir.file("full.mrc"), as(SampleType::UInt8));
    expectMaskError(dir.file("full.mrc"), -1, "every voxel is foreground: a mask needs background");
    writeVolume(*dense([](int x, int y, int z) { return float(x * 100 + y * 10 + z) * 0.37f; }), dir.file("grey.mrc"));
    expectMaskError(dir.file("grey.mrc"), -1, "looks like a grey-level image");
    writeVolume(*dense([](int x, int y, int z) { return float(x * 100 + y * 10 + z); }), dir.file("grey16.tif"),
                as(SampleType::UInt16));
    expectMaskError(dir.file("grey16.tif"), -1, "looks like a grey-level image");
}

// Timing on a 256^3 random-tube mask (run with --gtest_also_run_disabled_tests).
// MYOMESH_TUBES256_OUT=FILE also writes the mask (tools/bench/run_skeleton.sh).
TEST(Thinning, DISABLED_RandomTubes256)
{
    const auto mask = randomTubes(5, 256, 120, 4.0);
    if (const char* out = std::getenv("MYOMESH_TUBES256_OUT")) {
        setVolumeIndexBox(*mask, openvdb::CoordBBox(Coord(0), Coord(255)));
        writeVolume(*mask, out);
    }
    auto t0 = Clock::now();
    ThinningReport report;
    const auto skeleton = skeletonize(*mask, {}, &report);
    const double seconds = secondsSince(t0);
    t0 = Clock::now();
    const SkeletonGraph g = buildSkeletonGraph(*skeleton, {});
    std::printf("[ skeleton ] 256^3 tubes: %llu -> %llu voxels, %d passes, thinning %.3f s, graph %.3f s, %zu branches\n",
                (unsigned long long)report.inputVoxels, (unsigned long long)report.skeletonVoxels, report.passes, seconds,
                secondsSince(t0), g.branches.size());
    t0 = Clock::now();
    const auto b = computeBettiNumbers(*mask);
    std::printf("[ skeleton ] betti of the mask (%lld,%lld,%lld) in %.3f s\n", (long long)b.b0, (long long)b.b1, (long long)b.b2,
                secondsSince(t0));
}

} // namespace

TEST(SkeletonGraph, SheetHalfThicknessIsExactOnBothSidesOfTheMiddle)
{
    // Axis-aligned and tilted slabs T voxels thick: every voxel of the slab, centred or not,
    // measures T / 2 voxels (axis-aligned), where the nearest-background radius is up to half
    // a voxel low.
    for (int thickness : {4, 5}) {
        openvdb::BoolGrid mask(false);
        mask.setTransform(openvdb::math::Transform::createLinearTransform(3.5));
        auto acc = mask.getAccessor();
        for (int x = 0; x < thickness; ++x)
            for (int y = -20; y <= 20; ++y)
                for (int z = -20; z <= 20; ++z) acc.setValue(openvdb::Coord(x, y, z), true);
        for (int x = 0; x < thickness; ++x) {
            const openvdb::Coord c(x, 0, 0);
            EXPECT_NEAR(myomesh::localHalfThicknessNm(mask, c), 3.5 * thickness / 2.0, 1e-9) << thickness << " " << x;
            const double nearest = myomesh::localRadiusNm(mask, c);
            EXPECT_LE(nearest, 3.5 * thickness / 2.0 + 1e-9);
        }
        // Off the middle of an even slab the nearest-background radius is half a voxel low.
        if (thickness == 4) { EXPECT_NEAR(myomesh::localRadiusNm(mask, openvdb::Coord(1, 0, 0)), 3.5 * 1.5, 1e-9); }
    }
    // A slab 6 voxels thick tilted about z by 30 degrees: within a voxel of the truth.
    openvdb::BoolGrid tilted(false);
    tilted.setTransform(openvdb::math::Transform::createLinearTransform(1.0));
    auto acc = tilted.getAccessor();
    const double c30 = std::cos(M_PI / 6), s30 = std::sin(M_PI / 6);
    for (int x = -20; x <= 20; ++x)
        for (int y = -20; y <= 20; ++y)
            for (int z = -10; z <= 10; ++z)
                if (std::abs(c30 * x + s30 * y) < 3.0) acc.setValue(openvdb::Coord(x, y, z), true);
    double sum = 0;
    int n = 0;
    for (int y = -6; y <= 6; ++y)
        for (int x = -6; x <= 6; ++x)
            if (std::abs(c30 * x + s30 * y) < 0.6) sum += myomesh::localHalfThicknessNm(tilted, openvdb::Coord(x, y, 0)), ++n;
    ASSERT_GT(n, 0);
    EXPECT_NEAR(sum / n, 3.0, 0.5);
}
