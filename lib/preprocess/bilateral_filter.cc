#include "preprocess/bilateral_filter.h"

#include "core/error.h"
#include "preprocess/estimate_noise.h"
#include "preprocess/preprocess_common.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
#include <immintrin.h>
#define MYOMESH_BILATERAL_AVX2 1
#endif

namespace myomesh {

using namespace preprocess_detail;

namespace {

// The Gaussian range kernel exp(-t/2), t = d^2/sigma_r^2, is 0 beyond this (exp(-16) = 1e-7).
constexpr float kCutoff = 32.0f;

struct Tap {
    std::ptrdiff_t delta; // offset in the padded block
    float weight;         // spatial weight
};

// exp(-t/2) for t in [0, kCutoff], 0 beyond: 2^v with v = -t/(2 ln 2), split into the
// nearest integer k (built into the exponent bits) and f in [-1/2, 1/2] (a degree-5
// polynomial; relative error < 3e-6). Pure arithmetic, so it runs on SIMD lanes where a
// table lookup would need a gather.
constexpr float kHalfLog2e = 0.72134752044448170368f;
constexpr float kP1 = 0.693147180559945f, kP2 = 0.240226506959101f, kP3 = 0.0555041086648216f,
                kP4 = 0.00961812910762848f, kP5 = 0.00133335581464284f;

inline float gaussRange(float t)
{
    const float v = std::max(-t * kHalfLog2e, -24.0f);
    const float k = std::nearbyint(v);
    const float f = v - k;
    const float p = 1.0f + f * (kP1 + f * (kP2 + f * (kP3 + f * (kP4 + f * kP5))));
    return t <= kCutoff ? std::ldexp(p, int(k)) : 0.0f;
}

#if defined(__SSE2__)
inline __m128 gaussRange(__m128 t)
{
    const __m128 v = _mm_max_ps(_mm_mul_ps(t, _mm_set1_ps(-kHalfLog2e)), _mm_set1_ps(-24.0f));
    const __m128i ki = _mm_cvtps_epi32(v); // round to nearest (the default MXCSR mode)
    const __m128 f = _mm_sub_ps(v, _mm_cvtepi32_ps(ki));
    __m128 p = _mm_add_ps(_mm_set1_ps(kP4), _mm_mul_ps(f, _mm_set1_ps(kP5)));
    p = _mm_add_ps(_mm_set1_ps(kP3), _mm_mul_ps(f, p));
    p = _mm_add_ps(_mm_set1_ps(kP2), _mm_mul_ps(f, p));
    p = _mm_add_ps(_mm_set1_ps(kP1), _mm_mul_ps(f, p));
    p = _mm_add_ps(_mm_set1_ps(1.0f), _mm_mul_ps(f, p));
    const __m128 scale = _mm_castsi128_ps(_mm_slli_epi32(_mm_add_epi32(ki, _mm_set1_epi32(127)), 23));
    return _mm_and_ps(_mm_mul_ps(p, scale), _mm_cmple_ps(t, _mm_set1_ps(kCutoff)));
}
#endif

struct Scratch {
    explicit Scratch(int radius) : block(radius), activeF(size_t(block.n()) * block.n() * block.n()) {}
    PaddedBlock<openvdb::FloatGrid> block;
    std::vector<float> activeF;
};

// One z row of 8 voxels: sum over the taps of w (v_q - v_p) and of w, w = spatial weight
// x range kernel x (q active). The centre is not a tap: it adds 0 and 1.
template <RangeKernel K>
void filterRow(const float* centre, const float* active, const std::vector<Tap>& taps, float scale, float* num,
               float* den)
{
#if defined(__SSE2__)
    const __m128 c0 = _mm_loadu_ps(centre), c1 = _mm_loadu_ps(centre + 4), s = _mm_set1_ps(scale);
    __m128 n0 = _mm_setzero_ps(), n1 = _mm_setzero_ps(), d0 = _mm_set1_ps(1.0f), d1 = d0;
    for (const Tap& tap : taps) {
        const __m128 ws = _mm_set1_ps(tap.weight);
        const __m128 e0 = _mm_sub_ps(_mm_loadu_ps(centre + tap.delta), c0);
        const __m128 e1 = _mm_sub_ps(_mm_loadu_ps(centre + tap.delta + 4), c1);
        const __m128 t0 = _mm_mul_ps(_mm_mul_ps(e0, e0), s), t1 = _mm_mul_ps(_mm_mul_ps(e1, e1), s);
        __m128 w0, w1;
        if constexpr (K == RangeKernel::Gaussian) {
            w0 = gaussRange(t0);
            w1 = gaussRange(t1);
        } else {
            const __m128 one = _mm_set1_ps(1.0f);
            w0 = _mm_div_ps(one, _mm_add_ps(one, t0));
            w1 = _mm_div_ps(one, _mm_add_ps(one, t1));
        }
        w0 = _mm_mul_ps(w0, ws);
        w1 = _mm_mul_ps(w1, ws);
        if (active) {
            w0 = _mm_mul_ps(w0, _mm_loadu_ps(active + tap.delta));
            w1 = _mm_mul_ps(w1, _mm_loadu_ps(active + tap.delta + 4));
        }
        n0 = _mm_add_ps(n0, _mm_mul_ps(w0, e0));
        n1 = _mm_add_ps(n1, _mm_mul_ps(w1, e1));
        d0 = _mm_add_ps(d0, w0);
        d1 = _mm_add_ps(d1, w1);
    }
    _mm_storeu_ps(num, n0);
    _mm_storeu_ps(num + 4, n1);
    _mm_storeu_ps(den, d0);
    _mm_storeu_ps(den + 4, d1);
#else
    for (int z = 0; z < 8; ++z) {
        num[z] = 0.0f;
        den[z] = 1.0f;
    }
    for (const Tap& tap : taps)
        for (int z = 0; z < 8; ++z) {
            const float e = centre[z + tap.delta] - centre[z];
            const float t = e * e * scale;
            float w = (K == RangeKernel::Gaussian ? gaussRange(t) : 1.0f / (1.0f + t)) * tap.weight;
            if (active) w *= active[z + tap.delta];
            num[z] += w * e;
            den[z] += w;
        }
#endif
}

#if defined(MYOMESH_BILATERAL_AVX2)
// The same row on one 8-lane AVX2 register, where the CPU has it (checked at run time). The
// operations and their order are those of the SSE2 path (no fused multiply-add), so both
// give the same bits.
__attribute__((target("avx2"))) inline __m256 gaussRange8(__m256 t)
{
    const __m256 v = _mm256_max_ps(_mm256_mul_ps(t, _mm256_set1_ps(-kHalfLog2e)), _mm256_set1_ps(-24.0f));
    const __m256i ki = _mm256_cvtps_epi32(v);
    const __m256 f = _mm256_sub_ps(v, _mm256_cvtepi32_ps(ki));
    __m256 p = _mm256_add_ps(_mm256_set1_ps(kP4), _mm256_mul_ps(f, _mm256_set1_ps(kP5)));
    p = _mm256_add_ps(_mm256_set1_ps(kP3), _mm256_mul_ps(f, p));
    p = _mm256_add_ps(_mm256_set1_ps(kP2), _mm256_mul_ps(f, p));
    p = _mm256_add_ps(_mm256_set1_ps(kP1), _mm256_mul_ps(f, p));
    p = _mm256_add_ps(_mm256_set1_ps(1.0f), _mm256_mul_ps(f, p));
    const __m256 scale = _mm256_castsi256_ps(_mm256_slli_epi32(_mm256_add_epi32(ki, _mm256_set1_epi32(127)), 23));
    return _mm256_and_ps(_mm256_mul_ps(p, scale), _mm256_cmp_ps(t, _mm256_set1_ps(kCutoff), _CMP_LE_OQ));
}

template <RangeKernel K>
__attribute__((target("avx2"))) void filterRowAvx2(const float* centre, const float* active, const std::vector<Tap>& taps,
                                                   float scale, float* num, float* den)
{
    const __m256 c = _mm256_loadu_ps(centre), s = _mm256_set1_ps(scale), one = _mm256_set1_ps(1.0f);
    __m256 n = _mm256_setzero_ps(), d = one;
    for (const Tap& tap : taps) {
        const __m256 e = _mm256_sub_ps(_mm256_loadu_ps(centre + tap.delta), c);
        const __m256 t = _mm256_mul_ps(_mm256_mul_ps(e, e), s);
        __m256 w;
        if constexpr (K == RangeKernel::Gaussian) w = gaussRange8(t);
        else w = _mm256_div_ps(one, _mm256_add_ps(one, t));
        w = _mm256_mul_ps(w, _mm256_set1_ps(tap.weight));
        if (active) w = _mm256_mul_ps(w, _mm256_loadu_ps(active + tap.delta));
        n = _mm256_add_ps(n, _mm256_mul_ps(w, e));
        d = _mm256_add_ps(d, w);
    }
    _mm256_storeu_ps(num, n);
    _mm256_storeu_ps(den, d);
}

bool haveAvx2()
{
    static const bool have = __builtin_cpu_supports("avx2");
    return have;
}
#endif

template <typename GridT, RangeKernel K>
void filterLeaves(const GridT& input, GridT& output, const std::vector<Tap>& taps, int radius, double sigmaRange,
                  const openvdb::BoolGrid* mask)
{
    static_assert(std::is_same<typename GridT::ValueType, float>::value, "bilateralFilter works on float grids");
    using LeafT = typename GridT::TreeType::LeafNodeType;
    const auto leaves = mutableLeaves(output.tree());
    const float scale = float(1.0 / (sigmaRange * sigmaRange)); // t = d^2 / sigma_r^2
    tbb::enumerable_thread_specific<Scratch> scratch(radius);
    auto row = &filterRow<K>;
#if defined(MYOMESH_BILATERAL_AVX2) && defined(__SSE2__)
    if (haveAvx2()) row = &filterRowAvx2<K>;
#endif

    tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size(), 4), [&](const tbb::blocked_range<size_t>& r) {
        auto acc = input.getConstAccessor();
        std::unique_ptr<openvdb::BoolGrid::ConstAccessor> maskAcc;
        if (mask) maskAcc.reset(new openvdb::BoolGrid::ConstAccessor(mask->getConstAccessor()));
        Scratch& s = scratch.local();
        PaddedBlock<openvdb::FloatGrid>& block = s.block;
        alignas(16) float num[8], den[8];
        for (size_t li = r.begin(); li != r.end(); ++li) {
            LeafT& leaf = *leaves[li];
            const LeafMask writable = writableVoxels(maskAcc.get(), leaf.origin()) & leaf.getValueMask();
            if (writable.isOff()) continue;
            block.gather(acc, leaf.origin());
            const float* v = block.values();
            const bool allOn = block.allActive();
            if (!allOn)
                for (size_t i = 0; i < s.activeF.size(); ++i) s.activeF[i] = float(block.active()[i]);
            float* out = leaf.buffer().data();
            for (int x = 0; x < 8; ++x)
                for (int y = 0; y < 8; ++y) {
                    const unsigned rowBits = (writable.getWord<std::uint64_t>(x) >> (8 * y)) & 0xffu;
                    if (!rowBits) continue;
                    const size_t c = block.index(x + radius, y + radius, radius);
                    row(v + c, allOn ? nullptr : s.activeF.data() + c, taps, scale, num, den);
                    for (int z = 0; z < 8; ++z)
                        // Centre plus the weighted mean difference: exact for a constant window.
                        if (rowBits & (1u << z)) out[x * 64 + y * 8 + z] = v[c + z] + num[z] / den[z];
                }
        }
    });
}

} // namespace

