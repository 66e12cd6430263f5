#pragma once
/// \file surface_departure.h
/// How far the vertices of one mesh lie from the surface of another: what a remeshing
/// (coarsening, smoothing) costs in shape, measured both ways between input and result.
#include "mesh/triangle_bvh.h"
#include "mesh/triangle_mesh.h"

#include <cstddef>
#include <vector>

namespace myomesh {

/// Distances in the units of the coordinates (nm).
struct SurfaceDeparture {
    std::size_t vertices = 0; ///< vertices measured
    double mean = 0;
    double p99 = 0; ///< 99th percentile: linear between the two nearest ranks (numpy's default)
    double max = 0; ///< the one-sided Hausdorff distance from the vertices (points inside
                    ///< the triangles of \p from may lie farther)
};

/// The distance from every vertex of \p from (its triangles are not used: a point set will
/// do) to the nearest point of any triangle of \p to, exact point-triangle distances found
/// with a TriangleBvh of \p to; parallel over the vertices, the same result for any number
/// of threads.
/// \param from the points measured (a mesh's vertices)
/// \param to the surface measured against
/// \throws Error("mesh", ...) when \p to has no triangles (and \p from has vertices),
///         indices out of range, or non-finite coordinates
SurfaceDeparture surfaceDeparture(const TriangleMesh& from, const TriangleMesh& to);

/// The same against the tree of a surface built already (beside other work, or once for
/// several meshes); the surface is not checked again.
SurfaceDeparture surfaceDeparture(const TriangleMesh& from, const TriangleBvh& to);

/// The same, with trees of one slab of \p to at a time (its triangles with a vertex within
/// \p reach of the slab, or spanning it), so that the memory follows a slab: the slabs lie
/// across \p axis, between the increasing \p cuts. A vertex of \p from whose nearest point
/// so found is farther than the slab's reach is measured again against the whole surface,
/// so the distances are exactly those of surfaceDeparture().
SurfaceDeparture surfaceDepartureInSlabs(const TriangleMesh& from, const TriangleMesh& to, int axis,
                                         const std::vector<double>& cuts, double reach);

/// How much of a surface's area lies in wrinkles finer than another surface follows: each
/// triangle i of \p from (area A_i, unit normal n_i) is compared with the triangle of \p to
/// nearest its centroid (unit normal m_i). Flattened onto \p to, it keeps A_i |n_i . m_i|.
struct WrinkleArea {
    double share = 0;       ///< 1 - sum A_i |n_i . m_i| / sum A_i: the share a flattening loses
    double meanTiltDeg = 0; ///< arccos(sum A_i |n_i . m_i| / sum A_i), degrees
};
/// WrinkleArea of \p from against the surface in the tree \p to; parallel over the triangles
/// with a fixed-order sum, the same result for any number of threads. Degenerate triangles
/// (no normal) count with their zero area.
/// \param from the surface whose wrinkles are measured (the input)
/// \param to the tree of the surface it is flattened onto (the result)
/// \throws Error("mesh", ...) when \p to has no triangles or \p from has indices out of
///         range or non-finite coordinates
WrinkleArea wrinkleArea(const TriangleMesh& from, const TriangleBvh& to);

} // namespace myomesh
