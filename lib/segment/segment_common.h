#pragma once
/// \file segment_common.h
/// Internal helpers of the segmentation stage (not part of the public interface): leaf
/// lists, a deterministic linear voxel key, the 6- and 26-neighbourhoods, number formatting.
#include "core/leaf_list.h"

#include <openvdb/openvdb.h>

#include <array>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace myomesh::segment_detail {

using myomesh::constLeaves;
using myomesh::mutableLeaves;

/// Linear index of a voxel in a box (x fastest, then y, then z): a total order that is the
/// same whatever the tree layout. The box is padded by 2 voxels on every side, so the
/// neighbours of the voxels in the box get distinct keys too.
struct LinearKey {
    openvdb::Coord origin;
    std::uint64_t nx = 1, ny = 1;
    explicit LinearKey(const openvdb::CoordBBox& box)
    {
        const openvdb::Coord pad(2);
        origin = box.min() - pad;
        const openvdb::Coord extent = box.max() - box.min() + openvdb::Coord(1) + pad + pad;
        nx = std::uint64_t(extent.x());
        ny = std::uint64_t(extent.y());
    }
    std::uint64_t operator()(const openvdb::Coord& c) const
    {
        const std::uint64_t i = std::uint64_t(c.x() - origin.x()), j = std::uint64_t(c.y() - origin.y()),
                            k = std::uint64_t(c.z() - origin.z());
        return (k * ny + j) * nx + i;
    }
    openvdb::Coord coord(std::uint64_t key) const
    {
        const std::uint64_t i = key % nx, rest = key / nx, j = rest % ny, k = rest / ny;
        return origin + openvdb::Coord(int(i), int(j), int(k));
    }
};

/// The gradient of gradientAt from a voxel's value \p v and its neighbours: \p probe(axis,
/// step, value) says whether the neighbour one \p step (-1 or +1) along \p axis is active
/// and, if so, gives its value. One expression for both callers, so they agree to the bit.
template <typename ValueT, typename ProbeT>
openvdb::Vec3d gradientFromNeighbours(ValueT v, ProbeT&& probe, const openvdb::Vec3d& h, double hmin, double scale)
{
    openvdb::Vec3d g(0.0);
    for (int a = 0; a < 3; ++a) {
        ValueT vm{}, vp{};
        const bool hm = probe(a, -1, vm), hp = probe(a, 1, vp);
        double d = 0.0;
        if (hm && hp) d = (double(vp) - double(vm)) / 2.0;
        else if (hp) d = double(vp) - double(v);
        else if (hm) d = double(v) - double(vm);
        g[a] = d * scale * hmin / h[a];
    }
    return g;
}

/// Gradient at an active voxel of the image behind \p acc, per nm times \p hmin (so per
/// voxel for isotropic voxels): central differences, one-sided next to an inactive voxel,
/// 0 along an axis whose two neighbours are inactive. Values are multiplied by \p scale.
template <typename AccessorT>
openvdb::Vec3d gradientAt(const AccessorT& acc, const openvdb::Coord& c, const openvdb::Vec3d& h, double hmin,
                          double scale = 1.0)
{
    using ValueT = typename AccessorT::ValueType;
    auto probe = [&](int axis, int step, ValueT& value) {
        openvdb::Coord n = c;
        n[axis] += step;
        return acc.probeValue(n, value);
    };
    return gradientFromNeighbours(acc.getValue(c), probe, h, hmin, scale);
}

inline const std::array<openvdb::Coord, 6>& faceNeighbours()
{
    static const std::array<openvdb::Coord, 6> n = {openvdb::Coord(-1, 0, 0), openvdb::Coord(1, 0, 0),
                                                    openvdb::Coord(0, -1, 0), openvdb::Coord(0, 1, 0),
                                                    openvdb::Coord(0, 0, -1), openvdb::Coord(0, 0, 1)};
    return n;
}

inline const std::array<openvdb::Coord, 26>& allNeighbours()
{
    static const std::array<openvdb::Coord, 26> n = [] {
        std::array<openvdb::Coord, 26> a;
        int m = 0;
        for (int k = -1; k <= 1; ++k)
            for (int j = -1; j <= 1; ++j)
                for (int i = -1; i <= 1; ++i)
                    if (i || j || k) a[m++] = openvdb::Coord(i, j, k);
        return a;
    }();
    return n;
}

/// A number as %g with enough digits for a message.
inline std::string formatNumber(double v)
{
    char buffer[64];
    std::snprintf(buffer, sizeof buffer, "%.6g", v);
    return buffer;
}

inline std::string formatPoint(const openvdb::Vec3d& p)
{
    return "(" + formatNumber(p.x()) + ", " + formatNumber(p.y()) + ", " + formatNumber(p.z()) + ")";
}

} // namespace myomesh::segment_detail
