#pragma once
/// \file tetrahedralize.h
/// Volumetric meshing with TetGen: closed surfaces (plus a bounding sphere or box) become a
/// piecewise linear complex with region seeds, holes and face markers; TetGen runs in a
/// forked child process under a time limit, so its aborts, crashes and thrown error codes
/// become Error exceptions instead of taking the caller down.
#include "tetmesh/tet_mesh.h"

#include <functional>
#include <string>
#include <vector>

namespace myomesh {

/// What the volume just inside a surface (and outside the surfaces nested in it) is.
enum class SurfaceInterior {
    Region, ///< meshed, with the surface's region id (e.g. cytosol inside the cell boundary)
    Hole    ///< left empty (e.g. T-tubule lumen, Fig. 4H)
};

/// One closed input surface.
struct TetSurface {
    TriangleMesh mesh;
    std::string name;   ///< for messages (the file it came from); "" gives "surface <i+1>"
    SurfaceInterior interior = SurfaceInterior::Region;
    int region = 0;     ///< region id of its interior; 0 gives i + 2 (the bound's region is 1)
    int marker = 0;     ///< face marker of its triangles; 0 gives the mesh's own markers when it has them, else i + 2
    double maxVolume = 0; ///< largest tetrahedron in its region, nm^3; 0: the global bound only
};

enum class BoundingDomain { None, Sphere, Box };

/// Test hook: makes the TetGen child process fail on purpose.
enum class ChildFault { None, Crash, Abort, Hang };

struct TetrahedralizeOptions {
    std::vector<TetSurface> surfaces;
    /// The domain around the surfaces. Sphere: centred on the surfaces' bounding box,
    /// radius boundFactor x its half-diagonal. Box: the bounding box scaled by boundFactor
    /// about its centre (or boundBoxMin/boundBoxMax when those are set).
    BoundingDomain bound = BoundingDomain::Sphere;
    double boundFactor = 2.0;
    int boundSubdivisions = 3; ///< icosphere level of the bounding sphere (20 * 4^s triangles)
    Vec3 boundBoxMin{0, 0, 0}, boundBoxMax{0, 0, 0};
    int boundRegion = 1, boundMarker = 1;
    double boundMaxVolume = 0; ///< nm^3, 0: the global bound only

