#include "preprocess/geometric_diffusion.h"

#include "core/error.h"
#include "core/progress.h"
#include "preprocess/preprocess_common.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <memory>
#include <tuple>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace myomesh {

using namespace preprocess_detail;

namespace {

// Block geometry: the core (one leaf, or a box of 1 x LY x LZ leaves) with a 3-voxel rim.
// The rim is what the stencil chain needs: S (1 voxel) -> derivatives of S and D (1 voxel)
// -> faces next to the core (1). Every per-voxel formula is the same for either core size,
// so a voxel's new value does not depend on which block it was stepped in (given the same
// filled-in values, see fillInactive and groupIsExact).
constexpr int kPad = 3;

template <int LY, int LZ>
struct Geometry {
    static constexpr int leavesY = LY, leavesZ = LZ;
    static constexpr int CX = 8, CY = 8 * LY, CZ = 8 * LZ; // the core
    static constexpr int NX = CX + 2 * kPad, NY = CY + 2 * kPad, NZ = CZ + 2 * kPad;
    static constexpr int SX = NY * NZ, SY = NZ, SZ = 1;
    static constexpr int cells = NX * NY * NZ;
    static constexpr int coreCells = CX * CY * CZ;
    static constexpr int idx(int x, int y, int z) { return (x * NY + y) * NZ + z; }
};
using LeafGeometry = Geometry<1, 1>;

// Cubic B-spline stencils at the nodes.
constexpr float kV0 = 1.0f / 6.0f, kV1 = 4.0f / 6.0f; // value (1,4,1)/6
constexpr float kD = 0.5f;                            // first derivative (-1,0,1)/2
// second derivative (1,-2,1)

enum class Filter { Value, First, Second };

// out = filter(in) along the axis with stride s, for x in [x0,x1], y in [y0,y1], z in [z0,z1].
template <Filter F, typename G>
inline void apply(const float* in, float* out, int s, int x0, int x1, int y0, int y1, int z0, int z1)
{
    for (int x = x0; x <= x1; ++x)
        for (int y = y0; y <= y1; ++y) {
            const int b = G::idx(x, y, 0);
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

// Scratch of one thread for one block geometry: every array is a full block so that all
// share one index. The stages of a step reuse 12 arrays (see stepBlock); `next` holds the
// new values of the core, index (x * CY + y) * CZ + z.
template <typename G>
struct Workspace {
    static constexpr int kArrays = 12;
    PaddedBlock<openvdb::FloatGrid> block{kPad, openvdb::Coord(1, G::leavesY, G::leavesZ)};
    std::vector<float> phi = std::vector<float>(G::cells); // the block with inactive voxels filled in
    std::vector<std::uint8_t> known = std::vector<std::uint8_t>(G::cells), knownNext = std::vector<std::uint8_t>(G::cells);
    std::vector<float> arrays = std::vector<float>(size_t(kArrays) * G::cells);
    std::vector<float> next = std::vector<float>(G::coreCells);
    float* array(int k) { return arrays.data() + size_t(k) * G::cells; }
};

// Inactive voxels of the block take the nearest known value along z, then y, then x
// (up to kPad voxels away; the lower side wins a tie): for a box-shaped active region
// this is clamp-to-edge replication, i.e. each outside voxel gets the value of the
// nearest active voxel. The stencils of the active voxels reach at most 2 voxels beyond them.
template <typename G>
void fillInactive(Workspace<G>& w)
{
    const std::uint8_t* on = w.block.active();
    std::copy(on, on + G::cells, w.known.begin());
    float* phi = w.phi.data();
    // One pass along the axis with stride s and n voxels; c(x, y, z) is the coordinate on it.
    const auto pass = [&](int s, int n, auto c) {
        w.knownNext = w.known;
        const std::uint8_t* known = w.known.data();
        for (int x = 0; x < G::NX; ++x)
            for (int y = 0; y < G::NY; ++y) {
                const int row = G::idx(x, y, 0);
                if (!std::memchr(known + row, 0, G::NZ)) continue; // the row is known
                for (int z = 0; z < G::NZ; ++z) {
                    const int i = row + z;
                    if (known[i]) continue;
                    const int ci = c(x, y, z);
                    for (int d = 1; d <= kPad; ++d) {
                        if (ci - d >= 0 && known[i - d * s]) {
                            phi[i] = phi[i - d * s];
                            w.knownNext[i] = 1;
                            break;
                        }
                        if (ci + d < n && known[i + d * s]) {
                            phi[i] = phi[i + d * s];
                            w.knownNext[i] = 1;
                            break;
                        }
                    }
                }
            }
        w.known.swap(w.knownNext);
    };
    pass(G::SZ, G::NZ, [](int, int, int z) { return z; });
    pass(G::SY, G::NY, [](int, int y, int) { return y; });
    pass(G::SX, G::NX, [](int x, int, int) { return x; });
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
    static M nonzero(const std::uint8_t* p) { return *p != 0; }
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
    static M nonzero(const std::uint8_t* p) // 4 flags, one per lane
    {
        std::int32_t bytes;
        std::memcpy(&bytes, p, 4);
        const __m128i zero = _mm_setzero_si128();
        const __m128i wide = _mm_unpacklo_epi16(_mm_unpacklo_epi8(_mm_cvtsi32_si128(bytes), zero), zero);
        return _mm_castsi128_ps(_mm_cmpgt_epi32(wide, zero));
    }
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

// The x stage of the derivatives of S and D, one z row at a time, where the fluxes read D:
// R = [2, N-3] on each axis is the core and a 1-voxel rim, and a face next to the core
// joins a core voxel to one in the rim beside it, so D is needed in R less the rows and
// voxels that are in the rim along two or three axes. A row with x or y in the rim takes
// the core's CZ z positions; the others all of R's CZ + 2, rounded up to whole lanes (the
// extra two lie outside R and are never read).
template <typename G>
void computeTensors(const float* const in[6], float* const d[6], const Params& p)
{
    constexpr int r0 = 2, l0 = kPad, r1x = G::NX - 3, r1y = G::NY - 3;
    constexpr int W = TensorLanes::width;
    constexpr int lanes = (G::CZ + 2 + W - 1) / W * W;
    static_assert(r0 + lanes <= G::NZ, "the rounded row stays in the block");
    static_assert(G::CZ % W == 0, "core rows are whole lanes");
    const float *vv = in[0], *dv = in[1], *sv = in[2], *vd = in[3], *dd = in[4], *vs = in[5];
    alignas(16) float gx[lanes], gy[lanes], gz[lanes], hxx[lanes], hxy[lanes], hxz[lanes], hyy[lanes], hyz[lanes],
        hzz[lanes];
    for (int x = r0; x <= r1x; ++x)
        for (int y = r0; y <= r1y; ++y) {
            const bool rimX = x == r0 || x == r1x, rimY = y == r0 || y == r1y;
            if (rimX && rimY) continue;
            const int z0 = rimX || rimY ? l0 : r0, count = rimX || rimY ? G::CZ : lanes;
            const int row = G::idx(x, y, z0);
            for (int k = 0; k < count; ++k) {
                const int i = row + k, m = i - G::SX, q = i + G::SX;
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
            diffusionTensors<TensorLanes>(gx, gy, gz, hxx, hxy, hxz, hyy, hyz, hzz, p, d[0] + row, d[1] + row,
                                          d[2] + row, d[3] + row, d[4] + row, d[5] + row, count);
        }
}

// The fluxes of `count` faces normal to axis A (0 = x, 1 = y, 2 = z), between i and i + e_A
// for i from i0 on along z (a multiple of L::width): (D_f g_f)_A / sqrt(|g_f|^2 + eps^2),
// 0 where a face joins an inactive voxel (only looked at when AllOn is false).
template <typename L, int A, bool AllOn, typename G>
void faceRow(const float* phi, const std::uint8_t* on, const float* d0, const float* d1, const float* d2, float eps2,
             float* f, int i0, int count)
{
    using T = typename L::T;
    constexpr int strides[3] = {G::SX, G::SY, G::SZ};
    constexpr int s = strides[A];
    const T zero = L::set(0.0f), half = L::set(0.5f), quarter = L::set(0.25f), e2 = L::set(eps2);
    for (int k = 0; k < count; k += L::width) {
        const int i = i0 + k, j = i + s;
        // The face gradient: the difference across, central differences averaged along.
        T g[3];
        for (int b = 0; b < 3; ++b) {
            const int t = strides[b];
            g[b] = b == A ? L::load(phi + j) - L::load(phi + i)
                          : quarter * (((L::load(phi + i + t) - L::load(phi + i - t)) + L::load(phi + j + t)) -
                                       L::load(phi + j - t));
        }
        T num = half * ((L::load(d0 + i) + L::load(d0 + j)) * g[0] + (L::load(d1 + i) + L::load(d1 + j)) * g[1] +
                        (L::load(d2 + i) + L::load(d2 + j)) * g[2]);
        if constexpr (!AllOn) num = L::sel(L::both(L::nonzero(on + i), L::nonzero(on + j)), num, zero);
        const T den2 = g[0] * g[0] + g[1] * g[1] + g[2] * g[2] + e2;
        L::store(f + i, num / L::sqrt(den2));
    }
}

// Fluxes on the faces that bound the core's voxels: the face between p and p + e_a for
// p_a in [kPad-1, kPad+C_a-1], the other coordinates in the core, in SIMD lanes per z row.
// The rows of z faces are rounded up to whole lanes: the extra entries lie past the row's
// faces and are never read.
template <bool AllOn, typename G>
void computeFluxes(const float* phi, const std::uint8_t* on, const float* const d[6], float* const f[3], const Params& p)
{
    const float *dxx = d[0], *dxy = d[1], *dxz = d[2], *dyy = d[3], *dyz = d[4], *dzz = d[5];
    constexpr int l0 = kPad, l1x = kPad + G::CX - 1, l1y = kPad + G::CY - 1;
    constexpr int W = TensorLanes::width;
    constexpr int rowZ = (G::CZ + W - 1) / W * W, rowZ1 = (G::CZ + 1 + W - 1) / W * W;
    static_assert(l0 - 1 + rowZ1 <= G::NZ, "rounded rows stay in the block");
    using L = TensorLanes;
    for (int x = l0 - 1; x <= l1x; ++x)
        for (int y = l0; y <= l1y; ++y)
            faceRow<L, 0, AllOn, G>(phi, on, dxx, dxy, dxz, p.eps2, f[0], G::idx(x, y, l0), rowZ);
    for (int x = l0; x <= l1x; ++x)
        for (int y = l0 - 1; y <= l1y; ++y)
            faceRow<L, 1, AllOn, G>(phi, on, dxy, dyy, dyz, p.eps2, f[1], G::idx(x, y, l0), rowZ);
    for (int x = l0; x <= l1x; ++x)
        for (int y = l0; y <= l1y; ++y)
            faceRow<L, 2, AllOn, G>(phi, on, dxz, dyz, dzz, p.eps2, f[2], G::idx(x, y, l0 - 1), rowZ1);
}

// phi + dt |grad phi| div over `count` voxels of a z row (a multiple of L::width).
template <typename L>
void updateRow(const float* phi, const float* gx, const float* gy, const float* gz, const float* div, float dt,
               float* out, int count)
{
    const typename L::T step = L::set(dt);
    for (int k = 0; k < count; k += L::width) {
        const typename L::T x = L::load(gx + k), y = L::load(gy + k), z = L::load(gz + k);
        L::store(out + k, L::load(phi + k) + step * L::sqrt(x * x + y * y + z * z) * L::load(div + k));
    }
}

/// One explicit step of the core at \p origin (one leaf or a box of leaves), read from
/// \p acc: the new values of all core voxels go to w.next.
template <typename G>
void stepBlock(const openvdb::FloatGrid::ConstAccessor& acc, const openvdb::Coord& origin, const Params& p,
               Workspace<G>& w)
{
    constexpr int SX = G::SX, SY = G::SY, SZ = G::SZ, NX = G::NX, NY = G::NY, NZ = G::NZ;
    w.block.gather(acc, origin);
    const std::uint8_t* on = w.block.active();
    // phi: the block itself when every voxel of it is active, else a copy with the inactive
    // voxels filled in.
    const float* phi = w.block.values();
    if (!w.block.allActive()) {
        std::copy(w.block.values(), w.block.values() + G::cells, w.phi.begin());
        fillInactive(w);
        phi = w.phi.data();
    }

    // The stages reuse the workspace's arrays a[0..11]: each stage's inputs are the last
    // stage's outputs, and what one stage writes is no longer read by then.
    float* a[Workspace<G>::kArrays];
    for (int k = 0; k < Workspace<G>::kArrays; ++k) a[k] = w.array(k);

    // S: one B-spline value pass along each axis, valid on [1, N-2]^3 (phi -> a0 -> a1 -> a2).
    float* const S = a[2];
    apply<Filter::Value, G>(phi, a[0], SZ, 0, NX - 1, 0, NY - 1, 1, NZ - 2);
    apply<Filter::Value, G>(a[0], a[1], SY, 0, NX - 1, 1, NY - 2, 1, NZ - 2);
    apply<Filter::Value, G>(a[1], S, SX, 1, NX - 2, 1, NY - 2, 1, NZ - 2);

    // Derivatives of S on R = [2, N-3]^3 (the core and a 1-voxel rim), separably: the z
    // stage (value, first, second) into a0, a1, a3, the y stage into a4..a9, the x stage
    // with the tensors.
    constexpr int r0 = 2, r1y = NY - 3, r1z = NZ - 3;
    float *const zv = a[0], *const zd = a[1], *const zs = a[3];
    apply<Filter::Value, G>(S, zv, SZ, 1, NX - 2, 1, NY - 2, r0, r1z);
    apply<Filter::First, G>(S, zd, SZ, 1, NX - 2, 1, NY - 2, r0, r1z);
    apply<Filter::Second, G>(S, zs, SZ, 1, NX - 2, 1, NY - 2, r0, r1z);
    float* const yStage[6] = {a[4], a[5], a[6], a[7], a[8], a[9]}; // vv, dv, sv, vd, dd, vs
    apply<Filter::Value, G>(zv, yStage[0], SY, 1, NX - 2, r0, r1y, r0, r1z);
    apply<Filter::First, G>(zv, yStage[1], SY, 1, NX - 2, r0, r1y, r0, r1z);
    apply<Filter::Second, G>(zv, yStage[2], SY, 1, NX - 2, r0, r1y, r0, r1z);
    apply<Filter::Value, G>(zd, yStage[3], SY, 1, NX - 2, r0, r1y, r0, r1z);
    apply<Filter::First, G>(zd, yStage[4], SY, 1, NX - 2, r0, r1y, r0, r1z);
    apply<Filter::Value, G>(zs, yStage[5], SY, 1, NX - 2, r0, r1y, r0, r1z);

    // D, symmetric (xx, xy, xz, yy, yz, zz), into a0..a3, a10, a11.
    float* const d[6] = {a[0], a[1], a[2], a[3], a[10], a[11]};
    computeTensors<G>(yStage, d, p);

    // Face fluxes into a4..a6: f[0][q] on the face between q and q + e_x (likewise y, z).
    float* const f[3] = {a[4], a[5], a[6]};
    if (w.block.allActive()) computeFluxes<true, G>(phi, on, d, f, p);
    else computeFluxes<false, G>(phi, on, d, f, p);

    constexpr int l0 = kPad, l1x = kPad + G::CX - 1, l1y = kPad + G::CY - 1, l1z = kPad + G::CZ - 1;
    // |grad phi| at the core's voxels from the B-spline gradient stencils (separable: the
    // z stage into a7, a8, the y stage into a9, a0, a1).
    float *const gzv = a[7], *const gzd = a[8], *const vv = a[9], *const dv = a[0], *const vd = a[1];
    apply<Filter::Value, G>(phi, gzv, SZ, l0 - 1, l1x + 1, l0 - 1, l1y + 1, l0, l1z);
    apply<Filter::First, G>(phi, gzd, SZ, l0 - 1, l1x + 1, l0 - 1, l1y + 1, l0, l1z);
    apply<Filter::Value, G>(gzv, vv, SY, l0 - 1, l1x + 1, l0, l1y, l0, l1z);
    apply<Filter::First, G>(gzv, dv, SY, l0 - 1, l1x + 1, l0, l1y, l0, l1z);
    apply<Filter::Value, G>(gzd, vd, SY, l0 - 1, l1x + 1, l0, l1y, l0, l1z);

    const float *fx = f[0], *fy = f[1], *fz = f[2];
    alignas(16) float gx[G::CZ], gy[G::CZ], gz[G::CZ], div[G::CZ];
    for (int x = l0; x <= l1x; ++x)
        for (int y = l0; y <= l1y; ++y) {
            const int row = G::idx(x, y, l0);
            for (int k = 0; k < G::CZ; ++k) {
                const int i = row + k, m = i - SX, q = i + SX;
                gx[k] = kD * (vv[q] - vv[m]);
                gy[k] = kV0 * (dv[m] + dv[q]) + kV1 * dv[i];
                gz[k] = kV0 * (vd[m] + vd[q]) + kV1 * vd[i];
                div[k] = (fx[i] - fx[i - SX]) + (fy[i] - fy[i - SY]) + (fz[i] - fz[i - SZ]);
            }
            updateRow<TensorLanes>(phi + row, gx, gy, gz, div, p.dt,
                                   w.next.data() + ((x - l0) * G::CY + (y - l0)) * G::CZ, G::CZ);
        }
}

// A group: the 1 x 2 x 4 leaves (an 8 x 16 x 32 core) of one slab in one aligned box,
// stepped in one block (14 x 22 x 38) instead of one 14^3 block per leaf, which cuts the
// stencil work per voxel by about half and the tensor work by a quarter. The block costs
// about as much as 4 to 5 leaf blocks, so a group is stepped this way when at least
// kMinGroupLeaves of its leaves have writable voxels; the others go leaf by leaf, so cost
// still follows the active voxels in sparse grids.
using GroupGeometry = Geometry<2, 4>;
constexpr int kMinGroupLeaves = 5;

// Whether the group's block gives every leaf of the group the values the leaf's own block
// gives. The stencils are the same; only the fill-in of inactive voxels (fillInactive)
// could differ, where a search from a voxel of the leaf's block reaches past that block
// (up to kPad voxels) and finds a known voxel that the leaf's block does not have. It
// cannot in two cases, which cover dense volumes, their borders and tiles:
// (a) The active flags are constant on each leaf-sized cell (of the tree's 8^3 grid) as
//     far as the block goes. A leaf's block ends kPad voxels into the neighbouring cells,
//     so a search that reaches past it starts in such a cell and goes on in the same one
//     (2 kPad < 8); each pass of the fill runs along one axis, so after it the known flags
//     are still constant along the other two axes within a cell: the voxels past the
//     leaf's block are known exactly when the voxel searched from is, and that one is not.
// (b) The active voxels of the block form a box. On every line the known voxels then form
//     an interval (the box, then the box grown along the axes already filled), and its
//     nearest voxel lies between the searched voxel and the leaf, whose writable voxels
//     are active: inside the leaf's block.
static_assert(2 * kPad < 8, "a leaf's block ends inside the neighbouring cells");
bool groupIsExact(const openvdb::FloatGrid::ConstAccessor& acc, const openvdb::Coord& origin,
                  PaddedBlock<openvdb::FloatGrid>& block)
{
    // (a), for whole cells: every leaf the block touches is all on or all off, or a tile.
    const openvdb::Coord lo = origin.offsetBy(-kPad),
                         hi = origin.offsetBy(7 + kPad, GroupGeometry::CY - 1 + kPad, GroupGeometry::CZ - 1 + kPad);
    bool uniform = true;
    for (int x = lo.x() & ~7; x <= hi.x() && uniform; x += 8)
        for (int y = lo.y() & ~7; y <= hi.y() && uniform; y += 8)
            for (int z = lo.z() & ~7; z <= hi.z() && uniform; z += 8)
                if (const auto* leaf = acc.probeConstLeaf(openvdb::Coord(x, y, z)))
                    uniform = leaf->getValueMask().isOn() || leaf->getValueMask().isOff();
    if (uniform) return true;
    // (b): the active voxels of the block fill their bounding box.
    block.gather(acc, origin);
    const openvdb::Coord n = block.dims();
    const std::uint8_t* on = block.active();
    int x0 = n.x(), x1 = -1, y0 = n.y(), y1 = -1, z0 = n.z(), z1 = -1;
    size_t count = 0;
    for (int x = 0; x < n.x(); ++x)
        for (int y = 0; y < n.y(); ++y)
            for (int z = 0; z < n.z(); ++z)
                if (on[block.index(x, y, z)]) {
                    x0 = std::min(x0, x), x1 = std::max(x1, x);
                    y0 = std::min(y0, y), y1 = std::max(y1, y);
                    z0 = std::min(z0, z), z1 = std::max(z1, z);
                    ++count;
                }
    return count == size_t(x1 - x0 + 1) * size_t(y1 - y0 + 1) * size_t(z1 - z0 + 1);
}

// What one step of a slab does: a group, or leaves one by one.
struct Member {
    std::uint32_t slot; // the leaf's index in its slab (and in the slab buffers)
    std::uint8_t cy, cz; // its place in the group
};
struct Item {
    openvdb::Coord origin; // of the group (of the leaf for a single leaf)
    bool group;            // one block for the group, else one per member
    std::uint32_t begin, end; // members
};
struct Slab {
    std::vector<size_t> leaves;
    std::vector<Member> members;
    std::vector<Item> items;
};

struct Workspaces {
    Workspace<LeafGeometry> leaf;
    std::unique_ptr<Workspace<GroupGeometry>> group; // made on first use
};

// Copies the writable voxels of the leaf at (cy, cz) in the core of geometry G from `next`
// to out (leaf offset order).
template <typename G>
void scatter(const std::vector<float>& next, int cy, int cz, const LeafMask& writable, float* out)
{
    const auto at = [&](int x, int y, int z) { return next.data() + (x * G::CY + cy * 8 + y) * G::CZ + cz * 8 + z; };
    if (writable.isOn()) {
        for (int x = 0; x < 8; ++x)
            for (int y = 0; y < 8; ++y) std::copy(at(x, y, 0), at(x, y, 8), out + (x * 8 + y) * 8);
        return;
    }
    for (auto it = writable.beginOn(); it; ++it) {
        const openvdb::Index i = it.pos();
        out[i] = *at(int(i >> 6), int((i >> 3) & 7), int(i & 7));
    }
}

template <typename GridT>
GeometricDiffusionResult<GridT> diffuse(const GridT& input, const GeometricDiffusionOptions& options,
                                        const openvdb::BoolGrid* mask, bool groups, size_t* groupBlocks)
{
    static_assert(std::is_same<typename GridT::ValueType, float>::value, "geometricDiffusion works on float grids");
    if (options.iterations < 1) throw Error("--iterations", "must be at least 1");
    if (!(options.dt > 0.0) || !(options.dt <= 1.0 / 6.0))
        throw Error("--dt", "must be in (0, 1/6] (the explicit stability bound in voxel units)");
    if (!(options.lambda > 0.0) || !std::isfinite(options.lambda)) throw Error("--lambda", "must be > 0");
    if (!(options.normalWeight >= 0.0 && options.normalWeight <= 1.0))
        throw Error("--normal-weight", "must be in [0, 1]");
    requireActiveVoxels(input);
    if (groupBlocks) *groupBlocks = 0;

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
    std::vector<Slab> slabs;
    {
        std::vector<std::pair<int, size_t>> byX;
        for (size_t i = 0; i < leaves.size(); ++i)
            if (!writable[i].isOff()) byX.emplace_back(leaves[i]->origin().x(), i);
        std::sort(byX.begin(), byX.end());
        for (size_t i = 0; i < byX.size(); ++i) {
            if (i == 0 || byX[i].first != byX[i - 1].first) slabs.emplace_back();
            slabs.back().leaves.push_back(byX[i].second);
        }
    }
    // The items of each slab: the leaves by group (in y, then z order), a group where it
    // has enough leaves, else its leaves one by one.
    std::vector<std::pair<size_t, size_t>> candidates; // (slab, item) of the groups
    for (size_t k = 0; k < slabs.size(); ++k) {
        Slab& slab = slabs[k];
        std::vector<std::tuple<int, int, std::uint32_t>> keyed; // group origin y, z; slot
        for (size_t j = 0; j < slab.leaves.size(); ++j) {
            const openvdb::Coord o = leaves[slab.leaves[j]]->origin();
            keyed.emplace_back(o.y() & ~(GroupGeometry::CY - 1), o.z() & ~(GroupGeometry::CZ - 1), std::uint32_t(j));
        }
        std::sort(keyed.begin(), keyed.end());
        for (size_t b = 0, e; b < keyed.size(); b = e) {
            const int gy = std::get<0>(keyed[b]), gz = std::get<1>(keyed[b]);
            for (e = b + 1; e < keyed.size() && std::get<0>(keyed[e]) == gy && std::get<1>(keyed[e]) == gz; ++e) {}
            const openvdb::Coord origin(leaves[slab.leaves[std::get<2>(keyed[b])]]->origin().x(), gy, gz);
            const bool group = groups && e - b >= size_t(kMinGroupLeaves);
            for (size_t m = b; m < e; ++m) {
                const openvdb::Coord o = leaves[slab.leaves[std::get<2>(keyed[m])]]->origin();
                slab.members.push_back({std::get<2>(keyed[m]), std::uint8_t((o.y() - gy) / 8), std::uint8_t((o.z() - gz) / 8)});
                if (!group) {
                    slab.items.push_back({o, false, std::uint32_t(slab.members.size() - 1), std::uint32_t(slab.members.size())});
                }
            }
            if (group) {
                candidates.emplace_back(k, slab.items.size());
                slab.items.push_back({origin, true, std::uint32_t(slab.members.size() - (e - b)), std::uint32_t(slab.members.size())});
            }
        }
    }
    // Groups whose block would fill in inactive voxels differently go leaf by leaf (the
    // active set does not change, so this holds for every iteration).
    tbb::parallel_for(tbb::blocked_range<size_t>(0, candidates.size()), [&](const tbb::blocked_range<size_t>& r) {
        auto acc = a->getConstAccessor();
        PaddedBlock<openvdb::FloatGrid> block(kPad, openvdb::Coord(1, GroupGeometry::leavesY, GroupGeometry::leavesZ));
        for (size_t c = r.begin(); c != r.end(); ++c) {
            Item& item = slabs[candidates[c].first].items[candidates[c].second];
            item.group = groupIsExact(acc, item.origin, block);
        }
    });
    if (groupBlocks)
        for (const auto& slab : slabs)
            for (const auto& item : slab.items) *groupBlocks += item.group;

    size_t widest = 0;
    for (const auto& slab : slabs) widest = std::max(widest, slab.leaves.size());
    std::vector<std::array<float, 512>> pending(widest), stepped(widest);

    const auto commit = [&](const Slab& slab, const std::vector<std::array<float, 512>>& values) {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, slab.leaves.size(), 16), [&](const tbb::blocked_range<size_t>& r) {
            for (size_t j = r.begin(); j != r.end(); ++j) {
                float* data = leaves[slab.leaves[j]]->buffer().data();
                const LeafMask& w = writable[slab.leaves[j]];
                if (w.isOn()) std::copy(values[j].begin(), values[j].end(), data);
                else
                    for (auto it = w.beginOn(); it; ++it) data[it.pos()] = values[j][it.pos()];
            }
        });
    };

    // Scratch per thread (contents never carry over between blocks, so results do not
    // depend on which thread ran which item).
    tbb::enumerable_thread_specific<Workspaces> workspaces;
    Progress progress("geometric diffusion", size_t(options.iterations));
    for (int it = 0; it < options.iterations; ++it) {
        for (size_t k = 0; k < slabs.size(); ++k) {
            const Slab& slab = slabs[k];
            tbb::parallel_for(tbb::blocked_range<size_t>(0, slab.items.size()), [&](const tbb::blocked_range<size_t>& r) {
                auto acc = a->getConstAccessor();
                Workspaces& w = workspaces.local();
                for (size_t i = r.begin(); i != r.end(); ++i) {
                    const Item& item = slab.items[i];
                    if (item.group) {
                        if (!w.group) w.group.reset(new Workspace<GroupGeometry>);
                        stepBlock(acc, item.origin, p, *w.group);
                    }
                    for (std::uint32_t m = item.begin; m != item.end; ++m) {
                        const Member& mb = slab.members[m];
                        const size_t leaf = slab.leaves[mb.slot];
                        if (item.group) {
                            scatter<GroupGeometry>(w.group->next, mb.cy, mb.cz, writable[leaf], stepped[mb.slot].data());
                        } else {
                            stepBlock(acc, leaves[leaf]->origin(), p, w.leaf);
                            scatter<LeafGeometry>(w.leaf.next, 0, 0, writable[leaf], stepped[mb.slot].data());
                        }
                    }
                }
            });
            if (k > 0) commit(slabs[k - 1], pending);
            std::swap(pending, stepped);
        }
        if (!slabs.empty()) commit(slabs.back(), pending);
        progress.advance();
    }
    return result;
}

} // namespace

template <typename GridT>
GeometricDiffusionResult<GridT> geometricDiffusion(const GridT& input, const GeometricDiffusionOptions& options,
                                                   const openvdb::BoolGrid* mask)
{
    return diffuse(input, options, mask, true, nullptr);
}

namespace geometric_diffusion_detail {
GeometricDiffusionResult<openvdb::FloatGrid> geometricDiffusion(const openvdb::FloatGrid& input,
                                                               const GeometricDiffusionOptions& options,
                                                               const openvdb::BoolGrid* mask, bool groups,
                                                               std::size_t* groupBlocks)
{
    return diffuse(input, options, mask, groups, groupBlocks);
}
} // namespace geometric_diffusion_detail

template GeometricDiffusionResult<openvdb::FloatGrid> geometricDiffusion<openvdb::FloatGrid>(
    const openvdb::FloatGrid&, const GeometricDiffusionOptions&, const openvdb::BoolGrid*);

} // namespace myomesh
