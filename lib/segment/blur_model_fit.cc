#include "segment/blur_model_fit.h"

#include "core/error.h"
#include "core/gaussian_blur.h"
#include "core/volume.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numeric>
#include <map>
#include <vector>

namespace myomesh {

namespace {

using openvdb::Coord;
using openvdb::CoordBBox;

/// A dense box of the index space, x fastest.
struct Box {
    Coord lo;
    int nx = 0, ny = 0, nz = 0;
    std::size_t size() const { return std::size_t(nx) * ny * nz; }
    std::size_t index(int i, int j, int k) const { return (std::size_t(k) * ny + j) * nx + i; }
};

/// Whether voxel (i, j, k) has a 6-neighbour m in the box where \p where(m) holds.
template <typename Where>
bool hasNeighbourWhere(const Box& b, int i, int j, int k, Where&& where)
{
    const std::size_t m = b.index(i, j, k), sy = std::size_t(b.nx), sz = sy * b.ny;
    return (i > 0 && where(m - 1)) || (i + 1 < b.nx && where(m + 1)) || (j > 0 && where(m - sy)) ||
        (j + 1 < b.ny && where(m + sy)) || (k > 0 && where(m - sz)) || (k + 1 < b.nz && where(m + sz));
}

/// 6-connected (L1) distance in voxels from the voxels where \p from is set, up to \p maxDistance
/// (255 beyond).
std::vector<std::uint8_t> distanceFrom(const Box& b, const std::vector<std::uint8_t>& from, int maxDistance)
{
    std::vector<std::uint8_t> d(b.size(), 255);
    std::vector<std::size_t> front, next;
    for (std::size_t n = 0; n < b.size(); ++n)
        if (from[n]) d[n] = 0, front.push_back(n);
    const std::size_t sx = 1, sy = std::size_t(b.nx), sz = std::size_t(b.nx) * b.ny;
    for (int step = 1; step <= maxDistance && !front.empty(); ++step) {
        next.clear();
        for (std::size_t n : front) {
            const int i = int(n % sy), j = int((n / sy) % b.ny), k = int(n / sz);
            auto visit = [&](bool inside, std::size_t m) {
                if (inside && d[m] == 255) d[m] = std::uint8_t(step), next.push_back(m);
            };
            visit(i > 0, n - sx);
            visit(i + 1 < b.nx, n + sx);
            visit(j > 0, n - sy);
            visit(j + 1 < b.ny, n + sy);
            visit(k > 0, n - sz);
            visit(k + 1 < b.nz, n + sz);
        }
        front.swap(next);
    }
    return d;
}

/// Depth in voxels (6-connected) of the voxels where \p inside is set: 1 next to a voxel of the
/// box where it is not, up to \p maxDepth (255 deeper); 0 outside.
std::vector<std::uint8_t> depthWithin(const Box& b, const std::vector<std::uint8_t>& inside, int maxDepth)
{
    std::vector<std::uint8_t> surface(b.size(), 0);
    for (int k = 0; k < b.nz; ++k)
        for (int j = 0; j < b.ny; ++j)
            for (int i = 0; i < b.nx; ++i) {
                const std::size_t m = b.index(i, j, k);
                if (inside[m]) surface[m] = hasNeighbourWhere(b, i, j, k, [&](std::size_t q) { return !inside[q]; });
            }
    // Distance from the surface layer, within the set, plus one.
    std::vector<std::uint8_t> d = distanceFrom(b, surface, maxDepth - 1);
    for (std::size_t m = 0; m < d.size(); ++m) d[m] = !inside[m] ? 0 : d[m] == 255 ? 255 : std::uint8_t(d[m] + 1);
    return d;
}

/// The model's kernels stop at 3 sigma (weights down to 1.1% of the peak); the fitted
/// thresholds depend on it.
constexpr double kKernelRadiusSigmas = 3.0;

/// The model's Gaussian: per axis (for gaussianBlur) and as a 3D stencil (for single-voxel updates).
struct Kernels {
    openvdb::Vec3d sigma;                    ///< in voxels, x, y, z
    std::array<std::vector<double>, 3> axis; ///< x, y, z
    std::vector<double> stencil;             ///< the 3D kernel, x fastest
    std::array<int, 3> radius{};
};

Kernels makeKernels(double sigmaNm, const openvdb::Vec3d& h)
{
    Kernels k;
    for (int a = 0; a < 3; ++a) {
        k.sigma[a] = sigmaNm / h[a];
        k.axis[a] = gaussianKernel(k.sigma[a], kKernelRadiusSigmas);
        k.radius[a] = int(k.axis[a].size() / 2);
    }
    for (double gz : k.axis[2])
        for (double gy : k.axis[1])
            for (double gx : k.axis[0]) k.stencil.push_back(gx * gy * gz);
    return k;
}

/// Solves the symmetric system A x = y (Gaussian elimination with partial pivoting); false when singular.
template <int N>
bool solve(std::array<std::array<double, N>, N> a, std::array<double, N> y, std::array<double, N>& x)
{
    for (int c = 0; c < N; ++c) {
        int p = c;
        for (int r = c + 1; r < N; ++r)
            if (std::abs(a[r][c]) > std::abs(a[p][c])) p = r;
        if (!(std::abs(a[p][c]) > 1e-12 * (std::abs(a[0][0]) + 1e-300))) return false;
        std::swap(a[c], a[p]);
        std::swap(y[c], y[p]);
        for (int r = c + 1; r < N; ++r) {
            const double f = a[r][c] / a[c][c];
            for (int q = c; q < N; ++q) a[r][q] -= f * a[c][q];
            y[r] -= f * y[c];
        }
    }
    for (int c = N - 1; c >= 0; --c) {
        double s = y[c];
        for (int q = c + 1; q < N; ++q) s -= a[c][q] * x[q];
        x[c] = s / a[c][c];
    }
    return true;
}

/// Voxels (6-connected) the PSF fit keeps from the jSR.
constexpr int kSigmaJsrClearance = 6;

class Fit {
public:
    Fit(const openvdb::FloatGrid& image, const openvdb::FloatGrid& linear, const openvdb::Int32Grid& labels,
        const BlurModelFitInput& input, const BlurModelFitOptions& options)
        : in_(input), options_(options), h_(voxelSizeNm(image))
    {
        CoordBBox objects;
        bool anyTtubule = false;
        for (auto it = labels.cbeginValueOn(); it; ++it)
            if (*it == 1 || *it == 2) objects.expand(it.getCoord()), anyTtubule = anyTtubule || *it == 1;
        if (!anyTtubule) return; // nothing to fit: the thresholds stay
        const double hmin = std::min({h_.x(), h_.y(), h_.z()});
        sigmaMaxNm_ = 4.0 * hmin;
        fitMargin_ = options.bandVoxels + 6;
        const int margin = fitMargin_ + int(std::ceil(3.0 * sigmaMaxNm_ / hmin));
        objects.expand(margin);
        CoordBBox box = volumeIndexBox(image);
        box.intersect(objects);
        box_.lo = box.min();
        box_.nx = box.dim().x();
        box_.ny = box.dim().y();
        box_.nz = box.dim().z();
        const std::size_t n = box_.size();
        p_.assign(n, 0.0f);
        im_.assign(n, 0.0f);
        lab0_.assign(n, 0);
        valid_.assign(n, 0);
        auto pa = image.getConstAccessor();
        auto la = linear.getConstAccessor();
        auto ka = labels.getConstAccessor();
        std::vector<std::uint8_t> isT(n, 0), isJ(n, 0), any(n, 0);
        for (int k = 0; k < box_.nz; ++k)
            for (int j = 0; j < box_.ny; ++j)
                for (int i = 0; i < box_.nx; ++i) {
                    const Coord c = box_.lo + Coord(i, j, k);
                    const std::size_t m = box_.index(i, j, k);
                    float pv = 0.0f, lv = 0.0f;
                    const bool ok = pa.probeValue(c, pv) && la.probeValue(c, lv) && std::isfinite(pv) && std::isfinite(lv);
                    p_[m] = pv;
                    im_[m] = lv;
                    valid_[m] = ok;
                    int l = 0;
                    if (ka.probeValue(c, l) && ok && (l == 1 || l == 2)) lab0_[m] = std::uint8_t(l);
                    isT[m] = lab0_[m] == 1;
                    isJ[m] = lab0_[m] == 2;
                    any[m] = lab0_[m] != 0;
                }
        // The band: within bandVoxels of a class's boundary, either side; deeper class voxels
        // (the core) keep their class.
        const int band = options.bandVoxels;
        const auto dT = distanceFrom(box_, isT, band), dJ = distanceFrom(box_, isJ, band);
        const auto depthT = depthWithin(box_, isT, band + 1), depthJ = depthWithin(box_, isJ, band + 1);
        const auto dAny = distanceFrom(box_, any, fitMargin_);
        inT_.assign(n, 0);
        inJ_.assign(n, 0);
        coreT_.assign(n, 0);
        coreJ_.assign(n, 0);
        weight_.assign(n, 0);
        for (std::size_t m = 0; m < n; ++m) {
            coreT_[m] = isT[m] && depthT[m] > band;
            coreJ_[m] = isJ[m] && depthJ[m] > band;
            inT_[m] = valid_[m] && dT[m] <= band && lab0_[m] != 2 && !coreT_[m];
            inJ_[m] = valid_[m] && dJ[m] <= band && lab0_[m] != 1 && !coreJ_[m];
            weight_[m] = valid_[m] && dAny[m] <= fitMargin_;
            fitVoxels_ += weight_[m];
        }
        hasJsr_ = std::any_of(isJ.begin(), isJ.end(), [](std::uint8_t v) { return v != 0; });
        ok_ = true;
    }

