#include "preprocess/geometric_diffusion.h"

#include "core/error.h"
#include "core/progress.h"
#include "preprocess/preprocess_common.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace myomesh {

using namespace preprocess_detail;

namespace {

// Block geometry: the leaf (8^3) with a 3-voxel rim. The rim is what the stencil chain
// needs: S (1 voxel) -> derivatives of S and D (1 voxel) -> faces next to the leaf (1).
constexpr int kPad = 3;
constexpr int kN = 8 + 2 * kPad;
constexpr int kSX = kN * kN, kSY = kN, kSZ = 1;
constexpr int kCells = kN * kN * kN;
constexpr int idx(int x, int y, int z) { return (x * kN + y) * kN + z; }

// Cubic B-spline stencils at the nodes.
constexpr float kV0 = 1.0f / 6.0f, kV1 = 4.0f / 6.0f; // value (1,4,1)/6
constexpr float kD = 0.5f;                            // first derivative (-1,0,1)/2
// second derivative (1,-2,1)

enum class Filter { Value, First, Second };

// out = filter(in) along the axis with stride s, for x in [x0,x1], y in [y0,y1], z in [z0,z1].
template <Filter F>
inline void apply(const float* in, float* out, int s, int x0, int x1, int y0, int y1, int z0, int z1)
{
    for (int x = x0; x <= x1; ++x)
        for (int y = y0; y <= y1; ++y) {
            const int b = idx(x, y, 0);
            const float* a = in + b;
            float* o = out + b;
            for (int z = z0; z <= z1; ++z) {
                const float m = a[z - s], c = a[z], p = a[z + s];
                if constexpr (F == Filter::Value) o[z] = kV0 * (m + p) + kV1 * c;
                else if constexpr (F == Filter::First) o[z] = kD * (p - m);
                else o[z] = (m + p) - 2.0f * c;
            }
        }
}

struct Params {
    float dt, invLambda2, gn, eps2;
};

// Scratch of one thread: every array is a full block so that all share one index.
struct Workspace {
    PaddedBlock<openvdb::FloatGrid> block{kPad};
    std::vector<float> phi = std::vector<float>(kCells);
    std::vector<std::uint8_t> known = std::vector<std::uint8_t>(kCells), knownNext = std::vector<std::uint8_t>(kCells);
    std::vector<float> t1 = std::vector<float>(kCells), t2 = std::vector<float>(kCells), s = std::vector<float>(kCells);
    std::vector<float> zv = std::vector<float>(kCells), zd = std::vector<float>(kCells), zs = std::vector<float>(kCells);
    std::vector<float> vv = std::vector<float>(kCells), dv = std::vector<float>(kCells), sv = std::vector<float>(kCells);
    std::vector<float> vd = std::vector<float>(kCells), dd = std::vector<float>(kCells), vs = std::vector<float>(kCells);
    // D, symmetric: xx, xy, xz, yy, yz, zz.
    std::vector<float> d[6] = {std::vector<float>(kCells), std::vector<float>(kCells), std::vector<float>(kCells),
                               std::vector<float>(kCells), std::vector<float>(kCells), std::vector<float>(kCells)};
    // Face fluxes: fx[p] on the face between p and p + ex (likewise y, z).
    std::vector<float> fx = std::vector<float>(kCells), fy = std::vector<float>(kCells), fz = std::vector<float>(kCells);
};

// Inactive voxels of the block take the nearest known value along z, then y, then x
// (up to kPad voxels away; the lower side wins a tie): for a box-shaped active region
// this is clamp-to-edge replication, i.e. each outside voxel gets the value of the
// nearest active voxel. The stencils of the active voxels reach at most 2 voxels beyond them.
void fillInactive(Workspace& w)
{
    const std::uint8_t* on = w.block.active();
    std::copy(on, on + kCells, w.known.begin());
    float* phi = w.phi.data();
    static const int strides[3] = {kSZ, kSY, kSX};
    for (int axis = 0; axis < 3; ++axis) {
        const int s = strides[axis];
        w.knownNext = w.known;
        for (int i = 0; i < kCells; ++i) {
            if (w.known[i]) continue;
            const int c = axis == 0 ? i % kN : axis == 1 ? (i / kN) % kN : i / (kN * kN); // coordinate on the axis
            for (int d = 1; d <= kPad; ++d) {
                if (c - d >= 0 && w.known[i - d * s]) {
                    phi[i] = phi[i - d * s];
                    w.knownNext[i] = 1;
                    break;
                }
                if (c + d < kN && w.known[i + d * s]) {
                    phi[i] = phi[i + d * s];
                    w.knownNext[i] = 1;
                    break;
                }
            }
        }
        w.known.swap(w.knownNext);
    }
}

// Lane policies for the per-voxel tensor: 4 SSE lanes where available, else scalar. Both
// compute the same IEEE operations (add, mul, div, sqrt, min/max, selects), so the result
// does not depend on which is used for a voxel.
struct ScalarLanes {
    using T = float;
    using M = bool;
    static constexpr int width = 1;
    static T set(float f) { return f; }
    static T load(const float* p) { return *p; }
    static void store(float* p, T v) { *p = v; }
    static T sqrt(T v) { return std::sqrt(v); }
    static T abs(T v) { return std::fabs(v); }
    static T min(T a, T b) { return b < a ? b : a; }
    static T max(T a, T b) { return a < b ? b : a; }
    static M gt(T a, T b) { return a > b; }
    static M le(T a, T b) { return a <= b; }
    static M both(M a, M b) { return a && b; }
    static M notFirst(M a, M b) { return !a && b; }
    static T sel(M m, T a, T b) { return m ? a : b; }
    static T copysign(T mag, T sign) { return std::copysign(mag, sign); }
};

#if defined(__SSE2__)
struct SseLanes {
    using T = __m128;
    using M = __m128;
    static constexpr int width = 4;
    static T set(float f) { return _mm_set1_ps(f); }
    static T load(const float* p) { return _mm_loadu_ps(p); }
    static void store(float* p, T v) { _mm_storeu_ps(p, v); }
    static T sqrt(T v) { return _mm_sqrt_ps(v); }
    static T abs(T v) { return _mm_andnot_ps(_mm_set1_ps(-0.0f), v); }
    static T min(T a, T b) { return _mm_min_ps(b, a); }
    static T max(T a, T b) { return _mm_max_ps(b, a); }
    static M gt(T a, T b) { return _mm_cmpgt_ps(a, b); }
    static M le(T a, T b) { return _mm_cmple_ps(a, b); }
    static M both(M a, M b) { return _mm_and_ps(a, b); }
    static M notFirst(M a, M b) { return _mm_andnot_ps(a, b); }
    static T sel(M m, T a, T b) { return _mm_or_ps(_mm_and_ps(m, a), _mm_andnot_ps(m, b)); }
    static T copysign(T mag, T sign)
    {
        const T s = _mm_set1_ps(-0.0f);
        return _mm_or_ps(_mm_andnot_ps(s, mag), _mm_and_ps(s, sign));
    }
};
using TensorLanes = SseLanes;
#else
using TensorLanes = ScalarLanes;
#endif

// The diffusion tensor D for `count` voxels (a multiple of L::width) from the B-spline
// gradient and Hessian of S. Branch-free (selects only) so that it runs on SIMD lanes;
// positions that are inactive get a tensor too, which is never read.
template <typename L>
void diffusionTensors(const float* gx, const float* gy, const float* gz, const float* hxx, const float* hxy,
                      const float* hxz, const float* hyy, const float* hyz, const float* hzz, const Params& p,
                      float* d0, float* d1, float* d2, float* d3, float* d4, float* d5, int count)
{
    using T = typename L::T;
    const T one = L::set(1.0f), zero = L::set(0.0f), half_ = L::set(0.5f), tiny = L::set(1e-30f);
    const T eps2 = L::set(p.eps2), invLambda2 = L::set(p.invLambda2), gn = L::set(p.gn);
    for (int k = 0; k < count; k += L::width) {
        const T Gx = L::load(gx + k), Gy = L::load(gy + k), Gz = L::load(gz + k);
        const T Hxx = L::load(hxx + k), Hxy = L::load(hxy + k), Hxz = L::load(hxz + k);
        const T Hyy = L::load(hyy + k), Hyz = L::load(hyz + k), Hzz = L::load(hzz + k);
        const T g2 = Gx * Gx + Gy * Gy + Gz * Gz;
        const auto level = L::gt(g2, eps2); // else no level set to follow: D = I
        const T inv = one / L::sqrt(L::sel(level, g2, one));
        const T nx = Gx * inv, ny = Gy * inv, nz = Gz * inv;
        // A tangent t = n x e_a with e_a the axis least aligned with n.
        const T ax = L::abs(nx), ay = L::abs(ny), az = L::abs(nz);
        const auto useX = L::both(L::le(ax, ay), L::le(ax, az));
        const auto useY = L::notFirst(useX, L::le(ay, az));
        T tx = L::sel(useX, zero, L::sel(useY, zero - nz, ny));
        T ty = L::sel(useX, nz, L::sel(useY, zero, zero - nx));
        T tz = L::sel(useX, zero - ny, L::sel(useY, nx, zero));
        const T tl = one / L::sqrt(L::max(tx * tx + ty * ty + tz * tz, tiny));
        tx = tx * tl;
        ty = ty * tl;
        tz = tz * tl;
        const T ux = ny * tz - nz * ty, uy = nz * tx - nx * tz, uz = nx * ty - ny * tx;
        // The shape operator on the tangent plane, Q = [t u]^T H [t u] / |g|.
        const T htx = Hxx * tx + Hxy * ty + Hxz * tz, hty = Hxy * tx + Hyy * ty + Hyz * tz,
                htz = Hxz * tx + Hyz * ty + Hzz * tz;
        const T hux = Hxx * ux + Hxy * uy + Hxz * uz, huy = Hxy * ux + Hyy * uy + Hyz * uz,
                huz = Hxz * ux + Hyz * uy + Hzz * uz;
        const T q11 = (tx * htx + ty * hty + tz * htz) * inv;
        const T q12 = (tx * hux + ty * huy + tz * huz) * inv;
        const T q22 = (ux * hux + uy * huy + uz * huz) * inv;
        const T mean = half_ * (q11 + q22), hd = half_ * (q11 - q22);
        const T disc = L::sqrt(hd * hd + q12 * q12);
        const T k1 = mean + disc, k2 = mean - disc;
        // The eigenvector of k1 at angle theta in the (t, u) plane, from the double angle.
        // With disc = 0 any direction is one; then g1 = g2 and it does not matter.
        const T c2 = L::min(one, L::max(zero - one, hd / L::max(disc, tiny)));
        const T c = L::sqrt(half_ * (one + c2));
        const T sn = L::copysign(L::sqrt(L::max(zero, half_ * (one - c2))), q12);
        const T e1x = c * tx + sn * ux, e1y = c * ty + sn * uy, e1z = c * tz + sn * uz;
        const T g1 = one / (one + k1 * k1 * invLambda2);
        const T g2c = one / (one + k2 * k2 * invLambda2);
        // D = g2 (I - n n^T) + (g1 - g2) e1 e1^T + g_n n n^T  (e1 e1^T + e2 e2^T = I - n n^T).
        const T a = g1 - g2c, b = gn - g2c;
        L::store(d0 + k, L::sel(level, g2c + a * e1x * e1x + b * nx * nx, one));
        L::store(d1 + k, L::sel(level, a * e1x * e1y + b * nx * ny, zero));
        L::store(d2 + k, L::sel(level, a * e1x * e1z + b * nx * nz, zero));
        L::store(d3 + k, L::sel(level, g2c + a * e1y * e1y + b * ny * ny, one));
        L::store(d4 + k, L::sel(level, a * e1y * e1z + b * ny * nz, zero));
        L::store(d5 + k, L::sel(level, g2c + a * e1z * e1z + b * nz * nz, one));
    }
}

// The x stage of the derivatives of S and D on R = [2, kN-3]^3, one z row at a time. The
// row is rounded up to whole lanes (12 of the block's 14 z positions); the extra two are
// outside R and never read.
void computeTensors(Workspace& w, const Params& p)
{
    constexpr int r0 = 2, r1 = kN - 3, len = r1 - r0 + 1;
    constexpr int lanes = (len + TensorLanes::width - 1) / TensorLanes::width * TensorLanes::width;
    static_assert(r0 + lanes <= kN, "the rounded row stays in the block");
    const float *vv = w.vv.data(), *dv = w.dv.data(), *sv = w.sv.data(), *vd = w.vd.data(), *dd = w.dd.data(),
                *vs = w.vs.data();
    alignas(16) float gx[lanes], gy[lanes], gz[lanes], hxx[lanes], hxy[lanes], hxz[lanes], hyy[lanes], hyz[lanes],
        hzz[lanes];
    for (int x = r0; x <= r1; ++x)
        for (int y = r0; y <= r1; ++y) {
            const int row = idx(x, y, r0);
            for (int k = 0; k < lanes; ++k) {
                const int i = row + k, m = i - kSX, q = i + kSX;
                gx[k] = kD * (vv[q] - vv[m]);
                hxx[k] = vv[m] + vv[q] - 2.0f * vv[i];
                gy[k] = kV0 * (dv[m] + dv[q]) + kV1 * dv[i];
                hxy[k] = kD * (dv[q] - dv[m]);
                hyy[k] = kV0 * (sv[m] + sv[q]) + kV1 * sv[i];
                gz[k] = kV0 * (vd[m] + vd[q]) + kV1 * vd[i];
                hxz[k] = kD * (vd[q] - vd[m]);
                hyz[k] = kV0 * (dd[m] + dd[q]) + kV1 * dd[i];
                hzz[k] = kV0 * (vs[m] + vs[q]) + kV1 * vs[i];
            }
            diffusionTensors<TensorLanes>(gx, gy, gz, hxx, hxy, hxz, hyy, hyz, hzz, p, w.d[0].data() + row,
                                          w.d[1].data() + row, w.d[2].data() + row, w.d[3].data() + row,
                                          w.d[4].data() + row, w.d[5].data() + row, lanes);
        }
}

// num / sqrt(den2) over `count` entries (a multiple of L::width), in place in num.
template <typename L>
void normaliseFluxes(float* num, const float* den2, int count)
{
    for (int k = 0; k < count; k += L::width)
        L::store(num + k, L::load(num + k) / L::sqrt(L::load(den2 + k)));
}

// Fluxes on the faces that bound the leaf's voxels: the face between p and p + e_a for
// p_a in [kPad-1, kPad+7], the other coordinates in the leaf. First the numerator
// (D_f g_f)_a and |g_f|^2 + eps^2 per face, then the division in SIMD lanes per z row.
void computeFluxes(Workspace& w, const float* phi, const std::uint8_t* on, const Params& p)
{
    const float *dxx = w.d[0].data(), *dxy = w.d[1].data(), *dxz = w.d[2].data(), *dyy = w.d[3].data(),
                *dyz = w.d[4].data(), *dzz = w.d[5].data();
    float* den2 = w.t1.data(); // free scratch by now
    constexpr int l0 = kPad, l1 = kPad + 7;
    constexpr int W = TensorLanes::width;
    constexpr int row8 = (8 + W - 1) / W * W, row9 = (9 + W - 1) / W * W;
    static_assert(l0 - 1 + row9 <= kN, "rounded rows stay in the block");
    const bool allOn = w.block.allActive();
    auto face = [&](int i, int j, float gxf, float gyf, float gzf, const float* d0, const float* d1, const float* d2,
                    float* f) {
        const bool open = allOn || (on[i] && on[j]); // no flux to an inactive voxel
        f[i] = open ? 0.5f * ((d0[i] + d0[j]) * gxf + (d1[i] + d1[j]) * gyf + (d2[i] + d2[j]) * gzf) : 0.0f;
        den2[i] = gxf * gxf + gyf * gyf + gzf * gzf + p.eps2;
    };
    for (int x = l0 - 1; x <= l1; ++x)
        for (int y = l0; y <= l1; ++y) {
            for (int z = l0; z <= l1; ++z) {
                const int i = idx(x, y, z), j = i + kSX;
                face(i, j, phi[j] - phi[i], 0.25f * (phi[i + kSY] - phi[i - kSY] + phi[j + kSY] - phi[j - kSY]),
                     0.25f * (phi[i + kSZ] - phi[i - kSZ] + phi[j + kSZ] - phi[j - kSZ]), dxx, dxy, dxz, w.fx.data());
            }
            normaliseFluxes<TensorLanes>(w.fx.data() + idx(x, y, l0), den2 + idx(x, y, l0), row8);
        }
    for (int x = l0; x <= l1; ++x)
        for (int y = l0 - 1; y <= l1; ++y) {
            for (int z = l0; z <= l1; ++z) {
                const int i = idx(x, y, z), j = i + kSY;
                face(i, j, 0.25f * (phi[i + kSX] - phi[i - kSX] + phi[j + kSX] - phi[j - kSX]), phi[j] - phi[i],
                     0.25f * (phi[i + kSZ] - phi[i - kSZ] + phi[j + kSZ] - phi[j - kSZ]), dxy, dyy, dyz, w.fy.data());
            }
            normaliseFluxes<TensorLanes>(w.fy.data() + idx(x, y, l0), den2 + idx(x, y, l0), row8);
        }
    for (int x = l0; x <= l1; ++x)
        for (int y = l0; y <= l1; ++y) {
            for (int z = l0 - 1; z <= l1; ++z) {
                const int i = idx(x, y, z), j = i + kSZ;
                face(i, j, 0.25f * (phi[i + kSX] - phi[i - kSX] + phi[j + kSX] - phi[j - kSX]),
                     0.25f * (phi[i + kSY] - phi[i - kSY] + phi[j + kSY] - phi[j - kSY]), phi[j] - phi[i], dxz, dyz, dzz,
                     w.fz.data());
            }
            // Rounded up to whole lanes: the extra entries lie past the row's faces and are
            // never read; give them a harmless denominator.
            for (int z = l1 + 1; z < l0 - 1 + row9; ++z) den2[idx(x, y, z)] = 1.0f;
            normaliseFluxes<TensorLanes>(w.fz.data() + idx(x, y, l0 - 1), den2 + idx(x, y, l0 - 1), row9);
        }
}

// phi + dt |grad phi| div over one z row of the leaf (8 voxels).
template <typename L>
void updateRow(const float* phi, const float* gx, const float* gy, const float* gz, const float* div, float dt,
               float* out)
{
    const typename L::T step = L::set(dt);
    for (int k = 0; k < 8; k += L::width) {
        const typename L::T x = L::load(gx + k), y = L::load(gy + k), z = L::load(gz + k);
        L::store(out + k, L::load(phi + k) + step * L::sqrt(x * x + y * y + z * z) * L::load(div + k));
    }
}

// One explicit step for one leaf: reads the padded neighbourhood of phi^n from \p acc,
// writes phi^{n+1} into \p outLeaf at the writable voxels.
/// One explicit step of the leaf at \p origin, read from \p acc: the new values of its
/// writable voxels go to out[offset] (the other entries of out are left alone).
void stepLeaf(const openvdb::FloatGrid::ConstAccessor& acc, const openvdb::Coord& origin, const LeafMask& writable,
              const Params& p, Workspace& w, float* out)
{
    w.block.gather(acc, origin);
    const std::uint8_t* on = w.block.active();
    // phi: the block itself when every voxel of it is active, else a copy with the inactive
    // voxels filled in.
    const float* phi = w.block.values();
    if (!w.block.allActive()) {
        std::copy(w.block.values(), w.block.values() + kCells, w.phi.begin());
        fillInactive(w);
        phi = w.phi.data();
    }

    // S: one B-spline value pass along each axis, valid on [1, kN-2]^3.
    apply<Filter::Value>(phi, w.t1.data(), kSZ, 0, kN - 1, 0, kN - 1, 1, kN - 2);
    apply<Filter::Value>(w.t1.data(), w.t2.data(), kSY, 0, kN - 1, 1, kN - 2, 1, kN - 2);
    apply<Filter::Value>(w.t2.data(), w.s.data(), kSX, 1, kN - 2, 1, kN - 2, 1, kN - 2);

    // Derivatives of S on R = [2, kN-3]^3 (the leaf and a 1-voxel rim), separably.
    const int r0 = 2, r1 = kN - 3;
    apply<Filter::Value>(w.s.data(), w.zv.data(), kSZ, 1, kN - 2, 1, kN - 2, r0, r1);
    apply<Filter::First>(w.s.data(), w.zd.data(), kSZ, 1, kN - 2, 1, kN - 2, r0, r1);
    apply<Filter::Second>(w.s.data(), w.zs.data(), kSZ, 1, kN - 2, 1, kN - 2, r0, r1);
    apply<Filter::Value>(w.zv.data(), w.vv.data(), kSY, 1, kN - 2, r0, r1, r0, r1);
    apply<Filter::First>(w.zv.data(), w.dv.data(), kSY, 1, kN - 2, r0, r1, r0, r1);
    apply<Filter::Second>(w.zv.data(), w.sv.data(), kSY, 1, kN - 2, r0, r1, r0, r1);
    apply<Filter::Value>(w.zd.data(), w.vd.data(), kSY, 1, kN - 2, r0, r1, r0, r1);
    apply<Filter::First>(w.zd.data(), w.dd.data(), kSY, 1, kN - 2, r0, r1, r0, r1);
    apply<Filter::Value>(w.zs.data(), w.vs.data(), kSY, 1, kN - 2, r0, r1, r0, r1);

    computeTensors(w, p);

    computeFluxes(w, phi, on, p);

    const int l0 = kPad, l1 = kPad + 7;
    // |grad phi| at the leaf's voxels from the B-spline gradient stencils (separable:
    // z stage into zv/zd, y stage into vv/dv/vd, reusing the scratch arrays).
    apply<Filter::Value>(phi, w.zv.data(), kSZ, l0 - 1, l1 + 1, l0 - 1, l1 + 1, l0, l1);
    apply<Filter::First>(phi, w.zd.data(), kSZ, l0 - 1, l1 + 1, l0 - 1, l1 + 1, l0, l1);
    apply<Filter::Value>(w.zv.data(), w.vv.data(), kSY, l0 - 1, l1 + 1, l0, l1, l0, l1);
    apply<Filter::First>(w.zv.data(), w.dv.data(), kSY, l0 - 1, l1 + 1, l0, l1, l0, l1);
    apply<Filter::Value>(w.zd.data(), w.vd.data(), kSY, l0 - 1, l1 + 1, l0, l1, l0, l1);

    const float *vv = w.vv.data(), *dv = w.dv.data(), *vd = w.vd.data();
    const float *fx = w.fx.data(), *fy = w.fy.data(), *fz = w.fz.data();
    alignas(16) float gx[8], gy[8], gz[8], div[8], next[512];
    for (int x = l0; x <= l1; ++x)
        for (int y = l0; y <= l1; ++y) {
            const int row = idx(x, y, l0);
            for (int k = 0; k < 8; ++k) {
                const int i = row + k, m = i - kSX, q = i + kSX;
                gx[k] = kD * (vv[q] - vv[m]);
                gy[k] = kV0 * (dv[m] + dv[q]) + kV1 * dv[i];
                gz[k] = kV0 * (vd[m] + vd[q]) + kV1 * vd[i];
                div[k] = (fx[i] - fx[i - kSX]) + (fy[i] - fy[i - kSY]) + (fz[i] - fz[i - kSZ]);
            }
            updateRow<TensorLanes>(phi + row, gx, gy, gz, div, p.dt, next + ((x - l0) * 64 + (y - l0) * 8));
        }
    for (auto it = writable.beginOn(); it; ++it) out[it.pos()] = next[it.pos()];
}

} // namespace

