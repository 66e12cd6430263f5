// Tests of the segmentation stage: seed files, automatic seeds, seed classification,
// multi-seeded fast marching (Eikonal accuracy, anisotropic voxels, competition, merging,
// determinism, errors), the paper's em-dyad recipe on the EM phantom against its truth, and
// the real cryo-ET microtubule crop.
#include "segment/blur_model_fit.h"
#include "segment/multi_seeded_fast_marching.h"
#include "segment/seeds.h"
#include "segment/segment_em_dyad.h"

#include "core/error.h"
#include "core/progress.h"
#include "core/volume.h"
#include "io/volume_file.h"
#include "phantom/phantom.h"
#include "preprocess/bilateral_filter.h"
#include "test_support.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>

namespace {

using namespace myomesh;
using openvdb::Coord;
using openvdb::CoordBBox;
using openvdb::FloatGrid;
using openvdb::Int32Grid;
using openvdb::Vec3d;

struct Quiet {
    Quiet() { setQuiet(true); }
} quietForTests;

// --- helpers ---------------------------------------------------------------------------

FloatGrid::Ptr denseGrid(const Coord& dims, const std::function<float(int, int, int)>& f, const Vec3d& voxel = Vec3d(1.0))
{
    initializeOpenVdb();
    auto grid = FloatGrid::create(0.0f);
    grid->setTransform(makeTransformNm(voxel));
    grid->setName("image");
    auto acc = grid->getAccessor();
    for (int k = 0; k < dims.z(); ++k)
        for (int j = 0; j < dims.y(); ++j)
            for (int i = 0; i < dims.x(); ++i) acc.setValueOn(Coord(i, j, k), f(i, j, k));
    setVolumeIndexBox(*grid, CoordBBox(Coord(0), dims - Coord(1)));
    return grid;
}

FloatGrid::Ptr uniformGrid(const Coord& dims, const Vec3d& voxel = Vec3d(1.0))
{
    return denseGrid(dims, [](int, int, int) { return 1.0f; }, voxel);
}

Seed seedAt(const openvdb::GridBase& grid, const Coord& c, const std::string& cls)
{
    return {grid.transform().indexToWorld(c), cls};
}

float timeAt(const SegmentationResult& r, const Coord& c)
{
    float t = -1.0f;
    EXPECT_TRUE(r.arrivalTime->tree().probeValue(c, t)) << c;
    return t;
}

// Dice of {ours == a} against {truth == b} over the truth's index box.
double dice(const Int32Grid& ours, int a, const Int32Grid& truth, int b)
{
    const CoordBBox box = volumeIndexBox(truth);
    auto oa = ours.getConstAccessor();
    auto ta = truth.getConstAccessor();
    double both = 0, nOurs = 0, nTruth = 0;
    for (auto it = box.begin(); it; ++it) {
        const bool x = oa.getValue(*it) == a, y = ta.getValue(*it) == b;
        both += x && y, nOurs += x, nTruth += y;
    }
    return nOurs + nTruth > 0 ? 2.0 * both / (nOurs + nTruth) : 1.0;
}

// Fraction of the voxels of truth label b that we label a.
double fractionLabelled(const Int32Grid& ours, int a, const Int32Grid& truth, int b)
{
    const CoordBBox box = volumeIndexBox(truth);
    auto oa = ours.getConstAccessor();
    auto ta = truth.getConstAccessor();
    double hit = 0, n = 0;
    for (auto it = box.begin(); it; ++it)
        if (ta.getValue(*it) == b) n += 1, hit += oa.getValue(*it) == a;
    return n > 0 ? hit / n : 0.0;
}

// 6-connected components of the voxels with value == label.
int components(const Int32Grid& labels, int label)
{
    std::map<Coord, bool> seen;
    std::vector<Coord> voxels;
    for (auto it = labels.cbeginValueOn(); it; ++it)
        if (*it == label) voxels.push_back(it.getCoord());
    auto acc = labels.getConstAccessor();
    std::set<Coord> visited;
    int count = 0;
    for (const Coord& c : voxels) {
        if (visited.count(c)) continue;
        ++count;
        std::vector<Coord> stack{c};
        visited.insert(c);
        while (!stack.empty()) {
            const Coord v = stack.back();
            stack.pop_back();
            for (const Coord& d : {Coord(1, 0, 0), Coord(-1, 0, 0), Coord(0, 1, 0), Coord(0, -1, 0), Coord(0, 0, 1), Coord(0, 0, -1)}) {
                const Coord w = v + d;
                int value;
                if (acc.probeValue(w, value) && value == label && visited.insert(w).second) stack.push_back(w);
            }
        }
    }
    return count;
}

template <typename F>
void expectError(F&& f, const std::string& subject, const std::string& fragment)
{
    try {
        f();
        ADD_FAILURE() << "expected an Error containing '" << fragment << "'";
    } catch (const Error& e) {
        EXPECT_EQ(e.subject(), subject) << e.what();
        EXPECT_NE(e.problem().find(fragment), std::string::npos) << "message: " << e.problem();
    }
}

// --- fast marching: accuracy -----------------------------------------------------------

// First-order upwind Eikonal, unit speed, one seed at a corner of a 51^3 uniform volume.
// Along an axis the scheme is exact; off the axes it overestimates the distance (the
// point source is not resolved by one-sided differences): measured 2.4 % along the face
// diagonal and 3.9 % along the body diagonal at 50 voxels; we assert < 5 % there. The
// node-weighted update gives the L1 (city-block) distance exactly.
TEST(FastMarching, EikonalAccuracyUnitSpeed)
{
    auto image = uniformGrid(Coord(51));
    const std::vector<SegmentClass> classes = {{"a", 1}};
    const auto r = multiSeededFastMarching(*image, {seedAt(*image, Coord(0), "a")}, classes);
    EXPECT_EQ(r.classes[0].voxels, 51u * 51u * 51u);
    EXPECT_EQ(r.boundaryVoxels, 0u);
    const double axis = timeAt(r, Coord(50, 0, 0));
    const double face = timeAt(r, Coord(35, 35, 0)), faceTrue = 35.0 * std::sqrt(2.0);
    const double body = timeAt(r, Coord(29, 29, 29)), bodyTrue = 29.0 * std::sqrt(3.0);
    const double axisErr = std::abs(axis - 50.0) / 50.0, faceErr = (face - faceTrue) / faceTrue,
                 bodyErr = (body - bodyTrue) / bodyTrue;
    std::cout << "[ eikonal  ] relative error at ~50 voxels: axis " << axisErr << ", face diagonal " << faceErr
              << ", body diagonal " << bodyErr << "\n";
    EXPECT_LT(axisErr, 1e-6);
    EXPECT_GT(faceErr, 0.0); // first order upwind overestimates off-axis
    EXPECT_LT(faceErr, 0.05);
    EXPECT_GT(bodyErr, 0.0);
    EXPECT_LT(bodyErr, 0.05);
    // Everywhere: never below the true distance; the worst relative error (along the body
    // diagonal) falls with the distance r: measured 11.7 % beyond 10 voxels, 7.5 % beyond 20,
    // 4.6 % beyond 40 (about r^-0.6).
    double worst10 = 0.0, worst20 = 0.0, worst40 = 0.0;
    for (auto it = r.arrivalTime->cbeginValueOn(); it; ++it) {
        const double d = it.getCoord().asVec3d().length();
        EXPECT_GE(*it, d * (1.0 - 1e-6)) << it.getCoord();
        const double e = d > 0.0 ? (*it - d) / d : 0.0;
        if (d >= 10.0) worst10 = std::max(worst10, e);
        if (d >= 20.0) worst20 = std::max(worst20, e);
        if (d >= 40.0) worst40 = std::max(worst40, e);
    }
    std::cout << "[ eikonal  ] worst relative error beyond 10, 20, 40 voxels: " << worst10 << ", " << worst20 << ", "
              << worst40 << "\n";
    EXPECT_LT(worst10, 0.13);
    EXPECT_LT(worst20, 0.08);
    EXPECT_LT(worst40, 0.05);

    FastMarchingOptions nodeWeighted;
    nodeWeighted.update = ArrivalUpdate::NodeWeighted;
    const auto d = multiSeededFastMarching(*image, {seedAt(*image, Coord(0), "a")}, classes, nodeWeighted);
    EXPECT_FLOAT_EQ(timeAt(d, Coord(35, 35, 0)), 70.0f);
    EXPECT_FLOAT_EQ(timeAt(d, Coord(29, 29, 29)), 87.0f);
}

// Seeds at the centres of all 8000 leaves of a 160^3 volume: every leaf has its block from
// the start, and the blocks retire as the time passes their corners, so the arena packs the
// live blocks into fewer chunks several times while the march goes on. With unit speed the
// time field is the tiling of one leaf's (a voxel's time comes from its own seed's side; at
// equal distances the neighbour leaf's voxels have the same times), so every voxel must have
// exactly the time of the march on that one leaf, whatever was moved where.
TEST(FastMarching, BlocksPackedDuringTheMarchKeepTheirState)
{
    const std::vector<SegmentClass> classes = {{"a", 1}};
    auto cell = uniformGrid(Coord(8));
    const auto one = multiSeededFastMarching(*cell, {seedAt(*cell, Coord(4), "a")}, classes);
    auto big = uniformGrid(Coord(160));
    std::vector<Seed> seeds;
    for (int k = 4; k < 160; k += 8)
        for (int j = 4; j < 160; j += 8)
            for (int i = 4; i < 160; i += 8) seeds.push_back(seedAt(*big, Coord(i, j, k), "a"));
    const auto r = multiSeededFastMarching(*big, seeds, classes);
    EXPECT_EQ(r.classes[0].voxels, 160u * 160u * 160u);
    EXPECT_EQ(r.classes[0].seeds, 8000u);
    std::size_t compared = 0;
    for (auto it = r.arrivalTime->cbeginValueOn(); it; ++it, ++compared) {
        const Coord c = it.getCoord();
        ASSERT_EQ(*it, timeAt(one, Coord(c.x() % 8, c.y() % 8, c.z() % 8))) << c;
    }
    EXPECT_EQ(compared, 160u * 160u * 160u);
}

TEST(FastMarching, AnisotropicVoxels)
{
    auto image = uniformGrid(Coord(21, 21, 21), Vec3d(1.0, 1.0, 3.0));
    const std::vector<SegmentClass> classes = {{"a", 1}};
    const auto r = multiSeededFastMarching(*image, {seedAt(*image, Coord(10, 10, 0), "a")}, classes);
    // Along z the time is the distance in nm: 3 nm per voxel.
    for (int k = 1; k <= 20; ++k) EXPECT_NEAR(timeAt(r, Coord(10, 10, k)), 3.0 * k, 1e-4 * k) << k;
    EXPECT_NEAR(timeAt(r, Coord(20, 10, 0)), 10.0, 1e-5);
    // Off axis (10 nm in x, 30 nm in z): within the first-order bound.
    const double t = timeAt(r, Coord(20, 10, 10)), truth = std::hypot(10.0, 30.0);
    EXPECT_GE(t, truth * (1 - 1e-6));
    EXPECT_LT(t, truth * 1.10);
    const double voxelVolume = 3.0;
    EXPECT_DOUBLE_EQ(r.classes[0].volumeNm3, double(21 * 21 * 21) * voxelVolume);
}

// --- fast marching: competition and merging ------------------------------------------------

TEST(FastMarching, CompetingFrontsSplitAlongTheBisector)
{
    auto image = uniformGrid(Coord(41, 31, 31));
    const std::vector<SegmentClass> classes = {{"left", 1}, {"right", 2}};
    // Seeds at x = 8 and x = 31: the bisecting plane is x = 19.5.
    const std::vector<Seed> seeds = {seedAt(*image, Coord(8, 15, 15), "left"), seedAt(*image, Coord(31, 12, 17), "right")};
    const Vec3d a(8, 15, 15), b(31, 12, 17), n = (b - a).unit();
    const double mid = n.dot(0.5 * (a + b));
    // The default: the voxels where the two fronts meet are boundary voxels, a layer along the bisector.
    const auto split = multiSeededFastMarching(*image, seeds, classes);
    for (auto it = split.labels->cbeginValueOn(); it; ++it)
        if (*it < 0) { EXPECT_LE(std::abs(n.dot(it.getCoord().asVec3d()) - mid), 1.5) << it.getCoord(); }
    EXPECT_EQ(split.reachedVoxels, 41u * 31u * 31u);
    EXPECT_GT(split.boundaryVoxels, 0u);
    // ContactVoxels::Class: every voxel goes to the front that reaches it first.
    FastMarchingOptions options;
    options.contact = ContactVoxels::Class;
    const auto r = multiSeededFastMarching(*image, seeds, classes, options);
    std::uint64_t wrong = 0;
    for (auto it = r.labels->cbeginValueOn(); it; ++it) {
        const double s = n.dot(it.getCoord().asVec3d()) - mid; // signed distance to the bisector
        if (*it == 1) { EXPECT_LE(s, 1.0) << it.getCoord(); }
        if (*it == 2) { EXPECT_GE(s, -1.0) << it.getCoord(); }
        wrong += (*it == 1 && s > 0.5) || (*it == 2 && s < -0.5);
    }
    EXPECT_EQ(r.reachedVoxels, 41u * 31u * 31u);
    EXPECT_EQ(r.boundaryVoxels, 0u);
    EXPECT_EQ(r.classes[0].voxels + r.classes[1].voxels, 41u * 31u * 31u);
    EXPECT_EQ(r.classes[0].voxels + r.classes[1].voxels, split.classes[0].voxels + split.classes[1].voxels + split.boundaryVoxels);
    EXPECT_EQ(components(*r.labels, 1), 1);
    EXPECT_EQ(components(*r.labels, 2), 1);
    std::cout << "[ compete  ] voxels more than half a voxel on the wrong side: " << wrong << "\n";
}

TEST(FastMarching, FrontsOfOneClassMerge)
{
    auto image = uniformGrid(Coord(41, 21, 21));
    const std::vector<SegmentClass> classes = {{"a", 5}};
    const auto r = multiSeededFastMarching(
        *image, {seedAt(*image, Coord(5, 10, 10), "a"), seedAt(*image, Coord(35, 10, 10), "a")}, classes);
    EXPECT_EQ(r.classes[0].voxels, 41u * 21u * 21u);
    EXPECT_EQ(r.boundaryVoxels, 0u);
    EXPECT_EQ(components(*r.labels, 5), 1);
    EXPECT_EQ(r.classes[0].seeds, 2u);
    // The time is the distance to the nearer seed.
    EXPECT_NEAR(timeAt(r, Coord(20, 10, 10)), 15.0, 1e-5);
    EXPECT_NEAR(timeAt(r, Coord(38, 10, 10)), 3.0, 1e-5);
    EXPECT_EQ(r.labels->metaValue<std::string>("class_5"), "a");
    EXPECT_EQ(r.labels->getName(), "labels");
    auto mask = classMask(*r.labels, 5);
    EXPECT_EQ(mask->activeVoxelCount(), 41u * 21u * 21u);
}

TEST(FastMarching, IntensityRangeAndEdgesStopTheFront)
{
    // A bright slab x in [10, 20] in a dark volume: a class restricted to the bright range
    // fills exactly the slab; its boundary voxels are the first dark voxels it reached.
    auto image = denseGrid(Coord(31, 11, 11), [](int i, int, int) { return i >= 10 && i <= 20 ? 1.0f : 0.0f; });
    const std::vector<SegmentClass> classes = {{"slab", 1, 0.5, 2.0}};
    const auto r = multiSeededFastMarching(*image, {seedAt(*image, Coord(15, 5, 5), "slab")}, classes);
    EXPECT_EQ(r.classes[0].voxels, 11u * 11u * 11u);
    EXPECT_EQ(r.classes[0].boundaryVoxels, 2u * 11u * 11u);
    auto acc = r.labels->getConstAccessor();
    EXPECT_EQ(acc.getValue(Coord(9, 5, 5)), -1);
    EXPECT_EQ(acc.getValue(Coord(8, 5, 5)), 0);
    EXPECT_FALSE(acc.isValueOn(Coord(8, 5, 5)));
    // The speed at the edge is exp(-alpha 127.5) (half the [0, 255] step per voxel).
    auto speed = fastMarchingSpeed(*image, 0.1);
    EXPECT_NEAR(speed->tree().getValue(Coord(10, 5, 5)), std::exp(-12.75), 1e-7);
    EXPECT_NEAR(speed->tree().getValue(Coord(15, 5, 5)), 1.0, 1e-7);
}

TEST(FastMarching, ThinSheetBetweenTwoClassesKeepsItsVolume)
{
    // A sheet 4.6 voxels thick (the EM phantom's jSR: 16 nm at 3.5 nm) between a bright and a
    // dark class, inclined to the grid, the image blurred with sigma = 1 voxel; each class's
    // range ends at the midpoints of the levels (where a blurred edge is). The truth: the voxel
    // centres within the slab. Where a front of an outer class reaches one of the sheet's edge
    // voxels first, the voxel is still the sheet's (the old rule froze it as that class's
    // boundary voxel), and the sheet's voxels next to the outer classes count.
    const Vec3d n = Vec3d(1.0, 0.35, 0.2).unit(), centre(20.0, 12.0, 12.0);
    const double half = 2.3;
    auto distance = [&](int i, int j, int k) { return n.dot(Vec3d(i, j, k) - centre); };
    auto phi = [](double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); };
    auto image = denseGrid(Coord(41, 25, 25), [&](int i, int j, int k) {
        const double d = distance(i, j, k);
        return float(1.0 * (1.0 - phi(d + half)) + 0.5 * (phi(d + half) - phi(d - half)));
    });
    const std::vector<SegmentClass> classes = {
        {"bright", 1, 0.75, INFINITY}, {"sheet", 2, 0.25, 0.75}, {"dark", 3, -INFINITY, 0.25}};
    std::vector<Seed> seeds = {seedAt(*image, Coord(4, 12, 12), "bright"), seedAt(*image, Coord(36, 12, 12), "dark"),
                               seedAt(*image, Coord(20, 12, 12), "sheet"), seedAt(*image, Coord(20, 3, 20), "sheet"),
                               seedAt(*image, Coord(20, 21, 4), "sheet")};
    for (std::size_t s = 2; s < seeds.size(); ++s) ASSERT_LT(std::abs(n.dot(seeds[s].positionNm - centre)), half);
    // With the default contact rule the sheet loses its contact layers, about a voxel on each face.
    const auto layered = multiSeededFastMarching(*image, seeds, classes);
    FastMarchingOptions options;
    options.contact = ContactVoxels::Class;
    const auto r = multiSeededFastMarching(*image, seeds, classes, options);
    std::uint64_t truth[4] = {0, 0, 0, 0}, agree = 0;
    auto acc = r.labels->getConstAccessor();
    for (int i = 0; i < 41; ++i)
        for (int j = 0; j < 25; ++j)
            for (int k = 0; k < 25; ++k) {
                const double d = distance(i, j, k);
                const int t = d < -half ? 1 : d < half ? 2 : 3;
                ++truth[t];
                agree += acc.getValue(Coord(i, j, k)) == t;
            }
    const double sheet = double(r.classes[1].voxels);
    std::cout << "[ sheet    ] sheet " << sheet << " voxels, truth " << truth[2] << " (" << 100.0 * (sheet / truth[2] - 1.0)
              << " %); bright " << r.classes[0].voxels << " / " << truth[1] << ", dark " << r.classes[2].voxels << " / "
              << truth[3] << "; boundary voxels " << r.boundaryVoxels << "; labels as the truth's: " << agree << "\n";
    EXPECT_NEAR(sheet / double(truth[2]), 1.0, 0.03);
    EXPECT_LT(double(layered.classes[1].voxels) / double(truth[2]), 0.8);
    EXPECT_NEAR(double(r.classes[0].voxels) / double(truth[1]), 1.0, 0.02);
    EXPECT_NEAR(double(r.classes[2].voxels) / double(truth[3]), 1.0, 0.02);
    // Every voxel is in the range of one class, so every voxel ends as a class voxel.
    EXPECT_EQ(r.boundaryVoxels, 0u);
    EXPECT_EQ(r.reachedVoxels, 41u * 25u * 25u);
    EXPECT_EQ(components(*r.labels, 2), 1);
}

