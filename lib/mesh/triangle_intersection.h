#pragma once
/// \file triangle_intersection.h
/// Exact triangle-triangle intersection tests (Guigue & Devillers, "Fast and robust
/// triangle-triangle overlap test using orientation predicates", JGT 2003), evaluated with
/// Shewchuk's exact orient3d (mesh/orient3d.h), so the answer is exact for any double
/// coordinates. Triangles are closed sets: touching counts as intersecting.
#include "mesh/triangle_mesh.h"

namespace myomesh {

/// Sign (-1, 0, 1) of the determinant [a-d; b-d; c-d] (Shewchuk's orient3d): positive
/// when \p d lies below the plane of a, b, c (a, b, c counter-clockwise seen from above).
int orient3dSign(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);

/// True when a, b, c are exactly collinear (the triangle has zero area).
bool isDegenerateTriangle(const Vec3& a, const Vec3& b, const Vec3& c);

/// True when the closed triangles (p1, q1, r1) and (p2, q2, r2) share at least one point.
/// Both triangles must be non-degenerate.
bool trianglesIntersect(const Vec3& p1, const Vec3& q1, const Vec3& r1, const Vec3& p2, const Vec3& q2,
                        const Vec3& r2);

/// True when the closed segment [a, b] meets the closed non-degenerate triangle (t0, t1, t2).
bool segmentIntersectsTriangle(const Vec3& a, const Vec3& b, const Vec3& t0, const Vec3& t1, const Vec3& t2);

/// Whether mesh triangles \p s and \p t (vertex indices into \p vertices, both
/// non-degenerate) intersect in more than the vertices or edge they share: a shared vertex
/// counts only when the triangles also meet elsewhere, a shared edge only when the two are
/// coplanar and folded onto the same side of it. Identical triangles intersect.
bool meshTrianglesIntersect(const std::vector<Vec3>& vertices, const Triangle& s, const Triangle& t);

} // namespace myomesh
