/// \file lm_phantom.cc
/// The lm phantom: a two-photon-like T-tubule network with its graph as ground truth.
/// Transverse tubes join a jittered grid of nodes in each Z-disk plane; a few axial
/// connectors join the same node of neighbouring planes. The tubes are the union of
/// capsules of radius 125 nm around the straight segments. 59 nm voxels; --scale extends
/// the field of view along x (the cell's long axis), so it adds Z-disks, not resolution.
#include "phantom/narrow_band_level_set.h"
#include "phantom/phantom.h"
#include "phantom/phantom_common.h"

#include "core/error.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace myomesh {
namespace {

using namespace phantom_detail;
using openvdb::Vec3d;

// The voxel size, tube radius and PSF are PhantomOptions::LmImageModel's (59 nm, 125 nm,
// sigma 120 nm in x and y and 350 nm in z by default).
constexpr double kZDiskSpacingNm = 1800.0, kFirstZDiskNm = 900.0, kZDiskJitterNm = 50.0;
constexpr double kNodeSpacingNm = 1100.0;       // target spacing of the in-plane grid
constexpr double kNodeJitterYzNm = 150.0, kNodeJitterXNm = 40.0;
constexpr double kNodeMarginNm = 400.0;         // jittered nodes stay this far from the box faces
constexpr double kTransverseKeep = 0.8, kAxialKeep = 0.15;
constexpr double kInside = 1.0, kOutside = 0.1;
constexpr double kSnr = 6.0, kShotNoiseGain = 0.001;
constexpr int kSubsamples = 6;                  // per axis, for the partial volumes
constexpr int kBinVoxels = 8;                   // bins for the exact min over segments

// Random streams of the lm phantom.
constexpr std::uint64_t kPlaneStream = 0x1a01, kNodeStream = 0x1a02, kEdgeStream = 0x1a03, kNoiseStream = 0x1a04;
constexpr std::uint64_t kPoissonStream = 0x1a05, kReadNoiseStream = 0x1a06;

struct Network {
    std::vector<Vec3d> nodes;
    std::vector<std::array<int, 2>> segments;
    std::vector<double> zDisksNm;
};

/// Distance from \p p to the segment [a, b].
double segmentDistance(const Vec3d& p, const Vec3d& a, const Vec3d& b)
{
    const Vec3d ab = b - a;
    const double lengthSq = ab.lengthSqr();
    const double t = lengthSq > 0.0 ? std::clamp((p - a).dot(ab) / lengthSq, 0.0, 1.0) : 0.0;
    return (p - (a + t * ab)).length();
}

/// Angle (degrees, in [0, 90]) between a segment and the x axis; 90 = transverse.
double angleToXDeg(const Vec3d& d)
{
    return std::atan2(std::hypot(d.y(), d.z()), std::abs(d.x())) * 180.0 / M_PI;
}

/// The jittered node grids of the Z-disk planes and the kept edges, isolated nodes removed.
Network buildNetwork(std::uint64_t seed, const Vec3d& boxMin, const Vec3d& boxMax)
{
    const double marginYz = kNodeMarginNm + kNodeJitterYzNm;
    auto gridAxis = [&](double lo, double hi) {
        const double span = std::max(0.0, (hi - lo) - 2.0 * marginYz);
        const int n = std::max(2, int(std::lround(span / kNodeSpacingNm)) + 1);
        std::vector<double> positions(n);
        for (int i = 0; i < n; ++i) positions[i] = lo + marginYz + span * i / (n - 1);
        return positions;
    };
    const std::vector<double> ys = gridAxis(boxMin.y(), boxMax.y()), zs = gridAxis(boxMin.z(), boxMax.z());
    Network net;
    for (int k = 0;; ++k) {
        const double x = boxMin.x() + kFirstZDiskNm + k * kZDiskSpacingNm;
        if (x + kZDiskJitterNm + kNodeJitterXNm + kNodeMarginNm > boxMax.x()) break;
        net.zDisksNm.push_back(x + uniformAt(seed, kPlaneStream, k, -kZDiskJitterNm, kZDiskJitterNm));
    }
    const int nPlanes = int(net.zDisksNm.size()), nY = int(ys.size()), nZ = int(zs.size());
    auto nodeId = [&](int k, int iy, int iz) { return (k * nZ + iz) * nY + iy; };
    std::vector<Vec3d> nodes(std::size_t(nPlanes) * nY * nZ);
    for (int k = 0; k < nPlanes; ++k)
        for (int iz = 0; iz < nZ; ++iz)
            for (int iy = 0; iy < nY; ++iy) {
                const std::uint64_t id = nodeId(k, iy, iz);
                nodes[id] = Vec3d(net.zDisksNm[k] + uniformAt(seed, kNodeStream, 3 * id, -kNodeJitterXNm, kNodeJitterXNm),
                                  ys[iy] + uniformAt(seed, kNodeStream, 3 * id + 1, -kNodeJitterYzNm, kNodeJitterYzNm),
                                  zs[iz] + uniformAt(seed, kNodeStream, 3 * id + 2, -kNodeJitterYzNm, kNodeJitterYzNm));
            }
    // Each candidate edge has its own random number: 3 * (lower node id) + direction.
    std::vector<std::array<int, 2>> edges;
    auto consider = [&](int from, int to, int direction, double keep) {
        if (uniformAt(seed, kEdgeStream, 3 * std::uint64_t(from) + direction, 0.0, 1.0) < keep) edges.push_back({from, to});
    };
    for (int k = 0; k < nPlanes; ++k)
        for (int iz = 0; iz < nZ; ++iz)
            for (int iy = 0; iy < nY; ++iy) {
                const int id = nodeId(k, iy, iz);
                if (iy + 1 < nY) consider(id, nodeId(k, iy + 1, iz), 0, kTransverseKeep);
                if (iz + 1 < nZ) consider(id, nodeId(k, iy, iz + 1), 1, kTransverseKeep);
                if (k + 1 < nPlanes) consider(id, nodeId(k + 1, iy, iz), 2, kAxialKeep);
            }
    // Keep only nodes with an edge, renumbered in order.
    std::vector<int> newId(nodes.size(), -1);
    for (const auto& e : edges) newId[e[0]] = newId[e[1]] = 0;
    for (std::size_t i = 0; i < nodes.size(); ++i)
        if (newId[i] == 0) {
            newId[i] = int(net.nodes.size());
            net.nodes.push_back(nodes[i]);
        }
    for (const auto& e : edges) net.segments.push_back({newId[e[0]], newId[e[1]]});
    return net;
}

/// Branches of the graph: maximal chains through degree-2 nodes, between nodes of degree 1
/// (tips) or >= 3 (junctions), plus components in which every node has degree 2 (cycles).
nlohmann::json describeBranches(const Network& net, const std::vector<int>& degree, double& totalLength)
{
    std::vector<std::vector<std::pair<int, int>>> incident(net.nodes.size()); // (segment, other node)
    for (std::size_t s = 0; s < net.segments.size(); ++s) {
        incident[net.segments[s][0]].push_back({int(s), net.segments[s][1]});
        incident[net.segments[s][1]].push_back({int(s), net.segments[s][0]});
    }
    std::vector<char> used(net.segments.size(), 0);
    nlohmann::json branches = nlohmann::json::array();
    auto walk = [&](int start, int firstSegment, bool cycle) {
        std::vector<int> chain = {start};
        double length = 0.0, weightedAngle = 0.0;
        int node = start, segment = firstSegment;
        while (true) {
            used[segment] = 1;
            const auto& ends = net.segments[segment];
            const int next = ends[0] == node ? ends[1] : ends[0];
            const Vec3d d = net.nodes[next] - net.nodes[node];
            length += d.length();
            weightedAngle += d.length() * angleToXDeg(d);
            chain.push_back(next);
            node = next;
            if (degree[node] != 2 || node == start) break;
            const auto& inc = incident[node];
            segment = inc[0].first == segment ? inc[1].first : inc[0].first;
            if (used[segment]) break;
        }
        auto end = [&](int n) { return degree[n] == 1 ? std::string("tip") : std::string("junction"); };
        std::string type = cycle ? "cycle" : end(chain.front()) + "-" + end(chain.back());
        if (type == "junction-tip") type = "tip-junction";
        totalLength += length;
        branches.push_back({{"nodes", chain}, {"length_nm", length},
                            {"orientation_deg", length > 0.0 ? weightedAngle / length : 0.0}, {"type", type}});
    };
    for (std::size_t n = 0; n < net.nodes.size(); ++n)
        if (degree[n] != 2)
            for (const auto& [segment, other] : incident[n])
                if (!used[segment]) walk(int(n), segment, false);
    for (std::size_t s = 0; s < net.segments.size(); ++s)
        if (!used[s]) walk(net.segments[s][0], int(s), true);
    return branches;
}

/// \p model, checked: every length positive and finite, shares in [0, 1).
const PhantomOptions::LmImageModel& checkedImageModel(const PhantomOptions::LmImageModel& m)
{
    auto positive = [](double v) { return v > 0.0 && std::isfinite(v); };
    if (!positive(m.voxelSizeNm.x()) || !positive(m.voxelSizeNm.y()) || !positive(m.voxelSizeNm.z()) || m.voxelSizeNm.x() > 1000 ||
        m.voxelSizeNm.y() > 1000 || m.voxelSizeNm.z() > 1000)
        throw Error("--voxel-size", "the lm phantom's voxels must be in (0, 1000] nm along each axis");
    if (!positive(m.psfSigmaXyNm) || !positive(m.psfSigmaZNm)) throw Error("--psf-sigma", "must be positive lengths in nm");
    if (!positive(m.tubeRadiusNm) || m.tubeRadiusNm > 500) throw Error("--tube-radius", "must be in (0, 500] nm");
    if (!(m.illuminationGradient >= 0.0 && m.illuminationGradient < 1.0))
        throw Error("--illumination-gradient", "must be in [0, 1): the share the brightness falls across the field");
    if (!(m.depthAttenuationNm >= 0.0) || !std::isfinite(m.depthAttenuationNm))
        throw Error("--depth-attenuation", "must be a length in nm (0: none)");
    if (!(m.photons >= 0.0 && m.photons <= 60000.0)) throw Error("--photons", "must be in [0, 60000] (0: Gaussian noise)");
    if (!(m.readNoiseCounts >= 0.0) || !std::isfinite(m.readNoiseCounts)) throw Error("--read-noise", "must be >= 0 counts");
    return m;
}

/// Uneven illumination on the blurred image: a linear fall across y and an exponential one
/// with depth (nothing when both are off, so the standard phantom is unchanged).
void applyIllumination(std::vector<float>& image, const DenseDims& dims, const Vec3d& hv, const PhantomOptions::LmImageModel& m)
{
    if (m.illuminationGradient == 0.0 && m.depthAttenuationNm == 0.0) return;
    const double fieldY = dims.ny * hv.y();
    forEachSlice(dims.nz, [&](int k) {
        const double depth = m.depthAttenuationNm > 0.0 ? std::exp(-k * hv.z() / m.depthAttenuationNm) : 1.0;
        for (int j = 0; j < dims.ny; ++j) {
            const float factor = float(depth * (1.0 - m.illuminationGradient * (j + 0.5) * hv.y() / fieldY));
            for (std::size_t n = dims.index(0, j, k), end = n + std::size_t(dims.nx); n < end; ++n) image[n] *= factor;
        }
    });
}

/// One voxel's detector counts: Poisson with mean photons x intensity (Knuth's product of
/// uniforms below a mean of 30, round(mean + sqrt(mean) z) above), plus read noise, rounded
/// and clamped to uint16. Counter-based draws: the same for any thread count.
float detectorCounts(const PhantomOptions::LmImageModel& m, float intensity, std::uint64_t seed, std::size_t n)
{
    const double mean = m.photons * std::max(0.0f, intensity);
    double count = 0.0;
    if (mean < 30.0) {
        const double limit = std::exp(-mean);
        double product = 1.0;
        for (std::uint64_t k = 0; k < 200; ++k) {
            product *= uniformAt(seed, kPoissonStream, 256 * std::uint64_t(n) + k, 0.0, 1.0);
            if (product <= limit) break;
            count += 1.0;
        }
    } else {
        count = std::round(mean + std::sqrt(mean) * standardNormalAt(seed, kPoissonStream, 256 * std::uint64_t(n)));
    }
    if (m.readNoiseCounts > 0.0) count += m.readNoiseCounts * standardNormalAt(seed, kReadNoiseStream, n);
    return float(std::clamp(std::round(count), 0.0, 65535.0));
}

} // namespace