TEST(FastMarching, VoxelsOutsideEveryRangeAreBoundaryVoxels)
{
    // A bright ball (radius 6, blurred) in a dark volume; one class over the bright half of
    // the range: its voxels are the voxel centres brighter than the midpoint, and the first
    // voxels past it are its boundary voxels (no other class takes them), outside the class.
    auto image = denseGrid(Coord(25, 25, 25), [](int i, int j, int k) {
        const double r = (Vec3d(i, j, k) - Vec3d(12.0)).length();
        return float(0.5 * std::erfc((r - 6.0) / std::sqrt(2.0)));
    });
    const auto r = multiSeededFastMarching(*image, {seedAt(*image, Coord(12), "ball")}, {{"ball", 1, 0.5, INFINITY}});
    std::uint64_t above = 0;
    for (auto it = image->cbeginValueOn(); it; ++it) above += *it >= 0.5f;
    EXPECT_EQ(r.classes[0].voxels, above);
    const double ball = 4.0 / 3.0 * M_PI * 216.0;
    EXPECT_NEAR(double(r.classes[0].voxels) / ball, 1.0, 0.03);
    EXPECT_GT(r.classes[0].boundaryVoxels, 0u);
    for (auto it = r.labels->cbeginValueOn(); it; ++it)
        if (*it < 0) { EXPECT_LT(image->tree().getValue(it.getCoord()), 0.5f); }
}

