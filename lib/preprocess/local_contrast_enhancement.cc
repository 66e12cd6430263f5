#include "preprocess/local_contrast_enhancement.h"

#include "core/error.h"
#include "preprocess/preprocess_common.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <tuple>
#include <vector>

namespace myomesh {

using namespace preprocess_detail;

double localContrastTransfer(double I, double A, double M, double X)
{
    const double W = X - M;
    if (!(W > 0.0)) return I; // flat window: nothing to stretch
    const double sqrt2 = std::sqrt(2.0);
    const double Wp = std::sqrt(W * (510.0 - W));
    const double x = Wp * (I - M) / W;
    const double mu = Wp * (A - M) / W;
    const double alpha = (mu - x) / (128.0 * sqrt2 * Wp);
    // alpha s^2 - B s + C = 0 with s = x + y; the root that stays finite as alpha -> 0
    // (and gives y = x there) without the cancellation of the textbook formula. The
    // discriminant is (2 alpha W' - sqrt2)^2 + 8 sqrt2 alpha (W' - x) >= 0 for x <= W'.
    const double B = 2.0 * alpha * Wp + sqrt2;
    const double C = 2.0 * sqrt2 * x;
    const double disc = std::max(0.0, B * B - 4.0 * alpha * C);
    const double den = B + std::sqrt(disc);
    const double s = den > 0.0 ? 2.0 * C / den : 0.0; // den = 0 only with x = 0: s = 0
    const double y = std::clamp(s - x, 0.0, Wp);
    return std::clamp(M + y, 0.0, 255.0);
}

namespace {

// One row of leaves along an axis: leaves with the same two other origin coordinates,
// sorted along the axis.
struct Row {
    std::vector<std::pair<int, size_t>> leaves; // (origin along the axis, leaf index)
};

std::vector<Row> rowsAlong(int axis, const std::vector<openvdb::Coord>& origins)
{
    const int u = (axis + 1) % 3, v = (axis + 2) % 3;
    std::vector<std::tuple<int, int, int, size_t>> keys;
    keys.reserve(origins.size());
    for (size_t i = 0; i < origins.size(); ++i)
        keys.emplace_back(origins[i][u], origins[i][v], origins[i][axis], i);
    std::sort(keys.begin(), keys.end());
    std::vector<Row> rows;
    for (size_t i = 0; i < keys.size(); ++i) {
        if (i == 0 || std::get<0>(keys[i]) != std::get<0>(keys[i - 1]) || std::get<1>(keys[i]) != std::get<1>(keys[i - 1]))
            rows.emplace_back();
        rows.back().leaves.emplace_back(std::get<2>(keys[i]), std::get<3>(keys[i]));
    }
    return rows;
}

// The three running statistics of a line: average A, minimum and maximum envelopes M and X,
// on the [0, 255] scale as 16-bit fixed point (1/256 steps, well below the 8-bit steps the
// transfer works in). A and M live in the output leaf's own buffer (512 floats = 1024
// 16-bit slots), X in a side array: the statistics cost half a grid instead of two grids.
using AliasU16 = std::uint16_t __attribute__((may_alias));

inline std::uint16_t toFixed(float v) { return std::uint16_t(std::clamp(v, 0.0f, 255.0f) * 256.0f + 0.5f); }
inline float fromFixed(std::uint16_t q) { return float(q) * (1.0f / 256.0f); }
inline AliasU16* slotsOf(float* leafBuffer) { return reinterpret_cast<AliasU16*>(leafBuffer); }

struct Stats {
    std::vector<float*> am;                             // per leaf buffer: A in slots 0-511, M in 512-1023
    std::vector<std::array<std::uint16_t, 512>>& hi;    // per leaf: X
    std::vector<const LeafMask*> on;
};

void sweepAxis(int axis, const std::vector<Row>& rows, Stats& st, float r)
{
    // Offsets within a leaf: x stride 64, y stride 8, z stride 1.
    static const int stride[3] = {64, 8, 1};
    const int sa = stride[axis], su = stride[(axis + 1) % 3], sv = stride[(axis + 2) % 3];
    const float q = 1.0f - r;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, rows.size()), [&](const tbb::blocked_range<size_t>& range) {
        for (size_t ri = range.begin(); ri != range.end(); ++ri) {
            const auto& leaves = rows[ri].leaves;
            for (int a = 0; a < 8; ++a)
                for (int b = 0; b < 8; ++b) {
                    const int base = a * su + b * sv;
                    for (int dir = 0; dir < 2; ++dir) {
                        bool have = false; // is there a previous active voxel adjacent on the line?
                        float pa = 0.0f, pl = 0.0f, ph = 0.0f;
                        int lastOrigin = 0;
                        const size_t nl = leaves.size();
                        for (size_t k = 0; k < nl; ++k) {
                            const auto& [origin, li] = leaves[dir == 0 ? k : nl - 1 - k];
                            if (have && origin != lastOrigin + (dir == 0 ? 8 : -8)) have = false; // a gap
                            lastOrigin = origin;
                            AliasU16* A = slotsOf(st.am[li]);
                            AliasU16* M = A + 512;
                            std::uint16_t* X = st.hi[li].data();
                            const LeafMask& on = *st.on[li];
                            for (int t = 0; t < 8; ++t) {
                                const int o = base + (dir == 0 ? t : 7 - t) * sa;
                                if (!on.isOn(openvdb::Index(o))) {
                                    have = false;
                                    continue;
                                }
                                if (have) {
                                    A[o] = toFixed(q * fromFixed(A[o]) + r * pa);
                                    // The envelopes follow the recursion only where it
                                    // lowers the minimum (raises the maximum).
                                    const std::uint16_t m = toFixed(q * fromFixed(M[o]) + r * pl);
                                    if (m < M[o]) M[o] = m;
                                    const std::uint16_t x = toFixed(q * fromFixed(X[o]) + r * ph);
                                    if (x > X[o]) X[o] = x;
                                }
                                pa = fromFixed(A[o]);
                                pl = fromFixed(M[o]);
                                ph = fromFixed(X[o]);
                                have = true;
                            }
                        }
                    }
                }
        }
    });
}

} // namespace

