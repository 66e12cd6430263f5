#pragma once
/// \file em_geometry.h
/// The geometry of the em phantom's dyad, in nm, fixed whatever the voxel size (private
/// to the phantom library; the tests use it to check the exact volumes).
///
/// T-tubule: a tube along x whose centerline c(x) = (x, y0 + A (1 - cos(2 pi x / L)) / 2, z0)
/// is periodic with period L (the box length in x), with y'(0) = y'(L) = 0. Its cross-section
/// in the normal plane at c(x) is an ellipse with semi-axis a(x) along the in-plane normal
/// N(x) = (-y', 1, 0) / |c'| and b(x) along z, both shrunk by (1 - depth * cos^2) over a neck.
/// A point p is written in tube coordinates (x*, u, v): x* is the centerline foot, where
/// (p - c(x*)) . c'(x*) = 0, and p = c(x*) + u N(x*) + v z. The signed "distance" to the
/// T-tubule is the exact 2D signed distance from (u, v) to the ellipse of semi-axes
/// a(x*), b(x*) in that normal plane; it is the true 3D distance where a and b are constant
/// (|gradient| = 1), since the curvature radius (>= 158 nm) exceeds every offset used (<= 75 nm).
///
/// jSR: {cleft <= d_tt <= cleft + thickness} restricted to sheets, each a range of polar
/// angle phi = atan2(v, u) and of foot x*. SR island: an ellipsoid clear of both.
///
/// Exact volumes in tube coordinates: the volume element is |c'(x)| (1 - kappa(x) u) dx du dv,
/// kappa the signed curvature of the centerline towards N. The T-tubule's section is
/// symmetric, so its first moment vanishes and V = integral of pi a b |c'| dx. The jSR's
/// section integral is done in polar coordinates around the centerline between the radii
/// r_in(phi), r_out(phi) at which d_tt equals the cleft and cleft + thickness.
/// Because the tube is periodic in x with period L, its volume in any box of length L in x
/// is the same, so the volume in the voxel box [-h/2, L - h/2] does not depend on h.
#include <nlohmann/json.hpp>
#include <openvdb/openvdb.h>

#include <vector>

namespace myomesh::phantom_detail {

/// Signed distance from (u, v) to the ellipse (u/a)^2 + (v/b)^2 = 1, negative inside.
/// Eberly's robust method ("Distance from a point to an ellipse, an ellipsoid, or a
/// hyperellipsoid", 2013): bisection on the root of the parametrised quartic.
double signedDistanceToEllipse(double u, double v, double a, double b);

struct JsrSheet {
    double phiMinDeg, phiMaxDeg; ///< polar angle range around the centerline (0 = +N, 90 = +z)
    double xMin, xMax;           ///< range of the centerline foot x*, nm
};

struct EmDyadParameters {
    double lengthX = 353.5;      ///< L: period of the centerline = physical box length in x
    double centerlineY0 = 125.0; ///< y0
    double amplitude = 40.0;     ///< A
    double centerlineZ = 87.5;   ///< z0 (the middle of the box at scale 1)
    double semiAxisNormal = 45.0; ///< a0, along N
    double semiAxisZ = 30.0;      ///< b0, along z
    double neckDepth = 0.45;      ///< semi-axes x (1 - depth) at the neck's centre
    double neckCentre = 0.2 * 353.5;
    double neckWidth = 0.2 * 353.5; ///< full width of the cos^2 window
    double cleft = 12.5;
    double jsrThickness = 16.0;
    std::vector<JsrSheet> sheets = {{-70.0, 70.0, 0.45 * 353.5, 0.85 * 353.5},
                                    {100.0, 170.0, 0.5 * 353.5, 0.8 * 353.5}};
    openvdb::Vec3d islandCentre = openvdb::Vec3d(100.0, 40.0, 90.0); ///< below the neck
    openvdb::Vec3d islandSemiAxes = openvdb::Vec3d(14.0, 10.0, 9.0);
};

/// Tube coordinates of a point: foot x*, (u, v) in the normal plane, and the local semi-axes.
struct TubeCoordinates {
    double foot = 0.0, u = 0.0, v = 0.0, a = 0.0, b = 0.0;
};

/// What the phantom records at one point.
struct EmDyadSample {
    double ttubuleDistance;  ///< normal-plane signed distance to the T-tubule
    double jsrDistance;      ///< approximate signed distance to the jSR (sign exact)
    double islandDistance;   ///< approximate signed distance to the SR island (sign exact)
    int label;               ///< 0 background, 1 ttubule, 2 jsr, 3 sr_island
};

class EmDyadGeometry {
public:
    explicit EmDyadGeometry(EmDyadParameters parameters = {});
    const EmDyadParameters& parameters() const { return p_; }

    double centerlineY(double x) const;
    double centerlineSlope(double x) const;     ///< y'(x)
    double centerlineCurvature(double x) const; ///< kappa(x), signed towards N
    double neckFactor(double x) const;          ///< 1 - depth * bump(x)

    TubeCoordinates tubeCoordinates(const openvdb::Vec3d& p) const;
    EmDyadSample sample(const openvdb::Vec3d& p) const;
    int label(const openvdb::Vec3d& p) const { return sample(p).label; }

    /// Exact volumes (nm^3) by composite Gauss-Legendre quadrature; \p refinement
    /// multiplies the number of panels (the tests check that 2 changes nothing).
    double ttubuleVolume(int refinement = 1) const;
    double jsrVolume(int refinement = 1, double curvatureSign = 1.0) const;
    double islandVolume() const;

    /// The geometry parameters for truth.json.
    nlohmann::json toJson() const;

private:
    EmDyadParameters p_;
};

} // namespace myomesh::phantom_detail