    BlurModelFitResult run()
    {
        BlurModelFitResult r;
        r.ttubuleMax = in_.ttubuleMax;
        r.jsrMax = in_.jsrMax;
        if (!ok_) return r;
        double tt = in_.ttubuleMax, jsr = in_.jsrMax;
        sigmaNm_ = options_.psfSigmaNm;
        if (!std::isnan(sigmaNm_) && !(sigmaNm_ > 0.0)) throw Error("--psf-sigma", "must be > 0");
        if (std::isnan(sigmaNm_)) sigmaNm_ = fitSigma(labelsFor(tt, jsr));
        kernels_ = makeKernels(sigmaNm_, h_);
        double before = std::numeric_limits<double>::quiet_NaN(), after = 0.0;
        for (int round = 0; round < options_.rounds; ++round) {
            tt = sweep(1, tt, jsr, after, round == 0 ? &before : nullptr);
            if (hasJsr_) jsr = sweep(2, tt, jsr, after, nullptr);
        }
        std::array<double, 3> levels{};
        model(labelsFor(tt, jsr)).energy(&levels);
        const double n = double(std::max<std::uint64_t>(fitVoxels_, 1));
        r.fitted = true;
        r.psfSigmaNm = sigmaNm_;
        r.background = levels[0];
        r.ttubule = levels[0] + levels[1];
        r.jsr = levels[0] + levels[2];
        r.ttubuleMax = tt;
        r.jsrMax = jsr;
        r.rmsBefore = std::sqrt(std::max(0.0, before) / n);
        r.rmsAfter = std::sqrt(std::max(0.0, after) / n);
        r.fitVoxels = fitVoxels_;
        return r;
    }

private:
    /// The normal equations of the regression linear ~ c0 + c1 bt + c2 bj over the fit region
    /// (bt, bj: the blurred T-tubule and jSR indicators). The levels are profiled out: the
    /// residual of a labelling is that of its best levels.
    struct Sums {
        double n = 0, t = 0, j = 0, tt = 0, tj = 0, jj = 0, i = 0, ti = 0, ji = 0, ii = 0;
        double energy(std::array<double, 3>* levels = nullptr) const
        {
            std::array<double, 3> x{};
            double e;
            if (solve<3>({{{n, t, j}, {t, tt, tj}, {j, tj, jj}}}, {i, ti, ji}, x)) {
                e = ii - (x[0] * i + x[1] * ti + x[2] * ji);
            } else { // no jSR (or no T-tubule): two columns
                std::array<double, 2> x2{};
                if (!solve<2>({{{n, t}, {t, tt}}}, {i, ti}, x2)) x2 = {n > 0 ? i / n : 0.0, 0.0};
                x = {x2[0], x2[1], 0.0};
                e = ii - (x[0] * i + x[1] * ti);
            }
            if (levels) *levels = x;
            return e;
        }
    };

