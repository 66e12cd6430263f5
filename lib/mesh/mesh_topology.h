#pragma once
/// \file mesh_topology.h
/// Clean-up of triangle meshes: edge-connected components, removing small components,
/// welding coincident vertices, dropping degenerate triangles and unused vertices.
#include "mesh/concurrent_disjoint_sets.h"
#include "mesh/triangle_mesh.h"

#include <cstddef>
#include <vector>

namespace myomesh {

/// The triangles at each vertex in compressed rows: vertex v's are triangles[start[v]] to
/// triangles[start[v + 1] - 1], ascending, each once (also one that repeats v).
struct VertexTriangles {
    std::vector<std::size_t> start; ///< one row per vertex (and per index used beyond them), plus the end
    std::vector<int> triangles;
};

VertexTriangles vertexTriangles(const TriangleMesh& mesh);

/// The component of each of \p sets's elements, numbered 0, 1, ... in the order of their
/// smallest elements once the unions are done; \p count receives the number of components.
std::vector<int> componentsOfSets(const ConcurrentDisjointSets& sets, int* count = nullptr);

/// Component id (0-based) of every triangle; triangles sharing an edge share a component; the
/// components are numbered in the order of their first triangles. \p count receives the
/// number of components. The same for any number of threads.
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
