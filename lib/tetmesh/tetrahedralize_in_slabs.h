#pragma once
/// \file tetrahedralize_in_slabs.h
/// TetGen on the domain cut into slabs across the surfaces' longest axis. TetGen holds about
/// 0.65 kB a tetrahedron, so one run over a whole cell's network (~50 M tetrahedra) needs
/// more memory than a workstation has; in slabs the peak is that of the slabs meshed at once,
/// and those runs share the cores (TetGen uses one). The slabs meet face to face: a cut face
/// is triangulated once, by the run of the slab on one side (its points graded from the
/// lengths of the cut's edges), and kept as it is (-Y) by the run of the slab on the other.
#include "tetmesh/tetrahedralize.h"

#include <cstddef>
#include <vector>

namespace myomesh {

struct SlabOptions {
    /// Number of slabs (>= 2): cuts at quantiles of the surfaces' triangles. 0: automatic
    /// (automaticSlabCount), the whole run when that is 1 or the input is not one slabs take.
    int slabs = 2;
    int concurrent = 2;          ///< TetGen processes at a time
    double nudgeFraction = 0.4;  ///< a vertex nearer a cut than this fraction of its shortest edge moves to that distance from it
};

/// What the cutting did.
struct SlabReport {
    int axis = 0;                         ///< 0 x, 1 y, 2 z
    std::vector<double> cuts;             ///< the planes' positions on the axis, nm
    std::size_t nudged = 0;               ///< vertices moved away from a plane
    std::size_t cutFacePoints = 0;        ///< points placed inside the cut faces
    std::vector<std::size_t> tetrahedra;  ///< per slab
    std::vector<double> seconds;          ///< TetGen's wall time per slab
};

/// The slab count of SlabOptions::slabs = 0: 1 (one TetGen run) up to 1 M surface
/// triangles, else one slab per 500 k of them (TetGen's memory for these is in
/// docs/benchmarks.md); 1 when tetrahedralizeInSlabs does not take \p options (see there).
/// \param options the surfaces' options (their triangle count and switches)
int automaticSlabCount(const TetrahedralizeOptions& options);

/// tetrahedralizeSurfaces in \p slabs.slabs slabs. Needs options.preserveSurface (-Y, which
/// keeps the cut faces as triangulated), a bound without a volume bound of its own, every
/// surface a hole and none nested in another (the lm-network preset's case); the inside of
/// every closed component of the surfaces is then left empty. The surfaces change only
/// where a vertex lay within nudgeFraction of its shortest edge of a cut (moved along the
/// axis to that distance) and where their triangles are split along the cuts. Throws
/// Error("--slabs", ...) for inputs it does not handle, the input checks' and TetGen's
/// errors as tetrahedralizeSurfaces does, and Error(options.subject, ...) when the slabs'
/// tetrahedra do not fill the domain.
TetMesh tetrahedralizeInSlabs(const TetrahedralizeOptions& options, const SlabOptions& slabs,
                              TetMeshReport* report = nullptr, TetgenRun* run = nullptr,
                              const TetrahedralizeSteps& steps = {}, SlabReport* slabReport = nullptr);

} // namespace myomesh
