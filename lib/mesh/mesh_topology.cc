#include "mesh/mesh_topology.h"

#include <algorithm>
#include <map>
#include <numeric>
#include <tbb/parallel_sort.h>

namespace myomesh {

namespace {

int findRoot(std::vector<int>& parent, int i)
{
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
}

double signedVolume(const Vec3& a, const Vec3& b, const Vec3& c) { return (a | (b % c)) / 6.0; }

} // namespace

std::vector<int> triangleComponents(const TriangleMesh& mesh, int* count)
{
    const std::size_t n = mesh.triangles.size();
    std::vector<int> parent(n);
    std::iota(parent.begin(), parent.end(), 0);
    // Each vertex's triangles (compressed rows; 4 bytes a corner, where sorting the edges
    // took 16): triangle t shares its edge (a, b) with the triangles of a's that contain b.
    int top = -1;
    for (const Triangle& t : mesh.triangles)
        for (int v : t) top = std::max(top, v);
    std::vector<std::size_t> start(std::size_t(top) + 2, 0);
    for (const Triangle& t : mesh.triangles)
        for (int v : t) ++start[std::size_t(v) + 1];
    std::partial_sum(start.begin(), start.end(), start.begin());
    std::vector<int> incident(start.back());
    {
        std::vector<std::size_t> fill(start.begin(), start.end() - 1);
        for (std::size_t t = 0; t < n; ++t)
            for (int v : mesh.triangles[t]) incident[fill[std::size_t(v)]++] = int(t);
    }
    for (std::size_t t = 0; t < n; ++t)
        for (int k = 0; k < 3; ++k) {
            const int a = mesh.triangles[t][k], b = mesh.triangles[t][(k + 1) % 3];
            for (std::size_t i = start[std::size_t(a)]; i < start[std::size_t(a) + 1]; ++i) {
                const int u = incident[i];
                if (u <= int(t)) continue; // each pair once, from its lower triangle
                const Triangle& o = mesh.triangles[std::size_t(u)];
                // A repeated index (a == b) is an edge only of triangles that repeat it too.
                if (a == b ? std::count(o.begin(), o.end(), a) < 2 : o[0] != b && o[1] != b && o[2] != b) continue;
                const int x = findRoot(parent, int(t)), y = findRoot(parent, u);
                if (x != y) parent[std::max(x, y)] = std::min(x, y);
            }
        }
    std::vector<int> component(n, -1), id(n, -1);
    int next = 0;
    for (std::size_t t = 0; t < n; ++t) {
        const int root = findRoot(parent, int(t));
        if (id[root] < 0) id[root] = next++;
        component[t] = id[root];
    }
    if (count) *count = next;
    return component;
}

std::size_t removeSmallComponents(TriangleMesh& mesh, double minVolume, double* removedVolume)
{
    int count = 0;
    const std::vector<int> component = triangleComponents(mesh, &count);
    std::vector<double> volume(count, 0.0);
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        const Triangle& f = mesh.triangles[t];
        volume[component[t]] += signedVolume(mesh.vertices[f[0]], mesh.vertices[f[1]], mesh.vertices[f[2]]);
    }
    std::vector<bool> remove(count, false);
    std::size_t removed = 0;
    for (int c = 0; c < count; ++c)
        if (std::abs(volume[c]) < minVolume) {
            remove[c] = true;
            ++removed;
            if (removedVolume) *removedVolume += std::abs(volume[c]);
        }
    if (removed == 0) return 0;
    TriangleMesh kept;
    kept.vertices = mesh.vertices;
    const bool markers = !mesh.markers.empty();
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
        if (!remove[component[t]]) {
            kept.triangles.push_back(mesh.triangles[t]);
            if (markers) kept.markers.push_back(mesh.markers[t]);
        }
    removeUnusedVertices(kept);
    mesh = std::move(kept);
    return removed;
}

std::size_t weldIdenticalVertices(TriangleMesh& mesh)
{
    // Sort vertex indices by coordinates (then index, so the first of equals is the lowest).
    const std::size_t n = mesh.vertices.size();
    std::vector<int> order(n);
    std::iota(order.begin(), order.end(), 0);
    const auto& v = mesh.vertices;
    auto less = [&](int a, int b) {
        for (int k = 0; k < 3; ++k)
            if (v[a][k] != v[b][k]) return v[a][k] < v[b][k];
        return a < b;
    };
    tbb::parallel_sort(order.begin(), order.end(), less);
    std::vector<int> remap(n);
    std::size_t merged = 0;
    for (std::size_t k = 0; k < n; ++k) {
        const int i = order[k];
        if (k > 0 && v[i] == v[order[k - 1]]) {
            remap[i] = remap[order[k - 1]];
            ++merged;
        } else {
            remap[i] = i;
        }
    }
    if (merged == 0) return 0;
    for (Triangle& t : mesh.triangles)
        for (int& i : t) i = remap[i];
    removeUnusedVertices(mesh);
    return merged;
}

std::size_t removeDegenerateTriangles(TriangleMesh& mesh)
{
    std::size_t kept = 0;
    const bool markers = !mesh.markers.empty();
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        const Triangle& f = mesh.triangles[t];
        if (f[0] == f[1] || f[1] == f[2] || f[2] == f[0]) continue;
        mesh.triangles[kept] = f;
        if (markers) mesh.markers[kept] = mesh.markers[t];
        ++kept;
    }
    const std::size_t removed = mesh.triangles.size() - kept;
    mesh.triangles.resize(kept);
    if (markers) mesh.markers.resize(kept);
    return removed;
}

void removeUnusedVertices(TriangleMesh& mesh)
{
    std::vector<int> remap(mesh.vertices.size(), -1);
    for (const Triangle& t : mesh.triangles)
        for (int i : t) remap[i] = 0;
    int next = 0;
    std::vector<Vec3> vertices;
    vertices.reserve(std::size_t(std::count(remap.begin(), remap.end(), 0)));
    for (std::size_t v = 0; v < remap.size(); ++v)
        if (remap[v] == 0) {
            remap[v] = next++;
            vertices.push_back(mesh.vertices[v]);
        }
    for (Triangle& t : mesh.triangles)
        for (int& i : t) i = remap[i];
    mesh.vertices = std::move(vertices);
}

void flipOrientation(TriangleMesh& mesh)
{
    for (Triangle& t : mesh.triangles) std::swap(t[1], t[2]);
}

} // namespace myomesh
