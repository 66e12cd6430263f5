// Tests of the synthetic phantoms: determinism, consistency of the ground truth with the
// voxels (labels, signed distances, intensities), the exact volumes against supersampled
// counts, the lm graph truth, and the files writePhantom produces.
#include "phantom/em_geometry.h"
#include "phantom/phantom.h"

#include "core/error.h"
#include "core/progress.h"
#include "core/volume.h"
#include "io/vdb.h"
#include "io/volume_file.h"
#include "test_support.h"

#include <gtest/gtest.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <fstream>
#include <map>
#include <set>

namespace {

using namespace myomesh;
using openvdb::Coord;
using openvdb::Vec3d;

const Phantom& emPhantom()
{
    static const Phantom phantom = makeEmPhantom({1, 1.0, {}});
    return phantom;
}

const Phantom& lmPhantom()
{
    static const Phantom phantom = makeLmPhantom({1, 1.0, {}});
    return phantom;
}

/// The grid's values over its index box, x fastest.
template <typename GridT>
std::vector<typename GridT::ValueType> denseValues(const GridT& grid, Coord& dims)
{
    const openvdb::CoordBBox box = volumeIndexBox(grid);
    dims = box.dim();
    std::vector<typename GridT::ValueType> values(std::size_t(dims.x()) * dims.y() * dims.z());
    auto accessor = grid.getConstAccessor();
    std::size_t n = 0;
    for (int k = box.min().z(); k <= box.max().z(); ++k)
        for (int j = box.min().y(); j <= box.max().y(); ++j)
            for (int i = box.min().x(); i <= box.max().x(); ++i) values[n++] = accessor.getValue(Coord(i, j, k));
    return values;
}

std::vector<float> floats(const openvdb::FloatGrid& grid)
{
    Coord dims;
    return denseValues(grid, dims);
}

std::vector<std::int32_t> labelsOf(const Phantom& phantom, Coord& dims)
{
    return denseValues(*phantom.labels, dims);
}

const openvdb::FloatGrid& sdfNamed(const Phantom& phantom, const std::string& name)
{
    for (const auto& grid : phantom.signedDistances)
        if (grid->getName() == name) return *grid;
    throw std::runtime_error("no grid " + name);
}

double relativeError(double value, double reference) { return std::abs(value - reference) / reference; }

// --- em -------------------------------------------------------------------------------

TEST(EmPhantom, GridsHaveTheContractMetadata)
{
    const Phantom& p = emPhantom();
    EXPECT_EQ(p.kind, "em");
    EXPECT_EQ(p.labels->getName(), "labels");
    EXPECT_EQ(p.labels->metaValue<std::string>("class_1"), "ttubule");
    EXPECT_EQ(p.labels->metaValue<std::string>("class_2"), "jsr");
    EXPECT_EQ(p.labels->metaValue<std::string>("class_3"), "sr_island");
    for (const openvdb::GridBase* grid : {static_cast<const openvdb::GridBase*>(p.image.get()),
                                          static_cast<const openvdb::GridBase*>(p.cleanImage.get()),
                                          static_cast<const openvdb::GridBase*>(p.labels.get())}) {
        EXPECT_EQ(grid->metaValue<std::string>(meta::kModality), "em");
        EXPECT_EQ(grid->metaValue<std::string>(meta::kUnits), "nm");
        EXPECT_EQ(volumeIndexBox(*grid), openvdb::CoordBBox(Coord(0), Coord(100, 90, 50)));
        EXPECT_EQ(grid->activeVoxelCount(), openvdb::Index64(101 * 91 * 51)); // background voxels active too
        EXPECT_NEAR(voxelSizeNm(*grid).x(), 3.5, 1e-12);
        EXPECT_NEAR(originNm(*grid).length(), 0.0, 1e-12);
    }
    ASSERT_EQ(p.signedDistances.size(), 3u);
    EXPECT_EQ(p.signedDistances[0]->getName(), "sdf_ttubule");
    EXPECT_EQ(p.signedDistances[1]->getName(), "sdf_jsr");
    EXPECT_EQ(p.signedDistances[2]->getName(), "sdf_sr_island");
    EXPECT_EQ(p.truth["dims"], nlohmann::json({101, 91, 51}));
    EXPECT_EQ(p.truth["classes"][0]["name"], "ttubule");
    EXPECT_EQ(p.truth["classes"][1]["name"], "jsr");
    EXPECT_EQ(p.truth["classes"][2]["name"], "sr_island");
}

TEST(EmPhantom, SameSeedSameImagesWhateverTheThreadCount)
{
    const Phantom& reference = emPhantom();
    Phantom serial;
    tbb::task_arena oneThread(1);
    oneThread.execute([&] { serial = makeEmPhantom({1, 1.0, {}}); });
    EXPECT_EQ(floats(*serial.image), floats(*reference.image)); // bitwise
    EXPECT_EQ(floats(*serial.cleanImage), floats(*reference.cleanImage));
    Coord dims;
    EXPECT_EQ(labelsOf(serial, dims), labelsOf(reference, dims));
    EXPECT_EQ(serial.truth, reference.truth);

    const Phantom other = makeEmPhantom({2, 1.0, {}});
    const std::vector<float> a = floats(*reference.image), b = floats(*other.image);
    std::size_t differing = 0;
    for (std::size_t n = 0; n < a.size(); ++n) differing += a[n] != b[n];
    EXPECT_GT(differing, a.size() * 9 / 10);
    EXPECT_EQ(labelsOf(other, dims), labelsOf(reference, dims)); // geometry does not depend on the seed
}

/// Label voxel counts x voxel volume against truth.json's volumes.
std::map<std::string, double> labelVolumeErrors(const Phantom& p)
{
    Coord dims;
    const std::vector<std::int32_t> labels = labelsOf(p, dims);
    const double h = p.truth["voxel_size_nm"][0];
    std::map<std::string, double> errors;
    for (const auto& c : p.truth["classes"]) {
        const int label = c["label"];
        const double voxels = double(std::count(labels.begin(), labels.end(), label));
        EXPECT_EQ(voxels, p.truth["label_voxels"][c["name"].get<std::string>()].get<double>());
        errors[c["name"]] = relativeError(voxels * h * h * h, c["volume_nm3"]);
        std::cout << "  " << c["name"] << " scale " << p.truth["scale"] << ": voxels x h^3 = " << voxels * h * h * h
                  << " nm^3, exact " << c["volume_nm3"] << " nm^3, relative error " << errors[c["name"]] << "\n";
    }
    return errors;
}

TEST(EmPhantom, LabelVolumesMatchTheExactVolumes)
{
    const auto coarse = labelVolumeErrors(emPhantom());
    EXPECT_LT(coarse.at("ttubule"), 0.02);
    EXPECT_LT(coarse.at("jsr"), 0.02);
    EXPECT_LT(coarse.at("sr_island"), 0.10);
    const auto fine = labelVolumeErrors(makeEmPhantom({1, 2.0, {}}));
    EXPECT_LT(fine.at("ttubule"), 0.01);
    EXPECT_LT(fine.at("jsr"), 0.01);
    EXPECT_LT(fine.at("sr_island"), 0.05);
    // The true volumes do not depend on the voxel size.
    const Phantom& p = emPhantom();
    const phantom_detail::EmDyadGeometry geometry;
    EXPECT_DOUBLE_EQ(p.truth["classes"][0]["volume_nm3"].get<double>(), geometry.ttubuleVolume());
}

TEST(EmPhantom, ExactVolumesMatchSupersampledCounts)
{
    // 4^3 sub-samples in voxels near a surface, the centre's class elsewhere. The stored signed
    // distances are within a factor 1.5 of the true distance, so a voxel whose centre is more
    // than two voxel diagonals away cannot straddle the surface.
    const Phantom& p = emPhantom();
    const phantom_detail::EmDyadGeometry geometry;
    Coord dims;
    const std::vector<std::int32_t> labels = labelsOf(p, dims);
    const std::vector<float> sdfTt = floats(sdfNamed(p, "sdf_ttubule")), sdfJsr = floats(sdfNamed(p, "sdf_jsr"));
    const double h = 3.5, nearSurface = 2.0 * h * std::sqrt(3.0);
    constexpr int kSub = 4;
    using Counts = std::array<std::uint64_t, 4>; // sub-samples per label
    const Counts counts = tbb::parallel_reduce(
        tbb::blocked_range<int>(0, dims.z()), Counts{},
        [&](const tbb::blocked_range<int>& range, Counts c) {
            for (int k = range.begin(); k != range.end(); ++k)
                for (int j = 0; j < dims.y(); ++j)
                    for (int i = 0; i < dims.x(); ++i) {
                        const std::size_t n = i + std::size_t(dims.x()) * (j + std::size_t(dims.y()) * k);
                        if (std::abs(sdfTt[n]) > nearSurface && std::abs(sdfJsr[n]) > nearSurface) {
                            c[labels[n]] += kSub * kSub * kSub;
                            continue;
                        }
                        for (int a = 0; a < kSub; ++a)
                            for (int b = 0; b < kSub; ++b)
                                for (int d = 0; d < kSub; ++d) {
                                    const Vec3d offset = (Vec3d(a, b, d) + Vec3d(0.5)) / kSub - Vec3d(0.5);
                                    ++c[geometry.label((Vec3d(i, j, k) + offset) * h)];
                                }
                    }
            return c;
        },
        [](Counts a, const Counts& b) {
            for (int l = 0; l < 4; ++l) a[l] += b[l];
            return a;
        });
    const double sampleVolume = std::pow(h / kSub, 3);
    const double ttubule = counts[1] * sampleVolume, jsr = counts[2] * sampleVolume;
    std::cout << "  supersampled ttubule " << ttubule << " vs exact " << geometry.ttubuleVolume() << ", jsr " << jsr
              << " vs exact " << geometry.jsrVolume() << " (curvature sign flipped: " << geometry.jsrVolume(1, -1.0)
              << ")\n";
    EXPECT_LT(relativeError(ttubule, geometry.ttubuleVolume()), 0.005);
    EXPECT_LT(relativeError(jsr, geometry.jsrVolume()), 0.005);
    // The curvature term matters: with its sign flipped the analytic volume is far off.
    EXPECT_GT(relativeError(jsr, geometry.jsrVolume(1, -1.0)), 0.03);
    // The quadrature has converged.
    EXPECT_LT(relativeError(geometry.ttubuleVolume(2), geometry.ttubuleVolume()), 1e-9);
    EXPECT_LT(relativeError(geometry.jsrVolume(2), geometry.jsrVolume()), 1e-7);
}

TEST(EmPhantom, EllipseDistanceIsExact)
{
    using phantom_detail::signedDistanceToEllipse;
    EXPECT_NEAR(signedDistanceToEllipse(0, 0, 45, 30), -30, 1e-12);
    EXPECT_NEAR(signedDistanceToEllipse(50, 0, 45, 30), 5, 1e-12);
    EXPECT_NEAR(signedDistanceToEllipse(0, -40, 45, 30), 10, 1e-12);
    EXPECT_NEAR(signedDistanceToEllipse(10, 0, 30, 45), -20, 1e-12); // a < b: on the minor axis
    // On the major axis near the centre the nearest point is off the axis: (18, 27.50) for (10, 0).
    EXPECT_NEAR(signedDistanceToEllipse(10, 0, 45, 30), -std::hypot(8.0, 30.0 * std::sqrt(0.84)), 1e-12);
    // A point off the surface along the outward normal at a surface point is at that offset.
    for (double t = 0.1; t < 6.3; t += 0.37) {
        const double a = 45, b = 30, x = a * std::cos(t), y = b * std::sin(t);
        const Vec3d normal = Vec3d(x / (a * a), y / (b * b), 0).unit();
        for (double offset : {-12.0, -3.0, 0.5, 12.5, 28.5})
            EXPECT_NEAR(signedDistanceToEllipse(x + offset * normal.x(), y + offset * normal.y(), a, b), offset, 1e-9)
                << "t " << t << " offset " << offset;
    }
}

TEST(EmPhantom, SignedDistancesAgreeWithLabels)
{
    const Phantom& p = emPhantom();
    Coord dims;
    const std::vector<std::int32_t> labels = labelsOf(p, dims);
    const std::vector<float> tt = floats(sdfNamed(p, "sdf_ttubule")), jsr = floats(sdfNamed(p, "sdf_jsr")),
                             island = floats(sdfNamed(p, "sdf_sr_island"));
    for (std::size_t n = 0; n < labels.size(); ++n) {
        ASSERT_EQ(tt[n] < 0.0f, labels[n] == 1) << n;
        ASSERT_EQ(jsr[n] < 0.0f, labels[n] == 2) << n;
        ASSERT_EQ(island[n] < 0.0f, labels[n] == 3) << n;
    }
    // |gradient| = 1 outside the tube away from the neck (where the semi-axes vary) and the faces.
    const double h = 3.5, length = 353.5;
    auto at = [&](int i, int j, int k) { return tt[i + std::size_t(dims.x()) * (j + std::size_t(dims.y()) * k)]; };
    int tested = 0, unit = 0;
    for (int k = 1; k + 1 < dims.z(); ++k)
        for (int j = 1; j + 1 < dims.y(); ++j)
            for (int i = 1; i + 1 < dims.x(); ++i) {
                const double x = i * h, d = at(i, j, k);
                if (d < 3.0 || d > 40.0 || (x > 0.03 * length && x < 0.37 * length)) continue;
                const Vec3d gradient(at(i + 1, j, k) - at(i - 1, j, k), at(i, j + 1, k) - at(i, j - 1, k),
                                     at(i, j, k + 1) - at(i, j, k - 1));
                ++tested;
                unit += std::abs(gradient.length() / (2 * h) - 1.0) < 0.03;
            }
    std::cout << "  |grad sdf_ttubule| within 3% of 1 at " << unit << " of " << tested << " voxels\n";
    EXPECT_GT(tested, 10000);
    EXPECT_GT(unit, 0.99 * tested);
    // The jSR mid-surface (sdf_ttubule = 20.5) inside the sheets lies in the jsr labels.
    int onMidSurface = 0;
    for (std::size_t n = 0; n < labels.size(); ++n)
        if (std::abs(tt[n] - 20.5) < 0.5 * h && jsr[n] < -h) {
            ++onMidSurface;
            ASSERT_EQ(labels[n], 2) << n;
        }
    EXPECT_GT(onMidSurface, 500);
}

/// Checks \p levelSets against the analytic \p phantom.signedDistances: level sets of
/// background 3 voxels whose active voxels are those of the box within the band, holding
/// the analytic distance, and whose other voxels are -+background with the analytic sign.
void expectNarrowBands(const Phantom& phantom, const std::vector<openvdb::FloatGrid::Ptr>& levelSets)
{
    ASSERT_EQ(levelSets.size(), phantom.signedDistances.size());
    for (std::size_t g = 0; g < levelSets.size(); ++g) {
        const openvdb::FloatGrid& ls = *levelSets[g];
        const openvdb::FloatGrid& analytic = *phantom.signedDistances[g];
        const float h = float(voxelSizeNm(analytic).x()), background = 3.0f * h;
        EXPECT_EQ(ls.getName(), analytic.getName());
        EXPECT_EQ(ls.getGridClass(), openvdb::GRID_LEVEL_SET);
        EXPECT_EQ(ls.background(), background);
        EXPECT_EQ(ls.metaValue<std::string>(meta::kUnits), "nm");
        const openvdb::CoordBBox box = volumeIndexBox(ls);
        EXPECT_EQ(box, volumeIndexBox(*phantom.labels));
        EXPECT_TRUE(box.isInside(ls.evalActiveVoxelBoundingBox())) << ls.getName();
        EXPECT_LT(ls.activeVoxelCount(), box.volume() / 2) << ls.getName() << ": a narrow band, not the box";
        auto la = ls.getConstAccessor();
        auto aa = analytic.getConstAccessor();
        std::size_t band = 0, wrong = 0;
        for (auto c = box.begin(); c; ++c) {
            const float v = la.getValue(*c), d = aa.getValue(*c);
            const bool inBand = std::abs(d) < background;
            band += inBand;
            wrong += la.isValueOn(*c) != inBand || v != (inBand ? d : std::copysign(background, d));
        }
        EXPECT_EQ(wrong, 0u) << ls.getName();
        EXPECT_EQ(ls.activeVoxelCount(), band) << ls.getName();
    }
}

TEST(EmPhantom, SdfVdbHoldsNarrowBandLevelSets)
{
    const Phantom& p = emPhantom();
    const std::vector<openvdb::FloatGrid::Ptr> levelSets = signedDistanceLevelSets(p);
    expectNarrowBands(p, levelSets);
    // The analytic far field is bounded (the centerline foot search no longer diverges at the
    // box corners, where it gave 5e13 nm).
    for (const auto& g : p.signedDistances) {
        const std::vector<float> values = floats(*g);
        const auto [lo, hi] = std::minmax_element(values.begin(), values.end());
        EXPECT_GT(*lo, -50.0f) << g->getName();
        EXPECT_LT(*hi, 506.0f) << g->getName(); // the box diagonal
    }
    // sdf_jsr is a distance in its band outside the sheets too, at their edges and corners.
    Coord dims;
    const std::vector<float> jsr = floats(sdfNamed(p, "sdf_jsr"));
    dims = volumeIndexBox(*p.labels).dim();
    const double h = 3.5;
    auto at = [&](int i, int j, int k) { return jsr[i + std::size_t(dims.x()) * (j + std::size_t(dims.y()) * k)]; };
    int tested = 0, unit = 0;
    for (int k = 1; k + 1 < dims.z(); ++k)
        for (int j = 1; j + 1 < dims.y(); ++j)
            for (int i = 1; i + 1 < dims.x(); ++i) {
                const double d = at(i, j, k);
                if (d < 0.5 * h || d > 3.0 * h) continue;
                const Vec3d gradient(at(i + 1, j, k) - at(i - 1, j, k), at(i, j + 1, k) - at(i, j - 1, k),
                                     at(i, j, k + 1) - at(i, j, k - 1));
                ++tested;
                unit += std::abs(gradient.length() / (2 * h) - 1.0) < 0.1;
            }
    // 86% (17,211 of 19,961); the max of the pieces' distances, used before outside too, gave 81%.
    std::cout << "  |grad sdf_jsr| within 10% of 1 at " << unit << " of " << tested << " voxels of the outer band\n";
    EXPECT_GT(tested, 5000);
    EXPECT_GT(unit, 0.85 * tested);
}

TEST(LmPhantom, SdfVdbHoldsANarrowBandLevelSet)
{
    expectNarrowBands(lmPhantom(), signedDistanceLevelSets(lmPhantom()));
}

TEST(EmPhantom, GeometryKeepsItsClearances)
{
    const phantom_detail::EmDyadGeometry geometry;
    const auto& g = geometry.parameters();
    // The SR island is at least 25 nm from the T-tubule and the jSR: Euclidean distance from
    // points of its surface to the voxels (3.5 nm) labelled ttubule or jsr, less half a voxel diagonal.
    const Phantom& p = emPhantom();
    Coord dims;
    const std::vector<std::int32_t> labels = labelsOf(p, dims);
    std::vector<Vec3d> surface;
    for (double t = 0.05; t < M_PI; t += 0.1)
        for (double s = 0; s < 2 * M_PI; s += 0.1)
            surface.push_back(g.islandCentre + Vec3d(g.islandSemiAxes.x() * std::sin(t) * std::cos(s),
                                                     g.islandSemiAxes.y() * std::sin(t) * std::sin(s),
                                                     g.islandSemiAxes.z() * std::cos(t)));
    const double h = 3.5;
    double nearest = 1e9;
    for (int k = 0; k < dims.z(); ++k)
        for (int j = 0; j < dims.y(); ++j)
            for (int i = 0; i < dims.x(); ++i) {
                const int label = labels[i + std::size_t(dims.x()) * (j + std::size_t(dims.y()) * k)];
                if (label != 1 && label != 2) continue;
                const Vec3d x(i * h, j * h, k * h);
                if ((x - g.islandCentre).length() > nearest + 20.0) continue;
                for (const Vec3d& q : surface) nearest = std::min(nearest, (x - q).length());
            }
    std::cout << "  island clearance to ttubule/jsr voxels: " << nearest << " nm\n";
    EXPECT_GT(nearest - 0.5 * h * std::sqrt(3.0), 25.0);
    // The jSR keeps away from the box faces: no jsr label on the outer two voxel layers.
    for (int k = 0; k < dims.z(); ++k)
        for (int j = 0; j < dims.y(); ++j)
            for (int i = 0; i < dims.x(); ++i) {
                const bool face = i < 2 || j < 2 || k < 2 || i >= dims.x() - 2 || j >= dims.y() - 2 || k >= dims.z() - 2;
                if (face) {
                    ASSERT_NE(labels[i + std::size_t(dims.x()) * (j + std::size_t(dims.y()) * k)], 2);
                }
            }
}

TEST(EmPhantom, TtubuleIsDarkestSrIntermediate)
{
    const Phantom& p = emPhantom();
    Coord dims;
    const std::vector<std::int32_t> labels = labelsOf(p, dims);
    const std::vector<float> image = floats(*p.image);
    std::array<double, 4> sum{}, count{};
    for (std::size_t n = 0; n < labels.size(); ++n) sum[labels[n]] += image[n], ++count[labels[n]];
    const double background = sum[0] / count[0], ttubule = sum[1] / count[1], jsr = sum[2] / count[2];
    std::cout << "  mean image: ttubule " << ttubule << ", jsr " << jsr << ", background " << background << "\n";
    EXPECT_LT(ttubule, jsr);
    EXPECT_LT(jsr, background);
    // The noise has the stated sigma: compare the image with the clean (blurred, noise-free) one.
    const std::vector<float> clean = floats(*p.cleanImage);
    double sq = 0.0;
    for (std::size_t n = 0; n < image.size(); ++n) sq += (image[n] - clean[n]) * double(image[n] - clean[n]);
    EXPECT_NEAR(std::sqrt(sq / image.size()), p.truth["noise_sigma"].get<double>(), 0.002);
}

// --- lm -------------------------------------------------------------------------------

TEST(LmPhantom, GraphTruthIsConsistent)
{
    const nlohmann::json& truth = lmPhantom().truth;
    EXPECT_EQ(truth["dims"], nlohmann::json({153, 102, 51}));
    double branchSum = 0.0, segmentSum = 0.0, transverse = 0.0;
    for (const auto& b : truth["branches"]) branchSum += b["length_nm"].get<double>();
    std::map<int, int> degree;
    std::set<std::pair<int, int>> segmentSet;
    for (const auto& s : truth["segments"]) {
        const double length = s["length_nm"];
        segmentSum += length;
        if (s["orientation_deg"].get<double>() >= 60.0) transverse += length;
        const int a = s["nodes"][0], b = s["nodes"][1];
        ++degree[a], ++degree[b];
        segmentSet.insert({std::min(a, b), std::max(a, b)});
    }
    EXPECT_NEAR(branchSum, truth["total_length_nm"].get<double>(), 1e-6 * branchSum);
    EXPECT_NEAR(segmentSum, branchSum, 1e-6 * branchSum);
    EXPECT_GT(transverse / segmentSum, 0.5);
    int junctions = 0, endpoints = 0;
    for (const auto& [node, d] : degree) junctions += d >= 3, endpoints += d == 1;
    EXPECT_EQ(truth["junctions"].get<int>(), junctions);
    EXPECT_EQ(truth["endpoints"].get<int>(), endpoints);
    EXPECT_GT(junctions, 5);
    // No isolated nodes; every node is used by a segment.
    EXPECT_EQ(degree.size(), truth["nodes"].size());
    // Branches follow segments, and their interior nodes have degree 2.
    std::size_t branchSegments = 0;
    for (const auto& b : truth["branches"]) {
        const auto& nodes = b["nodes"];
        for (std::size_t i = 0; i + 1 < nodes.size(); ++i) {
            const int a = nodes[i], c = nodes[i + 1];
            EXPECT_TRUE(segmentSet.count({std::min(a, c), std::max(a, c)}));
            if (i > 0) {
                EXPECT_EQ(degree[a], 2);
            }
        }
        branchSegments += nodes.size() - 1;
        if (b["type"] == "tip-tip") {
            EXPECT_TRUE(degree[nodes.front()] == 1 && degree[nodes.back()] == 1);
        }
    }
    EXPECT_EQ(branchSegments, truth["segments"].size());
    std::cout << "  lm: " << truth["nodes"].size() << " nodes, " << truth["segments"].size() << " segments, "
              << truth["branches"].size() << " branches, " << junctions << " junctions, total length "
              << branchSum << " nm, transverse fraction " << transverse / segmentSum << "\n";
}

TEST(LmPhantom, LabelsSignedDistanceAndVolumeAgree)
{
    const Phantom& p = lmPhantom();
    Coord dims;
    const std::vector<std::int32_t> labels = labelsOf(p, dims);
    const std::vector<float> sdf = floats(sdfNamed(p, "sdf_ttubule"));
    const double h = 59.0, radius = p.truth["tube_radius_nm"];
    std::vector<std::pair<Vec3d, Vec3d>> segments;
    for (const auto& s : p.truth["segments"]) {
        auto position = [&](int id) {
            const auto& q = p.truth["nodes"][id]["position_nm"];
            return Vec3d(q[0].get<double>(), q[1].get<double>(), q[2].get<double>());
        };
        segments.push_back({position(s["nodes"][0]), position(s["nodes"][1])});
    }
    std::uint64_t tube = 0;
    for (int k = 0; k < dims.z(); ++k)
        for (int j = 0; j < dims.y(); ++j)
            for (int i = 0; i < dims.x(); ++i) {
                const std::size_t n = i + std::size_t(dims.x()) * (j + std::size_t(dims.y()) * k);
                ASSERT_EQ(sdf[n] < 0.0f, labels[n] == 1) << n;
                tube += labels[n] == 1;
                if ((i + j + k) % 7 != 0) continue;
                // The binned search finds the true nearest segment: compare with brute force.
                const Vec3d x(i * h, j * h, k * h);
                double nearest = 1e300;
                for (const auto& [a, b] : segments) {
                    const Vec3d ab = b - a;
                    const double t = std::clamp((x - a).dot(ab) / ab.lengthSqr(), 0.0, 1.0);
                    nearest = std::min(nearest, (x - (a + t * ab)).length());
                }
                ASSERT_NEAR(sdf[n], nearest - radius, 1e-2) << n;
            }
    const double volume = p.truth["classes"][0]["volume_nm3"];
    std::cout << "  lm ttubule: voxels x h^3 = " << tube * h * h * h << " nm^3, supersampled " << volume
              << " nm^3, relative error " << relativeError(tube * h * h * h, volume) << "\n";
    EXPECT_EQ(p.truth["label_voxels"]["ttubule"].get<std::uint64_t>(), tube);
    EXPECT_LT(relativeError(tube * h * h * h, volume), 0.06);
    // The supersampled volume is near the capsules' analytic length x pi r^2 (overlaps at nodes aside).
    const double cylinders = p.truth["total_length_nm"].get<double>() * M_PI * radius * radius;
    EXPECT_LT(relativeError(volume, cylinders), 0.1);
    EXPECT_EQ(p.labels->metaValue<std::string>("class_1"), "ttubule");
    EXPECT_EQ(p.labels->activeVoxelCount(), openvdb::Index64(153 * 102 * 51));
}

TEST(LmPhantom, DeterministicAndTubesBright)
{
    const Phantom& reference = lmPhantom();
    Phantom serial;
    tbb::task_arena oneThread(1);
    oneThread.execute([&] { serial = makeLmPhantom({1, 1.0, {}}); });
    EXPECT_EQ(floats(*serial.image), floats(*reference.image));
    EXPECT_EQ(serial.truth, reference.truth);
    const Phantom other = makeLmPhantom({5, 1.0, {}});
    EXPECT_NE(floats(*other.image), floats(*reference.image));
    EXPECT_NE(other.truth["segments"], reference.truth["segments"]);

    Coord dims;
    const std::vector<std::int32_t> labels = labelsOf(reference, dims);
    const std::vector<float> image = floats(*reference.image);
    double inside = 0, outside = 0, nIn = 0, nOut = 0;
    for (std::size_t n = 0; n < labels.size(); ++n)
        (labels[n] ? inside : outside) += image[n], (labels[n] ? nIn : nOut) += 1;
    // The PSF (sigma_z 350 nm) spreads a 250 nm tube: the mean inside is well under 1.0.
    std::cout << "  lm mean image: tubes " << inside / nIn << ", background " << outside / nOut << "\n";
    EXPECT_GT(inside / nIn, outside / nOut + 0.1);
    // Scale extends x only.
    const Phantom longer = makeLmPhantom({1, 2.0, {}});
    EXPECT_EQ(longer.truth["dims"], nlohmann::json({306, 102, 51}));
    EXPECT_GT(longer.truth["z_disks_x_nm"].size(), reference.truth["z_disks_x_nm"].size());
}

// --- writePhantom ----------------------------------------------------------------------

void expectPhantomFiles(const Phantom& phantom, const std::string& imageName)
{
    test::ScratchDir scratch;
    const std::string dir = scratch.file("out/phantom"); // created, parents too
    const std::vector<std::string> written = writePhantom(phantom, dir);
    EXPECT_EQ(written.size(), 5u);
    for (const std::string& name : {imageName, "image_clean" + imageName.substr(5), std::string("labels.vdb"),
                                    std::string("sdf.vdb"), std::string("truth.json")})
        EXPECT_TRUE(test::fileExists(dir + "/" + name)) << name;

    std::ifstream in(dir + "/truth.json");
    const nlohmann::json truth = nlohmann::json::parse(in);
    EXPECT_EQ(truth["files"]["image"], imageName);
    EXPECT_TRUE(truth.contains("generator"));
    EXPECT_EQ(truth["classes"], phantom.truth["classes"]);
    EXPECT_EQ(truth["voxel_size_nm"], phantom.truth["voxel_size_nm"]);

    const VolumePtr image = readVolume(dir + "/" + imageName);
    EXPECT_EQ(volumeIndexBox(*image).dim(), volumeIndexBox(*phantom.image).dim());
    EXPECT_NEAR(voxelSizeNm(*image).x(), phantom.truth["voxel_size_nm"][0].get<double>(), 1e-3);
    ReadOptions asLabels;
    asLabels.valueType = VolumeValueType::Int32;
    const VolumePtr labels = readVolume(dir + "/labels.vdb", asLabels);
    EXPECT_EQ(labels->getName(), "labels");
    EXPECT_EQ(labels->metaValue<std::string>("class_1"), "ttubule");
    const std::vector<VolumePtr> sdfs = readVdbGrids(dir + "/sdf.vdb");
    ASSERT_EQ(sdfs.size(), phantom.signedDistances.size());
    std::set<std::string> sdfNames, expected; // OpenVDB files list grids by name, not in write order
    for (const auto& g : sdfs) {
        sdfNames.insert(g->getName());
        EXPECT_EQ(g->getGridClass(), openvdb::GRID_LEVEL_SET) << g->getName();
        const auto grid = openvdb::gridPtrCast<openvdb::FloatGrid>(g);
        ASSERT_TRUE(grid);
        EXPECT_NEAR(grid->background(), 3.0 * voxelSizeNm(*grid).x(), 1e-4);
        EXPECT_LT(grid->activeVoxelCount(), volumeIndexBox(*grid).volume()); // a narrow band
        float lo = 0, hi = 0;
        OPENVDB_NO_DEPRECATION_WARNING_BEGIN // Grid::evalMinMax: deprecated in OpenVDB 10
        grid->evalMinMax(lo, hi);
        OPENVDB_NO_DEPRECATION_WARNING_END
        EXPECT_GE(lo, -grid->background() - 1e-4f);
        EXPECT_LE(hi, grid->background() + 1e-4f);
    }
    for (const auto& g : phantom.signedDistances) expected.insert(g->getName());
    EXPECT_EQ(sdfNames, expected);
}

TEST(WritePhantom, WritesTheContractFiles)
{
    setQuiet(true); // no progress lines from the writers
    expectPhantomFiles(makeEmPhantom({3, 0.5, {}}), "image.mrc");
    expectPhantomFiles(makeLmPhantom({3, 0.5, {}}), "image.tif");
}

TEST(WritePhantom, RejectsBadScale)
{
    EXPECT_THROW(makeEmPhantom({1, 0.0, {}}), std::runtime_error);
    EXPECT_THROW(makeEmPhantom({1, -1.0, {}}), std::runtime_error);
    EXPECT_THROW(makeLmPhantom({1, std::nan(""), {}}), std::runtime_error);
}

} // namespace

