/// \file em_phantom.cc
/// The em phantom: an electron-tomogram-like dyad (T-tubule, jSR sheets, an SR island)
/// with exact ground truth. Geometry is fixed in nm (em_geometry.h); --scale refines the
/// voxels (3.5 nm / scale, dims round(101 s) x round(91 s) x round(51 s)) over the same
/// 353.5 x 318.5 x 178.5 nm field of view, so the true volumes do not change with scale.
#include "phantom/em_geometry.h"
#include "phantom/narrow_band_level_set.h"
#include "phantom/phantom.h"
#include "phantom/phantom_common.h"

#include "core/error.h"

#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace myomesh {
namespace phantom_detail {

using openvdb::Vec3d;

double signedDistanceToEllipse(double u, double v, double a, double b)
{
    // Work in the first quadrant with e0 >= e1 (the ellipse is symmetric in both axes).
    double y0 = std::abs(u), y1 = std::abs(v), e0 = a, e1 = b;
    if (e0 < e1) std::swap(y0, y1), std::swap(e0, e1);
    const bool inside = (y0 / e0) * (y0 / e0) + (y1 / e1) * (y1 / e1) < 1.0;
    double distance;
    if (y1 > 0.0) {
        if (y0 > 0.0) {
            const double z0 = y0 / e0, z1 = y1 / e1, g = z0 * z0 + z1 * z1 - 1.0;
            if (g == 0.0) return 0.0;
            // The closest point is x = (r0 y0 / (s + r0), y1 / (s + 1)) e1^2-scaled, where s is
            // the root of F(s) = (r0 z0 / (s + r0))^2 + (z1 / (s + 1))^2 - 1, bracketed below.
            const double r0 = (e0 / e1) * (e0 / e1), n0 = r0 * z0;
            double s0 = z1 - 1.0, s1 = g < 0.0 ? 0.0 : std::hypot(n0, z1) - 1.0, s = 0.0;
            for (int iteration = 0; iteration < 1100; ++iteration) {
                s = 0.5 * (s0 + s1);
                if (s == s0 || s == s1) break;
                const double ratio0 = n0 / (s + r0), ratio1 = z1 / (s + 1.0);
                const double f = ratio0 * ratio0 + ratio1 * ratio1 - 1.0;
                if (f > 0.0) s0 = s;
                else if (f < 0.0) s1 = s;
                else break;
            }
            const double x0 = r0 * y0 / (s + r0), x1 = y1 / (s + 1.0);
            distance = std::hypot(x0 - y0, x1 - y1);
        } else {
            distance = std::abs(y1 - e1); // on the minor axis the nearest point is its vertex
        }
    } else {
        // On the major axis: near the centre the nearest point is off the axis.
        const double numer0 = e0 * y0, denom0 = e0 * e0 - e1 * e1;
        if (numer0 < denom0) {
            const double xde0 = numer0 / denom0;
            const double x0 = e0 * xde0, x1 = e1 * std::sqrt(std::max(0.0, 1.0 - xde0 * xde0));
            distance = std::hypot(x0 - y0, x1);
        } else {
            distance = std::abs(y0 - e0);
        }
    }
    return inside ? -distance : distance;
}

namespace {

constexpr double kDegree = M_PI / 180.0;

/// Radius along polar angle phi at which the ellipse's signed distance equals \p offset > 0.
/// The outer parallel curves of an ellipse are convex, so the distance grows monotonically
/// along the ray once outside and bisection finds the one crossing.
double parallelCurveRadius(double phi, double a, double b, double offset)
{
    const double c = std::cos(phi), s = std::sin(phi);
    double lo = 0.0, hi = std::max(a, b) + offset + 1.0;
    for (int iteration = 0; iteration < 200 && hi - lo > 1e-13 * hi; ++iteration) {
        const double mid = 0.5 * (lo + hi);
        if (signedDistanceToEllipse(mid * c, mid * s, a, b) < offset) lo = mid;
        else hi = mid;
    }
    return 0.5 * (lo + hi);
}

/// Signed angular distance (radians) of phi to [lo, hi], negative inside, measured around the circle.
double signedAngularDistance(double phi, double lo, double hi)
{
    if (phi >= lo && phi <= hi) return -std::min(phi - lo, hi - phi);
    auto wrap = [](double t) { return t - 2.0 * M_PI * std::floor(t / (2.0 * M_PI)); };
    return std::min(wrap(lo - phi), wrap(phi - hi));
}

/// Integral over [lo, hi] split at \p breaks (where the integrand is only C^1), each piece
/// by composite Gauss-Legendre with \p panels panels.
template <typename F>
double integratePiecewise(const F& f, double lo, double hi, std::vector<double> breaks, int panels)
{
    breaks.push_back(lo);
    breaks.push_back(hi);
    std::sort(breaks.begin(), breaks.end());
    double sum = 0.0;
    for (std::size_t i = 0; i + 1 < breaks.size(); ++i) {
        const double a = std::max(lo, breaks[i]), b = std::min(hi, breaks[i + 1]);
        if (b > a) sum += integrateGaussLegendre(f, a, b, panels);
    }
    return sum;
}

} // namespace

EmDyadGeometry::EmDyadGeometry(EmDyadParameters parameters)
    : p_(std::move(parameters))
{
}

double EmDyadGeometry::centerlineY(double x) const
{
    return p_.centerlineY0 + 0.5 * p_.amplitude * (1.0 - std::cos(2.0 * M_PI * x / p_.lengthX));
}

double EmDyadGeometry::centerlineSlope(double x) const
{
    return p_.amplitude * M_PI / p_.lengthX * std::sin(2.0 * M_PI * x / p_.lengthX);
}

double EmDyadGeometry::centerlineCurvature(double x) const
{
    const double k = 2.0 * M_PI / p_.lengthX;
    const double slope = centerlineSlope(x), second = 0.5 * p_.amplitude * k * k * std::cos(k * x);
    return second / std::pow(1.0 + slope * slope, 1.5);
}

double EmDyadGeometry::neckFactor(double x) const
{
    // Periodic like the centerline, so the tube is invariant under x -> x + L.
    const double period = p_.lengthX;
    const double xm = x - period * std::floor(x / period);
    const double t = (xm - p_.neckCentre) / p_.neckWidth;
    if (std::abs(t) >= 0.5) return 1.0;
    const double c = std::cos(M_PI * t);
    return 1.0 - p_.neckDepth * c * c;
}

TubeCoordinates EmDyadGeometry::tubeCoordinates(const Vec3d& p) const
{
    // Newton on g(x) = (p - c(x)) . c'(x) from x = p.x; the centerline is shallow (|y'| < 0.36),
    // so this converges in a few steps to the foot of the perpendicular.
    const double k = 2.0 * M_PI / p_.lengthX;
    auto newtonFrom = [&](double x, bool& converged) {
        converged = false;
        for (int iteration = 0; iteration < 30; ++iteration) {
            const double dy = p.y() - centerlineY(x), slope = centerlineSlope(x);
            const double second = 0.5 * p_.amplitude * k * k * std::cos(k * x);
            const double g = (p.x() - x) + dy * slope;
            const double dg = -(1.0 + slope * slope) + dy * second;
            const double step = g / dg;
            x -= step;
            // dg < 0: a minimum of the distance (past the centre of curvature Newton can go to a maximum).
            if (std::abs(step) < 1e-12) {
                converged = dg < 0.0;
                break;
            }
        }
        return x;
    };
    // The nearest foot is within reach |p - c(p.x)| of p.x in x (c(p.x) is that close).
    const double reach = std::abs(p.y() - centerlineY(p.x()));
    auto squaredDistance = [&](double x) { return (p.x() - x) * (p.x() - x) + std::pow(p.y() - centerlineY(x), 2); };
    bool converged = false;
    double x = newtonFrom(p.x(), converged);
    if (!converged || !(std::abs(x - p.x()) <= reach + 1e-9)) {
        // Far on the concave side (beyond the 158 nm curvature radius) Newton can diverge: the
        // nearest of 65 samples over the reach, polished by Newton when that stays a minimum nearby.
        double best = p.x(), bestDistance = squaredDistance(best);
        for (int s = 0; s <= 64; ++s) {
            const double t = p.x() - reach + 2.0 * reach * s / 64.0;
            if (const double d = squaredDistance(t); d < bestDistance) best = t, bestDistance = d;
        }
        const double polished = newtonFrom(best, converged);
        x = converged && squaredDistance(polished) <= bestDistance ? polished : best;
    }
    const double slope = centerlineSlope(x), norm = std::sqrt(1.0 + slope * slope);
    TubeCoordinates tc;
    tc.foot = x;
    tc.u = (-(p.x() - x) * slope + (p.y() - centerlineY(x))) / norm;
    tc.v = p.z() - p_.centerlineZ;
    const double f = neckFactor(x);
    tc.a = p_.semiAxisNormal * f;
    tc.b = p_.semiAxisZ * f;
    return tc;
}

EmDyadSample EmDyadGeometry::sample(const Vec3d& p) const
{
    const TubeCoordinates tc = tubeCoordinates(p);
    EmDyadSample s;
    s.ttubuleDistance = signedDistanceToEllipse(tc.u, tc.v, tc.a, tc.b);

    // jSR: intersection of a slab around the mid-surface with angle and foot ranges, whose
    // faces meet at right angles: inside, the max of the pieces' distances (the nearest
    // face); outside, the length of their positive parts (the nearest face, edge or corner).
    const double halfThickness = 0.5 * p_.jsrThickness, midOffset = p_.cleft + halfThickness;
    const double slab = std::abs(s.ttubuleDistance - midOffset) - halfThickness;
    const double radius = std::hypot(tc.u, tc.v), phi = std::atan2(tc.v, tc.u);
    const double speed = std::sqrt(1.0 + centerlineSlope(tc.foot) * centerlineSlope(tc.foot));
    s.jsrDistance = std::numeric_limits<double>::max();
    for (const JsrSheet& sheet : p_.sheets) {
        const double angular = radius * signedAngularDistance(phi, sheet.phiMinDeg * kDegree, sheet.phiMaxDeg * kDegree);
        const double along = std::max(sheet.xMin - tc.foot, tc.foot - sheet.xMax) * speed;
        const double inside = std::max({slab, angular, along});
        const double outside = std::sqrt(std::pow(std::max(slab, 0.0), 2) + std::pow(std::max(angular, 0.0), 2) +
                                         std::pow(std::max(along, 0.0), 2));
        s.jsrDistance = std::min(s.jsrDistance, inside < 0.0 ? inside : outside);
    }

    // Island: the first-order ellipsoid distance k0 (k0 - 1) / k1 (sign exact).
    const Vec3d q = p - p_.islandCentre, e = p_.islandSemiAxes;
    const double k0 = Vec3d(q.x() / e.x(), q.y() / e.y(), q.z() / e.z()).length();
    const double k1 = Vec3d(q.x() / (e.x() * e.x()), q.y() / (e.y() * e.y()), q.z() / (e.z() * e.z())).length();
    s.islandDistance = k1 > 0.0 ? k0 * (k0 - 1.0) / k1 : -std::min({e.x(), e.y(), e.z()});

    s.label = s.ttubuleDistance < 0.0 ? 1 : s.jsrDistance < 0.0 ? 2 : s.islandDistance < 0.0 ? 3 : 0;
    return s;
}

double EmDyadGeometry::ttubuleVolume(int refinement) const
{
    auto crossSectionTimesSpeed = [&](double x) {
        const double slope = centerlineSlope(x), f = neckFactor(x);
        return M_PI * p_.semiAxisNormal * f * p_.semiAxisZ * f * std::sqrt(1.0 + slope * slope);
    };
    const std::vector<double> neckEdges = {p_.neckCentre - 0.5 * p_.neckWidth, p_.neckCentre + 0.5 * p_.neckWidth};
    return integratePiecewise(crossSectionTimesSpeed, 0.0, p_.lengthX, neckEdges, 8 * refinement);
}

double EmDyadGeometry::jsrVolume(int refinement, double curvatureSign) const
{
    const double inner = p_.cleft, outer = p_.cleft + p_.jsrThickness;
    const std::vector<double> neckEdges = {p_.neckCentre - 0.5 * p_.neckWidth, p_.neckCentre + 0.5 * p_.neckWidth};
    double volume = 0.0;
    for (const JsrSheet& sheet : p_.sheets) {
        // The section integrals depend on x only through (a, b), constant away from the neck: cache them.
        double cachedA = -1.0, cachedB = -1.0, area = 0.0, moment = 0.0;
        auto sectionIntegrals = [&](double a, double b) {
            if (a == cachedA && b == cachedB) return;
            // integral of (1 - kappa u) dA = integral dphi of [r^2/2 - kappa cos(phi) r^3/3] from r_in to r_out
            area = integrateGaussLegendre([&](double phi) {
                const double ri = parallelCurveRadius(phi, a, b, inner), ro = parallelCurveRadius(phi, a, b, outer);
                return 0.5 * (ro * ro - ri * ri);
            }, sheet.phiMinDeg * kDegree, sheet.phiMaxDeg * kDegree, 8 * refinement);
            moment = integrateGaussLegendre([&](double phi) {
                const double ri = parallelCurveRadius(phi, a, b, inner), ro = parallelCurveRadius(phi, a, b, outer);
                return std::cos(phi) * (ro * ro * ro - ri * ri * ri) / 3.0;
            }, sheet.phiMinDeg * kDegree, sheet.phiMaxDeg * kDegree, 8 * refinement);
            cachedA = a;
            cachedB = b;
        };
        auto slice = [&](double x) {
            const double f = neckFactor(x), slope = centerlineSlope(x);
            sectionIntegrals(p_.semiAxisNormal * f, p_.semiAxisZ * f);
            return std::sqrt(1.0 + slope * slope) * (area - curvatureSign * centerlineCurvature(x) * moment);
        };
        volume += integratePiecewise(slice, sheet.xMin, sheet.xMax, neckEdges, 4 * refinement);
    }
    return volume;
}

double EmDyadGeometry::islandVolume() const
{
    const Vec3d& e = p_.islandSemiAxes;
    return 4.0 / 3.0 * M_PI * e.x() * e.y() * e.z();
}

nlohmann::json EmDyadGeometry::toJson() const
{
    nlohmann::json sheets = nlohmann::json::array();
    for (const JsrSheet& s : p_.sheets)
        sheets.push_back({{"phi_min_deg", s.phiMinDeg}, {"phi_max_deg", s.phiMaxDeg},
                          {"x_min_nm", s.xMin}, {"x_max_nm", s.xMax}});
    const Vec3d c = p_.islandCentre, e = p_.islandSemiAxes;
    return {
        {"centerline", {{"formula", "c(x) = (x, y0 + A (1 - cos(2 pi x / L)) / 2, z0)"},
                        {"y0_nm", p_.centerlineY0}, {"amplitude_nm", p_.amplitude},
                        {"z0_nm", p_.centerlineZ}, {"period_nm", p_.lengthX}}},
        {"cross_section", {{"shape", "ellipse in the normal plane"},
                           {"semi_axis_normal_nm", p_.semiAxisNormal}, {"semi_axis_z_nm", p_.semiAxisZ}}},
        {"neck", {{"formula", "semi-axes x (1 - depth cos^2(pi (x - centre) / width)) for |x - centre| < width / 2"},
                  {"centre_x_nm", p_.neckCentre}, {"width_nm", p_.neckWidth}, {"depth", p_.neckDepth}}},
        {"jsr_sheets", sheets},
        {"jsr_sheet_angle", "phi = atan2(v, u): u along the in-plane normal N = (-y', 1, 0) / |c'|, v along z"},
        {"sr_island", {{"shape", "ellipsoid"}, {"centre_nm", {c.x(), c.y(), c.z()}},
                       {"semi_axes_nm", {e.x(), e.y(), e.z()}}}},
    };
}

} // namespace phantom_detail

