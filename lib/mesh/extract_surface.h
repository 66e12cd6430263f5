#pragma once
/// \file extract_surface.h
/// The isosurface of a density grid as a closed, outward-oriented triangle mesh
/// (OpenVDB's volumeToMesh, a dual-contouring scheme that gives watertight output).
///
/// The object is where the density exceeds the isovalue; volumeToMesh calls values below
/// the isovalue inside, so its windings are reversed. Quads are split along their shorter
/// diagonal, coincident vertices welded, degenerate triangles dropped, and components whose
/// enclosed volume is below a fraction of the largest one (stray blobs) removed and counted.
/// Interior voids (components of negative volume) are removed too by default: a boundary
/// packing is a shell of blobs, and its density has an inner surface h below the layer
/// that bounds no real cavity.
#include "mesh/triangle_mesh.h"

#include <openvdb/openvdb.h>

#include <optional>
#include <string>

namespace myomesh {

struct SurfaceOptions {
    std::optional<double> isovalue; ///< default: the grid's "isovalue" metadata (written by rasterizeDensity)
    double adaptivity = 0.0;        ///< volumeToMesh adaptivity in [0, 1]: 0 keeps every cell, higher merges flat regions
    double minComponentFraction = 1e-2; ///< remove components smaller than this fraction of the largest's volume
    bool removeVoids = true;            ///< drop components of negative enclosed volume
    /// When set (nm^3, e.g. the segmented voxel volume), the isovalue is refined by the secant
    /// method, starting from the given one, until the mesh encloses this volume within
    /// volumeTolerance (at most 8 meshings).
    std::optional<double> targetVolume;
    double volumeTolerance = 1e-3;
    std::string subject = "density";    ///< named in errors
};

struct SurfaceReport {
    double isovalue = 0.0;        ///< the isovalue meshed (after refinement when a volume was asked for)
    double initialIsovalue = 0.0; ///< the isovalue given or recorded
    int meshings = 0;
    std::size_t removedComponents = 0; ///< small components
    std::size_t removedVoids = 0;      ///< interior voids
    double removedVolume = 0.0; ///< nm^3, absolute
    std::size_t weldedVertices = 0;
    std::size_t degenerateTriangles = 0;
};

/// The closed, outward-oriented isosurface of \p density (see above).
/// \param density the density (values above the isovalue are inside)
/// \param options isovalue, adaptivity, clean-up, target volume
/// \param report (optional) what was chosen and removed
/// \throws Error(options.subject, ...) when the grid is empty, the isovalue is unknown or not
///         finite, or no surface results (the isovalue is above or below every value)
TriangleMesh extractSurface(const openvdb::FloatGrid& density, const SurfaceOptions& options = {},
                            SurfaceReport* report = nullptr);

} // namespace myomesh