    std::vector<std::uint8_t> labelsFor(double tt, double jsr) const
    {
        std::vector<std::uint8_t> lab(box_.size(), 0);
        for (std::size_t m = 0; m < lab.size(); ++m) {
            const double v = p_[m];
            if (coreT_[m] || (inT_[m] && v <= tt)) lab[m] = 1;
            else if (coreJ_[m] || (inJ_[m] && v >= in_.jsrMin && v < jsr)) lab[m] = 2;
        }
        return lab;
    }

    /// Blurs the indicators of \p lab into bt_, bj_ and returns the regression's sums.
    Sums model(const std::vector<std::uint8_t>& lab)
    {
        const std::size_t n = box_.size();
        bt_.resize(n);
        bj_.resize(n);
        for (std::size_t m = 0; m < n; ++m) bt_[m] = lab[m] == 1, bj_[m] = lab[m] == 2;
        const Coord dims(box_.nx, box_.ny, box_.nz);
        gaussianBlur(bt_, dims, kernels_.sigma, kKernelRadiusSigmas);
        gaussianBlur(bj_, dims, kernels_.sigma, kKernelRadiusSigmas);
        Sums s;
        for (std::size_t m = 0; m < n; ++m) {
            if (!weight_[m]) continue;
            const double t = bt_[m], j = bj_[m], i = im_[m];
            s.n += 1;
            s.t += t;
            s.j += j;
            s.tt += t * t;
            s.tj += t * j;
            s.jj += j * j;
            s.i += i;
            s.ti += t * i;
            s.ji += j * i;
            s.ii += i * i;
        }
        return s;
    }

