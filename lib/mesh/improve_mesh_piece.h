#pragma once
/// \file improve_mesh_piece.h
/// The parts of improveMesh that improve a large surface in slabs (improve_mesh_in_slabs.cc):
/// the improvement of one open piece of a surface with its rim frozen, and the slab driver.
#include "mesh/improve_mesh.h"
#include "mesh/triangle_mesh.h"

#include <utility>
#include <vector>

namespace myomesh {

/// One piece of a surface: its triangles, which need not close (the piece was cut out of a
/// closed surface), and which of its vertices stay where they are.
struct ImproveMeshPiece {
    TriangleMesh mesh;        ///< in: the piece; out: the piece improved
    std::vector<char> frozen; ///< per input vertex: never moved or removed (every rim vertex must be)
    /// nm^3: the piece's cone volume about the origin is restored to within this (with its
    /// rim fixed, the change of that volume is the change of the whole surface's volume).
    double volumeSlack = 0;
    std::vector<int> origin; ///< out: per output vertex, the input vertex it is, or -1 (a new one)
    /// out: the input's self-intersecting triangle pairs (input indices), when the guard ran.
    std::vector<std::pair<int, int>> inputIntersections;
};

/// improveMesh's iterations on \p piece: the frozen vertices are never moved, removed or
/// smoothed, no edge between two of them is split, and nothing collapses onto the rim; the
/// stopping test and the guard see the piece only. Needs ImproveOptions::coarsenEdgeLength
/// when coarsening (the whole surface's, not the piece's); measures no departure.
ImproveReport improveMeshPiece(ImproveMeshPiece& piece, const ImproveOptions& options);

/// improveMesh in \p slabs slabs (see ImproveOptions::slabs) of \p mesh, which improveMesh
/// has validated.
ImproveReport improveMeshInSlabs(TriangleMesh& mesh, const ImproveOptions& options, int slabs);

} // namespace myomesh
