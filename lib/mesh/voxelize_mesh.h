#pragma once
/// \file voxelize_mesh.h
/// The voxel mask of a closed triangle mesh: the voxels whose centres lie inside it.
///
/// Exact scan conversion (the approach of OpenVDB's meshToVolume sign pass, done without a
/// distance band): a ray along +z through every column of voxel centres crosses the
/// triangles whose xy projection contains the column; each crossing adds the triangle's
/// orientation to the winding number, and centres with a nonzero winding number are inside.
/// Points on a projected edge or vertex are decided by a symbolic perturbation evaluated
/// the same way for both triangles of an edge, so a closed mesh is never crossed twice or
/// missed at an edge: the result is exact up to centres within rounding of the surface.
#include "mesh/triangle_mesh.h"

#include <openvdb/openvdb.h>

#include <string>

namespace myomesh {

/// The voxels, of size \p voxelSizeNm with centres at i * voxelSizeNm (transform from
/// makeTransformNm), whose centres are inside the closed mesh \p mesh (nonzero winding
/// number, so either orientation works). The grid is named "mask", records units "nm" and
/// holds voxels only (no active tiles).
/// \param mesh a closed mesh (nm)
/// \param voxelSizeNm the mask's voxel size
/// \param subject the file named in errors
/// \throws Error(subject, ...) for an empty mesh, a voxel size that is not > 0, invalid
///         indices or non-finite coordinates, and open meshes (edges not matched by an edge in
///         the opposite direction: holes, or inconsistent windings), with their count
openvdb::BoolGrid::Ptr voxelizeMesh(const TriangleMesh& mesh, double voxelSizeNm, const std::string& subject = "mesh");

} // namespace myomesh
