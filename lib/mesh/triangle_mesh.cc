#include "mesh/triangle_mesh.h"

#include "core/error.h"

namespace myomesh {

void checkTriangleIndices(const TriangleMesh& mesh, const std::string& subject)
{
    const long long nv = static_cast<long long>(mesh.vertices.size());
    for (std::size_t i = 0; i < mesh.triangles.size(); ++i)
        for (int v : mesh.triangles[i])
            if (v < 0 || v >= nv)
                throw Error(subject, "triangle " + std::to_string(i) + " has vertex index " + std::to_string(v) +
                                         " out of range [0, " + std::to_string(nv) + ")");
}

void appendMesh(TriangleMesh& mesh, const TriangleMesh& other)
{
    const int offset = static_cast<int>(mesh.vertices.size());
    const bool withMarkers = !mesh.markers.empty() || !other.markers.empty();
    if (withMarkers) mesh.markers.resize(mesh.triangles.size(), 0);
    mesh.vertices.insert(mesh.vertices.end(), other.vertices.begin(), other.vertices.end());
    for (const Triangle& t : other.triangles)
        mesh.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
    if (withMarkers) {
        if (other.markers.empty()) mesh.markers.resize(mesh.triangles.size(), 0);
        else mesh.markers.insert(mesh.markers.end(), other.markers.begin(), other.markers.end());
    }
}

} // namespace myomesh