// --- errors ---------------------------------------------------------------------------------

TEST(FastMarching, BadInput)
{
    auto image = denseGrid(Coord(10), [](int i, int, int) { return float(i); });
    const std::vector<SegmentClass> classes = {{"ttubule", 1, -1.0, 3.0}, {"jsr", 2}, {"background", 3}};
    expectError([&] { multiSeededFastMarching(*image, {}, classes); }, "(seeds)", "no seeds");
    expectError([&] { multiSeededFastMarching(*image, {{Vec3d(1, 1, 1), "jsr"}, {Vec3d(2, 2, 2), "jsr"}, {Vec3d(40, 2, 2), "jsr"}}, classes); },
                "(seeds)", "seed 3 at (40, 2, 2) nm is outside the volume");
    expectError([&] { multiSeededFastMarching(*image, {{Vec3d(1, 1, 1), "foo"}}, classes); }, "(seeds)",
                "unknown class 'foo' (classes: ttubule, jsr, background)");
    expectError([&] { multiSeededFastMarching(*image, {{Vec3d(5, 1, 1), "ttubule"}, {Vec3d(7, 1, 1), "ttubule"}}, classes); },
                "(seeds)", "class 'ttubule': its intensity range [-1, 3] admits none of its seeds");
    expectError([&] { multiSeededFastMarching(*image, {{Vec3d(1, 1, 1), "jsr"}}, {{"a", 1}, {"a", 2}}); }, "--classes",
                "given twice");
    expectError([&] { multiSeededFastMarching(*image, {{Vec3d(1, 1, 1), "a"}}, {{"a", 0}}); }, "--classes", "label must be > 0");
    FastMarchingOptions bad;
    bad.alpha = -1.0;
    expectError([&] { multiSeededFastMarching(*image, {{Vec3d(1, 1, 1), "jsr"}}, classes, bad); }, "--alpha", ">= 0");
    // A seed in an inactive voxel of a sparse volume is outside it too.
    image->tree().setValueOff(Coord(4, 4, 4));
    expectError([&] { multiSeededFastMarching(*image, {{Vec3d(4, 4, 4), "jsr"}}, classes); }, "(seeds)",
                "seed 1 at (4, 4, 4) nm is outside the volume");
}

