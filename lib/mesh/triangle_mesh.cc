#include "mesh/triangle_mesh.h"

#include "core/error.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>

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

std::vector<char> trianglesAcross(const TriangleMesh& mesh, int axis, double lo, double hi)
{
    std::vector<char> across(mesh.triangles.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, mesh.triangles.size()), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i < r.end(); ++i) {
            const Triangle& t = mesh.triangles[i];
            const double a = mesh.vertices[std::size_t(t[0])][axis], b = mesh.vertices[std::size_t(t[1])][axis],
                         c = mesh.vertices[std::size_t(t[2])][axis];
            across[i] = std::max({a, b, c}) >= lo && std::min({a, b, c}) <= hi;
        }
    });
    return across;
}

TriangleMesh submesh(const TriangleMesh& mesh, const std::vector<char>& keep, std::vector<int>* originalVertex)
{
    auto kept = [&](std::size_t i) { return keep.empty() || keep[i]; };
    std::vector<int> index(mesh.vertices.size(), -1);
    for (std::size_t i = 0; i < mesh.triangles.size(); ++i)
        if (kept(i))
            for (int v : mesh.triangles[i]) index[std::size_t(v)] = 0;
    TriangleMesh part;
    if (originalVertex) originalVertex->clear();
    for (std::size_t v = 0; v < index.size(); ++v)
        if (index[v] == 0) {
            index[v] = static_cast<int>(part.vertices.size());
            part.vertices.push_back(mesh.vertices[v]);
            if (originalVertex) originalVertex->push_back(static_cast<int>(v));
        }
    for (std::size_t i = 0; i < mesh.triangles.size(); ++i) {
        if (!kept(i)) continue;
        const Triangle& t = mesh.triangles[i];
        part.triangles.push_back({index[std::size_t(t[0])], index[std::size_t(t[1])], index[std::size_t(t[2])]});
        if (!mesh.markers.empty()) part.markers.push_back(mesh.markers[i]);
    }
    return part;
}

} // namespace myomesh
