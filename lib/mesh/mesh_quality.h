#pragma once
/// \file mesh_quality.h
/// The quality report of a triangle mesh (docs/cli.md `quality` fields): angles,
/// topology (boundary and non-manifold edges, components, genus from the Euler
/// characteristic), self-intersections (a bounding-volume hierarchy of triangles and exact
/// triangle-triangle tests on Shewchuk's exact orient3d), area and enclosed volume.
#include "core/provenance.h"
#include "core/warnings.h"
#include "mesh/triangle_mesh.h"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace myomesh {

class TriangleBvh;

struct MeshQuality {
    std::size_t vertices = 0, triangles = 0;
    double minAngleDeg = 0, maxAngleDeg = 0;
    std::size_t anglesBelow15 = 0, anglesAbove150 = 0;
    std::size_t boundaryEdges = 0, nonmanifoldEdges = 0;
    /// Edges of two triangles that both run through them in the same direction: the
    /// triangles are not consistently oriented there (the volume is then not meaningful).
    std::size_t inconsistentEdges = 0;
    std::size_t selfIntersections = 0; ///< intersecting pairs of triangles (neighbours: only real overlaps)
    std::size_t components = 0;        ///< edge-connected components
    long genus = 0;                    ///< sum over closed components of (2 - chi) / 2
    double area = 0;                   ///< nm^2
    /// nm^3, signed: positive for outward normals. The sum is always computed, but it is the
    /// enclosed volume only when volumeUnavailableReason() is empty.
    double volume = 0;
    std::size_t degenerateTriangles = 0; ///< zero area
    std::vector<std::size_t> angleHistogram; ///< 180 bins of one degree (every corner angle)
};

struct MeshQualityOptions {
    bool selfIntersections = true; ///< the test costs about as much as the rest together
};

/// Computes every field of MeshQuality for \p mesh. Self-intersections are counted only
/// when \p options.selfIntersections is set (0 otherwise); the count does not depend on the
/// number of threads.
/// \param mesh any triangle mesh (open, non-manifold and inconsistent ones are measured too)
/// \param options what to count
/// \throws Error("mesh", ...) for indices out of range
MeshQuality computeMeshQuality(const TriangleMesh& mesh, const MeshQualityOptions& options = {});

/// Why \p quality's volume means nothing, or "" when it is the enclosed volume: it needs
/// a closed (no boundary edges), manifold (no edge of three or more triangles) and
/// consistently oriented (no inconsistent edges) surface with triangles.
std::string volumeUnavailableReason(const MeshQuality& quality);

/// The `quality` object of docs/cli.md plus `degenerate_triangles` and
/// `inconsistent_edges` (histogram left out). `volume` is null when it means nothing, and
/// `volume_unavailable` then says why (volumeUnavailableReason).
nlohmann::json qualityJson(const MeshQuality& quality);

/// What makes \p quality's mesh unfit for improve, tetmesh and a meaningful volume, one
/// warning each about \p subject (the file): inconsistently oriented edges (the volume is
/// then not meaningful), boundary edges (an open surface), non-manifold edges, and a
/// closed consistent surface whose normals point inward (negative volume).
/// \param quality the report of computeMeshQuality
/// \param subject the file the warnings name
Warnings meshQualityWarnings(const MeshQuality& quality, const std::string& subject);

/// Pairs (i, j), i < j, sorted, of triangles that intersect other than in a shared vertex
/// or edge (exact test; degenerate triangles are left out, they are counted separately).
std::vector<std::pair<int, int>> findSelfIntersections(const TriangleMesh& mesh);

/// The same with a tree of \p mesh built already (to share it with other queries; throws
/// Error("mesh", ...) when it is another mesh's).
std::vector<std::pair<int, int>> findSelfIntersections(const TriangleMesh& mesh, const TriangleBvh& bvh);

/// Signed enclosed volume (divergence theorem; nm^3 for nm coordinates).
double enclosedVolume(const TriangleMesh& mesh);

/// Writes the corner-angle histogram of \p quality as CSV: a `#` provenance line, then
/// `angle_deg_low,angle_deg_high,count`, one row per one-degree bin. Atomic.
void writeAngleHistogramCsv(const std::string& path, const MeshQuality& quality, const Provenance& provenance);

/// Writes the corner-angle histogram as a self-contained SVG bar chart with axes, labels
/// and \p title. Atomic.
void writeAngleHistogramSvg(const std::string& path, const MeshQuality& quality, const std::string& title);

} // namespace myomesh
