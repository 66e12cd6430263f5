/// \file orient_mesh.cc
/// Consistent and outward orientation: a breadth-first walk over manifold edges per
/// component, then the sign of each closed component's volume (and its nesting).
#include "mesh/orient_mesh.h"

#include "core/error.h"

#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <deque>
#include <limits>
#include <vector>

namespace myomesh {

namespace {

/// One use of an undirected edge: triangle t's edge from corner k to corner k + 1.
struct EdgeUse {
    std::uint64_t key; ///< (min index << 32) | max index
    int triangle;
    std::uint8_t corner;
    bool forward; ///< runs from the lower index to the higher
    bool operator<(const EdgeUse& o) const
    {
        return key != o.key ? key < o.key : triangle != o.triangle ? triangle < o.triangle : corner < o.corner;
    }
};

struct Box {
    Vec3 lo{std::numeric_limits<double>::max()}, hi{-std::numeric_limits<double>::max()};
    void add(const Vec3& p)
    {
        for (int a = 0; a < 3; ++a) lo[a] = std::min(lo[a], p[a]), hi[a] = std::max(hi[a], p[a]);
    }
    bool contains(const Vec3& p) const
    {
        for (int a = 0; a < 3; ++a)
            if (p[a] < lo[a] || p[a] > hi[a]) return false;
        return true;
    }
};

/// Solid angle of triangle (a, b, c) seen from the origin (van Oosterom and Strackee).
double solidAngle(const Vec3& a, const Vec3& b, const Vec3& c)
{
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double numerator = OpenMesh::dot(a, OpenMesh::cross(b, c));
    const double denominator = la * lb * lc + OpenMesh::dot(a, b) * lc + OpenMesh::dot(a, c) * lb + OpenMesh::dot(b, c) * la;
    return 2.0 * std::atan2(numerator, denominator);
}

} // namespace

OrientReport orientMesh(TriangleMesh& mesh, const std::string& subject)
{
    checkTriangleIndices(mesh, subject);
    const std::size_t nt = mesh.triangles.size();
    OrientReport report;
    report.triangles = nt;
    if (nt == 0) return report;
    if (nt > std::size_t(std::numeric_limits<int>::max() / 3)) throw Error(subject, "too many triangles to orient");

    // Every edge use, grouped by edge (a total order: the same groups for any thread count).
    std::vector<EdgeUse> uses;
    uses.reserve(3 * nt);
    for (std::size_t t = 0; t < nt; ++t)
        for (int k = 0; k < 3; ++k) {
            const int a = mesh.triangles[t][std::size_t(k)], b = mesh.triangles[t][std::size_t((k + 1) % 3)];
            if (a == b) continue; // a repeated index is no edge
            const std::uint64_t lo = std::uint64_t(std::min(a, b)), hi = std::uint64_t(std::max(a, b));
            uses.push_back({lo << 32 | hi, int(t), std::uint8_t(k), a < b});
        }
    tbb::parallel_sort(uses.begin(), uses.end());

    // Neighbours through manifold edges: slot 3 t + k holds the triangle across corner k's
    // edge and whether both run through it the same way (then one of them must flip).
    std::vector<int> neighbour(3 * nt, -1);
    std::vector<char> sameWay(3 * nt, 0);
    std::vector<std::pair<std::size_t, std::size_t>> groups; // [begin, end) of each edge's uses
    for (std::size_t i = 0; i < uses.size();) {
        std::size_t j = i;
        while (j < uses.size() && uses[j].key == uses[i].key) ++j;
        groups.emplace_back(i, j);
        if (j - i > 2) ++report.nonManifoldEdges;
        if (j - i == 2 && uses[i].triangle != uses[i + 1].triangle) {
            const EdgeUse &x = uses[i], &y = uses[i + 1];
            const char same = x.forward == y.forward;
            neighbour[3 * std::size_t(x.triangle) + x.corner] = y.triangle;
            neighbour[3 * std::size_t(y.triangle) + y.corner] = x.triangle;
            sameWay[3 * std::size_t(x.triangle) + x.corner] = same;
            sameWay[3 * std::size_t(y.triangle) + y.corner] = same;
        }
        i = j;
    }

    // The walk: flip[t] relative to the component's first triangle.
    std::vector<int> component(nt, -1);
    std::vector<char> flip(nt, 0), conflict;
    std::vector<int> firstTriangle;
    std::deque<int> queue;
    for (std::size_t t0 = 0; t0 < nt; ++t0) {
        if (component[t0] >= 0) continue;
        const int c = int(firstTriangle.size());
        firstTriangle.push_back(int(t0));
        conflict.push_back(0);
        component[t0] = c;
        queue.push_back(int(t0));
        while (!queue.empty()) {
            const std::size_t t = std::size_t(queue.front());
            queue.pop_front();
            for (int k = 0; k < 3; ++k) {
                const int s = neighbour[3 * t + std::size_t(k)];
                if (s < 0) continue;
                const char expected = char(flip[t] ^ sameWay[3 * t + std::size_t(k)]);
                if (component[std::size_t(s)] < 0) {
                    component[std::size_t(s)] = c;
                    flip[std::size_t(s)] = expected;
                    queue.push_back(s);
                } else if (flip[std::size_t(s)] != expected) {
                    conflict[std::size_t(c)] = 1;
                }
            }
        }
    }
    const std::size_t nc = firstTriangle.size();
    report.components = nc;

    // Closed: every edge of the component has exactly two of its triangles.
    std::vector<char> open(nc, 0);
    for (const auto& [begin, end] : groups)
        for (std::size_t i = begin; i < end; ++i) {
            const int c = component[std::size_t(uses[i].triangle)];
            std::size_t inComponent = 0;
            for (std::size_t j = begin; j < end; ++j) inComponent += component[std::size_t(uses[j].triangle)] == c;
            if (inComponent != 2) open[std::size_t(c)] = 1;
        }

    // Per component: triangles, those the walk flips, the box, and the volume as walked.
    std::vector<std::size_t> size(nc, 0), flipped(nc, 0);
    std::vector<Box> boxes(nc);
    for (std::size_t t = 0; t < nt; ++t) {
        const std::size_t c = std::size_t(component[t]);
        ++size[c];
        flipped[c] += std::size_t(flip[t]);
        for (int k = 0; k < 3; ++k) boxes[c].add(mesh.vertices[std::size_t(mesh.triangles[t][std::size_t(k)])]);
    }
    std::vector<double> volume(nc, 0.0);
    for (std::size_t t = 0; t < nt; ++t) {
        const std::size_t c = std::size_t(component[t]);
        if (open[c] || conflict[c]) continue;
        const Vec3 ref = 0.5 * (boxes[c].lo + boxes[c].hi); // keeps the terms small far from the origin
        const Triangle& f = mesh.triangles[t];
        const Vec3 a = mesh.vertices[std::size_t(f[0])] - ref, b = mesh.vertices[std::size_t(f[1])] - ref,
                   d = mesh.vertices[std::size_t(f[2])] - ref;
        const double v = OpenMesh::dot(a, OpenMesh::cross(b, d)) / 6.0;
        volume[c] += flip[t] ? -v : v;
    }

    // Which way each component turns as a whole.
    std::vector<char> invert(nc, 0);
    for (std::size_t c = 0; c < nc; ++c) {
        if (open[c] || conflict[c]) {
            // No outside to point to: keep the orientation most of its triangles had.
            invert[c] = 2 * flipped[c] > size[c];
            report.openComponents += open[c];
            report.nonOrientableComponents += conflict[c];
            continue;
        }
        // The wall of a void (inside an odd number of other closed surfaces) points into the void.
        const Triangle& f = mesh.triangles[std::size_t(firstTriangle[c])];
        const Vec3 p = (mesh.vertices[std::size_t(f[0])] + mesh.vertices[std::size_t(f[1])] +
                        mesh.vertices[std::size_t(f[2])]) / 3.0;
        int enclosing = 0;
        for (std::size_t d = 0; d < nc; ++d) {
            if (d == c || open[d] || conflict[d] || !boxes[d].contains(p)) continue;
            double angle = 0.0;
            for (std::size_t t = std::size_t(firstTriangle[d]); t < nt; ++t) {
                if (std::size_t(component[t]) != d) continue;
                const Triangle& g = mesh.triangles[t];
                const double w = solidAngle(mesh.vertices[std::size_t(g[0])] - p, mesh.vertices[std::size_t(g[1])] - p,
                                            mesh.vertices[std::size_t(g[2])] - p);
                angle += flip[t] ? -w : w;
            }
            enclosing += std::abs(angle) > 2.0 * M_PI; // winding number +-1 inside, 0 outside
        }
        const bool isVoid = enclosing % 2 == 1;
        report.voidComponents += isVoid;
        invert[c] = isVoid ? volume[c] > 0.0 : volume[c] < 0.0;
        report.flippedComponents += invert[c];
    }

    for (std::size_t t = 0; t < nt; ++t) {
        if (!(flip[t] ^ invert[std::size_t(component[t])])) continue;
        std::swap(mesh.triangles[t][1], mesh.triangles[t][2]);
        ++report.flippedTriangles;
    }
    return report;
}

nlohmann::json orientReportJson(const OrientReport& r)
{
    return {{"triangles", r.triangles},
            {"flipped_triangles", r.flippedTriangles},
            {"components", r.components},
            {"flipped_components", r.flippedComponents},
            {"void_components", r.voidComponents},
            {"open_components", r.openComponents},
            {"non_orientable_components", r.nonOrientableComponents},
            {"nonmanifold_edges", r.nonManifoldEdges}};
}

Warnings orientWarnings(const OrientReport& r, const std::string& subject)
{
    Warnings warnings;
    if (r.nonOrientableComponents > 0)
        warnings.push_back({subject, std::to_string(r.nonOrientableComponents) +
                                         " components cannot be oriented consistently (non-orientable, like a Moebius "
                                         "band): some of their edges stay inconsistently oriented and they enclose no volume"});
    if (r.openComponents > 0)
        warnings.push_back({subject, std::to_string(r.openComponents) +
                                         " components are open (boundary edges): oriented consistently, but they have no "
                                         "inside, so which side is out was kept from most of their triangles"});
    if (r.nonManifoldEdges > 0)
        warnings.push_back({subject, std::to_string(r.nonManifoldEdges) +
                                         " non-manifold edges (three or more triangles): the orientation is not carried "
                                         "across them, each side was oriented on its own"});
    return warnings;
}

} // namespace myomesh
