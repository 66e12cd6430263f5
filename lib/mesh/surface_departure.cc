#include "mesh/surface_departure.h"

#include "core/error.h"
#include "mesh/triangle_bvh.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace myomesh {

namespace {

void checkFinite(const TriangleMesh& mesh)
{
    for (std::size_t i = 0; i < mesh.vertices.size(); ++i)
        for (int k = 0; k < 3; ++k)
            if (!std::isfinite(mesh.vertices[i][k]))
                throw Error("mesh", "vertex " + std::to_string(i) + " has a non-finite coordinate");
}

/// Mean, 99th percentile and maximum of \p distance (sorted here).
SurfaceDeparture summarize(std::vector<double>& distance)
{
    SurfaceDeparture d;
    d.vertices = distance.size();
    if (distance.empty()) return d;
    tbb::parallel_sort(distance.begin(), distance.end());
    // Sum of the sorted values in a fixed split: the same rounding for any thread count.
    const double sum = tbb::parallel_deterministic_reduce(
        tbb::blocked_range<std::size_t>(0, distance.size(), 4096), 0.0,
        [&](const tbb::blocked_range<std::size_t>& r, double s) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) s += distance[i];
            return s;
        },
        [](double a, double b) { return a + b; });
    const std::size_t n = distance.size();
    d.mean = sum / double(n);
    d.max = distance.back();
    const double rank = 0.99 * double(n - 1);
    const std::size_t below = static_cast<std::size_t>(std::floor(rank));
    const std::size_t above = std::min(below + 1, n - 1);
    d.p99 = distance[below] + (rank - double(below)) * (distance[above] - distance[below]);
    return d;
}

/// Distances from the vertices \p which of \p from (all when null) to the surface of \p to,
/// into \p distance.
void nearestDistances(const TriangleMesh& from, const std::vector<std::size_t>* which, const TriangleBvh& to,
                      std::vector<double>& distance)
{
    const std::size_t n = which ? which->size() : from.vertices.size();
    // Each query is sequential and depends on its vertex only: any split gives the same values.
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t k = r.begin(); k != r.end(); ++k) {
            const std::size_t i = which ? (*which)[k] : k;
            distance[i] = to.nearest(from.vertices[i]).distance;
        }
    });
}

} // namespace

SurfaceDeparture surfaceDeparture(const TriangleMesh& from, const TriangleMesh& to)
{
    if (from.vertices.empty()) return {};
    if (to.triangles.empty()) throw Error("mesh", "no triangles to measure the departure from");
    checkFinite(to);
    checkTriangleIndices(to, "mesh");
    return surfaceDeparture(from, TriangleBvh(to));
}

SurfaceDeparture surfaceDeparture(const TriangleMesh& from, const TriangleBvh& to)
{
    if (from.vertices.empty()) return {};
    if (to.order().empty()) throw Error("mesh", "no triangles to measure the departure from");
    checkFinite(from);
    std::vector<double> distance(from.vertices.size());
    nearestDistances(from, nullptr, to, distance);
    return summarize(distance);
}

SurfaceDeparture surfaceDepartureInSlabs(const TriangleMesh& from, const TriangleMesh& to, int axis,
                                         const std::vector<double>& cuts, double reach)
{
    if (from.vertices.empty()) return {};
    if (to.triangles.empty()) throw Error("mesh", "no triangles to measure the departure from");
    checkFinite(from);
    checkFinite(to);
    checkTriangleIndices(to, "mesh");
    const double inf = std::numeric_limits<double>::infinity();
    auto x = [&](const Vec3& p) { return p[axis]; };
    std::vector<double> distance(from.vertices.size());
    std::vector<std::size_t> farther; // found beyond their slab's reach
    // Each vertex's slab, then the slabs' vertices in order: one pass, not one a slab.
    std::vector<int> slabOf(from.vertices.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, slabOf.size()), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i < r.end(); ++i)
            slabOf[i] = int(std::upper_bound(cuts.begin(), cuts.end(), x(from.vertices[i])) - cuts.begin());
    });
    std::vector<std::vector<std::size_t>> verticesOf(cuts.size() + 1);
    for (std::size_t i = 0; i < slabOf.size(); ++i) verticesOf[std::size_t(slabOf[i])].push_back(i);
    std::vector<int>().swap(slabOf);
    for (std::size_t k = 0; k <= cuts.size(); ++k) {
        const double lo = k == 0 ? -inf : cuts[k - 1], hi = k == cuts.size() ? inf : cuts[k];
        std::vector<std::size_t> which = std::move(verticesOf[k]);
        if (which.empty()) continue;
        const TriangleMesh part = submesh(to, trianglesAcross(to, axis, lo - reach, hi + reach));
        if (part.triangles.empty()) {
            farther.insert(farther.end(), which.begin(), which.end());
            continue;
        }
        nearestDistances(from, &which, TriangleBvh(part), distance);
        // A triangle left out lies wholly beyond lo - reach or hi + reach.
        for (std::size_t i : which) {
            const double xi = x(from.vertices[i]);
            if (distance[i] > std::min(xi - (lo - reach), (hi + reach) - xi)) farther.push_back(i);
        }
    }
    if (!farther.empty()) {
        std::sort(farther.begin(), farther.end());
        nearestDistances(from, &farther, TriangleBvh(to), distance);
    }
    return summarize(distance);
}

WrinkleArea wrinkleArea(const TriangleMesh& from, const TriangleBvh& to)
{
    WrinkleArea w;
    if (from.triangles.empty()) return w;
    if (to.order().empty()) throw Error("mesh", "no triangles to measure the wrinkles against");
    checkFinite(from);
    checkTriangleIndices(from, "mesh");
    const TriangleMesh& target = to.mesh();
    const std::size_t n = from.triangles.size();
    std::vector<double> area(n), flattened(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            const Triangle& t = from.triangles[i];
            const Vec3 a = from.vertices[std::size_t(t[0])], b = from.vertices[std::size_t(t[1])], c = from.vertices[std::size_t(t[2])];
            const Vec3 cross = OpenMesh::cross(b - a, c - a);
            const double twiceArea = cross.norm();
            area[i] = 0.5 * twiceArea;
            flattened[i] = 0;
            if (!(twiceArea > 0)) continue;
            const int j = to.nearest((a + b + c) / 3.0).triangle;
            const Triangle& u = target.triangles[std::size_t(j)];
            const Vec3 p = target.vertices[std::size_t(u[0])], q = target.vertices[std::size_t(u[1])], s = target.vertices[std::size_t(u[2])];
            const Vec3 m = OpenMesh::cross(q - p, s - p);
            const double lm = m.norm();
            flattened[i] = lm > 0 ? 0.5 * std::fabs(OpenMesh::dot(cross, m)) / lm : area[i];
        }
    });
    double total = 0, kept = 0; // fixed order: the same bits for any thread count
    for (std::size_t i = 0; i < n; ++i) total += area[i], kept += flattened[i];
    if (!(total > 0)) return w;
    const double ratio = std::min(1.0, kept / total);
    w.share = 1 - ratio;
    w.meanTiltDeg = std::acos(ratio) * 180 / 3.14159265358979323846;
    return w;
}

} // namespace myomesh
