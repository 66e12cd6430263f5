#pragma once
/// \file tet_mesh.h
/// The tetrahedral mesh of myomesh (TetGen's output, coordinates in nm) and its report:
/// counts, dihedral angles, per-region tetrahedra and volumes.
#include "mesh/triangle_mesh.h"

#include <nlohmann/json.hpp>

#include <array>
#include <cstddef>
#include <vector>

namespace myomesh {

using Tetrahedron = std::array<int, 4>;

/// Tetrahedra are positively oriented (det[b-a, c-a, d-a] > 0; made so on import). \c regions holds one region attribute per tetrahedron.
/// \c faces are the triangles on the input surfaces and on the bounding domain (TetGen's
/// subfaces), each wound counter-clockwise seen from outside the surface it lies on, with
/// that surface's marker in \c faceMarkers.
struct TetMesh {
    std::vector<Vec3> points;
    std::vector<Tetrahedron> tetrahedra;
    std::vector<int> regions;
    std::vector<Triangle> faces;
    std::vector<int> faceMarkers;

    std::size_t pointCount() const { return points.size(); }
    std::size_t tetrahedronCount() const { return tetrahedra.size(); }
};

struct TetRegionReport {
    int id = 0;
    std::size_t tetrahedra = 0;
    double volume = 0; ///< nm^3
};

struct TetMeshReport {
    std::size_t points = 0, tetrahedra = 0, faces = 0;
    double minDihedralDeg = 0, maxDihedralDeg = 0;
    std::vector<std::size_t> dihedralHistogram; ///< 180 bins of one degree (six angles per tetrahedron)
    std::vector<TetRegionReport> regions;       ///< ascending id
    double volume = 0;                          ///< sum of tetrahedron volumes, nm^3
    double seconds = 0;                         ///< TetGen's wall time (child process included); 0 when not meshed here
    std::size_t smoothedBelow = 0;              ///< tetrahedra below the dihedral bound after TetGen (before smoothing)
    std::size_t smoothedMoves = 0;              ///< vertex moves of the sliver smoothing
    std::size_t smoothedRemaining = 0;          ///< tetrahedra still below the dihedral bound after smoothing
    double dihedralBoundDeg = 0;                ///< that bound (0: none, nothing smoothed)
    std::size_t smoothedRoundsUndone = 0;       ///< smoothing rounds undone: they raised the count below the bound
    double smoothSeconds = 0;                   ///< time of the sliver smoothing
    /// The lower bound on dihedral angles asked for (TetrahedralizeOptions::minDihedralDeg,
    /// smoothed or not; 0: none) and the tetrahedra of the final mesh with an angle below it.
    double minDihedralBoundDeg = 0;
    std::size_t tetrahedraBelowBound = 0;
};

/// Signed volume of tetrahedron (a, b, c, d): det[b-a, c-a, d-a] / 6.
double tetrahedronVolume(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);

/// The six dihedral angles (radians) of a tetrahedron, at edges 01 02 03 12 13 23.
std::array<double, 6> dihedralAngles(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);

/// Counts, dihedral range and histogram, per-region counts and volumes of \p mesh; with
/// \p minDihedralBoundDeg > 0 also the tetrahedra with a dihedral angle below it.
TetMeshReport computeTetMeshReport(const TetMesh& mesh, double minDihedralBoundDeg = 0);

/// The `tetmesh` JSON fields of docs/cli.md: `tetrahedra`, `points`, `faces`,
/// `min_dihedral_deg`, `max_dihedral_deg`, `volume`, `regions` [{id, tetrahedra, volume}],
/// `dihedral_histogram`, `seconds`, the sliver smoothing's `smoothing`
/// {`below_before`, `moves`, `remaining_below`, `bound_deg`, `rounds_undone`, `seconds`}
/// and `below_min_dihedral` {`bound_deg`, `tetrahedra`} of the final mesh.
nlohmann::json tetMeshReportJson(const TetMeshReport& report);

} // namespace myomesh