template <typename GridT>
BilateralResult<GridT> bilateralFilter(const GridT& input, const BilateralOptions& options, const openvdb::BoolGrid* mask)
{
    if (!(options.sigmaSpace > 0.0) || !std::isfinite(options.sigmaSpace))
        throw Error("--sigma-space", "must be > 0");
    if (options.radius < 1) throw Error("--radius", "must be at least 1");
    if (options.radius > 16) throw Error("--radius", "must be at most 16");
    if (std::isnan(options.sigmaRange) || std::isinf(options.sigmaRange))
        throw Error("--sigma-range", "must be a finite number (<= 0 for automatic)");
    if (!(options.rangeFactor > 0.0) || !std::isfinite(options.rangeFactor))
        throw Error("--range-factor", "must be > 0");
    requireActiveVoxels(input);

    BilateralResult<GridT> result;
    result.sigmaSpace = options.sigmaSpace;
    result.radius = options.radius;
    result.rangeKernel = options.rangeKernel;
    result.sigmaRangeAutomatic = options.sigmaRange <= 0.0;
    const openvdb::Vec3d voxel = input.transform().voxelSize();
    const double minVoxel = std::min({voxel.x(), voxel.y(), voxel.z()});
    result.axisScale = minVoxel > 0.0 ? voxel / minVoxel : openvdb::Vec3d(1.0);

    result.grid = makeOutputGrid(input);
    const ValueRange range = activeValueRange(result.grid->tree());
    if (result.sigmaRangeAutomatic) {
        // A constant volume has no noise; skip the estimate (it would need a 3^3 block).
        result.noiseSigma = range.constant() ? 0.0 : estimateNoise(*result.grid, mask).sigma;
        result.sigmaRange = options.rangeFactor * result.noiseSigma;
    } else {
        result.sigmaRange = options.sigmaRange;
    }
    if (range.constant() || !(result.sigmaRange > 0.0)) return result; // documented no-ops

    // The spatial kernel, once: the taps of the (2r+1)^3 window but the centre (which
    // always weighs 1), with offsets into the padded block.
    const int r = options.radius;
    const int n = 8 + 2 * r;
    const double s2 = 2.0 * options.sigmaSpace * options.sigmaSpace;
    std::vector<Tap> taps;
    for (int dx = -r; dx <= r; ++dx)
        for (int dy = -r; dy <= r; ++dy)
            for (int dz = -r; dz <= r; ++dz) {
                if (dx == 0 && dy == 0 && dz == 0) continue;
                const double ax = dx * result.axisScale.x(), ay = dy * result.axisScale.y(), az = dz * result.axisScale.z();
                const float w = float(std::exp(-(ax * ax + ay * ay + az * az) / s2));
                if (w < 1e-7f) continue; // contributes nothing at float precision
                taps.push_back({(std::ptrdiff_t(dx) * n + dy) * n + dz, w});
            }

    if (options.rangeKernel == RangeKernel::Gaussian)
        filterLeaves<GridT, RangeKernel::Gaussian>(input, *result.grid, taps, r, result.sigmaRange, mask);
    else
        filterLeaves<GridT, RangeKernel::Lorentzian>(input, *result.grid, taps, r, result.sigmaRange, mask);
    return result;
}

template BilateralResult<openvdb::FloatGrid> bilateralFilter<openvdb::FloatGrid>(
    const openvdb::FloatGrid&, const BilateralOptions&, const openvdb::BoolGrid*);

} // namespace myomesh