// --- seed files -----------------------------------------------------------------------------

TEST(Seeds, CsvAndJsonRoundTrip)
{
    test::ScratchDir dir;
    const std::vector<Seed> seeds = {{Vec3d(1.5, -2.25, 3.0e3), "ttubule"}, {Vec3d(0.1, 0.2, 0.3), "jsr"}, {Vec3d(7, 8, 9), ""}};
    writeSeeds(dir.file("s.csv"), seeds);
    std::ifstream in(dir.file("s.csv"));
    std::string first, second;
    std::getline(in, first);
    std::getline(in, second);
    EXPECT_EQ(first.rfind("# myomesh ", 0), 0u) << first;
    EXPECT_EQ(second, "x_nm,y_nm,z_nm,class");
    const auto back = readSeeds(dir.file("s.csv"));
    ASSERT_EQ(back.size(), seeds.size());
    for (std::size_t i = 0; i < seeds.size(); ++i) {
        EXPECT_EQ(back[i].positionNm, seeds[i].positionNm);
        EXPECT_EQ(back[i].className, seeds[i].className);
    }

    // Voxel indices, converted with the volume's transform (2 x 2 x 5 nm, origin 10 nm).
    auto xform = makeTransformNm(Vec3d(2, 2, 5), Vec3d(10, 0, 0));
    {
        std::ofstream f(dir.file("idx.csv"));
        f << "# hand-made\n\ni,j,k,class\n1,2,3,jsr\n 0 , 0 , 0 , background \n";
    }
    const auto idx = readSeeds(dir.file("idx.csv"), xform.get());
    ASSERT_EQ(idx.size(), 2u);
    EXPECT_EQ(idx[0].positionNm, Vec3d(12, 4, 15));
    EXPECT_EQ(idx[1].className, "background");
    {
        std::ofstream f(dir.file("s.json"));
        f << R"({"seeds": [{"x_nm": 1.5, "y_nm": 2, "z_nm": 3, "class": "ttubule"}, {"index": [1, 2, 3], "class": "jsr"}]})";
    }
    const auto js = readSeeds(dir.file("s.json"), xform.get());
    ASSERT_EQ(js.size(), 2u);
    EXPECT_EQ(js[0].positionNm, Vec3d(1.5, 2, 3));
    EXPECT_EQ(js[0].className, "ttubule");
    EXPECT_EQ(js[1].positionNm, Vec3d(12, 4, 15));
}

