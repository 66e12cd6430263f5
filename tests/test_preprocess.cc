// Tests of the pre-processing stage: localized contrast enhancement, the noise estimate,
// the bilateral filter and anisotropic geometric diffusion. Ground truth from synthetic
// volumes (a blurred sphere with known noise, the EM phantom's clean image), invariants
// (constant volumes, affine intensity changes, thread counts), parameter checks, and the
// real cryo-ET microtubule crop.
#include "preprocess/bilateral_filter.h"
#include "preprocess/estimate_noise.h"
#include "preprocess/geometric_diffusion.h"
#include "preprocess/local_contrast_enhancement.h"

#include "core/error.h"
#include "core/progress.h"
#include "core/volume.h"
#include "io/volume_file.h"
#include "phantom/phantom.h"
#include "test_support.h"

#include <gtest/gtest.h>
#include <openvdb/tools/Interpolation.h>
#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <iostream>
#include <random>
#include <vector>

namespace {

using namespace myomesh;
using openvdb::Coord;
using openvdb::FloatGrid;
using openvdb::Vec3d;

// --- helpers ---------------------------------------------------------------------------

struct Quiet {
    Quiet() { setQuiet(true); }
} quietForTests;

FloatGrid::Ptr denseGrid(const Coord& dims, const std::function<float(int, int, int)>& f, double voxel = 1.0)
{
    initializeOpenVdb();
    auto grid = FloatGrid::create(0.0f);
    grid->setTransform(makeTransformNm(Vec3d(voxel)));
    grid->setName("image");
    auto acc = grid->getAccessor();
    for (int i = 0; i < dims.x(); ++i)
        for (int j = 0; j < dims.y(); ++j)
            for (int k = 0; k < dims.z(); ++k) acc.setValueOn(Coord(i, j, k), f(i, j, k));
    setVolumeIndexBox(*grid, openvdb::CoordBBox(Coord(0), dims - Coord(1)));
    grid->insertMeta("modality", openvdb::StringMetadata("test"));
    return grid;
}

// Deterministic standard normal numbers (Box-Muller on mt19937_64), the same everywhere.
struct Normal {
    std::mt19937_64 rng;
    explicit Normal(std::uint64_t seed) : rng(seed) {}
    double operator()()
    {
        const double u1 = (double(rng() >> 11) + 0.5) * (1.0 / 9007199254740992.0);
        const double u2 = (double(rng() >> 11) + 0.5) * (1.0 / 9007199254740992.0);
        return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
    }
};

// A sphere of intensity 0.15 in a 0.75 background, blurred by a Gaussian of sigma 1
// voxel (the profile 0.75 - 0.6 Phi((R - r)/sigma)), and the same with white Gaussian noise
// of sigma 0.12 = contrast / 5 (SNR 5).
constexpr int kSphereN = 40;
constexpr double kSphereR = 10.0, kSphereC = 19.5, kContrast = 0.6, kIso = 0.45, kNoise = kContrast / 5.0;

double sphereClean(double x, double y, double z)
{
    const double r = std::sqrt((x - kSphereC) * (x - kSphereC) + (y - kSphereC) * (y - kSphereC) + (z - kSphereC) * (z - kSphereC));
    return 0.75 - kContrast * 0.5 * std::erfc(-(kSphereR - r) / std::sqrt(2.0));
}

struct SpherePhantom {
    FloatGrid::Ptr clean, noisy;
};

const SpherePhantom& spherePhantom()
{
    static const SpherePhantom p = [] {
        SpherePhantom s;
        const Coord dims(kSphereN);
        s.clean = denseGrid(dims, [](int i, int j, int k) { return float(sphereClean(i, j, k)); });
        Normal normal(7);
        std::vector<float> noise(std::size_t(kSphereN) * kSphereN * kSphereN);
        for (auto& v : noise) v = float(kNoise * normal());
        s.noisy = denseGrid(dims, [&](int i, int j, int k) {
            return float(sphereClean(i, j, k)) + noise[(std::size_t(i) * kSphereN + j) * kSphereN + k];
        });
        return s;
    }();
    return p;
}

double psnr(const FloatGrid& image, const FloatGrid& clean)
{
    double sq = 0.0, lo = 1e300, hi = -1e300;
    std::size_t n = 0;
    auto acc = image.getConstAccessor();
    for (auto it = clean.cbeginValueOn(); it; ++it) {
        const double d = double(acc.getValue(it.getCoord())) - double(*it);
        sq += d * d;
        lo = std::min(lo, double(*it));
        hi = std::max(hi, double(*it));
        ++n;
    }
    return 10.0 * std::log10((hi - lo) * (hi - lo) / (sq / double(n)));
}

// The radius where the trilinear interpolant of the image crosses kIso along each of 400
// directions (Fibonacci sphere) from the sphere centre, searched outwards over R +- 3.
std::vector<double> isoRadii(const FloatGrid& grid)
{
    openvdb::tools::GridSampler<FloatGrid, openvdb::tools::BoxSampler> sampler(grid);
    std::vector<double> radii;
    const int dirs = 400;
    for (int d = 0; d < dirs; ++d) {
        const double z = 1.0 - 2.0 * (d + 0.5) / dirs, rho = std::sqrt(1.0 - z * z), phi = d * M_PI * (3.0 - std::sqrt(5.0));
        const Vec3d u(rho * std::cos(phi), rho * std::sin(phi), z);
        double prevT = kSphereR - 3.0, prevV = sampler.isSample(Vec3d(kSphereC) + u * prevT) - kIso;
        double found = kSphereR - 3.0;
        for (double t = prevT + 0.02; t <= kSphereR + 3.0; t += 0.02) {
            const double v = sampler.isSample(Vec3d(kSphereC) + u * t) - kIso;
            if (prevV <= 0.0 && v > 0.0) {
                found = prevT + (t - prevT) * (-prevV) / (v - prevV);
                break;
            }
            prevT = t;
            prevV = v;
        }
        radii.push_back(found);
    }
    return radii;
}

struct Shift {
    double meanAbs = 0.0, meanSigned = 0.0;
};

Shift isoShift(const FloatGrid& image, const FloatGrid& reference)
{
    const auto a = isoRadii(image), b = isoRadii(reference);
    Shift s;
    for (std::size_t i = 0; i < a.size(); ++i) {
        s.meanAbs += std::fabs(a[i] - b[i]);
        s.meanSigned += a[i] - b[i];
    }
    s.meanAbs /= double(a.size());
    s.meanSigned /= double(a.size());
    return s;
}

bool allFinite(const FloatGrid& g)
{
    for (auto it = g.cbeginValueOn(); it; ++it)
        if (!std::isfinite(*it)) return false;
    return true;
}

double maxAbsDifference(const FloatGrid& a, const FloatGrid& b, const std::function<double(double)>& map = nullptr)
{
    double m = 0.0;
    auto acc = b.getConstAccessor();
    for (auto it = a.cbeginValueOn(); it; ++it) {
        const double va = map ? map(*it) : double(*it);
        m = std::max(m, std::fabs(va - double(acc.getValue(it.getCoord()))));
    }
    return m;
}

FloatGrid::Ptr affine(const FloatGrid& g, double a, double b)
{
    auto out = g.deepCopy();
    for (auto it = out->beginValueOn(); it; ++it) it.setValue(float(a * *it + b));
    return out;
}

bool sameTopologyAndMetadata(const FloatGrid& out, const FloatGrid& in)
{
    if (out.activeVoxelCount() != in.activeVoxelCount()) return false;
    if (!out.tree().hasSameTopology(in.tree())) return false;
    if (out.transform() != in.transform()) return false;
    if (volumeIndexBox(out) != volumeIndexBox(in)) return false;
    auto m = out.getMetadata<openvdb::StringMetadata>("modality");
    return m && m->value() == "test";
}

template <typename F>
auto withThreads(int n, F&& f)
{
    tbb::task_arena arena(n);
    return arena.execute(std::forward<F>(f));
}

FloatGrid::Ptr emptyGrid()
{
    initializeOpenVdb();
    auto g = FloatGrid::create(0.0f);
    g->setTransform(makeTransformNm(Vec3d(1.0)));
    return g;
}

// --- parameters, empty and constant volumes ----------------------------------------------

template <typename F>
void expectError(F&& f, const std::string& subject)
{
    try {
        f();
        ADD_FAILURE() << "expected an error about " << subject;
    } catch (const Error& e) {
        EXPECT_EQ(e.subject(), subject) << e.what();
        EXPECT_FALSE(e.problem().empty());
    }
}

TEST(Preprocess, BadParametersAreErrors)
{
    const auto g = denseGrid(Coord(8), [](int i, int, int) { return float(i); });
    expectError([&] { localContrastEnhancement(*g, {-0.1}); }, "--rate");
    expectError([&] { localContrastEnhancement(*g, {1.5}); }, "--rate");
    expectError([&] { localContrastEnhancement(*g, {std::nan("")}); }, "--rate");
    BilateralOptions b;
    b.sigmaSpace = 0.0;
    expectError([&] { bilateralFilter(*g, b); }, "--sigma-space");
    b.sigmaSpace = -1.0;
    expectError([&] { bilateralFilter(*g, b); }, "--sigma-space");
    b = {};
    b.radius = 0;
    expectError([&] { bilateralFilter(*g, b); }, "--radius");
    b = {};
    b.sigmaRange = std::nan("");
    expectError([&] { bilateralFilter(*g, b); }, "--sigma-range");
    b = {};
    b.rangeFactor = 0.0;
    expectError([&] { bilateralFilter(*g, b); }, "--range-factor");
    GeometricDiffusionOptions d;
    d.iterations = 0;
    expectError([&] { geometricDiffusion(*g, d); }, "--iterations");
    d = {};
    d.dt = 0.2;
    expectError([&] { geometricDiffusion(*g, d); }, "--dt");
    d.dt = 0.0;
    expectError([&] { geometricDiffusion(*g, d); }, "--dt");
    d = {};
    d.lambda = 0.0;
    expectError([&] { geometricDiffusion(*g, d); }, "--lambda");
    d = {};
    d.normalWeight = -0.5;
    expectError([&] { geometricDiffusion(*g, d); }, "--normal-weight");
    d = {};
    d.dt = 1.0 / 6.0; // the bound itself is allowed
    EXPECT_NO_THROW(geometricDiffusion(*g, d));
}

TEST(Preprocess, EmptyVolumesAreErrors)
{
    const auto g = emptyGrid();
    expectError([&] { localContrastEnhancement(*g); }, "(input)");
    expectError([&] { bilateralFilter(*g); }, "(input)");
    expectError([&] { geometricDiffusion(*g); }, "(input)");
    expectError([&] { estimateNoise(*g); }, "(input)");
    // Too thin for a 3x3x3 neighbourhood: the noise estimate says so.
    const auto thin = denseGrid(Coord(5, 5, 2), [](int i, int, int) { return float(i); });
    expectError([&] { estimateNoise(*thin); }, "(input)");
}

TEST(Preprocess, ConstantVolumeStaysConstant)
{
    const auto g = denseGrid(Coord(20, 17, 12), [](int, int, int) { return 3.25f; });
    const auto e = localContrastEnhancement(*g);
    const auto b = bilateralFilter(*g);
    BilateralOptions fixed;
    fixed.sigmaRange = 0.5;
    const auto b2 = bilateralFilter(*g, fixed);
    const auto d = geometricDiffusion(*g);
    for (const FloatGrid* out : {e.grid.get(), b.grid.get(), b2.grid.get(), d.grid.get()}) {
        EXPECT_TRUE(sameTopologyAndMetadata(*out, *g));
        for (auto it = out->cbeginValueOn(); it; ++it) ASSERT_EQ(*it, 3.25f);
    }
    EXPECT_EQ(b.noiseSigma, 0.0);
    EXPECT_EQ(b.sigmaRange, 0.0);
    // A single voxel, and a volume made of active tiles, too.
    initializeOpenVdb();
    auto one = FloatGrid::create(0.0f);
    one->tree().setValueOn(Coord(5, -3, 2), 7.0f);
    EXPECT_EQ(localContrastEnhancement(*one).grid->tree().getValue(Coord(5, -3, 2)), 7.0f);
    EXPECT_EQ(bilateralFilter(*one).grid->tree().getValue(Coord(5, -3, 2)), 7.0f);
    EXPECT_EQ(geometricDiffusion(*one).grid->tree().getValue(Coord(5, -3, 2)), 7.0f);
    auto tiles = FloatGrid::create(0.0f);
    tiles->tree().fill(openvdb::CoordBBox(Coord(0), Coord(31)), 2.0f, true);
    const auto dt = geometricDiffusion(*tiles);
    EXPECT_EQ(dt.grid->activeVoxelCount(), tiles->activeVoxelCount());
    for (auto it = dt.grid->cbeginValueOn(); it; ++it) ASSERT_EQ(*it, 2.0f);
}

TEST(Preprocess, OutputsKeepTopologyMetadataAndAreFinite)
{
    const auto& p = spherePhantom();
    // A sparse input: only a slab is active.
    auto sparse = p.noisy->deepCopy();
    for (auto it = sparse->beginValueOn(); it; ++it)
        if (it.getCoord().z() < 5 || it.getCoord().z() > 30 || it.getCoord().x() > 33) it.setValueOff();
    const auto e = localContrastEnhancement(*sparse);
    const auto b = bilateralFilter(*sparse);
    const auto d = geometricDiffusion(*sparse);
    for (const FloatGrid* out : {e.grid.get(), b.grid.get(), d.grid.get()}) {
        EXPECT_TRUE(sameTopologyAndMetadata(*out, *sparse));
        EXPECT_TRUE(allFinite(*out));
        EXPECT_EQ(out->tree().activeVoxelCount(), sparse->tree().activeVoxelCount());
    }
}

// --- determinism and masks ---------------------------------------------------------------

TEST(Preprocess, SameResultForAnyThreadCount)
{
    const auto& p = spherePhantom();
    const auto e1 = withThreads(1, [&] { return localContrastEnhancement(*p.noisy); });
    const auto e2 = withThreads(2, [&] { return localContrastEnhancement(*p.noisy); });
    const auto b1 = withThreads(1, [&] { return bilateralFilter(*p.noisy); });
    const auto b2 = withThreads(2, [&] { return bilateralFilter(*p.noisy); });
    GeometricDiffusionOptions o;
    o.iterations = 3;
    const auto d1 = withThreads(1, [&] { return geometricDiffusion(*p.noisy, o); });
    const auto d2 = withThreads(2, [&] { return geometricDiffusion(*p.noisy, o); });
    EXPECT_EQ(maxAbsDifference(*e1.grid, *e2.grid), 0.0);
    EXPECT_EQ(maxAbsDifference(*b1.grid, *b2.grid), 0.0);
    EXPECT_EQ(b1.sigmaRange, b2.sigmaRange);
    EXPECT_EQ(maxAbsDifference(*d1.grid, *d2.grid), 0.0);
}

TEST(Preprocess, VoxelsOutsideTheMaskAreUnchanged)
{
    const auto& p = spherePhantom();
    auto mask = openvdb::BoolGrid::create(false);
    mask->tree().fill(openvdb::CoordBBox(Coord(4, 4, 4), Coord(24, 30, 21)), true, true);
    const auto e = localContrastEnhancement(*p.noisy, {}, mask.get());
    const auto b = bilateralFilter(*p.noisy, {}, mask.get());
    const auto d = geometricDiffusion(*p.noisy, {}, mask.get());
    auto inAcc = p.noisy->getConstAccessor();
    auto maskAcc = mask->getConstAccessor();
    for (const FloatGrid* out : {e.grid.get(), b.grid.get(), d.grid.get()}) {
        std::size_t changedInside = 0;
        for (auto it = out->cbeginValueOn(); it; ++it) {
            const float before = inAcc.getValue(it.getCoord());
            if (maskAcc.isValueOn(it.getCoord())) changedInside += (*it != before);
            else ASSERT_EQ(*it, before) << it.getCoord();
        }
        EXPECT_GT(changedInside, 1000u);
    }
}

// --- noise estimate ------------------------------------------------------------------------

TEST(EstimateNoise, GaussianNoiseOnASmoothRampWithinTenPercent)
{
    Normal normal(11);
    const int n = 48;
    std::vector<float> noise(std::size_t(n) * n * n);
    for (auto& v : noise) v = float(0.1 * normal());
    const auto g = denseGrid(Coord(n), [&](int i, int j, int k) {
        return float(0.02 * i + 0.01 * j - 0.015 * k + 2.0) + noise[(std::size_t(i) * n + j) * n + k];
    });
    const NoiseEstimate e = estimateNoise(*g);
    std::cout << "  noise estimate " << e.sigma << " (true 0.1) over " << e.samples << " voxels\n";
    EXPECT_NEAR(e.sigma, 0.1, 0.01);
    EXPECT_EQ(e.samples, std::uint64_t(46 * 46 * 46));
    // A noise-free ramp has no noise; edges of the sphere do not fool the median.
    const auto ramp = denseGrid(Coord(16), [](int i, int j, int k) { return float(0.3 * i - 0.2 * j + 0.1 * k); });
    EXPECT_NEAR(estimateNoise(*ramp).sigma, 0.0, 1e-5);
    const double sphere = estimateNoise(*spherePhantom().noisy).sigma;
    std::cout << "  sphere phantom: noise estimate " << sphere << " (true " << kNoise << ")\n";
    EXPECT_NEAR(sphere, kNoise, 0.1 * kNoise);
}

// --- bilateral filter ----------------------------------------------------------------------

TEST(BilateralFilter, RaisesPsnrAndKeepsTheIsosurface)
{
    const auto& p = spherePhantom();
    const auto r = bilateralFilter(*p.noisy);
    const double before = psnr(*p.noisy, *p.clean), after = psnr(*r.grid, *p.clean);
    const Shift shift = isoShift(*r.grid, *p.clean);
    const Shift noisyShift = isoShift(*p.noisy, *p.clean);
    std::cout << "  sphere, SNR 5: PSNR " << before << " -> " << after << " dB; sigma_range " << r.sigmaRange
              << " (noise " << r.noiseSigma << "); isosurface shift mean |d| " << shift.meanAbs << " (noisy "
              << noisyShift.meanAbs << "), mean " << shift.meanSigned << " voxel\n";
    EXPECT_TRUE(r.sigmaRangeAutomatic);
    EXPECT_NEAR(r.noiseSigma, kNoise, 0.1 * kNoise);
    EXPECT_NEAR(r.sigmaRange, 2.0 * r.noiseSigma, 1e-12);
    EXPECT_GT(after, before + 4.0);
    EXPECT_LT(shift.meanAbs, 0.5);
    EXPECT_LT(std::fabs(shift.meanSigned), 0.25);
    EXPECT_LT(estimateNoise(*r.grid).sigma, 0.5 * r.noiseSigma);
    // The Lorentzian kernel denoises too.
    BilateralOptions lor;
    lor.rangeKernel = RangeKernel::Lorentzian;
    const auto rl = bilateralFilter(*p.noisy, lor);
    EXPECT_GT(psnr(*rl.grid, *p.clean), before + 3.0);
    EXPECT_LT(isoShift(*rl.grid, *p.clean).meanAbs, 0.5);
}

TEST(BilateralFilter, AffineEquivariantWithScaledRangeSigma)
{
    const auto& p = spherePhantom();
    BilateralOptions o;
    o.sigmaRange = 0.25;
    const auto base = bilateralFilter(*p.noisy, o);
    for (const double a : {3.0, -0.5}) {
        const double b = 10.0;
        BilateralOptions scaled = o;
        scaled.sigmaRange = std::fabs(a) * o.sigmaRange;
        const auto out = bilateralFilter(*affine(*p.noisy, a, b), scaled);
        EXPECT_LT(maxAbsDifference(*base.grid, *out.grid, [&](double v) { return a * v + b; }), 2e-5 * (10.0 + std::fabs(a)));
        // The automatic range sigma scales with the intensities, so it is equivariant too.
        const auto autoBase = bilateralFilter(*p.noisy);
        const auto autoOut = bilateralFilter(*affine(*p.noisy, a, b));
        EXPECT_NEAR(autoOut.sigmaRange, std::fabs(a) * autoBase.sigmaRange, 1e-5 * autoOut.sigmaRange);
        EXPECT_LT(maxAbsDifference(*autoBase.grid, *autoOut.grid, [&](double v) { return a * v + b; }),
                  1e-4 * (10.0 + std::fabs(a)));
    }
}

TEST(BilateralFilter, AnisotropicVoxelsScaleTheSpatialKernel)
{
    auto g = spherePhantom().noisy->deepCopy();
    g->setTransform(makeTransformNm(Vec3d(1.0, 1.0, 3.0)));
    const auto r = bilateralFilter(*g);
    EXPECT_EQ(r.axisScale, Vec3d(1.0, 1.0, 3.0));
    EXPECT_TRUE(allFinite(*r.grid));
}

// --- geometric diffusion -------------------------------------------------------------------

TEST(GeometricDiffusion, RaisesPsnrAndKeepsTheIsosurface)
{
    const auto& p = spherePhantom();
    const auto r = geometricDiffusion(*p.noisy);
    const double before = psnr(*p.noisy, *p.clean), after = psnr(*r.grid, *p.clean);
    const Shift shift = isoShift(*r.grid, *p.clean);
    std::cout << "  sphere, SNR 5: PSNR " << before << " -> " << after << " dB (" << r.iterations << " x dt " << r.dt
              << ", lambda " << r.lambda << "); isosurface shift mean |d| " << shift.meanAbs << ", mean "
              << shift.meanSigned << " voxel; noise estimate " << estimateNoise(*p.noisy).sigma << " -> "
              << estimateNoise(*r.grid).sigma << "\n";
    EXPECT_GT(after, before + 3.0);
    EXPECT_LT(shift.meanAbs, 0.5);
    EXPECT_LT(std::fabs(shift.meanSigned), 0.25);
    EXPECT_LT(estimateNoise(*r.grid).sigma, 0.7 * estimateNoise(*p.noisy).sigma);
    // Bilateral then diffusion, as the paper chains them.
    const auto chained = geometricDiffusion(*bilateralFilter(*p.noisy).grid);
    std::cout << "  bilateral + diffusion: PSNR " << psnr(*chained.grid, *p.clean) << " dB, shift "
              << isoShift(*chained.grid, *p.clean).meanAbs << " voxel\n";
    EXPECT_LT(isoShift(*chained.grid, *p.clean).meanAbs, 0.5);
}

TEST(GeometricDiffusion, AffineEquivariant)
{
    const auto& p = spherePhantom();
    GeometricDiffusionOptions o;
    o.iterations = 4;
    const auto base = geometricDiffusion(*p.noisy, o);
    for (const double a : {4.0, -0.5}) {
        const double b = -3.0;
        const auto out = geometricDiffusion(*affine(*p.noisy, a, b), o);
        EXPECT_NEAR(out.epsilon, std::fabs(a) * base.epsilon, 1e-6 * out.epsilon);
        EXPECT_LT(maxAbsDifference(*base.grid, *out.grid, [&](double v) { return a * v + b; }), 1e-4 * (3.0 + std::fabs(a)));
    }
}

TEST(GeometricDiffusion, GroupedBlocksGiveTheValuesOfLeafBlocks)
{
    // Dense parts are stepped 1 x 2 x 4 leaves to a block, the rest leaf by leaf; no value
    // may depend on it. The volume has a dense box whose borders lie inside leaves, a part
    // with holes (partially active leaves that are not a box: those groups go leaf by
    // leaf), scattered small blobs (sparse groups) and an active tile; with and without a
    // mask.
    initializeOpenVdb();
    auto g = FloatGrid::create(0.0f);
    Normal normal(11);
    const auto value = [&](int i, int j, int k) {
        return float(0.5 + 0.3 * std::sin(0.21 * i + 0.13 * j - 0.17 * k) + 0.1 * normal());
    };
    {
        auto acc = g->getAccessor();
        for (int i = -5; i <= 42; ++i)
            for (int j = -16; j <= 37; ++j)
                for (int k = 0; k <= 69; ++k)
                    if (i < 20 || (i * 7 + j * 3 + k) % 11 != 0) acc.setValueOn(Coord(i, j, k), value(i, j, k));
        for (const Coord c : {Coord(-60, 5, 9), Coord(70, -40, 30), Coord(10, 90, -50)})
            for (int i = -4; i <= 4; ++i)
                for (int j = -4; j <= 4; ++j)
                    for (int k = -4; k <= 4; ++k)
                        if (i * i + j * j + k * k <= 16) acc.setValueOn(c.offsetBy(i, j, k), value(i, j, k));
    }
    g->tree().fill(openvdb::CoordBBox(Coord(48, 0, 0), Coord(79, 31, 63)), 0.8f, true);
    auto mask = openvdb::BoolGrid::create(false);
    mask->tree().fill(openvdb::CoordBBox(Coord(-5, -16, 0), Coord(30, 20, 69)), true, true);
    mask->tree().fill(openvdb::CoordBBox(Coord(60, -50, -60), Coord(100, 100, 60)), true, true);

    GeometricDiffusionOptions o;
    o.iterations = 2;
    const openvdb::BoolGrid* masks[] = {nullptr, mask.get()};
    for (const openvdb::BoolGrid* m : masks) {
        std::size_t groups = 0;
        const auto grouped = geometric_diffusion_detail::geometricDiffusion(*g, o, m, true, &groups);
        const auto perLeaf = geometric_diffusion_detail::geometricDiffusion(*g, o, m, false);
        const auto plain = geometricDiffusion(*g, o, m);
        EXPECT_GT(groups, 10u);
        EXPECT_EQ(grouped.grid->activeVoxelCount(), g->activeVoxelCount());
        auto leafAcc = perLeaf.grid->getConstAccessor(), plainAcc = plain.grid->getConstAccessor();
        std::size_t changed = 0;
        auto inAcc = g->getConstAccessor();
        for (auto it = grouped.grid->cbeginValueOn(); it; ++it) {
            ASSERT_EQ(*it, leafAcc.getValue(it.getCoord())) << it.getCoord();
            ASSERT_EQ(*it, plainAcc.getValue(it.getCoord())) << it.getCoord();
            changed += *it != inAcc.getValue(it.getCoord());
        }
        EXPECT_GT(changed, 50000u);
    }
}

// --- localized contrast enhancement --------------------------------------------------------

TEST(LocalContrast, TransferFunctionProperties)
{
    // Flat window: identity. alpha = 0 (voxel at the local mean): y = x, the voxel stays at
    // M + W'(I - M)/W; the ends of the window map to M and min(M + W', 255).
    EXPECT_EQ(localContrastTransfer(17.0, 17.0, 17.0, 17.0), 17.0);
    const double M = 40.0, X = 120.0, W = X - M, Wp = std::sqrt(W * (510.0 - W));
    EXPECT_NEAR(localContrastTransfer(M, 90.0, M, X), M, 1e-9);
    EXPECT_NEAR(localContrastTransfer(X, 90.0, M, X), std::min(255.0, M + Wp), 1e-9);
    EXPECT_NEAR(localContrastTransfer(70.0, 70.0, M, X), M + Wp * 30.0 / W, 1e-9);
    // Darker than the mean: darker than the plain stretch; brighter: brighter.
    EXPECT_LT(localContrastTransfer(60.0, 90.0, M, X), M + Wp * 20.0 / W);
    EXPECT_GT(localContrastTransfer(110.0, 90.0, M, X), M + Wp * 70.0 / W);
    // Monotone in I for fixed local statistics (A, M, X): the order of two voxels with the
    // same statistics is kept. Over a grid of windows (up to the full range) and means.
    int pairs = 0;
    for (double m = 0.0; m <= 250.0; m += 5.0)
        for (double w = 0.5; m + w <= 255.0; w *= 1.5)
            for (double fa = 0.0; fa <= 1.0; fa += 0.125) {
                const double x = m + w, a = m + fa * w;
                double prev = -1.0;
                for (int s = 0; s <= 200; ++s) {
                    const double I = m + w * s / 200.0;
                    const double y = localContrastTransfer(I, a, m, x);
                    ASSERT_TRUE(std::isfinite(y));
                    ASSERT_GE(y, prev - 1e-9) << "M " << m << " W " << w << " A " << a << " I " << I;
                    ASSERT_GE(y, 0.0);
                    ASSERT_LE(y, 255.0);
                    prev = y;
                    ++pairs;
                }
            }
    EXPECT_GT(pairs, 10000);
}

// Local contrast between two classes: within windows of 9^3 voxels on a grid, where both
// classes have >= 20 voxels, |mean_P - mean_Q| / (std_P + std_Q), averaged over windows.
double localClassContrast(const FloatGrid& image, const std::function<int(const Coord&)>& classOf, int p, int q,
                          const openvdb::CoordBBox& box)
{
    auto acc = image.getConstAccessor();
    double total = 0.0;
    int windows = 0;
    for (int x = box.min().x(); x + 8 <= box.max().x(); x += 5)
        for (int y = box.min().y(); y + 8 <= box.max().y(); y += 5)
            for (int z = box.min().z(); z + 8 <= box.max().z(); z += 5) {
                double s[2] = {0, 0}, s2[2] = {0, 0};
                int n[2] = {0, 0};
                for (int i = x; i < x + 9; ++i)
                    for (int j = y; j < y + 9; ++j)
                        for (int k = z; k < z + 9; ++k) {
                            const Coord c(i, j, k);
                            const int cls = classOf(c);
                            const int slot = cls == p ? 0 : cls == q ? 1 : -1;
                            if (slot < 0) continue;
                            const double v = acc.getValue(c);
                            s[slot] += v;
                            s2[slot] += v * v;
                            ++n[slot];
                        }
                if (n[0] < 20 || n[1] < 20) continue;
                double mean[2], sd[2];
                for (int c = 0; c < 2; ++c) {
                    mean[c] = s[c] / n[c];
                    sd[c] = std::sqrt(std::max(0.0, s2[c] / n[c] - mean[c] * mean[c]));
                }
                total += std::fabs(mean[0] - mean[1]) / (sd[0] + sd[1] + 1e-12);
                ++windows;
            }
    return windows ? total / windows : 0.0;
}

TEST(LocalContrast, RaisesLocalContrastAndKeepsLocalOrder)
{
    // A low-contrast version of the sphere: 0.45 sphere in 0.55 background, mild noise.
    Normal normal(5);
    std::vector<float> noise(std::size_t(kSphereN) * kSphereN * kSphereN);
    for (auto& v : noise) v = float(0.01 * normal());
    const auto g = denseGrid(Coord(kSphereN), [&](int i, int j, int k) {
        const double c = (sphereClean(i, j, k) - 0.45) / 6.0 + 0.5; // 0.4 .. 0.55
        return float(c) + noise[(std::size_t(i) * kSphereN + j) * kSphereN + k];
    });
    auto classOf = [](const Coord& c) {
        const double r = (Vec3d(c.x(), c.y(), c.z()) - Vec3d(kSphereC)).length();
        return r < kSphereR - 1.5 ? 1 : r > kSphereR + 1.5 ? 0 : -1;
    };
    const auto e = localContrastEnhancement(*g);
    const openvdb::CoordBBox box(Coord(0), Coord(kSphereN - 1));
    const double before = localClassContrast(*g, classOf, 1, 0, box), after = localClassContrast(*e.grid, classOf, 1, 0, box);
    std::cout << "  local contrast (sphere vs background, 9^3 windows): " << before << " -> " << after << "\n";
    EXPECT_GT(after, before * 1.05);
    EXPECT_TRUE(allFinite(*e.grid));
    EXPECT_DOUBLE_EQ(e.inputMin, e.inputMin);
    // The output stays in the input's range.
    double lo = 1e300, hi = -1e300;
    for (auto it = e.grid->cbeginValueOn(); it; ++it) lo = std::min(lo, double(*it)), hi = std::max(hi, double(*it));
    EXPECT_GE(lo, e.inputMin - 1e-5);
    EXPECT_LE(hi, e.inputMax + 1e-5);
    // r = 0: the statistics are the voxel itself, W = 0, the output is the input.
    const auto id = localContrastEnhancement(*g, {0.0});
    EXPECT_LT(maxAbsDifference(*id.grid, *g), 1e-6);
}

TEST(LocalContrast, AffineChangeOfInputMapsTheOutput)
{
    const auto& p = spherePhantom();
    const auto base = localContrastEnhancement(*p.noisy);
    for (const double a : {7.0, 0.25}) {
        const double b = 100.0;
        const auto out = localContrastEnhancement(*affine(*p.noisy, a, b));
        EXPECT_NEAR(out.inputMin, a * base.inputMin + b, 1e-4 * (a + b));
        EXPECT_LT(maxAbsDifference(*base.grid, *out.grid, [&](double v) { return a * v + b; }), 2e-4 * a + 1e-5 * b);
    }
}

// --- the EM phantom ------------------------------------------------------------------------

// Mean |distance| between the kIso crossings of the image and of the reference along grid
// lines: every edge between neighbouring voxels where the reference crosses kIso within
// 1.5 voxels of the T-tubule surface and away from the SR; the image's crossing is the one
// nearest on the same grid line (searched +-2 voxels; none found counts 2 voxels).
double gridLineIsoShift(const FloatGrid& image, const FloatGrid& reference, const FloatGrid& sdfTt, const FloatGrid& sdfSr)
{
    auto ia = image.getConstAccessor();
    auto ra = reference.getConstAccessor();
    auto ta = sdfTt.getConstAccessor();
    auto sa = sdfSr.getConstAccessor();
    const double voxel = sdfTt.transform().voxelSize().x();
    double total = 0.0;
    std::size_t edges = 0;
    for (auto it = reference.cbeginValueOn(); it; ++it) {
        const Coord c = it.getCoord();
        if (std::fabs(ta.getValue(c)) > 1.5 * voxel || sa.getValue(c) < 4.0 * voxel) continue;
        for (int axis = 0; axis < 3; ++axis) {
            Coord e(0);
            e[axis] = 1;
            const double r0 = *it - kIso, r1 = ra.getValue(c + e) - kIso;
            if (!ra.isValueOn(c + e) || !((r0 < 0) != (r1 < 0))) continue;
            const double tRef = r0 / (r0 - r1);
            double best = 2.0;
            for (int s = -2; s <= 2; ++s) {
                const Coord a = c + Coord(e.x() * s, e.y() * s, e.z() * s), b = a + e;
                if (!ia.isValueOn(a) || !ia.isValueOn(b)) continue;
                const double v0 = ia.getValue(a) - kIso, v1 = ia.getValue(b) - kIso;
                if ((v0 < 0) == (v1 < 0)) continue;
                best = std::min(best, std::fabs(s + v0 / (v0 - v1) - tRef));
            }
            total += best;
            ++edges;
        }
    }
    return edges ? total / double(edges) : 1e9;
}

FloatGrid::Ptr sdfNamed(const Phantom& p, const std::string& name)
{
    for (const auto& g : p.signedDistances)
        if (g->getName() == name) return g;
    return nullptr;
}

TEST(EmPhantom, BilateralAndDiffusionRaisePsnrAndKeepTheTtubuleBoundary)
{
    const Phantom p = makeEmPhantom({1, 1.0, {}});
    const auto tt = sdfNamed(p, "sdf_ttubule"), sr = sdfNamed(p, "sdf_jsr");
    ASSERT_TRUE(tt && sr);
    const double before = psnr(*p.image, *p.cleanImage);
    const double shiftNoisy = gridLineIsoShift(*p.image, *p.cleanImage, *tt, *sr);
    const auto b = bilateralFilter(*p.image);
    const auto d = geometricDiffusion(*p.image);
    const auto bd = geometricDiffusion(*b.grid);
    const double pb = psnr(*b.grid, *p.cleanImage), pd = psnr(*d.grid, *p.cleanImage), pbd = psnr(*bd.grid, *p.cleanImage);
    const double sb = gridLineIsoShift(*b.grid, *p.cleanImage, *tt, *sr), sd = gridLineIsoShift(*d.grid, *p.cleanImage, *tt, *sr),
                 sbd = gridLineIsoShift(*bd.grid, *p.cleanImage, *tt, *sr);
    std::cout << "  EM phantom: PSNR noisy " << before << ", bilateral " << pb << ", diffusion " << pd
              << ", both " << pbd << " dB; T-tubule iso shift noisy " << shiftNoisy << ", bilateral " << sb
              << ", diffusion " << sd << ", both " << sbd << " voxel; noise " << p.truth["noise_sigma"].get<double>()
              << " estimated " << b.noiseSigma << "\n";
    EXPECT_GT(pb, before + 3.0);
    EXPECT_GT(pd, before + 2.0);
    EXPECT_LT(sb, 0.5);
    EXPECT_LT(sd, 0.5);
    EXPECT_LT(sbd, 0.5);
}

TEST(EmPhantom, EnhancementRaisesLocalContrastBetweenClasses)
{
    const Phantom p = makeEmPhantom({1, 1.0, {}});
    const auto e = localContrastEnhancement(*p.cleanImage);
    auto la = p.labels->getConstAccessor();
    auto classOf = [&](const Coord& c) { return int(la.getValue(c)); };
    const openvdb::CoordBBox box = volumeIndexBox(*p.cleanImage);
    // On the noise-free image (the enhancement is applied first in the paper's chain,
    // and noise would be stretched alike): T-tubule vs SR, SR vs background, T-tubule vs background.
    for (auto [a, b] : {std::pair<int, int>{1, 2}, {2, 0}, {1, 0}}) {
        const double before = localClassContrast(*p.cleanImage, classOf, a, b, box);
        const double after = localClassContrast(*e.grid, classOf, a, b, box);
        std::cout << "  EM phantom local contrast classes " << a << " vs " << b << ": " << before << " -> " << after << "\n";
        EXPECT_GT(after, before);
    }
}

// --- real data: a cryo-ET microtubule ---------------------------------------------------------

// The crop is contrast-inverted (dense = bright) and the tube lies in the x-y plane at an
// angle. Its profile across the axis: project along z, find the axis x = x0 + slope y as
// the 20-voxel band of highest mean, then average the projection in 1-voxel bins of the
// distance across the axis. The walls are the maxima of that profile on either side of the
// axis, 4-18 voxels out (a 25 nm tube at 1.052 nm voxels), to sub-voxel precision.
struct TubeAxis {
    double x0 = 0.0, slope = 0.0;
};

std::vector<double> projectZ(const FloatGrid& g, const openvdb::CoordBBox& box)
{
    auto acc = g.getConstAccessor();
    const int nx = box.dim().x(), ny = box.dim().y();
    std::vector<double> p(std::size_t(nx) * ny, 0.0);
    for (int y = 0; y < ny; ++y)
        for (int x = 0; x < nx; ++x) {
            double s = 0.0;
            for (int z = box.min().z(); z <= box.max().z(); ++z) s += acc.getValue(Coord(box.min().x() + x, box.min().y() + y, z));
            p[std::size_t(y) * nx + x] = s / box.dim().z();
        }
    return p;
}

TubeAxis findTubeAxis(const std::vector<double>& p, int nx, int ny)
{
    double mean = 0.0;
    for (double v : p) mean += v;
    mean /= double(p.size());
    TubeAxis best;
    double bestScore = -1e300;
    for (int si = -100; si <= 100; ++si) {
        const double slope = si * 0.01;
        // Histogram of x - slope y (1-voxel bins), then the best 20-bin window.
        const int lo = int(std::floor(std::min(0.0, -slope * ny))) - 1, hi = int(std::ceil(nx + std::max(0.0, -slope * ny))) + 1;
        std::vector<double> sum(std::size_t(hi - lo + 1), 0.0), count(sum.size(), 0.0);
        for (int y = 0; y < ny; ++y)
            for (int x = 0; x < nx; ++x) {
                const int b = int(std::floor(x - slope * y)) - lo;
                sum[std::size_t(b)] += p[std::size_t(y) * nx + x] - mean;
                count[std::size_t(b)] += 1.0;
            }
        for (std::size_t b = 0; b + 20 < sum.size(); ++b) {
            double s = 0.0, n = 0.0;
            for (std::size_t k = b; k < b + 20; ++k) s += sum[k], n += count[k];
            if (n < 20.0 * ny * 0.8) continue; // the band must lie inside the crop along its length
            if (s / n > bestScore) {
                bestScore = s / n;
                best.slope = slope;
                best.x0 = double(lo) + double(b) + 10.0;
            }
        }
    }
    return best;
}

std::pair<double, double> tubeWalls(const std::vector<double>& p, int nx, int ny, const TubeAxis& axis)
{
    const double c = 1.0 / std::sqrt(1.0 + axis.slope * axis.slope);
    const int half = 20;
    std::vector<double> sum(2 * half + 1, 0.0), count(sum.size(), 0.0);
    for (int y = 0; y < ny; ++y)
        for (int x = 0; x < nx; ++x) {
            const int b = int(std::lround((x - axis.x0 - axis.slope * y) * c)) + half;
            if (b < 0 || b > 2 * half) continue;
            sum[std::size_t(b)] += p[std::size_t(y) * nx + x];
            count[std::size_t(b)] += 1.0;
        }
    std::vector<double> prof(sum.size());
    for (std::size_t i = 0; i < prof.size(); ++i) prof[i] = count[i] ? sum[i] / count[i] : 0.0;
    auto peak = [&](int from, int to) {
        int best = from;
        for (int i = from; i <= to; ++i)
            if (prof[std::size_t(i)] > prof[std::size_t(best)]) best = i;
        const double a = prof[std::size_t(best - 1)], b = prof[std::size_t(best)], cc = prof[std::size_t(best + 1)];
        const double den = a - 2 * b + cc;
        return double(best - half) + (den < 0.0 ? 0.5 * (a - cc) / den : 0.0);
    };
    return {peak(half - 18, half - 4), peak(half + 4, half + 18)};
}

TEST(RealData, MicrotubuleNoiseDropsAndWallsStay)
{
    const std::string dir = test::sharedDataDir();
    if (dir.empty()) GTEST_SKIP() << "../shared/data is absent";
    const auto grid = openvdb::gridPtrCast<FloatGrid>(readVolume(dir + "/cryoet/13pf_MT.tif"));
    ASSERT_TRUE(grid);
    const openvdb::CoordBBox box = volumeIndexBox(*grid);
    const int nx = box.dim().x(), ny = box.dim().y();
    const auto p0 = projectZ(*grid, box);
    const TubeAxis axis = findTubeAxis(p0, nx, ny);
    const auto before = tubeWalls(p0, nx, ny, axis);

    const double noise0 = estimateNoise(*grid).sigma;
    const auto b = bilateralFilter(*grid);
    const auto d = geometricDiffusion(*grid);
    const double noiseB = estimateNoise(*b.grid).sigma, noiseD = estimateNoise(*d.grid).sigma;
    const auto wb = tubeWalls(projectZ(*b.grid, box), nx, ny, axis);
    const auto wd = tubeWalls(projectZ(*d.grid, box), nx, ny, axis);
    std::cout << "  13pf microtubule (axis x = " << axis.x0 << " + " << axis.slope << " y): noise " << noise0
              << " -> bilateral " << noiseB << " (sigma_range " << b.sigmaRange << "), diffusion " << noiseD
              << "; walls at " << before.first << ", " << before.second << " voxels from the axis -> " << wb.first << ", "
              << wb.second << " (bilateral), " << wd.first << ", " << wd.second << " (diffusion)\n";
    // The walls of a 25 nm tube: 8-13 voxels either side of the axis.
    EXPECT_GT(before.second - before.first, 16.0);
    EXPECT_LT(before.second - before.first, 26.0);
    EXPECT_LT(noiseB, 0.8 * noise0);
    EXPECT_LT(noiseD, 0.8 * noise0);
    EXPECT_NEAR(wb.first, before.first, 1.0);
    EXPECT_NEAR(wb.second, before.second, 1.0);
    EXPECT_NEAR(wd.first, before.first, 1.0);
    EXPECT_NEAR(wd.second, before.second, 1.0);
}

} // namespace

