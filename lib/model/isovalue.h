#pragma once
/// \file isovalue.h
/// The isovalue of a blobby (Gaussian) pseudo-molecule surface at offset h from a layer
/// of spheres: the paper's eqs. 4 (sheets) and 5 (lines) in closed form, and the exact
/// value of the lattice sum they approximate.
///
/// The density of spheres of radius r0 at centres x_i is F(x) = sum_i exp(B (|x - x_i|^2 / r0^2 - 1)),
/// B < 0 the blobbyness. For spheres on a square lattice of spacing d in a plane (sheet)
/// or on a line, F at distance h from the plane (line) is, replacing the sum by an integral,
///   sheet (eq. 4): T0 = -(pi r0^2 / (B d^2)) exp(B (h^2 - r0^2) / r0^2)
///   line  (eq. 5): T0 = exp(B (h^2 - r0^2) / r0^2) sqrt(pi r0^2 / (-B d^2)).
/// The integral is exact to about 1e-8 when d <= r0 (Poisson summation) and drifts by a
/// few percent at d = 2 r0 and tens of percent at d = 3 r0, where the lattice value should
/// be used instead.
///
/// Note on the paper: for its jSR parameters (r0 = d = 3.5 nm, B = -0.5, h = 8.4 nm) eq. 5
/// gives 0.232; the paper prints 0.582, which is eq. 4 at h = 8.4. myomesh uses the
/// formula for the shape asked for (eq. 5 for lines), and the lattice value by default.

namespace myomesh {

enum class BlobShape { Sheet, Line };

struct IsovalueParams {
    BlobShape shape = BlobShape::Sheet;
    double radius = 3.5;      ///< r0, sphere radius (nm, > 0)
    double spacing = 3.5;     ///< d, lattice spacing (nm, > 0)
    double offset = 7.0;      ///< h, distance of the surface from the sphere centres (nm, >= 0)
    double blobbyness = -0.5; ///< B (< 0)
};

struct Isovalue {
    double closedForm = 0.0;  ///< eq. 4 or eq. 5
    double lattice = 0.0;     ///< the lattice sum at distance h above a sphere centre
    double latticeMin = 0.0;  ///< ... its minimum and maximum over positions along the layer
    double latticeMax = 0.0;
};

/// Both isovalues. Throws Error naming the parameter when one is out of range.
Isovalue computeIsovalue(const IsovalueParams& params);

} // namespace myomesh
