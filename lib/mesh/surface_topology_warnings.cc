#include "mesh/surface_topology_warnings.h"

namespace myomesh {

Warnings surfaceTopologyWarnings(const MeshQuality& surface, std::int64_t maskTunnels, const std::string& subject,
                                 const std::string& maskName)
{
    Warnings warnings;
    if (surface.triangles == 0 || surface.boundaryEdges > 0 || surface.nonmanifoldEdges > 0) return warnings;
    const std::int64_t genus = surface.genus;
    if (genus == maskTunnels) return warnings;
    const std::string counts = "the surface has genus " + std::to_string(genus) + " where the mask " + maskName +
                               " has " + std::to_string(maskTunnels) + " tunnels (b1)";
    if (genus < maskTunnels)
        warnings.push_back({subject, counts + ": " + std::to_string(maskTunnels - genus) +
                                         " of its tunnels are closed (blobs wider than a tunnel fill it); "
                                         "a smaller pack --radius-nm or --spacing, or a higher isovalue, keeps narrower ones"});
    else
        warnings.push_back({subject, counts + ": " + std::to_string(genus - maskTunnels) +
                                         " tunnels are opened that the mask does not have (gaps between blobs); "
                                         "a denser packing (smaller pack --spacing) or a lower isovalue closes them"});
    return warnings;
}

} // namespace myomesh