    double radiusEdgeRatio = 2.0; ///< -q bound on circumradius / shortest edge; 0: no quality refinement
    /// Lower bound on dihedral angles, degrees: TetGen's -q.../D (needs radiusEdgeRatio > 0),
    /// then the target of the sliver smoothing below. 0: neither.
    double minDihedralDeg = 5.0;
    /// -o/D: TetGen's mesh optimization flips away dihedral angles above this (degrees);
    /// 0 leaves TetGen's own 165. Slivers have a large angle too, so 150 removes most of them.
    /// Not passed with volume bounds (TetGen's flips ignore them and would break them).
    double optMaxDihedralDeg = 150.0;
    /// After TetGen: move interior vertices of the tetrahedra still below minDihedralDeg
    /// (TetGen's bound is not guaranteed near the surfaces) to raise the smallest dihedral
    /// angle of their star; vertices on the surfaces and the bound never move.
    bool smoothSlivers = true;
    double maxVolume = 0;         ///< -a global bound on tetrahedron volume, nm^3; 0: none
    bool preserveSurface = false; ///< -Y: no Steiner points on the input surfaces (volume and quality bounds may then be missed next to them)
    double timeLimitSeconds = 0;  ///< TetGen is killed after this; 0: no limit
    std::string subject = "tetmesh"; ///< the subject of TetGen's errors (the output file)
    std::string extraSwitches;    ///< appended to the switches (expert use)
    ChildFault childFault = ChildFault::None;
};

/// The piecewise linear complex handed to TetGen. Each input triangle is its own facet;
/// its TetGen marker is its index + 1, so every output face maps back to the triangle it
/// lies on (for its orientation and the user's marker).
struct TetgenPlc {
    struct Region {
        Vec3 point;
        int id = 0;
        double maxVolume = 0;
        int surface = -1; ///< the surface it lies in (surfaces.size() for the bound)
    };
    std::vector<Vec3> points;
    std::vector<Triangle> facets;   ///< wound outward of the surface they belong to
    std::vector<int> facetMarkers;  ///< the user's marker of each facet
    std::vector<int> facetSurface;  ///< index into the surfaces; surfaces.size() for the bound
    std::vector<Vec3> holes;
    std::vector<Region> regions;
    std::vector<int> parent;        ///< per surface: the surface it is nested in, -1 for none (the bound)
    /// Planar facets given as polygons (after the triangles; a slab's cut face): closed
    /// loops, single vertices (points TetGen's triangulation of the facet must use) and hole
    /// points in the facet's plane. Their output faces come back with \c marker.
    struct PolygonFacet {
        std::vector<std::vector<int>> polygons;
        std::vector<Vec3> holes;
        int marker = 0;
    };
    std::vector<PolygonFacet> polygonFacets;
};

/// Validates the surfaces (closed, manifold, consistently oriented, no degenerate
/// triangles, no self-intersections, no two crossing, all inside the bound), finds how
/// they nest and places region and hole seeds. Throws Error naming the offending surface
/// (with the first few offending triangles) or the option. With \p checkCrossings false
/// the (costly) self-intersection and crossing test is left to the caller, who runs
/// checkTetgenPlcCrossings, e.g. beside TetGen; a nesting error still reports crossings
/// first, since they are its cause.
TetgenPlc buildTetgenPlc(const TetrahedralizeOptions& options, bool checkCrossings = true);

/// Throws Error naming the surface(s) when triangles of the PLC's surfaces (the bound
/// included) intersect: a surface itself, two surfaces, or a surface and the bound.
void checkTetgenPlcCrossings(const TetgenPlc& plc, const TetrahedralizeOptions& options);

/// TetGen's switches for \p options: p (PLC), z (zero-based), A (region attributes; not for
/// a single region without a volume bound, see runTetgen), q ratio/dihedral, o/max
/// dihedral, a (global and per region), Y, Q (quiet).
std::string tetgenSwitches(const TetrahedralizeOptions& options, const TetgenPlc& plc);

/// Runs TetGen on \p plc with \p switches in a child process; kills it after
/// \p timeLimitSeconds (0: none). Throws Error(subject, ...) for TetGen's error codes,
/// signals, exits and the time limit. \p whileRunning, when given, runs in this process
/// while TetGen runs (TetGen uses one core); an exception from it kills TetGen and is
/// rethrown. Without A in \p switches and with one region in the PLC, every tetrahedron
/// gets that region's id (TetGen's flood of the attributes costs about 5 % of its time)
/// when the mesh's volume is the region's (the surface around its seed less those nested
/// in it); otherwise TetGen runs again with A, which numbers a pocket that no seed reaches
/// after the given regions.
/// \p run, when given, receives TetGen's wall time (the child process included) and the
/// switches it ran with (\p switches, or with A after such a second run).
struct TetgenRun {
    double seconds = 0;
    std::string switches;
};
TetMesh runTetgen(const TetgenPlc& plc, const std::string& switches, double timeLimitSeconds,
                  const std::string& subject, ChildFault fault = ChildFault::None, TetgenRun* run = nullptr,
                  const std::function<void()>& whileRunning = {});

/// What improveSmallDihedrals did.
struct SliverSmoothing {
    std::size_t below = 0;     ///< tetrahedra with a dihedral angle below the target, before
    std::size_t moved = 0;     ///< vertex moves made
    std::size_t remaining = 0; ///< tetrahedra still below the target (never more than \c below)
    std::size_t roundsUndone = 0; ///< rounds whose moves were taken back: they raised the count below the target
    double seconds = 0;
};

/// Raises the smallest dihedral angles of \p mesh towards \p targetDeg: every vertex of a
/// tetrahedron below the target whose star is a closed ball in one region (so not on a
/// surface, the bound or a region boundary) is moved, by a pattern search, to where the
/// smallest dihedral angle of its star is largest, keeping every tetrahedron positive, no
/// larger than the star's largest (so volume bounds that held still hold) and without a
/// dihedral angle above the mesh's largest (which never grows). The vertices move in
/// waves of vertices that share no tetrahedron, in parallel: the same for any thread count.
/// Region volumes, faces and markers are unchanged; no tetrahedron of a star gets a
/// dihedral angle smaller than the star had before. A round of moves that leaves more
/// tetrahedra below the target than it began with is taken back (and ends the smoothing):
/// the count below the target never grows.
SliverSmoothing improveSmallDihedrals(TetMesh& mesh, double targetDeg);

/// Copies what the smoothing did, against \p boundDeg (0: it did not run), into the report.
void recordSliverSmoothing(TetMeshReport& report, const SliverSmoothing& smoothing, double boundDeg);

/// What a caller of tetrahedralizeSurfaces does on the way (the CLI writes its files).
struct TetrahedralizeSteps {
    /// Called with the PLC and the switches before TetGen runs (e.g. to write a .poly). When
    /// given, the crossings are checked before it, not beside TetGen: a bad input's PLC is
    /// never handed on.
    std::function<void(const TetgenPlc&, const std::string& switches)> beforeTetgen;
    /// Called with the final mesh and the switches TetGen ran with (TetgenRun::switches),
    /// beside the report's scan (e.g. to write the mesh).
    std::function<void(const TetMesh&, const std::string& switches)> besideReport;
};

/// The whole step: buildTetgenPlc, tetgenSwitches, runTetgen, improveSmallDihedrals (when
/// options.smoothSlivers and minDihedralDeg > 0); fills \p report and \p run when given.
/// Throws Error(options.subject, "TetGen produced no tetrahedra") for an empty mesh.
TetMesh tetrahedralizeSurfaces(const TetrahedralizeOptions& options, TetMeshReport* report = nullptr,
                               TetgenRun* run = nullptr, const TetrahedralizeSteps& steps = {});

/// A point strictly inside the closed surface \p mesh and outside each of \p excluded, near
/// one of its largest triangles; throws Error(name, ...) when none is found.
Vec3 seedInside(const TriangleMesh& mesh, const std::vector<const TriangleMesh*>& excluded, const std::string& name);

/// The end of tetrahedralizeSurfaces for a mesh TetGen made (\p ran: its time and switches):
/// the sliver smoothing, the report and steps.besideReport. Throws for an empty mesh.
void finishTetMesh(TetMesh& mesh, const TetrahedralizeOptions& options, const TetgenRun& ran, TetMeshReport* report,
                   const TetrahedralizeSteps& steps);

/// Generalized winding number of \p mesh at \p p (about +-1 inside a closed surface, 0 outside).
double windingNumber(const TriangleMesh& mesh, const Vec3& p);

} // namespace myomesh
