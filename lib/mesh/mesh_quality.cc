#include "mesh/mesh_quality.h"

#include "core/xml_escape.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "mesh/mesh_topology.h"
#include "mesh/triangle_bvh.h"
#include "mesh/triangle_intersection.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

namespace myomesh {

namespace {

constexpr std::size_t kGrain = 4096; // fixed grain: deterministic reductions

void checkIndices(const TriangleMesh& mesh) { checkTriangleIndices(mesh, "mesh"); }

/// The corner angle at \p a of triangle (a, b, c), in degrees; atan2 of the cross and dot
/// products stays accurate near 0 and 180 degrees, where acos does not.
inline double cornerAngleDeg(const Vec3& a, const Vec3& b, const Vec3& c)
{
    Vec3 u = b - a, w = c - a;
    // Each edge scaled by its largest component first: the products stay finite for any
    // finite coordinates.
    const double su = u.max_abs(), sw = w.max_abs();
    if (su > 0.0) u /= su;
    if (sw > 0.0) w /= sw;
    return std::atan2(OpenMesh::cross(u, w).norm(), OpenMesh::dot(u, w)) * (180.0 / M_PI);
}

/// The 1-degree histogram bin of \p angle: compared as a double first, so that no value
/// (not even a NaN, which lands in bin 0) reaches an undefined conversion.
inline std::size_t angleBin(double angle) { return angle >= 1.0 ? std::size_t(std::min(angle, 179.0)) : 0; }

/// Per-triangle sums, joined in a fixed order (parallel_deterministic_reduce) so that the
/// floating-point totals do not depend on the number of threads.
struct TriangleSums {
    double minAngle = std::numeric_limits<double>::infinity();
    double maxAngle = -std::numeric_limits<double>::infinity();
    std::size_t below15 = 0, above150 = 0, degenerate = 0;
    double area = 0, volume = 0;
    std::array<std::size_t, 180> histogram{};

    void join(const TriangleSums& o)
    {
        minAngle = std::min(minAngle, o.minAngle);
        maxAngle = std::max(maxAngle, o.maxAngle);
        below15 += o.below15;
        above150 += o.above150;
        degenerate += o.degenerate;
        area += o.area;
        volume += o.volume;
        for (std::size_t k = 0; k < histogram.size(); ++k) histogram[k] += o.histogram[k];
    }
};

/// A reference point for the volume sum: the box centre keeps the terms small for meshes far
/// from the origin (the sum does not depend on it for closed meshes).
Vec3 referencePoint(const TriangleMesh& mesh)
{
    if (mesh.vertices.empty()) return Vec3(0, 0, 0);
    Vec3 lo = mesh.vertices[0], hi = lo;
    for (const Vec3& p : mesh.vertices) {
        lo.minimize(p);
        hi.maximize(p);
    }
    return 0.5 * (lo + hi);
}

TriangleSums triangleSums(const TriangleMesh& mesh)
{
    const Vec3 ref = referencePoint(mesh);
    return tbb::parallel_deterministic_reduce(
        tbb::blocked_range<std::size_t>(0, mesh.triangles.size(), kGrain), TriangleSums(),
        [&](const tbb::blocked_range<std::size_t>& r, TriangleSums s) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                const Triangle& t = mesh.triangles[i];
                const Vec3& a = mesh.vertices[std::size_t(t[0])];
                const Vec3& b = mesh.vertices[std::size_t(t[1])];
                const Vec3& c = mesh.vertices[std::size_t(t[2])];
                const double angles[3] = {cornerAngleDeg(a, b, c), cornerAngleDeg(b, c, a), cornerAngleDeg(c, a, b)};
                for (double angle : angles) {
                    s.minAngle = std::min(s.minAngle, angle);
                    s.maxAngle = std::max(s.maxAngle, angle);
                    s.below15 += angle < 15.0;
                    s.above150 += angle > 150.0;
                    s.histogram[angleBin(angle)] += 1;
                }
                s.area += 0.5 * OpenMesh::cross(b - a, c - a).norm();
                s.volume += OpenMesh::dot(a - ref, OpenMesh::cross(b - ref, c - ref)) / 6.0;
                s.degenerate += isDegenerateTriangle(a, b, c);
            }
            return s;
        },
        [](TriangleSums x, const TriangleSums& y) {
            x.join(y);
            return x;
        });
}

