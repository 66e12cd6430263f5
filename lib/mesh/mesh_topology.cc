#include "mesh/mesh_topology.h"

#include <algorithm>
#include <map>
#include <numeric>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

namespace myomesh {

namespace {

double signedVolume(const Vec3& a, const Vec3& b, const Vec3& c) { return (a | (b % c)) / 6.0; }

} // namespace

VertexTriangles vertexTriangles(const TriangleMesh& mesh)
{
    int top = -1;
    for (const Triangle& t : mesh.triangles)
        for (int v : t) top = std::max(top, v);
    VertexTriangles stars;
    stars.start.assign(std::max(mesh.vertices.size(), std::size_t(top + 1)) + 1, 0);
    const auto eachVertexOnce = [](const Triangle& t, auto&& use) {
        use(t[0]);
        if (t[1] != t[0]) use(t[1]);
        if (t[2] != t[0] && t[2] != t[1]) use(t[2]);
    };
    for (const Triangle& t : mesh.triangles) eachVertexOnce(t, [&](int v) { ++stars.start[std::size_t(v) + 1]; });
    std::partial_sum(stars.start.begin(), stars.start.end(), stars.start.begin());
    stars.triangles.resize(stars.start.back());
    std::vector<std::size_t> fill(stars.start.begin(), stars.start.end() - 1);
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
        eachVertexOnce(mesh.triangles[t], [&](int v) { stars.triangles[fill[std::size_t(v)]++] = int(t); });
    return stars;
}

std::vector<int> componentsOfSets(const ConcurrentDisjointSets& sets, int* count)
{
    // Every root is its set's smallest element: numbering the roots in order numbers the
    // components by their first triangle.
    const std::size_t n = sets.size();
    std::vector<int> component(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1 << 14), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t t = r.begin(); t != r.end(); ++t) component[t] = sets.find(int(t));
    });
    int next = 0;
    for (std::size_t t = 0; t < n; ++t) component[t] = component[t] == int(t) ? next++ : component[std::size_t(component[t])];
    if (count) *count = next;
    return component;
}

std::vector<int> triangleComponents(const TriangleMesh& mesh, int* count)
{
    const std::size_t n = mesh.triangles.size();
    // Triangle t shares its edge (a, b) with the triangles of a's that contain b (4 bytes a
    // corner, where sorting the edges took 16).
    const VertexTriangles stars = vertexTriangles(mesh);
    ConcurrentDisjointSets sets(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1 << 12), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t t = r.begin(); t != r.end(); ++t)
            for (int k = 0; k < 3; ++k) {
                const int a = mesh.triangles[t][k], b = mesh.triangles[t][(k + 1) % 3];
                // The rows are ascending: the edge's lowest triangle joins all the others.
                for (std::size_t i = stars.start[std::size_t(a)]; i < stars.start[std::size_t(a) + 1]; ++i) {
                    const int u = stars.triangles[i];
                    if (u == int(t)) continue;
                    const Triangle& o = mesh.triangles[std::size_t(u)];
                    // A repeated index (a == b) is an edge only of triangles that repeat it too.
                    if (a == b ? std::count(o.begin(), o.end(), a) < 2 : o[0] != b && o[1] != b && o[2] != b) continue;
                    if (u < int(t)) break;
                    sets.unite(int(t), u);
                }
            }
    });
    return componentsOfSets(sets, count);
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