/// Builds the lm phantom. The signed distance is exact (min over segments of the
/// point-segment distance, minus the radius), found per 8^3-voxel bin among the segments
/// that can be nearest there. Partial volumes of voxels near the surface come from
/// 6^3 sub-samples; they give the clean image (0.1 outside, 1.0 inside) and the true volume.
/// The image is the clean image blurred by an anisotropic Gaussian PSF plus noise of
/// variance ((mean blurred tube intensity - background) / SNR)^2 + 0.001 I (a small
/// shot-noise-like term).
Phantom makeLmPhantom(const PhantomOptions& options)
{
    if (!(options.scale > 0.0) || !std::isfinite(options.scale))
        throw Error("--scale", "must be a positive number");
    if (!options.dims.empty() && (options.dims.size() != 3 || *std::min_element(options.dims.begin(), options.dims.end()) < 8 ||
                                  *std::max_element(options.dims.begin(), options.dims.end()) > 20000))
        throw Error("--dims", "expected X,Y,Z voxels, each in [8, 20000]");
    const DenseDims dims = options.dims.empty() ? DenseDims{int(std::lround(153 * options.scale)), 102, 51}
                                                : DenseDims{options.dims[0], options.dims[1], options.dims[2]};
    const PhantomOptions::LmImageModel& model = checkedImageModel(options.lm);
    const Vec3d hv = model.voxelSizeNm;           // voxel size per axis (nm)
    const double h = std::max({hv.x(), hv.y(), hv.z()}); // the coarsest axis: bounds and the level set's band
    const double tubeRadius = model.tubeRadiusNm;
    const Vec3d boxMin = -0.5 * hv, boxMax = Vec3d(dims.nx * hv.x(), dims.ny * hv.y(), dims.nz * hv.z()) - 0.5 * hv;
    if (boxMax.x() - boxMin.x() < kFirstZDiskNm + kZDiskJitterNm + kNodeJitterXNm + kNodeMarginNm)
        throw Error("--scale", "too small: the lm phantom needs at least one Z-disk (scale >= 0.16)");
    const std::uint64_t seed = options.seed;
    const Network net = buildNetwork(seed, boxMin, boxMax);
    const std::size_t count = dims.count();

    std::vector<int> degree(net.nodes.size(), 0);
    for (const auto& s : net.segments) ++degree[s[0]], ++degree[s[1]];

    // Exact signed distance and sub-sample counts, bin by bin.
    std::vector<float> sdf(count);
    std::vector<std::uint8_t> insideSamples(count); // 0 .. kSubsamples^3
    constexpr int kAllSamples = kSubsamples * kSubsamples * kSubsamples;
    const double voxelDiagonal = h * std::sqrt(3.0);
    const int bx = (dims.nx + kBinVoxels - 1) / kBinVoxels, by = (dims.ny + kBinVoxels - 1) / kBinVoxels,
              bz = (dims.nz + kBinVoxels - 1) / kBinVoxels;
    tbb::parallel_for(tbb::blocked_range<int>(0, bx * by * bz), [&](const tbb::blocked_range<int>& range) {
        std::vector<int> candidates;
        for (int bin = range.begin(); bin != range.end(); ++bin) {
            const openvdb::Coord lo(bin % bx * kBinVoxels, bin / bx % by * kBinVoxels, bin / (bx * by) * kBinVoxels);
            const openvdb::Coord hi(std::min(lo.x() + kBinVoxels, dims.nx) - 1, std::min(lo.y() + kBinVoxels, dims.ny) - 1,
                                    std::min(lo.z() + kBinVoxels, dims.nz) - 1);
            // The bin's extent includes whole voxels, so it also holds every sub-sample.
            const Vec3d extentLo = lo.asVec3d() * hv - 0.5 * hv, extentHi = hi.asVec3d() * hv + 0.5 * hv;
            const Vec3d centre = 0.5 * (extentLo + extentHi);
            const double halfDiagonal = 0.5 * (extentHi - extentLo).length();
            std::vector<double> centreDistance(net.segments.size());
            double bound = std::numeric_limits<double>::max();
            for (std::size_t s = 0; s < net.segments.size(); ++s) {
                centreDistance[s] = segmentDistance(centre, net.nodes[net.segments[s][0]], net.nodes[net.segments[s][1]]);
                bound = std::min(bound, centreDistance[s] + halfDiagonal);
            }
            candidates.clear();
            for (std::size_t s = 0; s < net.segments.size(); ++s)
                if (centreDistance[s] - halfDiagonal <= bound) candidates.push_back(int(s));
            auto distance = [&](const Vec3d& p) {
                double d = std::numeric_limits<double>::max();
                for (int s : candidates)
                    d = std::min(d, segmentDistance(p, net.nodes[net.segments[s][0]], net.nodes[net.segments[s][1]]));
                return d - tubeRadius;
            };
            for (int k = lo.z(); k <= hi.z(); ++k)
                for (int j = lo.y(); j <= hi.y(); ++j)
                    for (int i = lo.x(); i <= hi.x(); ++i) {
                        const std::size_t n = dims.index(i, j, k);
                        const Vec3d p(i * hv.x(), j * hv.y(), k * hv.z());
                        const double d = distance(p);
                        sdf[n] = float(d);
                        if (std::abs(d) > voxelDiagonal) {
                            insideSamples[n] = d < 0.0 ? kAllSamples : 0;
                            continue;
                        }
                        int inside = 0;
                        for (int c = 0; c < kSubsamples; ++c)
                            for (int b = 0; b < kSubsamples; ++b)
                                for (int a = 0; a < kSubsamples; ++a) {
                                    const Vec3d offset = (Vec3d(a, b, c) + Vec3d(0.5)) / kSubsamples - Vec3d(0.5);
                                    if (distance(p + offset * hv) < 0.0) ++inside;
                                }
                        insideSamples[n] = std::uint8_t(inside);
                    }
        }
    });

    std::vector<std::int32_t> labels(count);
    std::vector<float> clean(count);
    std::uint64_t labelVoxels = 0, samplesInside = 0;
    for (std::size_t n = 0; n < count; ++n) {
        labels[n] = sdf[n] < 0.0f ? 1 : 0;
        labelVoxels += labels[n];
        samplesInside += insideSamples[n];
        clean[n] = float(kOutside + (kInside - kOutside) * insideSamples[n] / double(kAllSamples));
    }
    const double voxelVolume = hv.x() * hv.y() * hv.z();
    const double tubeVolume = double(samplesInside) / kAllSamples * voxelVolume;

    gaussianBlur(clean, dims.dim(), Vec3d(model.psfSigmaXyNm / hv.x(), model.psfSigmaXyNm / hv.y(), model.psfSigmaZNm / hv.z()),
                 kBlurRadiusSigmas);
    applyIllumination(clean, dims, hv, model);
    // SNR of the blurred tubes (the z blur flattens 250 nm tubes to about a third of the
    // clean contrast), so the stated SNR is what a user sees in the stack.
    double blurredInside = 0.0;
    for (std::size_t n = 0; n < count; ++n)
        if (labels[n]) blurredInside += clean[n];
    blurredInside = labelVoxels ? blurredInside / double(labelVoxels) : kInside;
    const double noiseSigma = (blurredInside - kOutside) / kSnr;
    std::vector<float> noisy(count);
    if (model.photons > 0.0) {
        forEachSlice(dims.nz, [&](int k) {
            for (std::size_t n = dims.index(0, 0, k), end = n + std::size_t(dims.nx) * dims.ny; n < end; ++n)
                noisy[n] = detectorCounts(model, clean[n], seed, n);
        });
    } else {
        forEachSlice(dims.nz, [&](int k) {
            for (std::size_t n = dims.index(0, 0, k), end = n + std::size_t(dims.nx) * dims.ny; n < end; ++n) {
                const double sigma = std::sqrt(noiseSigma * noiseSigma + kShotNoiseGain * std::max(0.0f, clean[n]));
                noisy[n] = clean[n] + float(sigma * standardNormalAt(seed, kNoiseStream, n));
            }
        });
    }

    Phantom phantom;
    phantom.kind = "lm";
    const Vec3d voxelSize = hv;
    if (model.photons > 0.0) phantom.imageSampleType = "uint16";
    phantom.image = gridFromDense<openvdb::FloatGrid>(noisy, dims, voxelSize, 0.0f, "image", "lm");
    phantom.cleanImage = gridFromDense<openvdb::FloatGrid>(clean, dims, voxelSize, 0.0f, "image_clean", "lm");
    phantom.labels = gridFromDense<openvdb::Int32Grid>(labels, dims, voxelSize, 0, "labels", "lm");
    phantom.labels->insertMeta("class_1", openvdb::StringMetadata("ttubule"));
    phantom.labels->tree().prune(); // uniform leaves become active tiles; every voxel stays active
    // The analytic distance; sdf.vdb holds its narrow band (signedDistanceLevelSets).
    phantom.signedDistances.push_back(gridFromDense<openvdb::FloatGrid>(
        sdf, dims, voxelSize, float(kLevelSetHalfWidthVoxels * h), "sdf_ttubule", "lm"));

    // Graph truth.
    nlohmann::json nodes = nlohmann::json::array(), segments = nlohmann::json::array();
    for (std::size_t n = 0; n < net.nodes.size(); ++n) {
        const Vec3d& p = net.nodes[n];
        nodes.push_back({{"id", n}, {"position_nm", {p.x(), p.y(), p.z()}}, {"degree", degree[n]}});
    }
    for (const auto& s : net.segments) {
        const Vec3d d = net.nodes[s[1]] - net.nodes[s[0]];
        segments.push_back({{"nodes", {s[0], s[1]}}, {"length_nm", d.length()}, {"orientation_deg", angleToXDeg(d)}});
    }
    double totalLength = 0.0;
    const nlohmann::json branches = describeBranches(net, degree, totalLength);
    int junctions = 0, endpoints = 0, cycles = 0;
    for (int d : degree) junctions += d >= 3, endpoints += d == 1;
    for (const auto& b : branches) cycles += b["type"] == "cycle";
    // Components, for the first Betti number (independent cycles) E - V + C.
    std::vector<int> parent(net.nodes.size());
    for (std::size_t n = 0; n < parent.size(); ++n) parent[n] = int(n);
    auto root = [&](int n) { while (parent[n] != n) n = parent[n] = parent[parent[n]]; return n; };
    for (const auto& s : net.segments) parent[root(s[0])] = root(s[1]);
    int components = 0;
    for (std::size_t n = 0; n < parent.size(); ++n) components += root(int(n)) == int(n);

    phantom.truth = {
        {"kind", "lm"},
        {"voxel_size_nm", {hv.x(), hv.y(), hv.z()}},
        {"dims", {dims.nx, dims.ny, dims.nz}},
        {"origin_nm", {0.0, 0.0, 0.0}},
        {"coordinates", "index (i,j,k) is the voxel centred at (i,j,k) * voxel_size_nm; x is the cell's long axis; "
                        "scale extends the field of view along x"},
        {"field_of_view_nm", {dims.nx * hv.x(), dims.ny * hv.y(), dims.nz * hv.z()}},
        {"seed", seed},
        {"scale", options.scale},
        {"snr", model.photons > 0.0 ? nlohmann::json() : nlohmann::json(kSnr)},
        {"noise_sigma", model.photons > 0.0 ? nlohmann::json() : nlohmann::json(noiseSigma)},
        {"noise", model.photons > 0.0
                      ? "detector counts: Poisson with photons x (illuminated clean intensity) expected, plus Gaussian read noise "
                        "(read_noise_counts), rounded and clamped to [0, 65535]; uint16. Poisson means above 30 drawn as "
                        "round(mean + sqrt(mean) z)"
                      : "Gaussian, variance noise_sigma^2 + 0.001 * clean intensity; noise_sigma = (mean blurred intensity over the tube labels - background) / snr"},
        {"photons", model.photons},
        {"read_noise_counts", model.readNoiseCounts},
        {"illumination", {{"gradient_across_y", model.illuminationGradient}, {"depth_attenuation_nm", model.depthAttenuationNm},
                          {"model", "brightness x (1 - gradient x y / field of view in y) x exp(-z / depth_attenuation_nm), "
                                    "on the blurred image (clean and noisy) before the noise"}}},
        {"psf_sigma_nm", {model.psfSigmaXyNm, model.psfSigmaXyNm, model.psfSigmaZNm}},
        {"intensities", {{"background", kOutside}, {"ttubule", kInside}}},
        {"clean_image", "blurred, noise-free (partial-volume intensities before the blur)"},
        {"classes", {{{"name", "ttubule"}, {"label", 1}, {"volume_nm3", tubeVolume}}}},
        {"label_voxels", {{"ttubule", labelVoxels}}},
        {"labels", "1 at voxel centres within tube_radius_nm of a segment; 0 background"},
        {"volume_method", "supersampled quadrature: 6^3 sub-samples in voxels whose centre is within one voxel "
                          "diagonal of the surface (exact distance to the union of capsules), 1 inside / 0 outside elsewhere"},
        {"signed_distances", {{"grids", {"sdf_ttubule"}}, {"file", "sdf.vdb: an OpenVDB narrow-band level set of this distance: the voxels within 3 voxels of the surface active, "
                                          "the others inactive at +-3 voxels (the background, nm), negative inside"},
                              {"half_width_voxels", kLevelSetHalfWidthVoxels},
                              {"sdf_ttubule", "exact: min over segments of the point-segment distance, minus tube_radius_nm"}}},
        {"tube_radius_nm", tubeRadius},
        {"z_disk_spacing_nm", kZDiskSpacingNm},
        {"z_disks_x_nm", net.zDisksNm},
        {"network", {{"node_grid_spacing_nm", kNodeSpacingNm}, {"node_jitter_nm", {kNodeJitterXNm, kNodeJitterYzNm, kNodeJitterYzNm}},
                     {"z_disk_jitter_nm", kZDiskJitterNm}, {"node_margin_nm", kNodeMarginNm},
                     {"transverse_keep_probability", kTransverseKeep}, {"axial_keep_probability", kAxialKeep}}},
        {"total_length_nm", totalLength},
        {"junctions", junctions},
        {"endpoints", endpoints},
        {"cycles", cycles},
        {"cycles_meaning", "components in which every node has degree 2; independent_cycles is E - V + components"},
        {"independent_cycles", int(net.segments.size()) - int(net.nodes.size()) + components},
        {"components", components},
        {"nodes", nodes},
        {"segments", segments},
        {"branches", branches},
    };
    return phantom;
}

} // namespace myomesh