    /// The PSF sigma that minimises the residual of \p lab: a parabola in log sigma through the
    /// smallest of the residuals at sigma = 2^(q/2) voxels, q = -1, 0, 1 and on outwards while
    /// the smallest is at an end (sigma in [0.25, 4] voxels of the smallest voxel size).
    double fitSigma(const std::vector<std::uint8_t>& lab)
    {
        // On the T-tubule's edge away from the jSR (weight_ restricted for the search): there the
        // edge is isolated, while a sheet a few sigma thick confounds its blur with its thickness.
        // All of the fit region when that leaves too little.
        std::vector<std::uint8_t> saved = weight_;
        {
            std::vector<std::uint8_t> isJ(weight_.size());
            for (std::size_t m = 0; m < isJ.size(); ++m) isJ[m] = lab0_[m] == 2;
            const auto dJ = distanceFrom(box_, isJ, kSigmaJsrClearance);
            std::uint64_t kept = 0;
            std::vector<std::uint8_t> w(weight_.size());
            for (std::size_t m = 0; m < w.size(); ++m) kept += w[m] = weight_[m] && dJ[m] > kSigmaJsrClearance;
            if (kept >= 1000) weight_.swap(w);
        }
        const double sigma = fitSigmaOnWeights(lab);
        weight_.swap(saved);
        return sigma;
    }

    double fitSigmaOnWeights(const std::vector<std::uint8_t>& lab)
    {
        const double hmin = std::min({h_.x(), h_.y(), h_.z()}), step = 0.5 * std::log(2.0);
        std::map<int, double> energy;
        auto at = [&](int q) {
            auto it = energy.find(q);
            if (it != energy.end()) return it->second;
            kernels_ = makeKernels(hmin * std::exp(q * step), h_);
            return energy[q] = model(lab).energy();
        };
        constexpr int qMin = -4, qMax = 4;
        int q = 0;
        for (;;) {
            const double e = at(q), left = q > qMin ? at(q - 1) : INFINITY, right = q < qMax ? at(q + 1) : INFINITY;
            if (left < e) { --q; continue; }
            if (right < e) { ++q; continue; }
            if (q == qMin || q == qMax) return hmin * std::exp(q * step);
            const double d = left - 2.0 * e + right;
            const double x = d > 0.0 ? 0.5 * (left - right) / d : 0.0;
            return hmin * std::exp((q + std::clamp(x, -1.0, 1.0)) * step);
        }
    }

