#pragma once
/// \file tet_mesh_warnings.h
/// Plausibility of a tetrahedral mesh against what was asked of it: the lower bound on
/// dihedral angles (TetGen's is not guaranteed next to the input surfaces, and the sliver
/// smoothing may not reach it).
#include "core/warnings.h"
#include "tetmesh/tet_mesh.h"

#include <string>

namespace myomesh {

/// A warning about \p subject (the output file) when the final mesh of \p report has
/// tetrahedra below its bound (TetMeshReport::minDihedralBoundDeg > 0 and
/// tetrahedraBelowBound > 0): how many, the smallest angle, what the sliver smoothing did
/// and what to try. None otherwise.
Warnings tetMeshWarnings(const TetMeshReport& report, const std::string& subject);

} // namespace myomesh