TEST(Seeds, BadFiles)
{
    test::ScratchDir dir;
    auto write = [&](const std::string& name, const std::string& text) {
        std::ofstream(dir.file(name)) << text;
        return dir.file(name);
    };
    std::string p = write("a.csv", "x,y,z,class\n1,2,3,a\n");
    expectError([&] { readSeeds(p); }, p, "line 1: expected the header x_nm,y_nm,z_nm,class");
    p = write("b.csv", "# c\nx_nm,y_nm,z_nm,class\n1,2,3,a\n1,2\n");
    expectError([&] { readSeeds(p); }, p, "line 4: expected 4 fields");
    p = write("c.csv", "x_nm,y_nm,z_nm,class\n1,2,3,a\n1,abc,3,a\n");
    expectError([&] { readSeeds(p); }, p, "line 3: field 2 ('abc') is not a finite number");
    p = write("d.csv", "x_nm,y_nm,z_nm,class\nnan,2,3,a\n");
    expectError([&] { readSeeds(p); }, p, "line 2: field 1");
    p = write("e.csv", "i,j,k,class\n1,2,3,a\n");
    expectError([&] { readSeeds(p); }, p, "line 1: seeds given as voxel indices need the volume's voxel size");
    auto xform = makeTransformNm(Vec3d(1));
    p = write("f.csv", "i,j,k,class\n1,2.5,3,a\n");
    expectError([&] { readSeeds(p, xform.get()); }, p, "line 2: field 2 ('2.5') is not an integer voxel index");
    p = write("g.csv", "# only a comment\n");
    expectError([&] { readSeeds(p); }, p, "no header line");
    p = write("h.json", "{\"seeds\": [1, 2");
    expectError([&] { readSeeds(p); }, p, "not valid JSON");
    p = write("i.json", "{\"points\": []}");
    expectError([&] { readSeeds(p); }, p, "\"seeds\" array");
    p = write("j.json", "{\"seeds\": [{\"x_nm\": 1, \"y_nm\": 2, \"class\": \"a\"}]}");
    expectError([&] { readSeeds(p); }, p, "seed 1: \"z_nm\" missing");
    p = write("k.json", "{\"seeds\": [{\"index\": [1, 2], \"class\": \"a\"}]}");
    expectError([&] { readSeeds(p, xform.get()); }, p, "seed 1: \"index\" must be an array of 3 integers");
    expectError([&] { readSeeds(dir.file("missing.csv")); }, dir.file("missing.csv"), "cannot open");
    expectError([&] { writeSeeds(dir.file("nofolder/x.csv"), {}); }, dir.file("nofolder/x.csv"), "does not exist");
    expectError([&] { writeSeeds(dir.file("x.csv"), {{Vec3d(0), "a,b"}}); }, dir.file("x.csv"), "contains a comma");
}

// --- automatic seeds and classification -------------------------------------------------------

TEST(Seeds, DetectsBlobCentresAndClassifies)
{
    // Three Gaussian blobs on a mid-grey background: two bright (1.0), one dark (0.0).
    const std::vector<std::pair<Vec3d, double>> blobs = {{Vec3d(8, 8, 8), 1.0}, {Vec3d(22, 9, 10), 1.0}, {Vec3d(15, 22, 12), 0.0}};
    auto image = denseGrid(Coord(31, 31, 21), [&](int i, int j, int k) {
        double v = 0.5;
        for (const auto& b : blobs) v += (b.second - 0.5) * std::exp(-(Vec3d(i, j, k) - b.first).lengthSqr() / (2 * 3.0 * 3.0));
        return float(v);
    });
    DetectSeedsOptions maxima;
    maxima.extrema = SeedExtrema::Maxima;
    auto bright = detectSeeds(*image, maxima);
    // Each bright blob gives one seed within a voxel of its centre (its cluster of critical
    // voxels can include neighbours of the maximum, where v(n) is 0 or orthogonal); the other
    // maxima are corners of the box, true maxima of the image there.
    int atBlobs = 0;
    for (const Seed& s : bright) {
        const bool nearBlob = (s.positionNm - blobs[0].first).length() <= std::sqrt(3.0) + 1e-9 ||
            (s.positionNm - blobs[1].first).length() <= std::sqrt(3.0) + 1e-9;
        atBlobs += nearBlob;
        const Coord c = Coord::round(s.positionNm);
        const bool onBorder = c.x() == 0 || c.x() == 30 || c.y() == 0 || c.y() == 30 || c.z() == 0 || c.z() == 20;
        EXPECT_TRUE(nearBlob || onBorder) << s.positionNm;
    }
    EXPECT_EQ(atBlobs, 2);
    EXPECT_EQ(bright[2].positionNm, blobs[0].first); // sorted by linear index (z, y, x)
    DetectSeedsOptions minima;
    minima.extrema = SeedExtrema::Minima;
    auto dark = detectSeeds(*image, minima);
    // The dark blob, and the corners of the box (the background is a minimum far from the
    // bright blobs, up to the border).
    bool found = false;
    for (const Seed& s : dark) found |= s.positionNm == blobs[2].first;
    EXPECT_TRUE(found);
    auto all = detectSeeds(*image);
    EXPECT_EQ(all.size(), bright.size() + dark.size());

    // Classification by given thresholds, and automatic (Otsu) on a three-level image.
    auto cls = classifySeedsByIntensity(all, *image, {"dark", "mid", "bright"}, {0.2, 0.8});
    EXPECT_FALSE(cls.automatic);
    EXPECT_GE(cls.counts[2], 2u);
    EXPECT_GE(cls.counts[0], 1u);
    for (const Seed& s : all)
        if (s.positionNm == blobs[0].first) { EXPECT_EQ(s.className, "bright"); }
    auto levels = denseGrid(Coord(30, 10, 10), [](int i, int, int) { return i < 10 ? 0.15f : i < 15 ? 0.45f : 0.75f; });
    const auto otsu = multiLevelOtsu(*levels, 3);
    ASSERT_EQ(otsu.thresholds.size(), 2u);
    EXPECT_GT(otsu.thresholds[0], 0.15);
    EXPECT_LE(otsu.thresholds[0], 0.45);
    EXPECT_GT(otsu.thresholds[1], 0.45);
    EXPECT_LE(otsu.thresholds[1], 0.75);
    EXPECT_NEAR(otsu.means[0], 0.15, 1e-6);
    EXPECT_NEAR(otsu.means[1], 0.45, 1e-6);
    EXPECT_NEAR(otsu.means[2], 0.75, 1e-6);
    std::vector<Seed> three = {{Vec3d(2, 5, 5), ""}, {Vec3d(12, 5, 5), ""}, {Vec3d(25, 5, 5), ""}};
    auto autoCls = classifySeedsByIntensity(three, *levels, {"ttubule", "sr", "background"});
    EXPECT_TRUE(autoCls.automatic);
    EXPECT_EQ(three[0].className, "ttubule");
    EXPECT_EQ(three[1].className, "sr");
    EXPECT_EQ(three[2].className, "background");
    std::vector<Seed> outside = {{Vec3d(2, 5, 5), ""}, {Vec3d(-3, 5, 5), ""}};
    expectError([&] { classifySeedsByIntensity(outside, *levels, {"a", "b"}, {0.3}); }, "(seeds)",
                "seed 2 at (-3, 5, 5) nm is outside the volume");
    expectError([&] { classifySeedsByIntensity(outside, *levels, {"a", "b"}, {0.3, 0.4}); }, "--thresholds", "give 1 thresholds");
}

