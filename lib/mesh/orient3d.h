#pragma once
/// \file orient3d.h
/// Shewchuk's exact 3D orientation predicate ("Adaptive Precision Floating-Point Arithmetic
/// and Fast Robust Geometric Predicates", 1997), in myomesh's own copy so that the surface
/// mesh library does not link TetGen for it. Only the sign is computed, and it is exact for
/// any double coordinates (barring overflow and underflow), so it equals the sign of
/// TetGen's orient3d (tests/test_tetmesh_orient3d.cc compares the two).

namespace myomesh {

/// Sign (-1, 0, 1) of det[a-d; b-d; c-d]: positive when \p d lies below the plane of
/// \p a, \p b, \p c (a, b, c counter-clockwise seen from above). Each point is 3 doubles.
int exactOrient3d(const double* a, const double* b, const double* c, const double* d);

} // namespace myomesh
