#pragma once
/// \file mesh_topology.h
/// Clean-up of triangle meshes: edge-connected components, removing small components,
/// welding coincident vertices, dropping degenerate triangles and unused vertices.
#include "mesh/triangle_mesh.h"

#include <cstddef>
#include <vector>

namespace myomesh {

/// Component id (0-based) of every triangle; triangles sharing an edge share a component.
/// \p count receives the number of components.
std::vector<int> triangleComponents(const TriangleMesh& mesh, int* count = nullptr);

/// Removes the components whose enclosed volume (absolute) is below \p minVolume; returns
/// how many were removed and adds their volume to \p removedVolume.
std::size_t removeSmallComponents(TriangleMesh& mesh, double minVolume, double* removedVolume = nullptr);

/// Merges vertices with bitwise-equal coordinates; returns how many were merged.
std::size_t weldIdenticalVertices(TriangleMesh& mesh);

/// Drops triangles that repeat a vertex; returns how many.
std::size_t removeDegenerateTriangles(TriangleMesh& mesh);

/// Drops vertices no triangle uses (indices renumbered in order).
void removeUnusedVertices(TriangleMesh& mesh);

/// Reverses every triangle's winding.
void flipOrientation(TriangleMesh& mesh);

} // namespace myomesh