/// How often triangle \p s has the edge {a, b} (a != b): twice for (a, b, a). \p forward
/// gets the uses that run from a to b.
inline int edgeUses(const Triangle& s, int a, int b, int& forward)
{
    int n = 0;
    for (int k = 0; k < 3; ++k) {
        const int x = s[std::size_t(k)], y = s[std::size_t((k + 1) % 3)];
        n += (x == a && y == b) || (x == b && y == a);
        forward += x == a && y == b;
    }
    return n;
}

/// Edge counts (boundary, non-manifold), edge-connected components and the genus. An edge
/// is a pair of distinct indices; the triangles using it are found among one end's
/// triangles (vertex stars: 4 bytes a corner, where sorting the edges took 12).
void topology(const TriangleMesh& mesh, MeshQuality& q)
{
    const std::size_t nt = mesh.triangles.size();
    const auto& triangles = mesh.triangles;
    const VertexTriangles stars = vertexTriangles(mesh);
    ConcurrentDisjointSets sets(nt);
    // Each edge is counted by its lowest triangle, at that triangle's first use of it: the
    // edges and the boundary edges each triangle counts (2 bits each), and the totals.
    std::vector<std::uint8_t> counted(nt, 0);
    struct EdgeCounts {
        std::size_t boundary = 0, nonmanifold = 0, inconsistent = 0;
    };
    const EdgeCounts totals = tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, nt, 1 << 12), EdgeCounts(),
        [&](const tbb::blocked_range<std::size_t>& r, EdgeCounts c) {
            for (std::size_t t = r.begin(); t != r.end(); ++t) {
                const Triangle& f = triangles[t];
                int edges = 0, boundary = 0;
                for (int k = 0; k < 3; ++k) {
                    const int a = f[std::size_t(k)], b = f[std::size_t((k + 1) % 3)];
                    if (a == b) continue; // a repeated index is no edge
                    // (a, b, a) has the edge twice: count it at the first.
                    bool earlier = false;
                    for (int j = 0; j < k; ++j) {
                        const int x = f[std::size_t(j)], y = f[std::size_t((j + 1) % 3)];
                        earlier = earlier || (x == a && y == b) || (x == b && y == a);
                    }
                    if (earlier) continue;
                    // The rows are ascending: a lower triangle with the edge counts it and
                    // joins its other triangles, this one included.
                    int uses = 0, forward = 0;
                    bool lowest = true;
                    for (std::size_t i = stars.start[std::size_t(a)]; i < stars.start[std::size_t(a) + 1] && lowest; ++i) {
                        const int s = stars.triangles[i];
                        const int n = edgeUses(triangles[std::size_t(s)], a, b, forward);
                        if (n == 0) continue;
                        lowest = s >= int(t);
                        uses += n;
                        if (s > int(t)) sets.unite(int(t), s);
                    }
                    if (!lowest) continue;
                    ++edges;
                    if (uses == 1) ++boundary, ++c.boundary;
                    if (uses > 2) ++c.nonmanifold;
                    if (uses == 2 && forward != 1) ++c.inconsistent; // both a -> b, or both b -> a
                }
                counted[t] = std::uint8_t(edges | boundary << 2);
            }
            return c;
        },
        [](EdgeCounts x, const EdgeCounts& y) {
            x.boundary += y.boundary;
            x.nonmanifold += y.nonmanifold;
            x.inconsistent += y.inconsistent;
            return x;
        });
    q.boundaryEdges = totals.boundary;
    q.nonmanifoldEdges = totals.nonmanifold;
    q.inconsistentEdges = totals.inconsistent;

    // V, E, F and boundary edges of each component.
    int count = 0;
    const std::vector<int> component = componentsOfSets(sets, &count);
    q.components = std::size_t(count);
    std::vector<long> V(std::size_t(count), 0), E(std::size_t(count), 0), F(std::size_t(count), 0),
        boundary(std::size_t(count), 0);
    for (std::size_t t = 0; t < nt; ++t) {
        const std::size_t c = std::size_t(component[t]);
        ++F[c];
        E[c] += counted[t] & 3;
        boundary[c] += counted[t] >> 2;
    }
    // A vertex counts once in every component it belongs to (components may share vertices).
    for (std::size_t v = 0; v + 1 < stars.start.size(); ++v)
        for (std::size_t i = stars.start[v]; i < stars.start[v + 1]; ++i) {
            const int c = component[std::size_t(stars.triangles[i])];
            bool seen = false;
            for (std::size_t j = stars.start[v]; j < i && !seen; ++j) seen = component[std::size_t(stars.triangles[j])] == c;
            if (!seen) ++V[std::size_t(c)];
        }

    q.genus = 0;
    for (std::size_t c = 0; c < std::size_t(count); ++c)
        if (boundary[c] == 0) q.genus += (2 - (V[c] - E[c] + F[c])) / 2;
}