TEST(Seeds, ClassifyByDistanceToAClass)
{
    // A class block x in [10, 19] on 2 x 1 x 3 nm voxels.
    initializeOpenVdb();
    auto labels = Int32Grid::create(0);
    labels->setTransform(makeTransformNm(Vec3d(2, 1, 3)));
    labels->tree().fill(CoordBBox(Coord(10, 0, 0), Coord(19, 9, 9)), 1, true);
    std::vector<Seed> seeds = {
        {Vec3d(30, 5, 15), "x"},        // inside (voxel 15, 5, 5)
        {Vec3d(38 + 44.9, 5, 15), "x"}, // 44.9 nm from the last class voxel centre x = 38 nm
        {Vec3d(38 + 45.1, 5, 15), "x"}, // just beyond
        {Vec3d(30, 5, 27 + 40), "x"},   // 40 nm above the top (z = 27 nm)
        {Vec3d(30, 5, 27 + 50), "x"}};
    const auto r = classifySeedsByDistance(seeds, *labels, 1, 45.0, "jsr", "background", "ttubule");
    EXPECT_EQ(r.inside, 1u);
    EXPECT_EQ(r.near, 2u);
    EXPECT_EQ(r.far, 2u);
    EXPECT_EQ(seeds[0].className, "ttubule");
    EXPECT_EQ(seeds[1].className, "jsr");
    EXPECT_EQ(seeds[2].className, "background");
    EXPECT_EQ(seeds[3].className, "jsr");
    EXPECT_EQ(seeds[4].className, "background");
    std::vector<Seed> keep = {{Vec3d(30, 5, 15), "mine"}};
    classifySeedsByDistance(keep, *labels, 1);
    EXPECT_EQ(keep[0].className, "mine");
    std::vector<Seed> none = {{Vec3d(30, 5, 15), "x"}};
    classifySeedsByDistance(none, *labels, 7);
    EXPECT_EQ(none[0].className, "background");
}

// --- the EM phantom: the paper's recipe ----------------------------------------------------

class EmDyad : public ::testing::Test {
protected:
    static void SetUpTestSuite()
    {
        initializeOpenVdb();
        phantom_ = new Phantom(makeEmPhantom(PhantomOptions{}));
        const auto t0 = std::chrono::steady_clock::now();
        denoised_ = bilateralFilter(*phantom_->image).grid;
        denoiseSeconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        result_ = new EmDyadResult(segmentEmDyad(*denoised_));
    }
    static void TearDownTestSuite()
    {
        delete result_;
        delete phantom_;
        denoised_.reset();
    }
    static Phantom* phantom_;
    static FloatGrid::Ptr denoised_;
    static EmDyadResult* result_;
    static double denoiseSeconds_;
};
Phantom* EmDyad::phantom_ = nullptr;
FloatGrid::Ptr EmDyad::denoised_;
EmDyadResult* EmDyad::result_ = nullptr;
double EmDyad::denoiseSeconds_ = 0.0;

TEST_F(EmDyad, DiceAgainstTruth)
{
    const auto& r = *result_;
    const Int32Grid& truth = *phantom_->labels;
    const double dTt = dice(*r.segmentation.labels, 1, truth, 1), dJsr = dice(*r.segmentation.labels, 2, truth, 2);
    const double voxels = double(denoised_->activeVoxelCount());
    std::cout << "[ em-dyad  ] " << r.automaticSeeds << " automatic seeds; thresholds: ttubule seeds < " << r.ttubuleSeedMax
              << ", ttubule <= " << r.ttubuleMax << ", jsr in [" << r.jsrMin << ", " << r.jsrMax << "]\n"
              << "[ em-dyad  ] Dice ttubule " << dTt << ", jsr " << dJsr << "; boundary voxels "
              << r.segmentation.boundaryVoxels << "\n"
              << "[ em-dyad  ] recipe " << r.seconds << " s for " << voxels << " voxels (" << voxels / r.seconds
              << " voxels/s, three marches and the seeds); bilateral filter " << denoiseSeconds_ << " s\n";
    // One three-class march alone (the third pass), best of 3, speed image included.
    const std::vector<SegmentClass> three = {{"ttubule", 1, -INFINITY, r.ttubuleMax}, {"jsr", 2, r.jsrMin, r.jsrMax},
                                             {"background", 3, r.jsrMax, INFINITY}};
    double best = 1e30;
    for (int i = 0; i < 3; ++i) best = std::min(best, multiSeededFastMarching(*denoised_, r.seeds, three).seconds);
    std::cout << "[ em-dyad  ] one three-class march: " << best << " s, " << voxels / best << " voxels/s\n";
    EXPECT_GE(dTt, 0.95);
    EXPECT_GE(dJsr, 0.85);
    ASSERT_EQ(r.segmentation.classes.size(), 2u);
    EXPECT_EQ(r.segmentation.classes[0].name, "ttubule");
    EXPECT_EQ(r.segmentation.classes[1].name, "jsr");
    EXPECT_EQ(r.segmentation.labels->metaValue<std::string>("class_1"), "ttubule");
    EXPECT_EQ(r.segmentation.labels->metaValue<std::string>("class_2"), "jsr");
    EXPECT_EQ(volumeIndexBox(*r.segmentation.labels), volumeIndexBox(*phantom_->image));
    // The volumes against the exact ones of truth.json.
    for (const auto& c : phantom_->truth["classes"])
        for (const auto& s : r.segmentation.classes)
            if (c["name"] == s.name)
                std::cout << "[ em-dyad  ] " << s.name << " volume " << s.volumeNm3 << " nm^3, truth "
                          << c["volume_nm3"].get<double>() << " nm^3\n";
    // Only ttubule, jsr and their boundary voxels are left.
    for (auto it = r.segmentation.labels->cbeginValueOn(); it; ++it) EXPECT_TRUE(*it == 1 || *it == 2 || *it == -1 || *it == -2);
}

TEST_F(EmDyad, SrIslandNeedsASeedOfItsOwn)
{
    const Int32Grid& truth = *phantom_->labels;
    const double without = fractionLabelled(*result_->segmentation.labels, 2, truth, 3);
    EmDyadOptions options;
    options.extraSeeds.push_back({Vec3d(100.0, 40.0, 90.0), "jsr"}); // the island's centre (em_geometry.h)
    const auto withSeed = segmentEmDyad(*denoised_, options);
    const double with = fractionLabelled(*withSeed.segmentation.labels, 2, truth, 3);
    // The voxels the island's seed adds to the jSR: how many of them are the island.
    auto before = result_->segmentation.labels->getConstAccessor();
    auto ta = truth.getConstAccessor();
    double added = 0, addedIsland = 0;
    for (auto it = withSeed.segmentation.labels->cbeginValueOn(); it; ++it)
        if (*it == 2 && before.getValue(it.getCoord()) != 2) added += 1, addedIsland += ta.getValue(it.getCoord()) == 3;
    std::cout << "[ em-dyad  ] SR island labelled jsr: " << without << " without a seed, " << with << " with one; "
              << added << " voxels added, " << addedIsland / std::max(added, 1.0) << " of them in the island\n";
    EXPECT_LT(without, 0.05);
    // The island is 28 x 20 x 18 nm: its blurred rim is brighter than a flat SR edge, so the
    // jSR threshold takes its core only.
    EXPECT_GT(with, 0.3);
    EXPECT_GT(addedIsland / added, 0.9);
    // The rest stays as it was.
    EXPECT_GE(dice(*withSeed.segmentation.labels, 1, truth, 1), 0.95);
}