    /// The threshold of class \p cls (1: T-tubule, I <= t; 2: jSR, I < t) that minimises the
    /// residual, the other class's threshold held. \p after gets the residual there; \p before
    /// (when given) the residual at the current threshold.
    double sweep(int cls, double tt, double jsr, double& after, double* before)
    {
        const double lo = cls == 1 ? in_.ttubuleLo : std::max(in_.jsrLo, in_.jsrMin);
        const double hi = cls == 1 ? in_.ttubuleHi : in_.jsrHi;
        const double current = cls == 1 ? tt : jsr;
        // Interface voxels of the current labelling (the parabola's window).
        std::vector<std::uint8_t> lab = labelsFor(tt, jsr);
        std::uint64_t interface = 0;
        for (int k = 0; k < box_.nz; ++k)
            for (int j = 0; j < box_.ny; ++j)
                for (int i = 0; i < box_.nx; ++i)
                    if (lab[box_.index(i, j, k)] == cls)
                        interface += hasNeighbourWhere(box_, i, j, k, [&](std::size_t q) { return lab[q] != cls; });
        const std::size_t sy = std::size_t(box_.nx), sz = sy * box_.ny;
        // The reference labelling at the range's low end, and the candidates in intensity order.
        if (hi > lo) lab = cls == 1 ? labelsFor(lo, jsr) : labelsFor(tt, lo);
        std::vector<std::size_t> candidates;
        for (std::size_t m = 0; hi > lo && m < lab.size(); ++m) {
            const double v = p_[m];
            if (cls == 1 && inT_[m] && lab[m] != 1 && v > lo && v <= hi) candidates.push_back(m);
            if (cls == 2 && inJ_[m] && lab[m] == 0 && v >= lo && v < hi && v >= in_.jsrMin) candidates.push_back(m);
        }
        std::stable_sort(candidates.begin(), candidates.end(), [&](std::size_t a, std::size_t b) { return p_[a] < p_[b]; });
        Sums s = model(lab);
        const auto& st = kernels_.stencil;
        const int rx = kernels_.radius[0], ry = kernels_.radius[1], rz = kernels_.radius[2];
        const int wx = 2 * rx + 1, wy = 2 * ry + 1;
        std::vector<double> energy(candidates.size() + 1, 0.0);
        energy[0] = s.energy();
        for (std::size_t c = 0; c < candidates.size(); ++c) {
            const std::size_t m = candidates[c];
            const int i = int(m % sy), j = int((m / sy) % box_.ny), k = int(m / sz);
            const double dt = double(cls == 1) - double(lab[m] == 1), dj = double(cls == 2) - double(lab[m] == 2);
            const int x0 = std::max(0, i - rx), x1 = std::min(box_.nx - 1, i + rx);
            const int y0 = std::max(0, j - ry), y1 = std::min(box_.ny - 1, j + ry);
            const int z0 = std::max(0, k - rz), z1 = std::min(box_.nz - 1, k + rz);
            for (int z = z0; z <= z1; ++z)
                for (int y = y0; y <= y1; ++y) {
                    const std::size_t row = box_.index(0, y, z);
                    const double* g = &st[(std::size_t(z - k + rz) * wy + (y - j + ry)) * wx + (x0 - i + rx)];
                    for (int x = x0; x <= x1; ++x, ++g) {
                        const std::size_t q = row + x;
                        if (!weight_[q]) continue;
                        const double t0 = bt_[q], j0 = bj_[q], t1 = t0 + dt * *g, j1 = j0 + dj * *g, v = im_[q];
                        s.t += t1 - t0;
                        s.j += j1 - j0;
                        s.tt += t1 * t1 - t0 * t0;
                        s.tj += t1 * j1 - t0 * j0;
                        s.jj += j1 * j1 - j0 * j0;
                        s.ti += (t1 - t0) * v;
                        s.ji += (j1 - j0) * v;
                        bt_[q] = float(t1);
                        bj_[q] = float(j1);
                    }
                }
            lab[m] = std::uint8_t(cls);
            energy[c + 1] = s.energy();
        }
        const std::size_t count = candidates.size();
        if (before) {
            std::size_t k0 = 0;
            while (k0 < count && (cls == 1 ? p_[candidates[k0]] <= current : p_[candidates[k0]] < current)) ++k0;
            *before = energy[k0];
        }
        if (count == 0) {
            after = energy[0];
            return current;
        }
        // The smallest residual, refined by a least-squares parabola over half an interface
        // layer either side (the residual's voxel-to-voxel noise averages out).
        const std::size_t best = std::size_t(std::min_element(energy.begin(), energy.end()) - energy.begin());
        const double window = std::max(10.0, 0.25 * double(interface));
        double kHat = double(best);
        {
            const long a = std::max(0L, long(std::floor(double(best) - window)));
            const long b = std::min(long(count), long(std::ceil(double(best) + window)));
            std::array<std::array<double, 3>, 3> A{};
            std::array<double, 3> y{}, q{};
            for (long t = a; t <= b; ++t) {
                const double x = (double(t) - double(best)) / window;
                const std::array<double, 3> f = {1.0, x, x * x};
                for (int u = 0; u < 3; ++u) {
                    y[u] += f[u] * (energy[std::size_t(t)] - energy[best]);
                    for (int v = 0; v < 3; ++v) A[u][v] += f[u] * f[v];
                }
            }
            if (b - a >= 3 && solve<3>(A, y, q) && q[2] > 0.0) {
                const double x = -q[1] / (2.0 * q[2]);
                if (std::abs(x) <= 1.0) kHat = double(best) + x * window;
            }
        }
        const std::size_t kk = std::size_t(std::clamp(std::lround(kHat), 0L, long(count)));
        after = energy[kk];
        if (kk == 0) return lo;
        if (kk == count) return hi;
        return 0.5 * (double(p_[candidates[kk - 1]]) + double(p_[candidates[kk]]));
    }

