#pragma once
/// \file surface_topology_warnings.h
/// Whether a closed surface keeps the topology of the voxel mask it models (skeleton -> pack
/// -> density -> surface): the boundary of a solid with b1 tunnels has a total genus of b1,
/// so a surface of lower genus has closed tunnels of the mask (blobs wider than a tunnel fill
/// it) and one of higher genus has opened tunnels the mask does not have (gaps between blobs).
#include "core/warnings.h"
#include "mesh/mesh_quality.h"

#include <cstdint>
#include <string>

namespace myomesh {

/// Warnings about \p subject (the surface file) when the genus of \p surface differs from
/// \p maskTunnels, the first Betti number of the mask \p maskName (26/6 voxel topology:
/// computeBettiNumbers). Says how many tunnels were closed or opened and what to try.
/// Nothing for a surface that is not closed and manifold (its genus means nothing; the
/// quality warnings say so).
/// \param surface the surface's quality report (genus, boundary and non-manifold edges)
/// \param maskTunnels b1 of the mask
Warnings surfaceTopologyWarnings(const MeshQuality& surface, std::int64_t maskTunnels, const std::string& subject,
                                 const std::string& maskName);

} // namespace myomesh
