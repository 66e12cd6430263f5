#pragma once
/// \file shape_meshes.h
/// Closed, outward-oriented triangle meshes of analytic shapes, for tests and benchmarks.
#include "mesh/triangle_mesh.h"

namespace myomesh {

/// Icosphere: an icosahedron subdivided \p subdivisions times, projected onto the sphere.
/// 20 * 4^s triangles.
TriangleMesh sphereMesh(const Vec3& center, double radius, int subdivisions);

/// Torus around the z axis through \p center: tube radius \p minorRadius around the circle
/// of radius \p majorRadius; \p majorSegments x \p minorSegments quads split into triangles.
TriangleMesh torusMesh(const Vec3& center, double majorRadius, double minorRadius,
                       int majorSegments, int minorSegments);

/// Axis-aligned box.
TriangleMesh boxMesh(const Vec3& min, const Vec3& max);

} // namespace myomesh
