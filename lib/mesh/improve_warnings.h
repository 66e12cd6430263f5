#pragma once
/// \file improve_warnings.h
/// Plausibility of an improved surface against its input: the membrane area (MCell's
/// reaction rates scale with it), the angle targets, self-intersections and the topology.
#include "core/warnings.h"
#include "mesh/improve_mesh.h"
#include "mesh/mesh_quality.h"

namespace myomesh {

/// The relative change of the membrane area beyond which improveWarnings warns.
constexpr double kImproveAreaTolerance = 0.01;

/// Warnings about options.subject (the input file) when the improvement of a mesh of quality
/// \p before into one of quality \p after
/// - changed the area by more than kImproveAreaTolerance (both areas, the triangle counts,
///   what removed triangles and, with \p report, the largest departure, and what to try);
/// - left angles outside [options.targetMinAngleDeg, options.targetMaxAngleDeg];
/// - left self-intersecting pairs (MeshQuality::selfIntersections of both, which the caller
///   fills from the ImproveReport: computeMeshQuality may have skipped them);
/// - changed the genus or the number of components.
/// \p report (optional) adds the iterations, collapses, removed vertices and departure.
/// Computes nothing from the meshes: the figures are those of the arguments.
/// \param before the input's quality
/// \param after the result's quality
/// \param options the improvement's options (targets, subject)
/// \param report (optional) the improvement's report (collapses, departure, wrinkles)
Warnings improveWarnings(const MeshQuality& before, const MeshQuality& after, const ImproveOptions& options,
                         const ImproveReport* report = nullptr);

} // namespace myomesh