namespace {

using namespace phantom_detail;

// Random streams of the em phantom: independent for the same seed.
constexpr std::uint64_t kTextureStream = 0x45d7e1, kNoiseStream = 0x45d7e2;

constexpr double kVoxelNmAtScale1 = 3.5;
constexpr double kBackground = 0.75, kSr = 0.45, kTtubule = 0.15;
constexpr double kTextureSigmaNm = 3.0 * kVoxelNmAtScale1, kTextureAmplitude = 0.06;
constexpr double kBlurSigmaNm = 1.0 * kVoxelNmAtScale1;
constexpr double kSnr = 5.0;

} // namespace

/// Builds the em phantom. Labels and signed distances are evaluated at voxel centres from
/// the analytic geometry; the clean image is the class intensities (texture on the
/// background), blurred by the PSF; the image adds white Gaussian noise of sigma
/// (background - ttubule) / SNR. Every random value is a hash of (seed, stream, voxel index).
Phantom makeEmPhantom(const PhantomOptions& options)
{
    if (!(options.scale > 0.0) || !std::isfinite(options.scale))
        throw Error("--scale", "must be a positive number");
    DenseDims dims{int(std::lround(101 * options.scale)), int(std::lround(91 * options.scale)),
                   int(std::lround(51 * options.scale))};
    if (dims.nx < 4 || dims.ny < 4 || dims.nz < 4) throw Error("--scale", "too small: the em phantom needs >= 4 voxels per axis");
    const double h = kVoxelNmAtScale1 / options.scale;
    const Vec3d voxelSize(h);
    const std::uint64_t seed = options.seed;
    const std::size_t count = dims.count();

    const EmDyadGeometry geometry;
    std::vector<std::int32_t> labels(count);
    std::vector<float> sdfTtubule(count), sdfJsr(count), sdfIsland(count);
    forEachSlice(dims.nz, [&](int k) {
        for (int j = 0; j < dims.ny; ++j)
            for (int i = 0; i < dims.nx; ++i) {
                const std::size_t n = dims.index(i, j, k);
                const EmDyadSample s = geometry.sample(Vec3d(i * h, j * h, k * h));
                labels[n] = s.label;
                sdfTtubule[n] = float(s.ttubuleDistance);
                sdfJsr[n] = float(s.jsrDistance);
                sdfIsland[n] = float(s.islandDistance);
            }
    });

    // Background texture: white noise blurred to a 10.5 nm correlation length, scaled to +-amplitude.
    std::vector<float> texture(count);
    forEachSlice(dims.nz, [&](int k) {
        for (std::size_t n = dims.index(0, 0, k), end = n + std::size_t(dims.nx) * dims.ny; n < end; ++n)
            texture[n] = float(standardNormalAt(seed, kTextureStream, n));
    });
    gaussianBlur(texture, dims.dim(), Vec3d(kTextureSigmaNm / h), kBlurRadiusSigmas);
    const float textureMax = tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, count), 0.0f,
        [&](const tbb::blocked_range<std::size_t>& r, float m) {
            for (std::size_t n = r.begin(); n != r.end(); ++n) m = std::max(m, std::abs(texture[n]));
            return m;
        },
        [](float a, float b) { return std::max(a, b); });
    const float textureGain = textureMax > 0.0f ? float(kTextureAmplitude) / textureMax : 0.0f;

    std::vector<float> clean(count);
    for (std::size_t n = 0; n < count; ++n) {
        const int label = labels[n];
        clean[n] = label == 1 ? float(kTtubule) : label != 0 ? float(kSr) : float(kBackground) + textureGain * texture[n];
    }
    gaussianBlur(clean, dims.dim(), Vec3d(kBlurSigmaNm / h), kBlurRadiusSigmas);
    const double noiseSigma = (kBackground - kTtubule) / kSnr;
    std::vector<float> noisy(count);
    forEachSlice(dims.nz, [&](int k) {
        for (std::size_t n = dims.index(0, 0, k), end = n + std::size_t(dims.nx) * dims.ny; n < end; ++n)
            noisy[n] = clean[n] + float(noiseSigma * standardNormalAt(seed, kNoiseStream, n));
    });

    Phantom phantom;
    phantom.kind = "em";
    phantom.image = gridFromDense<openvdb::FloatGrid>(noisy, dims, voxelSize, 0.0f, "image", "em");
    phantom.cleanImage = gridFromDense<openvdb::FloatGrid>(clean, dims, voxelSize, 0.0f, "image_clean", "em");
    phantom.labels = gridFromDense<openvdb::Int32Grid>(labels, dims, voxelSize, 0, "labels", "em");
    const std::array<const char*, 3> classNames = {"ttubule", "jsr", "sr_island"};
    for (int c = 0; c < 3; ++c)
        phantom.labels->insertMeta("class_" + std::to_string(c + 1), openvdb::StringMetadata(classNames[c]));
    phantom.labels->tree().prune(); // uniform leaves become active tiles; every voxel stays active
    const std::array<const std::vector<float>*, 3> sdfs = {&sdfTtubule, &sdfJsr, &sdfIsland};
    for (int c = 0; c < 3; ++c) // the analytic distances; sdf.vdb holds their narrow bands (signedDistanceLevelSets)
        phantom.signedDistances.push_back(gridFromDense<openvdb::FloatGrid>(
            *sdfs[c], dims, voxelSize, float(kLevelSetHalfWidthVoxels * h), std::string("sdf_") + classNames[c], "em"));

    std::array<std::uint64_t, 4> voxels{};
    for (std::int32_t label : labels) ++voxels[label];
    const std::array<double, 3> volumes = {geometry.ttubuleVolume(), geometry.jsrVolume(), geometry.islandVolume()};
    nlohmann::json classes = nlohmann::json::array(), labelVoxels = nlohmann::json::object();
    for (int c = 0; c < 3; ++c) {
        classes.push_back({{"name", classNames[c]}, {"label", c + 1}, {"volume_nm3", volumes[c]}});
        labelVoxels[classNames[c]] = voxels[c + 1];
    }
    const EmDyadParameters& g = geometry.parameters();
    phantom.truth = {
        {"kind", "em"},
        {"voxel_size_nm", {h, h, h}},
        {"dims", {dims.nx, dims.ny, dims.nz}},
        {"origin_nm", {0.0, 0.0, 0.0}},
        {"coordinates", "index (i,j,k) is the voxel centred at (i,j,k) * voxel_size_nm; geometry is in nm, "
                        "the same at every scale (scale refines the voxels)"},
        {"field_of_view_nm", {dims.nx * h, dims.ny * h, dims.nz * h}},
        {"seed", seed},
        {"scale", options.scale},
        {"snr", kSnr},
        {"noise_sigma", noiseSigma},
        {"noise", "white Gaussian, sigma = (background - ttubule) / snr"},
        {"blur_sigma_nm", kBlurSigmaNm},
        {"texture", {{"sigma_nm", kTextureSigmaNm}, {"amplitude", kTextureAmplitude},
                     {"where", "background only: white noise blurred, scaled to max |t| = amplitude"}}},
        {"intensities", {{"background", kBackground}, {"sr", kSr}, {"ttubule", kTtubule}}},
        {"clean_image", "blurred, noise-free"},
        {"classes", classes},
        {"label_voxels", labelVoxels},
        {"labels", "class at each voxel centre; 0 background"},
        {"cleft_nm", g.cleft},
        {"jsr_thickness_nm", g.jsrThickness},
        {"jsr_mid_offset_nm", g.cleft + 0.5 * g.jsrThickness},
        {"jsr_mid_surface", "the jSR mid-surface is the level set d = 20.5 nm of the T-tubule's distance within the "
                            "sheets (beyond sdf.vdb's 3-voxel band: see the geometry)"},
        {"geometry", geometry.toJson()},
        {"volume_method",
         "exact integrals in tube coordinates (foot x, normal-plane u, v; volume element |c'| (1 - kappa u)): "
         "ttubule = integral of pi a b |c'| dx; jsr = integral of |c'| [integral over the sheet's angles of "
         "(r^2/2 - kappa cos(phi) r^3/3) from r_in to r_out] dx, r_in/r_out the radii where sdf_ttubule = 12.5/28.5 "
         "(bisection); composite 20-point Gauss-Legendre in x and phi, split at the neck edges; "
         "sr_island = 4/3 pi a b c"},
        {"signed_distances",
         {{"grids", {"sdf_ttubule", "sdf_jsr", "sdf_sr_island"}},
          {"file", "sdf.vdb: OpenVDB narrow-band level sets of these distances: the voxels within 3 voxels of each "
                   "surface active, the others inactive at +-3 voxels (the background, nm), negative inside"},
          {"half_width_voxels", kLevelSetHalfWidthVoxels},
          {"sdf_ttubule", "exact signed distance to the section ellipse within each normal plane of the centerline "
                          "(the 3D distance where the semi-axes are constant, i.e. away from the neck)"},
          {"sdf_jsr", "per sheet, from the slab distance |sdf_ttubule - 20.5| - 8 and the angular (arc) and "
                      "along-centerline distances to the sheet's edges: inside their max (the nearest face), outside the "
                      "length of their positive parts (nearest face, edge or corner; the faces meet at right angles); "
                      "min over sheets; sign exact"},
          {"sdf_sr_island", "approximate ellipsoid distance k0 (k0 - 1) / k1; sign exact"}}},
    };
    return phantom;
}

} // namespace myomesh