/// Calls \p found(i, j) (i < j) for every intersecting pair, from several threads;
/// \p Reduce folds per-range results in a thread-count independent way.
template <typename Value, typename Found, typename Join>
Value reduceIntersectingPairs(const TriangleMesh& mesh, const TriangleBvh& bvh, Value identity, Found found, Join join)
{
    const std::size_t n = mesh.triangles.size();
    std::vector<char> degenerate(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            const Triangle& t = mesh.triangles[i];
            degenerate[i] = isDegenerateTriangle(mesh.vertices[std::size_t(t[0])], mesh.vertices[std::size_t(t[1])],
                                                 mesh.vertices[std::size_t(t[2])]);
        }
    });
    const std::vector<int>& order = bvh.order();
    // Walk the triangles in BVH order: neighbours in space are neighbours in memory.
    return tbb::parallel_deterministic_reduce(
        tbb::blocked_range<std::size_t>(0, n, 1024), identity,
        [&](const tbb::blocked_range<std::size_t>& r, Value value) {
            for (std::size_t k = r.begin(); k != r.end(); ++k) {
                const int i = order[k];
                if (degenerate[std::size_t(i)]) continue;
                bvh.query(bvh.box(i), [&](int j) {
                    if (j <= i || degenerate[std::size_t(j)]) return;
                    if (meshTrianglesIntersect(mesh.vertices, mesh.triangles[std::size_t(i)],
                                               mesh.triangles[std::size_t(j)]))
                        found(value, i, j);
                });
            }
            return value;
        },
        join);
}

std::size_t countSelfIntersections(const TriangleMesh& mesh)
{
    return reduceIntersectingPairs(
        mesh, TriangleBvh(mesh), std::size_t(0), [](std::size_t& count, int, int) { ++count; },
        [](std::size_t a, std::size_t b) { return a + b; });
}

std::vector<std::pair<int, int>> sortedIntersectingPairs(const TriangleMesh& mesh, const TriangleBvh& bvh)
{
    using Pairs = std::vector<std::pair<int, int>>;
    Pairs pairs = reduceIntersectingPairs(
        mesh, bvh, Pairs(), [](Pairs& p, int i, int j) { p.emplace_back(i, j); },
        [](Pairs a, const Pairs& b) {
            a.insert(a.end(), b.begin(), b.end());
            return a;
        });
    std::sort(pairs.begin(), pairs.end());
    return pairs;
}


} // namespace

double enclosedVolume(const TriangleMesh& mesh)
{
    checkIndices(mesh);
    const Vec3 ref = referencePoint(mesh);
    return tbb::parallel_deterministic_reduce(
        tbb::blocked_range<std::size_t>(0, mesh.triangles.size(), kGrain), 0.0,
        [&](const tbb::blocked_range<std::size_t>& r, double v) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                const Triangle& t = mesh.triangles[i];
                const Vec3& a = mesh.vertices[std::size_t(t[0])];
                const Vec3& b = mesh.vertices[std::size_t(t[1])];
                const Vec3& c = mesh.vertices[std::size_t(t[2])];
                v += OpenMesh::dot(a - ref, OpenMesh::cross(b - ref, c - ref)) / 6.0;
            }
            return v;
        },
        [](double a, double b) { return a + b; });
}

std::vector<std::pair<int, int>> findSelfIntersections(const TriangleMesh& mesh)
{
    checkIndices(mesh);
    return sortedIntersectingPairs(mesh, TriangleBvh(mesh));
}

