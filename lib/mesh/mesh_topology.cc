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
    // Sort the (edge, triangle) list so triangles on one edge are adjacent.
    std::vector<std::pair<std::uint64_t, int>> edges;
    edges.reserve(3 * n);
    for (std::size_t t = 0; t < n; ++t)
        for (int k = 0; k < 3; ++k) {
            const std::uint64_t a = std::uint32_t(mesh.triangles[t][k]), b = std::uint32_t(mesh.triangles[t][(k + 1) % 3]);
            edges.push_back({std::min(a, b) << 32 | std::max(a, b), int(t)});
        }
    tbb::parallel_sort(edges.begin(), edges.end()); // pairs are distinct or equal: any sort gives one order
    for (std::size_t k = 1; k < edges.size(); ++k)
        if (edges[k].first == edges[k - 1].first) {
            const int a = findRoot(parent, edges[k].second), b = findRoot(parent, edges[k - 1].second);
            if (a != b) parent[std::max(a, b)] = std::min(a, b);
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
