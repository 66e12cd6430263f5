#include "mesh/surface_departure.h"

#include "core/error.h"
#include "mesh/triangle_bvh.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cmath>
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
    SurfaceDeparture d;
    d.vertices = from.vertices.size();
    if (from.vertices.empty()) return d;
    if (to.order().empty()) throw Error("mesh", "no triangles to measure the departure from");
    checkFinite(from);
    std::vector<double> distance(from.vertices.size());
    // Each query is sequential and depends on its vertex only: any split gives the same values.
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, distance.size(), 1024),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t i = r.begin(); i != r.end(); ++i)
                              distance[i] = to.nearest(from.vertices[i]).distance;
                      });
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

} // namespace myomesh