std::vector<std::pair<int, int>> findSelfIntersections(const TriangleMesh& mesh, const TriangleBvh& bvh)
{
    if (&bvh.mesh() != &mesh) throw Error("mesh", "findSelfIntersections needs the tree of the mesh itself");
    checkIndices(mesh);
    return sortedIntersectingPairs(mesh, bvh);
}

MeshQuality computeMeshQuality(const TriangleMesh& mesh, const MeshQualityOptions& options)
{
    checkIndices(mesh);
    MeshQuality q;
    q.vertices = mesh.vertices.size();
    q.triangles = mesh.triangles.size();
    TriangleSums sums;
    // The topology's serial parts (the vertex stars, the counts per component) beside the sums.
    tbb::parallel_invoke([&] { sums = triangleSums(mesh); }, [&] { topology(mesh, q); });
    if (q.triangles > 0) {
        q.minAngleDeg = sums.minAngle;
        q.maxAngleDeg = sums.maxAngle;
    }
    q.anglesBelow15 = sums.below15;
    q.anglesAbove150 = sums.above150;
    q.area = sums.area;
    q.volume = sums.volume;
    q.degenerateTriangles = sums.degenerate;
    q.angleHistogram.assign(sums.histogram.begin(), sums.histogram.end());
    if (options.selfIntersections) q.selfIntersections = countSelfIntersections(mesh);
    return q;
}

std::string volumeUnavailableReason(const MeshQuality& q)
{
    std::vector<std::string> reasons;
    if (q.triangles == 0) reasons.push_back("no triangles");
    if (q.boundaryEdges > 0) reasons.push_back("open surface (" + std::to_string(q.boundaryEdges) + " boundary edges)");
    if (q.nonmanifoldEdges > 0) reasons.push_back(std::to_string(q.nonmanifoldEdges) + " non-manifold edges");
    if (q.inconsistentEdges > 0)
        reasons.push_back("triangles not consistently oriented (" + std::to_string(q.inconsistentEdges) +
                          " inconsistent edges; improve --reorient fixes that)");
    std::string text;
    for (std::size_t i = 0; i < reasons.size(); ++i) text += (i ? "; " : "") + reasons[i];
    return text;
}

nlohmann::json qualityJson(const MeshQuality& q)
{
    nlohmann::json j;
    j["vertices"] = q.vertices;
    j["triangles"] = q.triangles;
    j["min_angle_deg"] = q.minAngleDeg;
    j["max_angle_deg"] = q.maxAngleDeg;
    j["angles_below_15"] = q.anglesBelow15;
    j["angles_above_150"] = q.anglesAbove150;
    j["boundary_edges"] = q.boundaryEdges;
    j["nonmanifold_edges"] = q.nonmanifoldEdges;
    j["inconsistent_edges"] = q.inconsistentEdges;
    j["self_intersections"] = q.selfIntersections;
    j["components"] = q.components;
    j["genus"] = q.genus;
    j["area"] = q.area;
    // A number that is no volume would be read as one (MCell, the report): null and why.
    const std::string unavailable = volumeUnavailableReason(q);
    if (unavailable.empty()) {
        j["volume"] = q.volume;
    } else {
        j["volume"] = nullptr;
        j["volume_unavailable"] = unavailable;
    }
    j["degenerate_triangles"] = q.degenerateTriangles;
    return j;
}

Warnings meshQualityWarnings(const MeshQuality& q, const std::string& subject)
{
    Warnings warnings;
    auto figure = [](double v) {
        char text[32];
        std::snprintf(text, sizeof text, "%.6g", v);
        return std::string(text);
    };
    if (q.inconsistentEdges > 0)
        warnings.push_back({subject, std::to_string(q.inconsistentEdges) +
                                         " inconsistently oriented edges (two triangles run through each in the same "
                                         "direction): the triangles are not consistently oriented, so the volume (" +
                                         figure(q.volume) + " nm^3) and the normals are not meaningful; orient the "
                                         "triangles consistently before improve, tetmesh or MCell (improve --reorient)"});
    if (q.boundaryEdges > 0)
        warnings.push_back({subject, "open surface: " + std::to_string(q.boundaryEdges) +
                                         " boundary edges (holes), so the volume is not meaningful; improve and "
                                         "tetmesh need a closed surface"});
    if (q.nonmanifoldEdges > 0)
        warnings.push_back({subject, std::to_string(q.nonmanifoldEdges) +
                                         " non-manifold edges (used by more than two triangles); improve and tetmesh "
                                         "need a manifold surface"});
    if (volumeUnavailableReason(q).empty() && q.volume < 0.0)
        warnings.push_back({subject, "the normals point inward (enclosed volume " + figure(q.volume) +
                                         " nm^3 < 0): MCell and TetGen take the other side for the inside; improve "
                                         "--reorient turns them outward"});
    return warnings;
}

