#pragma once
/// \file write_support.h
/// Internal helpers of the volume writers (TIFF, raw): the value range of a grid over its
/// index box, the check that it fits the requested sample type, number formatting.
#include "core/error.h"
#include "io/sample_type.h"

#include <openvdb/openvdb.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

namespace myomesh::io_detail {

/// A number as text with up to \p digits significant digits.
inline std::string formatNumber(double v, int digits = 10)
{
    char buffer[64];
    std::snprintf(buffer, sizeof buffer, "%.*g", digits, v);
    return buffer;
}

/// The value of an active voxel, the background for an inactive one.
template <typename AccessorT, typename ValueT>
inline ValueT valueOrBackground(AccessorT& access, const openvdb::Coord& ijk, ValueT background)
{
    ValueT v;
    return access.probeValue(ijk, v) ? v : background;
}

struct ValueRange {
    double min = std::numeric_limits<double>::infinity();
    double max = -std::numeric_limits<double>::infinity();
    bool nonFinite = false;
    void add(double v)
    {
        if (!std::isfinite(v)) {
            nonFinite = true;
            return;
        }
        min = std::min(min, v);
        max = std::max(max, v);
    }
    void join(const ValueRange& o)
    {
        min = std::min(min, o.min);
        max = std::max(max, o.max);
        nonFinite = nonFinite || o.nonFinite;
    }
};

template <typename GridT>
ValueRange scanValues(const GridT& grid, const openvdb::CoordBBox& box)
{
    return tbb::parallel_reduce(
        tbb::blocked_range<int>(box.min().z(), box.max().z() + 1), ValueRange(),
        [&](const tbb::blocked_range<int>& r, ValueRange range) {
            auto access = grid.getConstAccessor();
            const auto background = grid.background();
            for (int z = r.begin(); z != r.end(); ++z)
                for (int y = box.min().y(); y <= box.max().y(); ++y)
                    for (int x = box.min().x(); x <= box.max().x(); ++x)
                        range.add(double(valueOrBackground(access, openvdb::Coord(x, y, z), background)));
            return range;
        },
        [](ValueRange a, const ValueRange& b) {
            a.join(b);
            return a;
        });
}

inline void checkFits(const std::string& path, SampleType type, const ValueRange& range)
{
    if (isFloatSample(type)) {
        if (type == SampleType::Float16 && range.min <= range.max && (range.min < -65504.0 || range.max > 65504.0))
            throw Error(path, "values from " + formatNumber(range.min, 7) + " to " + formatNumber(range.max, 7) +
                                  " do not fit float16 (-65504 to 65504); choose a wider sample type");
        return;
    }
    double lo = 0, hi = 0;
    switch (type) {
    case SampleType::Int8: lo = -128; hi = 127; break;
    case SampleType::UInt8: lo = 0; hi = 255; break;
    case SampleType::Int16: lo = -32768; hi = 32767; break;
    case SampleType::UInt16: lo = 0; hi = 65535; break;
    case SampleType::Int32: lo = -2147483648.0; hi = 2147483647.0; break;
    case SampleType::UInt32: lo = 0; hi = 4294967295.0; break;
    default: break;
    }
    if (range.nonFinite)
        throw Error(path, "the volume has NaN or Inf values, which cannot be written as " + sampleTypeName(type));
    if (range.min > range.max) return;
    if (std::round(range.min) < lo || std::round(range.max) > hi)
        throw Error(path, "values from " + formatNumber(range.min, 7) + " to " + formatNumber(range.max, 7) +
                              " do not fit " + sampleTypeName(type) + " (" + formatNumber(lo) + " to " +
                              formatNumber(hi) + "); choose a wider sample type");
}

} // namespace myomesh::io_detail