template <typename GridT>
LocalContrastResult<GridT> localContrastEnhancement(const GridT& input, const LocalContrastOptions& options,
                                                    const openvdb::BoolGrid* mask)
{
    using ValueT = typename GridT::ValueType;
    if (!(options.rate >= 0.0 && options.rate <= 1.0)) throw Error("--rate", "must be in [0, 1]");
    requireActiveVoxels(input);

    LocalContrastResult<GridT> result;
    result.rate = options.rate;
    result.grid = makeOutputGrid(input);
    const ValueRange range = activeValueRange(result.grid->tree());
    result.inputMin = range.min;
    result.inputMax = range.max;
    if (range.constant()) return result; // documented no-op

    const double lo = range.min, scale = 255.0 / (range.max - range.min);
    const auto leaves = mutableLeaves(result.grid->tree());
    std::vector<openvdb::Coord> origins(leaves.size());
    std::vector<std::array<std::uint16_t, 512>> maxEnv(leaves.size());
    std::vector<float*> am(leaves.size());
    std::vector<const LeafMask*> on(leaves.size());
    static_assert(std::is_same<ValueT, float>::value, "localContrastEnhancement works on float grids");

    // Rescale to [0, 255]: A, M and X all start as the voxel's value. The output buffer
    // holds the input's values, so each is read before its slots are overwritten.
    tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size()), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i != r.end(); ++i) {
            auto* leaf = leaves[i];
            origins[i] = leaf->origin();
            on[i] = &leaf->getValueMask();
            ValueT* data = leaf->buffer().data();
            std::array<std::uint16_t, 512> scaled;
            for (int o = 0; o < 512; ++o) scaled[o] = toFixed(float((double(data[o]) - lo) * scale));
            am[i] = data;
            AliasU16* slots = slotsOf(data);
            for (int o = 0; o < 512; ++o) {
                slots[o] = scaled[o];
                slots[512 + o] = scaled[o];
                maxEnv[i][o] = scaled[o];
            }
        }
    });

    Stats st{am, maxEnv, on};
    const float r = float(options.rate);
    for (int axis = 0; axis < 3; ++axis) sweepAxis(axis, rowsAlong(axis, origins), st, r);

    // The transfer per voxel, from the original intensity (read from the input).
    tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size()), [&](const tbb::blocked_range<size_t>& rr) {
        auto acc = input.getConstAccessor();
        std::unique_ptr<openvdb::BoolGrid::ConstAccessor> maskAcc;
        if (mask) maskAcc.reset(new openvdb::BoolGrid::ConstAccessor(mask->getConstAccessor()));
        std::array<std::uint16_t, 1024> stats;
        for (size_t i = rr.begin(); i != rr.end(); ++i) {
            auto* leaf = leaves[i];
            const LeafMask writable = writableVoxels(maskAcc.get(), leaf->origin());
            const auto* inLeaf = acc.probeConstLeaf(leaf->origin());
            const AliasU16* slots = slotsOf(am[i]);
            std::copy(slots, slots + 1024, stats.begin()); // the floats written below overlap them
            ValueT* data = leaf->buffer().data();
            for (int o = 0; o < 512; ++o) {
                const double orig = inLeaf ? double(inLeaf->getValue(openvdb::Index(o)))
                                           : double(acc.getValue(leaf->offsetToGlobalCoord(openvdb::Index(o))));
                if (!leaf->isValueOn(openvdb::Index(o)) || !writable.isOn(openvdb::Index(o))) {
                    data[o] = ValueT(orig);
                    continue;
                }
                const double I = (orig - lo) * scale;
                const double y = localContrastTransfer(I, fromFixed(stats[o]), fromFixed(stats[512 + o]), fromFixed(maxEnv[i][o]));
                data[o] = ValueT(lo + y / scale);
            }
        }
    });
    return result;
}

template LocalContrastResult<openvdb::FloatGrid> localContrastEnhancement<openvdb::FloatGrid>(
    const openvdb::FloatGrid&, const LocalContrastOptions&, const openvdb::BoolGrid*);

} // namespace myomesh