    BlurModelFitInput in_;
    BlurModelFitOptions options_;
    openvdb::Vec3d h_;
    Box box_;
    std::vector<float> p_, im_;
    std::vector<std::uint8_t> lab0_, valid_, inT_, inJ_, coreT_, coreJ_, weight_;
    std::vector<float> bt_, bj_;
    std::uint64_t fitVoxels_ = 0;
    bool hasJsr_ = false, ok_ = false;
    int fitMargin_ = 0;
    double sigmaMaxNm_ = 0.0, sigmaNm_ = 0.0;
    Kernels kernels_;
};

} // namespace

void checkFitImage(const openvdb::FloatGrid& image, const openvdb::FloatGrid& linear)
{
    const openvdb::Vec3d a = voxelSizeNm(image), b = voxelSizeNm(linear);
    const openvdb::Vec3d oa = originNm(image), ob = originNm(linear);
    for (int i = 0; i < 3; ++i)
        if (std::abs(a[i] - b[i]) > 1e-6 * a[i] || std::abs(oa[i] - ob[i]) > 1e-3 * a[i])
            throw Error("--fit-image", "its voxel grid (voxel size, origin) differs from the segmented image's");
}

BlurModelFitResult fitThresholdsToBlurModel(const openvdb::FloatGrid& image, const openvdb::FloatGrid& linear,
                                            const openvdb::Int32Grid& labels, const BlurModelFitInput& input,
                                            const BlurModelFitOptions& options)
{
    const auto start = std::chrono::steady_clock::now();
    checkFitImage(image, linear);
    if (options.bandVoxels < 1 || options.bandVoxels > 200) throw Error("band", "must be in [1, 200] voxels");
    Fit fit(image, linear, labels, input, options);
    BlurModelFitResult r = fit.run();
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return r;
}

} // namespace myomesh