namespace {

TEST(LmPhantom, DimsSetTheStackSize)
{
    using namespace myomesh;
    const Phantom p = makeLmPhantom({1, 1.0, {64, 40, 24}});
    EXPECT_EQ(p.truth["dims"], nlohmann::json({64, 40, 24}));
    const openvdb::CoordBBox box = volumeIndexBox(*p.image);
    EXPECT_EQ(box.dim(), openvdb::Coord(64, 40, 24));
    EXPECT_THROW(makeLmPhantom({1, 1.0, {64, 40}}), Error);
    EXPECT_THROW(makeLmPhantom({1, 1.0, {4, 40, 24}}), Error);
}

TEST(LmPhantom, ImageModelFamily)
{
    // What real stacks vary in: anisotropic voxels (70 x 70 x 200 nm), a wider z PSF, thinner
    // tubes, uneven illumination, detector counts. Two seeds each: labels agree with the
    // distances, the label volume with the supersampled one, counts are whole and uint16,
    // the brightness falls across y as asked.
    using namespace myomesh;
    for (std::uint64_t seed : {2u, 3u}) {
        PhantomOptions o;
        o.seed = seed;
        o.dims = {96, 64, 24};
        o.lm.voxelSizeNm = Vec3d(70, 70, 200);
        o.lm.psfSigmaZNm = 420;
        o.lm.tubeRadiusNm = 100;
        o.lm.illuminationGradient = 0.5;
        o.lm.photons = 40;
        o.lm.readNoiseCounts = 2;
        const Phantom p = makeLmPhantom(o);
        EXPECT_EQ(p.truth["voxel_size_nm"], nlohmann::json({70.0, 70.0, 200.0}));
        EXPECT_EQ(p.truth["tube_radius_nm"], 100.0);
        EXPECT_EQ(p.truth["psf_sigma_nm"], nlohmann::json({120.0, 120.0, 420.0}));
        EXPECT_EQ(p.imageSampleType, "uint16");
        EXPECT_NEAR(voxelSizeNm(*p.image).z(), 200.0, 1e-9);
        Coord dims;
        const std::vector<std::int32_t> labels = labelsOf(p, dims);
        const std::vector<float> sdf = floats(sdfNamed(p, "sdf_ttubule"));
        std::uint64_t tube = 0;
        for (std::size_t n = 0; n < labels.size(); ++n) {
            ASSERT_EQ(sdf[n] < 0.0f, labels[n] == 1) << n;
            tube += labels[n] == 1;
        }
        const double volume = p.truth["classes"][0]["volume_nm3"];
        EXPECT_LT(relativeError(tube * 70.0 * 70.0 * 200.0, volume), 0.15) << seed; // coarse z voxels
        const double cylinders = p.truth["total_length_nm"].get<double>() * M_PI * 100.0 * 100.0;
        EXPECT_LT(relativeError(volume, cylinders), 0.15) << seed;
        const std::vector<float> image = floats(*p.image), clean = floats(*p.cleanImage);
        double nearSum = 0, farSum = 0;
        std::size_t nearCount = 0, farCount = 0;
        for (int k = 0; k < dims.z(); ++k)
            for (int j = 0; j < dims.y(); ++j)
                for (int i = 0; i < dims.x(); ++i) {
                    const std::size_t n = i + std::size_t(dims.x()) * (j + std::size_t(dims.y()) * k);
                    ASSERT_EQ(image[n], std::round(image[n])) << n;
                    ASSERT_GE(image[n], 0.0f);
                    if (labels[n] == 1) continue; // the background's brightness
                    if (j < dims.y() / 8) nearSum += clean[n], ++nearCount;
                    if (j >= dims.y() * 7 / 8) farSum += clean[n], ++farCount;
                }
        // The background 0.1 (blurred tube light aside) times 1 - 0.5 y / field.
        EXPECT_NEAR((farSum / farCount) / (nearSum / nearCount), (1 - 0.5 * 0.9375) / (1 - 0.5 * 0.0625), 0.05) << seed;
    }
    // The defaults are the standard phantom's model; bad models are errors naming the option.
    PhantomOptions bad;
    bad.lm.illuminationGradient = 1.0;
    EXPECT_THROW(makeLmPhantom(bad), Error);
    bad = PhantomOptions();
    bad.lm.voxelSizeNm = Vec3d(59, 59, 0);
    EXPECT_THROW(makeLmPhantom(bad), Error);
}

} // namespace