TEST_F(EmDyad, SameLabelsForAnyThreadCount)
{
    auto run = [&](int threads) {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
        return segmentEmDyad(*denoised_);
    };
    const auto one = run(1), two = run(2);
    ASSERT_EQ(one.seeds.size(), two.seeds.size());
    for (std::size_t i = 0; i < one.seeds.size(); ++i) {
        EXPECT_EQ(one.seeds[i].positionNm, two.seeds[i].positionNm);
        EXPECT_EQ(one.seeds[i].className, two.seeds[i].className);
    }
    EXPECT_EQ(one.segmentation.labels->activeVoxelCount(), two.segmentation.labels->activeVoxelCount());
    auto acc = two.segmentation.labels->getConstAccessor();
    auto tacc = two.segmentation.arrivalTime->getConstAccessor();
    std::uint64_t differ = 0;
    for (auto it = one.segmentation.labels->cbeginValueOn(); it; ++it) differ += acc.getValue(it.getCoord()) != *it;
    for (auto it = one.segmentation.arrivalTime->cbeginValueOn(); it; ++it) differ += tacc.getValue(it.getCoord()) != *it;
    EXPECT_EQ(differ, 0u);
    // And the same as the fixture's run (default thread count).
    EXPECT_EQ(one.segmentation.labels->activeVoxelCount(), result_->segmentation.labels->activeVoxelCount());
}

TEST_F(EmDyad, ThresholdsFittedToTheTomogram)
{
    // The fixture's image is the bilateral-filtered tomogram; the thresholds are fitted to the
    // tomogram itself (blur_model_fit.h). The volumes against the exact ones of truth.json.
    EmDyadOptions options;
    options.fitImage = phantom_->image.get();
    const auto run = [&](int threads) {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
        return segmentEmDyad(*denoised_, options);
    };
    const auto r = run(2);
    const auto& f = r.blurFit;
    ASSERT_TRUE(f.fitted);
    std::map<std::string, double> truth;
    for (const auto& c : phantom_->truth["classes"]) truth[c["name"]] = c["volume_nm3"];
    std::map<std::string, double> rule;
    for (const auto& c : result_->segmentation.classes) rule[c.name] = 100.0 * (c.volumeNm3 / truth[c.name] - 1.0);
    ASSERT_EQ(r.segmentation.classes.size(), 2u);
    std::cout << "[ em-dyad  ] fitted: sigma " << f.psfSigmaNm << " nm, levels " << f.background << " / " << f.ttubule
              << " / " << f.jsr << ", ttubule <= " << r.ttubuleMax << " (rule " << r.ruleTtubuleMax << "), jsr < "
              << r.jsrMax << " (rule " << r.ruleJsrMax << "), rms " << f.rmsBefore << " -> " << f.rmsAfter << ", "
              << f.seconds << " s\n";
    for (const auto& c : r.segmentation.classes) {
        const double percent = 100.0 * (c.volumeNm3 / truth[c.name] - 1.0);
        std::cout << "[ em-dyad  ] " << c.name << " " << percent << " % against the truth (rule " << rule[c.name] << " %)\n";
        EXPECT_NEAR(percent, 0.0, 2.0) << c.name;
    }
    // The model's parameters are the phantom's: levels 0.75, 0.15, 0.45; the PSF's sigma 3.5 nm
    // (measured on labels from a lightly denoised image, whose rough edges look sharper: 3.0).
    EXPECT_NEAR(f.background, 0.75, 0.02);
    EXPECT_NEAR(f.ttubule, 0.15, 0.02);
    EXPECT_NEAR(f.jsr, 0.45, 0.02);
    EXPECT_NEAR(f.psfSigmaNm, 3.5, 0.7);
    EXPECT_LT(f.rmsAfter, f.rmsBefore);
    EXPECT_EQ(r.ruleTtubuleMax, result_->ttubuleMax);
    EXPECT_EQ(r.ruleJsrMax, result_->jsrMax);
    // The same labels for any thread count.
    const auto one = run(1);
    EXPECT_EQ(one.ttubuleMax, r.ttubuleMax);
    EXPECT_EQ(one.jsrMax, r.jsrMax);
    EXPECT_EQ(one.blurFit.psfSigmaNm, f.psfSigmaNm);
    auto acc = r.segmentation.labels->getConstAccessor();
    std::uint64_t differ = 0;
    for (auto it = one.segmentation.labels->cbeginValueOn(); it; ++it) differ += acc.getValue(it.getCoord()) != *it;
    EXPECT_EQ(differ, 0u);
    EXPECT_EQ(one.segmentation.labels->activeVoxelCount(), r.segmentation.labels->activeVoxelCount());
}

// --- thresholds fitted to a blurred-label model -------------------------------------------

// A ball of radius R (voxels) at level 0 in a background of level 1, blurred by a Gaussian of
// sigma s: the closed form of the convolution at distance r from the centre.
double blurredBall(double r, double R, double s)
{
    const double a = (R - r) / (std::sqrt(2.0) * s), b = (R + r) / (std::sqrt(2.0) * s);
    const double inside = r < 1e-9 ? std::erf(R / (std::sqrt(2.0) * s)) -
            std::sqrt(2.0 / M_PI) * (R / s) * std::exp(-0.5 * R * R / (s * s))
                                   : 0.5 * (std::erf(a) + std::erf(b)) -
            s / (r * std::sqrt(2.0 * M_PI)) * (std::exp(-a * a) - std::exp(-b * b));
    return 1.0 - inside;
}