void writeAngleHistogramCsv(const std::string& path, const MeshQuality& quality, const Provenance& provenance)
{
    std::string summary = provenance.summary() + " " + provenance.toJson();
    std::replace(summary.begin(), summary.end(), '\n', ' ');
    std::ostringstream out;
    out << "# " << summary << "\nangle_deg_low,angle_deg_high,count\n";
    for (std::size_t k = 0; k < quality.angleHistogram.size(); ++k)
        out << k << ',' << k + 1 << ',' << quality.angleHistogram[k] << '\n';
    writeFileAtomically(path, out.str());
}

void writeAngleHistogramSvg(const std::string& path, const MeshQuality& quality, const std::string& title)
{
    // Plot area 720 x 300 px, one 4 px bar per degree; y axis scaled to the largest bin.
    const double left = 70, top = 40, width = 720, height = 300;
    std::size_t peak = 0;
    for (std::size_t c : quality.angleHistogram) peak = std::max(peak, c);
    const double scale = peak > 0 ? height / double(peak) : 0;
    const double barWidth = width / 180.0;
    std::ostringstream out;
    out << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
        << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << left + width + 30 << "\" height=\""
        << top + height + 60 << "\" font-family=\"sans-serif\" font-size=\"12\">\n"
        << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
        << "<text x=\"" << left + width / 2 << "\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">"
        << xmlEscape(title) << "</text>\n";
    for (std::size_t k = 0; k < quality.angleHistogram.size(); ++k) {
        const std::size_t c = quality.angleHistogram[k];
        if (c == 0) continue;
        const double h = double(c) * scale;
        out << "<rect x=\"" << left + double(k) * barWidth << "\" y=\"" << top + height - h << "\" width=\""
            << barWidth << "\" height=\"" << h << "\" fill=\"steelblue\"><title>" << k << "-" << k + 1
            << " deg: " << c << "</title></rect>\n";
    }
    // Axes, ticks every 30 degrees and at 0, half and full peak count.
    out << "<line x1=\"" << left << "\" y1=\"" << top + height << "\" x2=\"" << left + width << "\" y2=\""
        << top + height << "\" stroke=\"black\"/>\n"
        << "<line x1=\"" << left << "\" y1=\"" << top << "\" x2=\"" << left << "\" y2=\"" << top + height
        << "\" stroke=\"black\"/>\n";
    for (int deg = 0; deg <= 180; deg += 30) {
        const double x = left + deg * barWidth;
        out << "<line x1=\"" << x << "\" y1=\"" << top + height << "\" x2=\"" << x << "\" y2=\"" << top + height + 5
            << "\" stroke=\"black\"/>\n"
            << "<text x=\"" << x << "\" y=\"" << top + height + 18 << "\" text-anchor=\"middle\">" << deg
            << "</text>\n";
    }
    for (int k = 0; k <= 2; ++k) {
        const std::size_t value = peak * std::size_t(k) / 2;
        const double y = top + height - double(value) * scale;
        out << "<line x1=\"" << left - 5 << "\" y1=\"" << y << "\" x2=\"" << left << "\" y2=\"" << y
            << "\" stroke=\"black\"/>\n"
            << "<text x=\"" << left - 8 << "\" y=\"" << y + 4 << "\" text-anchor=\"end\">" << value << "</text>\n";
    }
    out << "<text x=\"" << left + width / 2 << "\" y=\"" << top + height + 40
        << "\" text-anchor=\"middle\">corner angle (degrees)</text>\n"
        << "<text x=\"18\" y=\"" << top + height / 2 << "\" text-anchor=\"middle\" transform=\"rotate(-90 18 "
        << top + height / 2 << ")\">corners</text>\n"
        << "</svg>\n";
    writeFileAtomically(path, out.str());
}

} // namespace myomesh