template <typename GridT>
GeometricDiffusionResult<GridT> geometricDiffusion(const GridT& input, const GeometricDiffusionOptions& options,
                                                   const openvdb::BoolGrid* mask)
{
    static_assert(std::is_same<typename GridT::ValueType, float>::value, "geometricDiffusion works on float grids");
    if (options.iterations < 1) throw Error("--iterations", "must be at least 1");
    if (!(options.dt > 0.0) || !(options.dt <= 1.0 / 6.0))
        throw Error("--dt", "must be in (0, 1/6] (the explicit stability bound in voxel units)");
    if (!(options.lambda > 0.0) || !std::isfinite(options.lambda)) throw Error("--lambda", "must be > 0");
    if (!(options.normalWeight >= 0.0 && options.normalWeight <= 1.0))
        throw Error("--normal-weight", "must be in [0, 1]");
    requireActiveVoxels(input);

    GeometricDiffusionResult<GridT> result;
    result.iterations = options.iterations;
    result.dt = options.dt;
    result.lambda = options.lambda;
    result.normalWeight = options.normalWeight;

    // One grid, updated in place slab by slab. A slab is the leaves with one origin x; a
    // leaf's step reads kPad < 8 voxels around it, so only the slabs beside its own. The new
    // values of slab k wait in a buffer until slab k + 1 has been stepped (it reads the old
    // values of slab k), then replace them: the result is the same as reading one grid and
    // writing another, for the memory of one grid and two slabs.
    typename GridT::Ptr a = makeOutputGrid(input);
    const ValueRange range = activeValueRange(a->tree());
    result.epsilon = 1e-3 * (range.max - range.min);
    result.grid = a;
    if (range.constant()) return result; // documented no-op: nothing diffuses in a constant volume

    Params p;
    p.dt = float(options.dt);
    p.invLambda2 = float(1.0 / (options.lambda * options.lambda));
    p.gn = float(options.normalWeight);
    p.eps2 = float(result.epsilon * result.epsilon);

    const auto leaves = mutableLeaves(a->tree());
    // Writable voxels per leaf (active and in the mask), once.
    std::vector<LeafMask> writable(leaves.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size()), [&](const tbb::blocked_range<size_t>& r) {
        std::unique_ptr<openvdb::BoolGrid::ConstAccessor> maskAcc;
        if (mask) maskAcc.reset(new openvdb::BoolGrid::ConstAccessor(mask->getConstAccessor()));
        for (size_t i = r.begin(); i != r.end(); ++i)
            writable[i] = writableVoxels(maskAcc.get(), leaves[i]->origin()) & leaves[i]->getValueMask();
    });
    std::vector<std::vector<size_t>> slabs;
    {
        std::vector<std::pair<int, size_t>> byX;
        for (size_t i = 0; i < leaves.size(); ++i)
            if (!writable[i].isOff()) byX.emplace_back(leaves[i]->origin().x(), i);
        std::sort(byX.begin(), byX.end());
        for (size_t i = 0; i < byX.size(); ++i) {
            if (i == 0 || byX[i].first != byX[i - 1].first) slabs.emplace_back();
            slabs.back().push_back(byX[i].second);
        }
    }
    size_t widest = 0;
    for (const auto& slab : slabs) widest = std::max(widest, slab.size());
    std::vector<std::array<float, 512>> pending(widest), stepped(widest);

    const auto commit = [&](const std::vector<size_t>& slab, const std::vector<std::array<float, 512>>& values) {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, slab.size(), 16), [&](const tbb::blocked_range<size_t>& r) {
            for (size_t j = r.begin(); j != r.end(); ++j) {
                float* data = leaves[slab[j]]->buffer().data();
                for (auto it = writable[slab[j]].beginOn(); it; ++it) data[it.pos()] = values[j][it.pos()];
            }
        });
    };

    // Scratch per thread (contents never carry over between leaves, so results do not
    // depend on which thread ran which leaf).
    tbb::enumerable_thread_specific<Workspace> workspaces;
    Progress progress("geometric diffusion", size_t(options.iterations));
    for (int it = 0; it < options.iterations; ++it) {
        for (size_t k = 0; k < slabs.size(); ++k) {
            const auto& slab = slabs[k];
            tbb::parallel_for(tbb::blocked_range<size_t>(0, slab.size(), 2), [&](const tbb::blocked_range<size_t>& r) {
                auto acc = a->getConstAccessor();
                Workspace& w = workspaces.local();
                for (size_t j = r.begin(); j != r.end(); ++j)
                    stepLeaf(acc, leaves[slab[j]]->origin(), writable[slab[j]], p, w, stepped[j].data());
            });
            if (k > 0) commit(slabs[k - 1], pending);
            std::swap(pending, stepped);
        }
        if (!slabs.empty()) commit(slabs.back(), pending);
        progress.advance();
    }
    return result;
}

template GeometricDiffusionResult<openvdb::FloatGrid> geometricDiffusion<openvdb::FloatGrid>(
    const openvdb::FloatGrid&, const GeometricDiffusionOptions&, const openvdb::BoolGrid*);

} // namespace myomesh