TEST(BlurModelFit, FindsTheEdgeThroughAMonotoneDistortion)
{
    // A dark ball (level 0.2, radius 9 voxels) in a background of 0.8, blurred with sigma 1.2
    // voxels: the linear image. The segmented image is its cube, a monotone map that moves the
    // half-way level of the two classes (0.26 there, I = 0.64 in the linear image), as a
    // contrast enhancement does: the rule's ball is 21 % too big. The fit finds the threshold
    // whose ball, blurred, is the linear image. The PSF's sigma is measured on the rule's
    // labels, here 0.6 voxel too wide a ball, hence 11 % high; the threshold's fit does not
    // need it exact.
    const double R = 9.0, sigma = 1.2;
    const Vec3d centre(15.3, 15.1, 14.8);
    auto linearAt = [&](int i, int j, int k) {
        return float(0.2 + 0.6 * blurredBall((Vec3d(i, j, k) - centre).length(), R, sigma));
    };
    const Vec3d voxel(2.0);
    auto linear = denseGrid(Coord(31), linearAt, voxel);
    auto image = denseGrid(Coord(31), [&](int i, int j, int k) { return float(std::pow(linearAt(i, j, k), 3.0)); }, voxel);
    const double lo = std::pow(0.2, 3.0), hi = std::pow(0.8, 3.0), rule = 0.5 * (lo + hi);
    auto labels = Int32Grid::create(0);
    labels->setTransform(image->transformPtr());
    std::uint64_t truth = 0, ruleVoxels = 0;
    for (auto it = image->cbeginValueOn(); it; ++it) {
        labels->tree().setValueOn(it.getCoord(), *it <= rule ? 1 : 3);
        ruleVoxels += *it <= rule;
        truth += (it.getCoord().asVec3d() - centre).length() < R;
    }
    BlurModelFitInput in;
    in.ttubuleMax = rule;
    in.ttubuleLo = lo;
    in.ttubuleHi = hi;
    in.jsrMin = in.jsrMax = in.jsrLo = in.jsrHi = 1.0; // no jSR
    const BlurModelFitResult f = fitThresholdsToBlurModel(*image, *linear, *labels, in);
    ASSERT_TRUE(f.fitted);
    std::uint64_t fitted = 0;
    for (auto it = image->cbeginValueOn(); it; ++it) fitted += *it <= f.ttubuleMax;
    std::cout << "[ blur fit ] ball " << truth << " voxels; rule " << ruleVoxels << ", fitted " << fitted
              << "; threshold " << f.ttubuleMax << " (I = " << std::cbrt(f.ttubuleMax) << "), sigma " << f.psfSigmaNm
              << " nm, levels " << f.ttubule << " / " << f.background << ", rms " << f.rmsBefore << " -> " << f.rmsAfter << "\n";
    EXPECT_GT(double(ruleVoxels), 1.15 * double(truth));
    EXPECT_NEAR(double(fitted) / double(truth), 1.0, 0.01);
    EXPECT_NEAR(f.psfSigmaNm, sigma * voxel.x(), 0.15 * sigma * voxel.x());
    EXPECT_NEAR(f.ttubule, 0.2, 0.01);
    EXPECT_NEAR(f.background, 0.8, 0.01);
    EXPECT_LT(f.rmsAfter, 0.5 * f.rmsBefore);
    // A given sigma is used as it is; the jSR threshold, with no jSR, stays.
    BlurModelFitOptions given;
    given.psfSigmaNm = 2.0;
    const BlurModelFitResult g = fitThresholdsToBlurModel(*image, *linear, *labels, in, given);
    EXPECT_EQ(g.psfSigmaNm, 2.0);
    EXPECT_EQ(g.jsrMax, 1.0);
    // Nothing to fit without a T-tubule voxel.
    auto none = Int32Grid::create(0);
    none->setTransform(image->transformPtr());
    none->tree().setValueOn(Coord(1), 3);
    EXPECT_FALSE(fitThresholdsToBlurModel(*image, *linear, *none, in).fitted);
    // The linear image must be on the same voxels.
    auto other = denseGrid(Coord(31), linearAt, Vec3d(3.0));
    expectError([&] { fitThresholdsToBlurModel(*image, *other, *labels, in); }, "--fit-image", "voxel grid");
}

// --- real data: a microtubule in a cryo-electron tomogram ------------------------------------

TEST(RealData, MicrotubuleCrossSection)
{
    const std::string dir = test::sharedDataDir();
    if (dir.empty()) GTEST_SKIP() << "../shared/data is absent";
    const std::string path = dir + "/cryoet/13pf_MT.tif";
    auto grid = openvdb::gridPtrCast<FloatGrid>(readVolume(path));
    ASSERT_TRUE(grid);
    const CoordBBox box = volumeIndexBox(*grid);
    EXPECT_EQ(box.dim(), Coord(94, 206, 36));
    const Vec3d h = voxelSizeNm(*grid);
    EXPECT_NEAR(h.x(), 1.052, 1e-6);
    auto denoised = bilateralFilter(*grid).grid;
    AutomaticSegmentationOptions options;
    options.classNames = {"background", "microtubule"}; // dense = bright
    const auto r = segmentWithAutomaticSeeds(*denoised, options);
    const auto& mt = r.segmentation.classes[1];
    ASSERT_GT(mt.voxels, 0u);
    // The tube's axis: the principal axis of the segmented voxels.
    Vec3d mean(0.0);
    std::vector<Vec3d> points;
    for (auto it = r.segmentation.labels->cbeginValueOn(); it; ++it)
        if (*it == 2) points.push_back(it.getCoord().asVec3d() * h);
    for (const auto& p : points) mean += p;
    mean /= double(points.size());
    openvdb::math::Mat3d cov(openvdb::math::Mat3d::zero());
    for (const auto& p : points) {
        const Vec3d d = p - mean;
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b) cov(a, b) += d[a] * d[b];
    }
    openvdb::math::Mat3d vectors;
    openvdb::Vec3d values;
    openvdb::math::diagonalizeSymmetricMatrix(cov, vectors, values);
    int major = 0;
    for (int a = 1; a < 3; ++a)
        if (values[a] > values[major]) major = a;
    const Vec3d axis(vectors(0, major), vectors(1, major), vectors(2, major));
    const double length = box.dim().y() * h.y();
    const double area = mt.volumeNm3 / length;
    std::cout << "[ cryo-ET  ] " << r.seeds.size() << " seeds (" << r.classification.counts[0] << " background, "
              << r.classification.counts[1] << " microtubule), threshold " << r.classification.thresholds[0]
              << "; segmented " << mt.voxels << " voxels, " << mt.volumeNm3 << " nm^3; axis (" << axis.x() << ", "
              << axis.y() << ", " << axis.z() << "); " << area
              << " nm^2 per unit length (a microtubule: 314 nm^2 wall, 491 nm^2 filled)\n";
    EXPECT_GT(std::abs(axis.y()), 0.9); // the tube runs along y
    EXPECT_GT(area, 314.0 / 2.0);
    // The class takes every voxel brighter than the midpoint of the Otsu means that its front
    // reaches, the tube's blurred rim included (a filled 36 nm disc rather than 25 nm).
    EXPECT_LT(area, 491.0 * 2.5);
    // Separated: the microtubule class is brighter than the background it leaves.
    auto acc = denoised->getConstAccessor();
    double inside = 0, outside = 0, nIn = 0, nOut = 0;
    auto lacc = r.segmentation.labels->getConstAccessor();
    for (auto it = denoised->cbeginValueOn(); it; ++it) {
        const int l = lacc.getValue(it.getCoord());
        if (l == 2) inside += *it, nIn += 1;
        else if (l == 1) outside += *it, nOut += 1;
    }
    EXPECT_GT(inside / nIn, outside / nOut);
}

} // namespace
