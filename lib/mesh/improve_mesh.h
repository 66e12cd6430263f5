#pragma once
/// \file improve_mesh.h
/// Feature-preserving quality improvement of closed triangle surfaces (the GAMer approach,
/// Yu et al. 2008, and better): angle-based vertex smoothing damped by the local structure
/// tensor, angle-improving edge flips that respect ridges, collapse of needle edges,
/// optional coarsening of dense flat regions and refinement of long edges, and restoration
/// of the enclosed volume after every pass. The result does not depend on the thread count.
#include "mesh/surface_departure.h"
#include "mesh/triangle_mesh.h"

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace myomesh {

struct ImproveOptions {
    int maxIterations = 20; ///< cap on smoothing + flipping iterations
    /// Iterations that run even when the target is already met (e.g. to smooth the
    /// staircase of an isosurface of a voxel mask, whose right triangles meet the target).
    int minIterations = 0;
    double targetMinAngleDeg = 20;  ///< stop when every angle is at least this ...
    double targetMaxAngleDeg = 140; ///< ... and at most this
    /// Edges whose faces' normals differ by more than this are ridges: never flipped.
    double featureAngleDeg = 30;
    /// A vertex move or collapse is rejected when it turns a triangle's normal by more
    /// than this (keeps the surface from folding onto itself).
    double maxNormalTurnDeg = 30;

    /// Keep the vertices on the input: every smoothing move and collapse puts its vertex on
    /// the nearest point of the input surface (a tree of its triangles), so the result
    /// departs less from the input (on contour stacks half the Hausdorff distance), but the
    /// moves are constrained and on a wrinkled input the angle targets are met less often.
    /// Off (the default, the paper's): the moves also smooth the surface. Neither keeps the
    /// area of wrinkles finer than triangles within the targets (ImproveReport::inputWrinkles).
    bool stayOnInput = false;
    bool preserveVolume = true;    ///< restore the enclosed volume after every pass
    double volumeTolerance = 1e-3; ///< relative; the restore aims at a tenth of it

    /// Coarsening (off by default): a vertex whose faces all lie within
    /// \c coarsenFlatnessDeg of its normal is removed by a half-edge collapse onto a
    /// neighbour when no resulting edge is longer than \c coarsenEdgeLength
    /// (nm; 0: twice the mean edge length of the input).
    bool coarsen = false;
    double coarsenFlatnessDeg = 8;
    double coarsenEdgeLength = 0;

    /// Refinement (off by default): edges longer than \c refineEdgeLength (nm) are split
    /// at their midpoints, only those whose midpoint lies in [regionMin, regionMax] when
    /// \c refineInRegion.
    bool refine = false;
    double refineEdgeLength = 0;
    bool refineInRegion = false;
    Vec3 regionMin{0, 0, 0}, regionMax{0, 0, 0};

    /// Final check: count self-intersecting triangle pairs (findSelfIntersections);
    /// the target counts as met only when there are none.
    bool checkSelfIntersections = true;
    /// Self-intersection guard: the normal-turn test above is local, so two sheets or tubes
    /// that come close can still be pushed through each other. After every iteration (and
    /// the final pass) the intersecting pairs are found (findSelfIntersections); where there
    /// are more than in the input, the vertices of those triangles, then their rings, are
    /// moved back to their positions before the iteration (flips and collapses are kept);
    /// when that does not clear them the whole mesh goes back to its state before the
    /// iteration and the iterations stop. The result never has more self-intersecting
    /// pairs than the input. Costs one BVH check per iteration.
    bool repairSelfIntersections = true;
    /// With repairSelfIntersections: the iterations run unchecked first; when they end with
    /// more self-intersecting pairs than the input, true tries the guard's repair on the end
    /// result (reverts to where the last iteration began, then relaxation) before redoing
    /// them checked; false redoes them at once (the result is then exactly that of checking
    /// every iteration, at the cost of a second run).
    bool repairAtTheEnd = true;
    /// Measure how far the result departs from the input (ImproveReport::inputToResult and
    /// resultToInput, surfaceDeparture both ways). Two BVHs and a nearest-point query per
    /// vertex of each mesh.
    bool measureDeparture = true;

    /// Slabs (for surfaces too large for one half-edge mesh; its memory per triangle is in
    /// docs/benchmarks.md): 1
    /// improves the whole surface at once; N > 1 cuts it across its longest axis into N
    /// slabs of about equal vertex counts, improves each with the vertices near its cuts
    /// frozen, then a window around each cut with everything beyond it frozen, so that the
    /// memory follows a slab (improveMeshInSlabs); 0 chooses (automaticImproveSlabCount).
    /// Cuts closer than the frozen bands allow are dropped; with none left it is one run.
    int slabs = 1;

    std::string subject = "mesh"; ///< named in error messages (the file name)
};

struct ImproveReport {
    int iterations = 0;               ///< smoothing + flipping iterations run
    std::size_t flips = 0;            ///< edge flips
    std::size_t collapses = 0;        ///< needle edges collapsed (quality)
    std::size_t capSplits = 0;        ///< long edges of unflippable caps split (quality)
    std::size_t verticesRemoved = 0;  ///< vertices removed by coarsening
    std::size_t edgesSplit = 0;       ///< edges split by refinement
    std::size_t verticesMoved = 0;    ///< accepted smoothing moves, all passes
    double volumeBefore = 0, volumeAfter = 0; ///< nm^3
    double minAngleBefore = 0, maxAngleBefore = 0; ///< degrees
    double minAngleAfter = 0, maxAngleAfter = 0;   ///< degrees
    std::size_t selfIntersections = 0; ///< pairs after improvement (when checked)
    std::size_t selfIntersectionsBefore = 0; ///< pairs in the input (when repairing)
    std::size_t intersectionRepairs = 0;  ///< new intersecting pairs cleared by local reverts
    std::size_t verticesReverted = 0;     ///< vertices moved back by those reverts
    std::size_t intersectionRollbacks = 0; ///< whole iterations undone (local reverts failed)
    /// The iterations were redone, each checked for self-intersections, because the
    /// unchecked run ended with more than the input had.
    bool checkedEachIteration = false;
    /// The unchecked run ended with more than the input had, and the guard's local repair
    /// (reverts to where the last iteration began, then relaxation) cleared them, so the
    /// iterations were not redone.
    bool repairedAtTheEnd = false;
    /// From the input's vertices to the result's surface, and from the result's vertices to
    /// the input's surface (nm; when measureDeparture). Not in \c seconds.
    SurfaceDeparture inputToResult, resultToInput;
    /// The input's area in wrinkles finer than the result follows (wrinkleArea of the input
    /// against the result; when measureDeparture, whole surfaces only): what the result's
    /// area lacks when the input is rough at the scale of its triangles.
    std::optional<WrinkleArea> inputWrinkles;
    /// Slabs: how many were improved (1: the whole surface at once), across which axis, at
    /// which coordinates (nm), the frozen band's half-width (nm) and the largest piece.
    int slabs = 1;
    int slabAxis = 0;
    std::vector<double> slabCuts;
    double slabMargin = 0;
    std::size_t largestPieceTriangles = 0;
    /// Slabs: the wall seconds of the phases (preparing, the pieces, assembling the result,
    /// its self-intersections, the departure), in order.
    std::vector<std::pair<std::string, double>> phaseSeconds;
    double seconds = 0;
    bool targetMet = false; ///< every angle within [targetMinAngleDeg, targetMaxAngleDeg], no self-intersections
};

/// Improves the angles of the closed, oriented, manifold surface \p mesh in place (markers
/// are kept with their triangles; unreferenced vertices are dropped). Stops when every angle
/// lies within the targets (after \c minIterations) or after \c maxIterations.
/// \param mesh the surface, improved in place
/// \param options targets, iterations, coarsening, refinement, slabs, checks
/// \throws Error(options.subject, ...) for an empty mesh, invalid indices or coordinates,
///         boundary edges (holes), non-manifold or inconsistently oriented edges and
///         non-manifold vertices, with their counts: such meshes need a repair first
///         (improve --reorient, orientMesh, fixes orientation)
ImproveReport improveMesh(TriangleMesh& mesh, const ImproveOptions& options = {});

/// The slab count of ImproveOptions::slabs = 0: one up to 8 M triangles, else one slab per
/// 4 M triangles (the peaks these give are in docs/benchmarks.md).
/// \param triangles the surface's triangle count
int automaticImproveSlabCount(std::size_t triangles);

/// The slab count that \p options.slabs asks for on \p triangles (above 1: improveMesh works
/// in slabs, unless no cut has room).
int improveSlabCount(const ImproveOptions& options, std::size_t triangles);

} // namespace myomesh
