#pragma once
/// \file orient_mesh.h
/// Consistent, outward orientation of a triangle mesh's triangles (what `improve
/// --reorient` does before improving; docs/meshing.md "Orientation").
///
/// Each connected component is walked breadth-first over its manifold edges (edges of
/// exactly two triangles), from its lowest-numbered triangle: a neighbour that runs through
/// the shared edge in the same direction is flipped, so the component becomes consistently
/// oriented (two triangles run through each of its edges in opposite directions) unless it
/// is not orientable (a Moebius-like band: the walk meets a triangle already oriented the
/// other way). A closed component is then turned outward: its normals point out of the
/// solid it bounds, so its signed volume is positive, or negative when it lies inside an
/// odd number of the other closed components (the wall of a void). An open component
/// (boundary edges) has no inside: it keeps the orientation most of its triangles had.
/// Non-manifold edges (three or more triangles) are not walked through: the triangles
/// beyond them are oriented as components of their own.
#include "core/warnings.h"
#include "mesh/triangle_mesh.h"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <string>

namespace myomesh {

struct OrientReport {
    std::size_t triangles = 0;              ///< triangles in the mesh
    std::size_t flippedTriangles = 0;       ///< triangles whose winding was reversed
    std::size_t components = 0;             ///< components of the walk (connected through manifold edges)
    std::size_t flippedComponents = 0;      ///< closed components turned outward as a whole
    std::size_t voidComponents = 0;         ///< closed components inside an odd number of others (oriented as voids)
    std::size_t openComponents = 0;         ///< components with boundary edges: consistent, but no outside to point to
    std::size_t nonOrientableComponents = 0; ///< components whose walk met a conflict (some edges stay inconsistent)
    std::size_t nonManifoldEdges = 0;       ///< edges of three or more triangles (the walk stops there)
};

/// Makes every component of \p mesh consistently oriented and closed components outward,
/// in place (markers and vertices are kept; only the order of a triangle's corners
/// changes). The result does not depend on the number of threads.
/// \param mesh    the mesh (indices must be in range)
/// \param subject names the mesh in errors (the file)
/// \throws Error(subject, ...) for an index out of range
OrientReport orientMesh(TriangleMesh& mesh, const std::string& subject = "mesh");

/// {"triangles", "flipped_triangles", "components", "flipped_components", "void_components",
///  "open_components", "non_orientable_components", "nonmanifold_edges"}
nlohmann::json orientReportJson(const OrientReport& report);

/// What the orientation could not fix, one warning each about \p subject: non-orientable
/// components, open components (no outward direction) and non-manifold edges.
Warnings orientWarnings(const OrientReport& report, const std::string& subject);

} // namespace myomesh
