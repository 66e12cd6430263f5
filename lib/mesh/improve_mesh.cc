#include "mesh/improve_mesh.h"
#include "mesh/improve_mesh_piece.h"

#include "core/error.h"
#include "mesh/collect_garbage.h"
#include "mesh/half_edge_mesh.h"
#include "mesh/mesh_quality.h"
#include "mesh/triangle_bvh.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/parallel_reduce.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <future>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace myomesh {
namespace {

using VH = OpenMesh::VertexHandle;
using FH = OpenMesh::FaceHandle;
using HH = OpenMesh::HalfedgeHandle;
using EH = OpenMesh::EdgeHandle;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180;

double angleBetween(const Vec3& u, const Vec3& v) { return std::atan2(OpenMesh::cross(u, v).norm(), OpenMesh::dot(u, v)); }

/// Normalised corner quality: 1 exactly at the min or max angle target, above 1 inside,
/// so "every corner >= 1" is the stopping test and one number ranks flips and moves.
struct AngleScale {
    double minAngle, maxAngle; // radians
    double corner(double a) const { return std::min(a / minAngle, (kPi - a) / (kPi - maxAngle)); }
    double triangle(const Vec3& a, const Vec3& b, const Vec3& c) const
    {
        const double A = angleBetween(b - a, c - a), B = angleBetween(c - b, a - b);
        return std::min({corner(A), corner(B), corner(kPi - A - B)});
    }
    /// "triangle(a, b, c) >= q" from the corners' cosines, without the arc tangents: most
    /// triangles of a good mesh pass, and the passes need only the verdict for them.
    struct Bound {
        double cosMin, cosMax; // every corner's cosine must lie in [cosMax, cosMin]
    };
    Bound bound(double q) const
    {
        const double lo = q * minAngle, hi = kPi - q * (kPi - maxAngle);
        if (!(lo <= hi)) return {-2, 2}; // no triangle qualifies
        return {std::cos(lo), std::cos(hi)};
    }
    static bool cornerWithin(const Vec3& u, const Vec3& v, const Bound& b)
    {
        const double l = u.norm() * v.norm(), d = OpenMesh::dot(u, v);
        return l > 0 && d <= b.cosMin * l && d >= b.cosMax * l;
    }
    static bool within(const Vec3& a, const Vec3& b, const Vec3& c, const Bound& q)
    {
        return cornerWithin(b - a, c - a, q) && cornerWithin(c - b, a - b, q) && cornerWithin(a - c, b - c, q);
    }
};

void triangleAngles(const Vec3& a, const Vec3& b, const Vec3& c, double& lo, double& hi)
{
    const double A = angleBetween(b - a, c - a), B = angleBetween(c - b, a - b), C = kPi - A - B;
    lo = std::min({lo, A, B, C});
    hi = std::max({hi, A, B, C});
}

Vec3 faceCross(const Vec3& a, const Vec3& b, const Vec3& c) { return OpenMesh::cross(b - a, c - a); }

// ---------------------------------------------------------------------------------------
// Validation: everything OpenMesh's add_face would silently mangle is an error with counts.

void validateSurface(const TriangleMesh& mesh, const std::string& subject)
{
    if (mesh.triangles.empty()) throw Error(subject, "empty mesh: no triangles to improve");
    if (!mesh.markers.empty() && mesh.markers.size() != mesh.triangles.size())
        throw Error(subject, "has " + std::to_string(mesh.markers.size()) + " markers for " +
                                 std::to_string(mesh.triangles.size()) + " triangles");
    const long n = static_cast<long>(mesh.vertices.size());
    std::size_t badIndex = 0, degenerate = 0, nonFinite = 0;
    for (const Triangle& t : mesh.triangles) {
        if (t[0] < 0 || t[1] < 0 || t[2] < 0 || t[0] >= n || t[1] >= n || t[2] >= n) ++badIndex;
        else if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) ++degenerate;
    }
    for (const Vec3& p : mesh.vertices)
        if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) ++nonFinite;
    if (badIndex || degenerate || nonFinite)
        throw Error(subject, std::to_string(badIndex) + " triangles with vertex indices out of range, " +
                                 std::to_string(degenerate) + " with a repeated vertex, " +
                                 std::to_string(nonFinite) + " non-finite vertex coordinates");

    // Directed edges sorted by undirected key: counts give boundary / non-manifold /
    // inconsistently oriented edges.
    struct DirEdge {
        int lo, hi;
        bool forward;
    };
    std::vector<DirEdge> edges;
    edges.reserve(mesh.triangles.size() * 3);
    for (const Triangle& t : mesh.triangles)
        for (int k = 0; k < 3; ++k) {
            const int a = t[k], b = t[(k + 1) % 3];
            edges.push_back({std::min(a, b), std::max(a, b), a < b});
        }
    // The counts do not depend on the order within a key: a parallel sort gives the same.
    tbb::parallel_sort(edges.begin(), edges.end(), [](const DirEdge& x, const DirEdge& y) {
        return x.lo != y.lo ? x.lo < y.lo : x.hi < y.hi;
    });
    std::size_t boundary = 0, nonManifold = 0, misoriented = 0;
    for (std::size_t i = 0; i < edges.size();) {
        std::size_t j = i;
        while (j < edges.size() && edges[j].lo == edges[i].lo && edges[j].hi == edges[i].hi) ++j;
        const std::size_t uses = j - i;
        if (uses == 1) ++boundary;
        else if (uses > 2) ++nonManifold;
        else if (edges[i].forward == edges[i + 1].forward) ++misoriented;
        i = j;
    }
    std::vector<DirEdge>().swap(edges); // 12 bytes a corner, freed before the corners' map
    if (boundary || nonManifold || misoriented)
        throw Error(subject, "not a closed oriented manifold surface: " + std::to_string(boundary) +
                                 " boundary edges (holes), " + std::to_string(nonManifold) +
                                 " non-manifold edges, " + std::to_string(misoriented) +
                                 " inconsistently oriented edges; repair the mesh before improving it");

    // Non-manifold vertices (two fans touching in one vertex): the corner map a -> b of the
    // triangles (v, a, b) around v must form one cycle.
    std::vector<int> start(n + 1, 0);
    for (const Triangle& t : mesh.triangles)
        for (int k = 0; k < 3; ++k) ++start[t[k] + 1];
    for (long v = 0; v < n; ++v) start[v + 1] += start[v];
    std::vector<std::pair<int, int>> corners(start[n]);
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (const Triangle& t : mesh.triangles)
        for (int k = 0; k < 3; ++k) corners[fill[t[k]]++] = {t[(k + 1) % 3], t[(k + 2) % 3]};
    const std::size_t nonManifoldVertices = tbb::parallel_reduce(
        tbb::blocked_range<long>(0, n), std::size_t(0),
        [&](const tbb::blocked_range<long>& r, std::size_t count) {
            std::vector<std::pair<int, int>> ring;
            for (long v = r.begin(); v < r.end(); ++v) {
                ring.assign(corners.begin() + start[v], corners.begin() + start[v + 1]);
                if (ring.empty()) continue;
                std::sort(ring.begin(), ring.end());
                int cur = ring[0].first;
                std::size_t steps = 0;
                do {
                    auto it = std::lower_bound(ring.begin(), ring.end(), std::make_pair(cur, std::numeric_limits<int>::min()));
                    cur = it->second; // exists: every edge is used twice, consistently oriented
                    ++steps;
                } while (cur != ring[0].first && steps <= ring.size());
                if (steps != ring.size()) ++count;
            }
            return count;
        },
        std::plus<>());
    if (nonManifoldVertices)
        throw Error(subject, "not a manifold surface: " + std::to_string(nonManifoldVertices) +
                                 " non-manifold vertices (surface sheets touching in a point); "
                                 "repair the mesh before improving it");
}

/// Whether the self-intersection guard's copy of the input (and its tree) serves the
/// departure: without refinement it is the input's used surface.
bool keepsInput(const ImproveOptions& o) { return o.measureDeparture && o.repairSelfIntersections && !o.refine; }

/// Above this many triangles the input's tree (about 80 bytes a triangle) is not kept
/// through the iterations but built again for the departure once the half-edge mesh is
/// gone: 4.5 GB less at the peak of a cell-wide network's 55 M triangles, a second build
/// (a second or so) below.
constexpr std::size_t kKeepInputTreeTriangles = 4000000;

// ---------------------------------------------------------------------------------------

/// The working state: the half-edge mesh plus per-pass flat arrays for the parallel parts.
class Improver {
public:
    /// \p frozen (a piece of a surface, improveMeshPiece): per input vertex, whether it stays.
    Improver(const TriangleMesh& input, const ImproveOptions& options, const std::vector<char>* frozen = nullptr)
        : o_(options), source_(input), frozenInput_(frozen)
    {
        scale_ = {options.targetMinAngleDeg * kDeg, options.targetMaxAngleDeg * kDeg};
        build(input);
    }

    ImproveReport run();
    /// The improved surface; \p origin (piece mode): per vertex, its input vertex or -1.
    void output(TriangleMesh& mesh, bool withMarkers, std::vector<int>* origin = nullptr);
    /// Piece mode: the absolute volume tolerance (the piece has no volume of its own).
    void setVolumeSlack(double slack) { volumeSlack_ = slack; }
    /// The input's intersecting pairs (piece mode, after run() with the guard).
    std::vector<std::pair<int, int>> takeInputPairs() { return std::move(inputPairs_); }
    /// The input's surface and its tree, when the guard kept them for the departure
    /// (keepsInput); null otherwise.
    void takeInput(std::unique_ptr<TriangleMesh>& input, std::unique_ptr<TriangleBvh>& tree)
    {
        input = std::move(input_);
        tree = std::move(inputTree_);
    }

private:
    /// mesh_ made afresh from \p input's used vertices and its triangles (with markers).
    void build(const TriangleMesh& input)
    {
        mesh_ = HalfEdgeMesh();
        mesh_.add_property(marker_);
        mesh_.add_property(prev_);
        if (frozenInput_) mesh_.add_property(origin_);
        std::vector<VH> handle(input.vertices.size());
        std::vector<char> used(input.vertices.size(), 0);
        for (const Triangle& t : input.triangles) used[t[0]] = used[t[1]] = used[t[2]] = 1;
        // A closed surface has 3/2 edges a face: no regrowing of OpenMesh's arrays.
        mesh_.reserve(static_cast<std::size_t>(std::count(used.begin(), used.end(), 1)), input.triangles.size() * 3 / 2,
                      input.triangles.size());
        for (std::size_t i = 0; i < input.vertices.size(); ++i)
            if (used[i]) {
                handle[i] = mesh_.add_vertex(input.vertices[i]);
                if (frozenInput_) mesh_.property(origin_, handle[i]) = static_cast<int>(i);
            }
        for (std::size_t i = 0; i < input.triangles.size(); ++i) {
            const Triangle& t = input.triangles[i];
            const FH f = mesh_.add_face(handle[t[0]], handle[t[1]], handle[t[2]]);
            if (!f.is_valid()) throw Error(o_.subject, "triangle " + std::to_string(i) + " cannot be added to a manifold surface");
            mesh_.property(marker_, f) = input.markers.empty() ? 0 : input.markers[i];
        }
    }
    /// The iterations and the final flip pass; \p guard: check (and repair) the
    /// self-intersections after each of them.
    void iterate(ImproveReport& report, bool guard);
    // Topology passes (sequential but for coarsening: deterministic, cheap beside smoothing).
    std::size_t flipPass();
    std::size_t collapseNeedles(double shortFactor);
    std::size_t splitCaps();
    std::size_t coarsenPass(double maxEdge);
    /// A fixed partition of the vertices for coarsening by part in parallel: slabs along the
    /// longest axis with about equal vertex counts, as many as the vertex count gives (never
    /// the thread count, so the result does not depend on it). A collapse of v onto u reads
    /// and writes only elements within v's 2-ring (OpenMesh's link test tags u's ring): when
    /// that lies in v's slab, collapses in two slabs never touch the same element; and they
    /// only join vertices of their slab, so the flags hold for the whole parallel part.
    struct Slabs {
        int count = 1;
        std::vector<int> of;                   ///< slab of each vertex
        std::vector<char> twoRingInside;       ///< the vertex's 2-ring lies in its slab
        std::vector<std::vector<int>> members; ///< per slab, the live vertices in index order
    };
    Slabs partitionIntoSlabs() const;
    std::size_t refinePass();
    // Geometry passes on flat arrays (parallel, deterministic).
    void buildRings();
    std::size_t smoothPass();
    void restoreVolume(double target);
    double volume() const;
    double minQuality(double* minAngle = nullptr, double* maxAngle = nullptr) const;
    // Self-intersection guard (on pos_ / faces_, which must match mesh_).
    std::vector<std::pair<int, int>> intersectingPairs() const;
    void rememberPositions(std::size_t fromVertex = 0)
    {
        for (std::size_t i = fromVertex; i < mesh_.n_vertices(); ++i) {
            const VH v(static_cast<int>(i));
            mesh_.property(prev_, v) = mesh_.point(v);
        }
    }
    bool repairIntersections(ImproveReport& report);
    /// stayOnInput: the point of the input surface nearest \p p (else \p p).
    Vec3 onInput(const Vec3& p) const { return o_.stayOnInput && inputTree_ ? inputTree_->nearest(p).point : p; }
    /// After the iterations that need it: the input and its tree go unless the departure
    /// takes them (keepsInput); above kKeepInputTreeTriangles the tree goes too.
    void releaseInput()
    {
        if (!keepsInput(o_)) input_.reset(), inputTree_.reset();
        else if (input_->triangles.size() > kKeepInputTreeTriangles) inputTree_.reset();
    }

    /// Piece mode: a vertex of the frozen rim or band (never moved, never removed).
    bool frozen(VH v) const
    {
        if (!frozenInput_) return false;
        const int o = mesh_.property(origin_, v);
        return o >= 0 && (*frozenInput_)[static_cast<std::size_t>(o)];
    }
    bool frozenAt(int v) const { return !frozenNow_.empty() && frozenNow_[static_cast<std::size_t>(v)]; }

    bool uniformMarker(VH v) const
    {
        int m = std::numeric_limits<int>::min();
        for (auto f = mesh_.cvf_iter(v); f.is_valid(); ++f) {
            const int k = mesh_.property(marker_, *f);
            if (m != std::numeric_limits<int>::min() && k != m) return false;
            m = k;
        }
        return true;
    }
    Vec3 P(VH v) const { return mesh_.point(v); }
    /// Geometric test of collapsing edge a->b with b placed at \p p: the faces that survive
    /// keep their normals within the turn limit; returns their worst quality (or -1).
    /// With \p clampAt, qualities above it count as clampAt: enough for tests against it,
    /// and most faces are then decided without the arc tangents.
    double collapseQuality(HH h, const Vec3& p, double maxTurnCos, double maxPlaneDistance, double* oldQuality,
                           const std::optional<double>& clampAt = std::nullopt) const;
    Vec3 vertexNormal(VH v) const
    {
        Vec3 n(0, 0, 0);
        for (auto f = mesh_.cvf_iter(v); f.is_valid(); ++f) n += faceNormalArea(*f);
        const double len = n.norm();
        return len > 0 ? n / len : n;
    }
    Vec3 faceNormalArea(FH f) const
    {
        auto it = mesh_.cfv_iter(f);
        const Vec3 a = P(*it), b = P(*++it), c = P(*++it);
        return faceCross(a, b, c);
    }
    double faceQuality(FH f) const
    {
        auto it = mesh_.cfv_iter(f);
        const Vec3 a = P(*it), b = P(*++it), c = P(*++it);
        return scale_.triangle(a, b, c);
    }

    const ImproveOptions& o_;
    const TriangleMesh& source_; ///< the input (unchanged until output): the start, rebuilt
    AngleScale scale_;
    HalfEdgeMesh mesh_;
    OpenMesh::FPropHandleT<int> marker_;
    OpenMesh::VPropHandleT<Vec3> prev_; ///< positions before the current iteration
    HalfEdgeMesh good_;                 ///< the last state with few enough intersections
    std::size_t allowedIntersections_ = 0, intersections_ = 0;
    // The input for the guard's count, on the heap: the tree points to it.
    std::unique_ptr<TriangleMesh> input_;
    std::unique_ptr<TriangleBvh> inputTree_;
    // Flat arrays: rings in CCW order, triangle (v, ring[i], ring[i+1]) is a face.
    std::vector<Vec3> pos_;
    std::vector<int> ringStart_, ring_;
    std::vector<std::array<int, 3>> faces_;
    std::vector<int> colourStart_, colourOrder_;
    // Piece mode (improveMeshPiece): the input's frozen flags, each vertex's input index,
    // the flags by current index (with the rings), the absolute volume tolerance.
    const std::vector<char>* frozenInput_ = nullptr;
    OpenMesh::VPropHandleT<int> origin_;
    std::vector<char> frozenNow_;
    double volumeSlack_ = -1; // < 0: a tenth of the tolerance times the input's volume
    std::vector<std::pair<int, int>> inputPairs_;
};

// ---------------------------------------------------------------------------------------
// Edge flips: raise the worse of the two triangles, keep the area, never across ridges,
// never onto an existing edge (that would make it non-manifold), keep valence >= 3.

std::size_t Improver::flipPass()
{
    const double ridgeCos = std::cos(o_.featureAngleDeg * kDeg);
    const AngleScale::Bound wellInside = scale_.bound(1.5);
    std::size_t flips = 0;
    // An edge's test reads its two faces, the valences of its ends and whether its opposite
    // vertices are joined; a flip of (a, b) into (c, d) changes those only for the edges of
    // the faces around a, b, c and d. Later passes test just the edges marked so since their
    // last test, which gives the same flips in the same order as testing every edge again.
    std::vector<char> dirty(mesh_.n_edges(), 1);
    auto markAround = [&](VH v) {
        for (auto f = mesh_.cvf_iter(v); f.is_valid(); ++f)
            for (auto e = mesh_.cfe_iter(*f); e.is_valid(); ++e) dirty[static_cast<std::size_t>(e->idx())] = 1;
    };
    for (int pass = 0; pass < 8; ++pass) {
        std::size_t flipsThisPass = 0;
        for (EH e : mesh_.edges()) {
            char& mark = dirty[static_cast<std::size_t>(e.idx())];
            if (!mark) continue;
            mark = 0;
            if (mesh_.status(e).deleted() || mesh_.is_boundary(e)) continue;
            const HH h0 = mesh_.halfedge_handle(e, 0), h1 = mesh_.halfedge_handle(e, 1);
            const FH f0 = mesh_.face_handle(h0), f1 = mesh_.face_handle(h1);
            if (mesh_.property(marker_, f0) != mesh_.property(marker_, f1)) continue;
            const VH va = mesh_.from_vertex_handle(h0), vb = mesh_.to_vertex_handle(h0);
            const VH vc = mesh_.to_vertex_handle(mesh_.next_halfedge_handle(h0));
            const VH vd = mesh_.to_vertex_handle(mesh_.next_halfedge_handle(h1));
            // A piece changes only faces at its free vertices (others belong to other pieces).
            if (frozenInput_ && frozen(va) && frozen(vb) && frozen(vc) && frozen(vd)) continue;
            // The quality test first: it is the cheapest and rejects most edges.
            const Vec3 a = P(va), b = P(vb), c = P(vc), d = P(vd);
            // Both well inside the target: not worth a flip.
            if (AngleScale::within(a, b, c, wellInside) && AngleScale::within(b, a, d, wellInside)) continue;
            const double oldQ = std::min(scale_.triangle(a, b, c), scale_.triangle(b, a, d));
            if (oldQ >= 1.5) continue;
            const double newQ = std::min(scale_.triangle(a, d, c), scale_.triangle(d, b, c));
            if (!(newQ > oldQ + 1e-9)) continue;
            if (!mesh_.is_flip_ok(e) || mesh_.valence(va) <= 3 || mesh_.valence(vb) <= 3) continue;
            const Vec3 n0 = faceCross(a, b, c), n1 = faceCross(b, a, d);
            const Vec3 m0 = faceCross(a, d, c), m1 = faceCross(d, b, c);
            const double oldArea = n0.norm() + n1.norm(), newArea = m0.norm() + m1.norm();
            if (!(newArea <= 1.001 * oldArea && oldArea <= 1.001 * newArea)) continue;
            // Ridge test only where both normals mean something (not on slivers).
            if (oldQ > 0.1 && OpenMesh::dot(n0, n1) < ridgeCos * n0.norm() * n1.norm()) continue;
            const Vec3 up = n0 + n1;
            if (OpenMesh::dot(m0, up) <= 0 || OpenMesh::dot(m1, up) <= 0 ||
                OpenMesh::dot(m0, m1) < ridgeCos * m0.norm() * m1.norm())
                continue;
            mesh_.flip(e);
            for (VH v : {va, vb, vc, vd}) markAround(v);
            ++flipsThisPass;
        }
        flips += flipsThisPass;
        if (flipsThisPass == 0) break;
    }
    return flips;
}

// ---------------------------------------------------------------------------------------
// Collapses.

double Improver::collapseQuality(HH h, const Vec3& p, double maxTurnCos, double maxPlaneDistance, double* oldQuality,
                                 const std::optional<double>& clampAt) const
{
    const AngleScale::Bound enough = scale_.bound(clampAt.value_or(0));
    auto quality = [&](const Vec3& a, const Vec3& b, const Vec3& c) {
        if (!clampAt) return scale_.triangle(a, b, c);
        return AngleScale::within(a, b, c, enough) ? *clampAt : std::min(*clampAt, scale_.triangle(a, b, c));
    };
    const VH va = mesh_.from_vertex_handle(h), vb = mesh_.to_vertex_handle(h);
    double newQ = std::numeric_limits<double>::max(), oldQ = newQ;
    for (VH v : {va, vb})
        for (auto f = mesh_.cvf_iter(v); f.is_valid(); ++f) {
            // Faces around b are visited twice when also around a; harmless for a min.
            std::array<Vec3, 3> before, after;
            int k = 0;
            bool hasA = false, hasB = false;
            for (auto u = mesh_.cfv_iter(*f); u.is_valid(); ++u, ++k) {
                before[k] = P(*u);
                hasA |= *u == va;
                hasB |= *u == vb;
                after[k] = (*u == va || *u == vb) ? p : before[k];
            }
            oldQ = std::min(oldQ, quality(before[0], before[1], before[2]));
            const Vec3 n0 = faceCross(before[0], before[1], before[2]);
            // Shape error: distance of the new point from the planes of the old faces.
            const double l0n = n0.norm();
            if (l0n > 0 && std::fabs(OpenMesh::dot(p - before[0], n0)) > maxPlaneDistance * l0n) return -1;
            if (hasA && hasB) continue; // removed by the collapse
            const Vec3 n1 = faceCross(after[0], after[1], after[2]);
            const double l0 = n0.norm(), l1 = n1.norm();
            if (l1 <= 1e-12 * (after[1] - after[0]).sqrnorm()) return -1;
            if (l0 > 0 && OpenMesh::dot(n0, n1) < maxTurnCos * l0 * l1) return -1;
            newQ = std::min(newQ, quality(after[0], after[1], after[2]));
        }
    if (oldQuality) *oldQuality = oldQ;
    return newQ;
}

/// Needles (a triangle below target with one edge much shorter than the others) cannot be
/// fixed by flips or moves alone: collapse the short edge where that raises the local worst
/// quality. Positions tried: either end point, the midpoint.
std::size_t Improver::collapseNeedles(double shortFactor)
{
    const double turnCos = std::cos(o_.maxNormalTurnDeg * kDeg);
    // Most faces are within the target: the cosines say so without the arc tangents, with a
    // margin far above their rounding (so the faces tested are exactly those below 1).
    const AngleScale::Bound clearlyWithin = scale_.bound(1 + 1e-6);
    std::size_t collapses = 0;
    for (FH f : mesh_.faces()) {
        if (mesh_.status(f).deleted()) continue;
        {
            auto it = mesh_.cfv_iter(f);
            const Vec3 a = P(*it), b = P(*++it), c = P(*++it);
            if (AngleScale::within(a, b, c, clearlyWithin) || scale_.triangle(a, b, c) >= 1) continue;
        }
        // Shortest edge of the face.
        HH best;
        double shortest = std::numeric_limits<double>::max(), longest = 0;
        for (auto h = mesh_.cfh_iter(f); h.is_valid(); ++h) {
            const double len = (P(mesh_.to_vertex_handle(*h)) - P(mesh_.from_vertex_handle(*h))).norm();
            longest = std::max(longest, len);
            if (len < shortest) shortest = len, best = *h;
        }
        if (!(shortest < 0.6 * longest)) continue;
        const VH va = mesh_.from_vertex_handle(best), vb = mesh_.to_vertex_handle(best);
        if (frozen(va) || frozen(vb)) continue;
        // Only edges short for their neighbourhood: a merely distorted triangle is left to
        // the smoothing, which keeps the resolution.
        double ringSum = 0;
        int ringCount = 0;
        for (VH v : {va, vb})
            for (auto w = mesh_.cvv_iter(v); w.is_valid(); ++w, ++ringCount) ringSum += (P(*w) - P(v)).norm();
        if (!(shortest < shortFactor * ringSum / ringCount)) continue;
        if (!uniformMarker(va) || !uniformMarker(vb)) continue;
        const VH vc = mesh_.to_vertex_handle(mesh_.next_halfedge_handle(best));
        const VH vd = mesh_.to_vertex_handle(mesh_.next_halfedge_handle(mesh_.opposite_halfedge_handle(best)));
        if (mesh_.valence(va) + mesh_.valence(vb) < 7 || mesh_.valence(vc) <= 3 || mesh_.valence(vd) <= 3) continue;
        double bestQ = -1, oldQ = 0;
        HH bestH;
        Vec3 bestP;
        for (HH h : {best, mesh_.opposite_halfedge_handle(best)}) {
            if (!mesh_.is_collapse_ok(h)) continue;
            const Vec3 from = P(mesh_.from_vertex_handle(h)), to = P(mesh_.to_vertex_handle(h));
            for (const Vec3& p : {to, onInput(0.5 * (from + to))}) {
                const double q = collapseQuality(h, p, turnCos, 0.3 * ringSum / ringCount, &oldQ);
                if (q > bestQ) bestQ = q, bestH = h, bestP = p;
            }
        }
        if (!(bestQ > oldQ + 1e-9)) continue;
        const VH keep = mesh_.to_vertex_handle(bestH);
        mesh_.collapse(bestH);
        mesh_.set_point(keep, bestP);
        ++collapses;
    }
    if (collapses) collectGarbage(mesh_, prev_, marker_);
    return collapses;
}

/// Caps (an angle beyond the maximum target) that no flip fixed, typically across a ridge:
/// split their longest edge at its midpoint when it is long for its neighbourhood; the new
/// vertex is then placed by the smoothing.
std::size_t Improver::splitCaps()
{
    const double maxAngle = o_.targetMaxAngleDeg * kDeg;
    std::vector<EH> toSplit;
    for (FH f : mesh_.faces()) {
        HH longestH;
        double longest = 0;
        for (auto h = mesh_.cfh_iter(f); h.is_valid(); ++h) {
            const double len = (P(mesh_.to_vertex_handle(*h)) - P(mesh_.from_vertex_handle(*h))).norm();
            if (len > longest) longest = len, longestH = *h;
        }
        const VH va = mesh_.from_vertex_handle(longestH), vb = mesh_.to_vertex_handle(longestH);
        const VH vc = mesh_.to_vertex_handle(mesh_.next_halfedge_handle(longestH));
        if (angleBetween(P(va) - P(vc), P(vb) - P(vc)) <= maxAngle) continue;
        if (frozen(va) && frozen(vb)) continue; // a piece's rim stays as it is
        double ringSum = 0;
        int ringCount = 0;
        for (VH v : {va, vb})
            for (auto w = mesh_.cvv_iter(v); w.is_valid(); ++w, ++ringCount) ringSum += (P(*w) - P(v)).norm();
        if (longest > ringSum / ringCount) toSplit.push_back(mesh_.edge_handle(longestH));
    }
    std::sort(toSplit.begin(), toSplit.end());
    toSplit.erase(std::unique(toSplit.begin(), toSplit.end()), toSplit.end());
    for (EH e : toSplit) {
        const HH h = mesh_.halfedge_handle(e, 0);
        const VH added = mesh_.split_copy(e, 0.5 * (P(mesh_.from_vertex_handle(h)) + P(mesh_.to_vertex_handle(h))));
        if (frozenInput_) mesh_.property(origin_, added) = -1; // not an input vertex
    }
    return toSplit.size();
}

Improver::Slabs Improver::partitionIntoSlabs() const
{
    // Fewer vertices a slab would put too many near the slabs' faces (left to a serial sweep).
    constexpr std::size_t kVerticesPerSlab = 65536;
    constexpr int kMaxSlabs = 8;
    const int n = static_cast<int>(mesh_.n_vertices());
    Slabs slabs;
    std::vector<int> alive;
    alive.reserve(n);
    for (int i = 0; i < n; ++i)
        if (!mesh_.status(VH(i)).deleted()) alive.push_back(i);
    slabs.count = static_cast<int>(std::clamp<std::size_t>(alive.size() / kVerticesPerSlab, 1, kMaxSlabs));
    slabs.of.assign(n, 0);
    slabs.twoRingInside.assign(n, 1);
    if (slabs.count == 1) {
        slabs.members.push_back(std::move(alive));
        return slabs;
    }
    Vec3 lo(std::numeric_limits<double>::max()), hi(-std::numeric_limits<double>::max());
    for (int i : alive) lo.minimize(P(VH(i))), hi.maximize(P(VH(i)));
    const Vec3 extent = hi - lo;
    const int axis = extent[0] >= extent[1] && extent[0] >= extent[2] ? 0 : extent[1] >= extent[2] ? 1 : 2;
    // Slab boundaries at quantiles of every 16th live vertex's coordinate: a vertex's slab
    // then depends on its coordinate alone.
    std::vector<double> sample;
    for (std::size_t k = 0; k < alive.size(); k += 16) sample.push_back(P(VH(alive[k]))[axis]);
    std::sort(sample.begin(), sample.end());
    std::vector<double> bounds;
    for (int s = 1; s < slabs.count; ++s) bounds.push_back(sample[s * sample.size() / slabs.count]);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, alive.size()), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t k = r.begin(); k < r.end(); ++k) {
            const double x = P(VH(alive[k]))[axis];
            slabs.of[alive[k]] = static_cast<int>(std::upper_bound(bounds.begin(), bounds.end(), x) - bounds.begin());
        }
    });
    slabs.members.resize(slabs.count);
    for (int i : alive) slabs.members[slabs.of[i]].push_back(i);
    std::vector<char> ringInside(n, 0);
    auto allNeighbours = [&](int i, auto&& test) {
        for (auto w = mesh_.cvv_iter(VH(i)); w.is_valid(); ++w)
            if (!test(w->idx())) return false;
        return true;
    };
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, alive.size()), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t k = r.begin(); k < r.end(); ++k) {
            const int i = alive[k];
            ringInside[i] = allNeighbours(i, [&](int w) { return slabs.of[w] == slabs.of[i]; });
        }
    });
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, alive.size()), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t k = r.begin(); k < r.end(); ++k) {
            const int i = alive[k];
            slabs.twoRingInside[i] = ringInside[i] && allNeighbours(i, [&](int w) { return ringInside[w] != 0; });
        }
    });
    return slabs;
}

/// One independent set of half-edge collapses of flat, dense vertices (neighbours of a
/// removed vertex wait for the next pass, so each test sees the current ring). Greedy in
/// index order within each slab, the slabs in parallel; the vertices whose 2-ring leaves
/// their slab follow in one serial sweep, in index order.
std::size_t Improver::coarsenPass(double maxEdge)
{
    const double flatCos = std::cos(o_.coarsenFlatnessDeg * kDeg);
    const double turnCos = std::cos(std::min(o_.maxNormalTurnDeg, 2 * o_.coarsenFlatnessDeg) * kDeg);
    // A collapse changes the faces of the removed vertex's neighbours only, and those are
    // locked for the rest of the pass: the others' flatness can be decided beforehand.
    const int n = static_cast<int>(mesh_.n_vertices());
    std::vector<char> flat(n, 0);
    tbb::parallel_for(tbb::blocked_range<int>(0, n), [&](const tbb::blocked_range<int>& r) {
        for (int i = r.begin(); i < r.end(); ++i) {
            const VH v(i);
            if (mesh_.status(v).deleted() || frozen(v) || !uniformMarker(v)) continue;
            const Vec3 normal = vertexNormal(v);
            bool isFlat = true;
            for (auto f = mesh_.cvf_iter(v); f.is_valid() && isFlat; ++f) {
                const Vec3 fn = faceNormalArea(*f);
                isFlat = OpenMesh::dot(fn, normal) >= flatCos * fn.norm();
            }
            flat[i] = isFlat;
        }
    });
    std::vector<char> locked(n, 0);
    // Collapses v onto the nearest neighbour that keeps edges short, if any qualifies.
    auto collapseVertex = [&](VH v, std::vector<std::pair<double, HH>>& out) {
        if (locked[v.idx()] || mesh_.status(v).deleted()) return false;
        out.clear();
        for (auto h = mesh_.cvoh_iter(v); h.is_valid(); ++h)
            out.push_back({(P(mesh_.to_vertex_handle(*h)) - P(v)).norm(), *h});
        std::sort(out.begin(), out.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
        for (const auto& [len, h] : out) {
            // OpenMesh's topological test last: it costs more than the geometric ones,
            // which reject most candidates (the accepted collapses are the same).
            const VH u = mesh_.to_vertex_handle(h);
            if (frozenInput_ && mesh_.is_boundary(u)) continue; // a piece's rim keeps its faces' edges
            const VH vc = mesh_.to_vertex_handle(mesh_.next_halfedge_handle(h));
            const VH vd = mesh_.to_vertex_handle(mesh_.next_halfedge_handle(mesh_.opposite_halfedge_handle(h)));
            if (mesh_.valence(vc) <= 3 || mesh_.valence(vd) <= 3) continue;
            bool shortEdges = true;
            for (auto w = mesh_.cvv_iter(v); w.is_valid() && shortEdges; ++w)
                shortEdges = (P(*w) - P(u)).norm() <= maxEdge;
            if (!shortEdges) continue;
            double oldQ = 0;
            // Qualities clamped at 1.25 give the same verdict.
            const double q = collapseQuality(h, P(u), turnCos, 0.1 * maxEdge, &oldQ, 1.25);
            if (q < 0 || q < std::min(oldQ, 1.25)) continue;
            if (!mesh_.is_collapse_ok(h)) continue;
            for (auto w = mesh_.cvv_iter(v); w.is_valid(); ++w) locked[w->idx()] = 1;
            mesh_.collapse(h);
            return true;
        }
        return false;
    };
    const Slabs slabs = partitionIntoSlabs();
    std::vector<std::size_t> removedIn(slabs.count, 0);
    std::vector<std::vector<int>> deferredIn(slabs.count);
    tbb::parallel_for(0, slabs.count, [&](int s) {
        std::vector<std::pair<double, HH>> out;
        for (int i : slabs.members[s]) {
            if (!flat[i]) continue;
            if (!slabs.twoRingInside[i]) deferredIn[s].push_back(i);
            else if (collapseVertex(VH(i), out)) ++removedIn[s];
        }
    });
    std::size_t removed = 0;
    std::vector<int> deferred;
    for (int s = 0; s < slabs.count; ++s) {
        removed += removedIn[s];
        deferred.insert(deferred.end(), deferredIn[s].begin(), deferredIn[s].end());
    }
    std::sort(deferred.begin(), deferred.end());
    std::vector<std::pair<double, HH>> out;
    for (int i : deferred)
        if (collapseVertex(VH(i), out)) ++removed;
    if (removed) collectGarbage(mesh_, prev_, marker_);
    return removed;
}

/// Splits edges longer than the limit (longest first), optionally only in the region.
std::size_t Improver::refinePass()
{
    const double limit = o_.refineEdgeLength;
    if (!(limit > 0)) throw Error(o_.subject, "refinement needs a positive maximum edge length");
    auto inRegion = [&](const Vec3& p) {
        if (!o_.refineInRegion) return true;
        for (int k = 0; k < 3; ++k)
            if (p[k] < o_.regionMin[k] || p[k] > o_.regionMax[k]) return false;
        return true;
    };
    std::size_t splits = 0;
    for (int pass = 0; pass < 32; ++pass) {
        std::vector<std::pair<double, int>> longEdges;
        for (EH e : mesh_.edges()) {
            const HH h = mesh_.halfedge_handle(e, 0);
            const Vec3 a = P(mesh_.from_vertex_handle(h)), b = P(mesh_.to_vertex_handle(h));
            const double len = (b - a).norm();
            if (frozen(mesh_.from_vertex_handle(h)) && frozen(mesh_.to_vertex_handle(h))) continue;
            if (len > limit && inRegion(0.5 * (a + b))) longEdges.push_back({len, e.idx()});
        }
        if (longEdges.empty()) break;
        std::sort(longEdges.begin(), longEdges.end(), [](const auto& x, const auto& y) {
            return x.first != y.first ? x.first > y.first : x.second < y.second;
        });
        for (const auto& [len, idx] : longEdges) {
            const EH e = mesh_.edge_handle(idx);
            const HH h = mesh_.halfedge_handle(e, 0);
            const Vec3 a = P(mesh_.from_vertex_handle(h)), b = P(mesh_.to_vertex_handle(h));
            if ((b - a).norm() <= limit) continue; // cannot happen (edges only shrink), kept for safety
            const VH added = mesh_.split_copy(e, 0.5 * (a + b)); // split_copy: new faces keep the markers
            if (frozenInput_) mesh_.property(origin_, added) = -1;
            ++splits;
        }
    }
    return splits;
}

// ---------------------------------------------------------------------------------------
// Flat arrays for the parallel passes.

void Improver::buildRings()
{
    // Called on a collected mesh (no deleted elements): vertex and face i are entries i.
    const int n = static_cast<int>(mesh_.n_vertices()), nFaces = static_cast<int>(mesh_.n_faces());
    pos_.resize(n);
    if (frozenInput_) frozenNow_.assign(n, 0);
    ringStart_.assign(n + 1, 0);
    auto eachRingVertex = [&](VH v, auto&& f) {
        const HH h0 = mesh_.halfedge_handle(v);
        HH h = h0;
        do {
            f(mesh_.to_vertex_handle(h).idx());
            h = mesh_.ccw_rotated_halfedge_handle(h); // next ring vertex: (v, r_i, r_i+1) is a face
        } while (h != h0);
    };
    tbb::parallel_for(tbb::blocked_range<int>(0, n), [&](const tbb::blocked_range<int>& r) {
        for (int i = r.begin(); i < r.end(); ++i) {
            const VH v(i);
            if (mesh_.status(v).deleted()) throw Error(o_.subject, "internal: rings built before the garbage collection");
            pos_[i] = P(v);
            if (frozenInput_) frozenNow_[i] = frozen(v);
            int k = 0;
            eachRingVertex(v, [&](int) { ++k; });
            ringStart_[i + 1] = k;
        }
    });
    for (int i = 0; i < n; ++i) ringStart_[i + 1] += ringStart_[i];
    ring_.resize(static_cast<std::size_t>(ringStart_[n]));
    faces_.resize(static_cast<std::size_t>(nFaces));
    tbb::parallel_for(tbb::blocked_range<int>(0, n), [&](const tbb::blocked_range<int>& r) {
        for (int i = r.begin(); i < r.end(); ++i) {
            int at = ringStart_[i];
            eachRingVertex(VH(i), [&](int w) { ring_[at++] = w; });
        }
    });
    tbb::parallel_for(tbb::blocked_range<int>(0, nFaces), [&](const tbb::blocked_range<int>& r) {
        for (int i = r.begin(); i < r.end(); ++i) {
            auto it = mesh_.cfv_iter(FH(i));
            const int a = (it++)->idx(), b = (it++)->idx(), c = it->idx();
            faces_[i] = {a, b, c};
        }
    });
    // Greedy colouring: vertices of one colour share no edge, so a colour moves in parallel
    // with every ring fixed (deterministic for any thread count).
    std::vector<int> colour(n, -1);
    int colours = 0;
    std::vector<char> taken;
    for (int v = 0; v < n; ++v) {
        taken.assign(colours + 1, 0);
        for (int i = ringStart_[v]; i < ringStart_[v + 1]; ++i)
            if (colour[ring_[i]] >= 0) taken[colour[ring_[i]]] = 1;
        int c = 0;
        while (taken[c]) ++c;
        colour[v] = c;
        colours = std::max(colours, c + 1);
    }
    colourStart_.assign(colours + 1, 0);
    for (int v = 0; v < n; ++v) ++colourStart_[colour[v] + 1];
    for (int c = 0; c < colours; ++c) colourStart_[c + 1] += colourStart_[c];
    colourOrder_.resize(n);
    std::vector<int> fill(colourStart_.begin(), colourStart_.end() - 1);
    for (int v = 0; v < n; ++v) colourOrder_[fill[colour[v]]++] = v;
}

/// Eigen decomposition of a symmetric 3x3 matrix (cyclic Jacobi); columns of \p vec.
void symmetricEigen(double a[3][3], double val[3], double vec[3][3])
{
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) vec[i][j] = i == j;
    for (int sweep = 0; sweep < 16; ++sweep) {
        const double off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
        const double diag = a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2];
        if (off <= 1e-24 * diag || off == 0) break;
        for (int p = 0; p < 2; ++p)
            for (int q = p + 1; q < 3; ++q) {
                if (a[p][q] == 0) continue;
                const double theta = (a[q][q] - a[p][p]) / (2 * a[p][q]);
                const double t = (theta >= 0 ? 1 : -1) / (std::fabs(theta) + std::sqrt(theta * theta + 1));
                const double c = 1 / std::sqrt(t * t + 1), s = t * c;
                for (int k = 0; k < 3; ++k) { // A <- A J
                    const double akp = a[k][p], akq = a[k][q];
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for (int k = 0; k < 3; ++k) { // A <- J^T A
                    const double apk = a[p][k], aqk = a[q][k];
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for (int k = 0; k < 3; ++k) {
                    const double vkp = vec[k][p], vkq = vec[k][q];
                    vec[k][p] = c * vkp - s * vkq;
                    vec[k][q] = s * vkp + c * vkq;
                }
            }
    }
    for (int i = 0; i < 3; ++i) val[i] = a[i][i];
}

/// One Gauss-Seidel-by-colour sweep of the angle-based move (GAMer): v is projected onto
/// the bisector plane of every opposite wedge (a, b, c), the projections weighted by
/// (cos(abc) + 1); the displacement is damped along the eigenvectors of the 2-ring
/// structure tensor by 1 / (1 + lambda_k) (unit normals, so lambda ~ the number of 2-ring
/// vertices facing that way): it slides in the surface and along ridges, not across. A move is kept only when no ring triangle turns by more than the limit and
/// the ring's worst quality stays above min(before, 1.25 x target); otherwise half and a
/// quarter of it are tried.
std::size_t Improver::smoothPass()
{
    const int n = static_cast<int>(pos_.size());
    // Damping from the pass's starting positions (2-ring data would race within a colour).
    std::vector<Vec3> normal(n);
    tbb::parallel_for(tbb::blocked_range<int>(0, n), [&](const tbb::blocked_range<int>& r) {
        for (int v = r.begin(); v < r.end(); ++v) {
            const int k = ringStart_[v + 1] - ringStart_[v];
            Vec3 s(0, 0, 0);
            for (int i = 0; i < k; ++i)
                s += faceCross(pos_[v], pos_[ring_[ringStart_[v] + i]], pos_[ring_[ringStart_[v] + (i + 1) % k]]);
            const double len = s.norm();
            normal[v] = len > 0 ? s / len : s;
        }
    });
    std::vector<std::array<double, 12>> damping(n); // 3 eigenvectors + 3 factors
    tbb::parallel_for(tbb::blocked_range<int>(0, n), [&](const tbb::blocked_range<int>& r) {
        std::vector<int> near;
        for (int v = r.begin(); v < r.end(); ++v) {
            // Local structure tensor: sum of n n^T over the vertex and its 2-ring (each once).
            near.assign(1, v);
            for (int i = ringStart_[v]; i < ringStart_[v + 1]; ++i) {
                const int u = ring_[i];
                near.insert(near.end(), ring_.begin() + ringStart_[u], ring_.begin() + ringStart_[u + 1]);
            }
            std::sort(near.begin(), near.end());
            near.erase(std::unique(near.begin(), near.end()), near.end());
            double a[3][3] = {}, val[3], vec[3][3];
            for (int u : near)
                for (int i = 0; i < 3; ++i)
                    for (int j = 0; j < 3; ++j) a[i][j] += normal[u][i] * normal[u][j];
            symmetricEigen(a, val, vec);
            auto& d = damping[v];
            for (int k = 0; k < 3; ++k) {
                for (int j = 0; j < 3; ++j) d[3 * k + j] = vec[j][k];
                d[9 + k] = 1 / (1 + std::max(0.0, val[k]));
            }
        }
    });

    const double turnCos = std::cos(o_.maxNormalTurnDeg * kDeg);
    const AngleScale::Bound good125 = scale_.bound(1.25);
    std::vector<int> moved(n, 0);
    for (std::size_t c = 0; c + 1 < colourStart_.size(); ++c) {
        tbb::parallel_for(tbb::blocked_range<int>(colourStart_[c], colourStart_[c + 1], 256), [&](const tbb::blocked_range<int>& r) {
            std::vector<Vec3> oldNormal;
            for (int idx = r.begin(); idx < r.end(); ++idx) {
                const int v = colourOrder_[idx];
                if (frozenAt(v)) continue;
                const int* rv = &ring_[ringStart_[v]];
                const int k = ringStart_[v + 1] - ringStart_[v];
                const Vec3 x = pos_[v];
                Vec3 sum(0, 0, 0);
                double wsum = 0;
                for (int i = 0; i < k; ++i) {
                    const Vec3 a = pos_[rv[(i + k - 1) % k]], b = pos_[rv[i]], cc = pos_[rv[(i + 1) % k]];
                    Vec3 es = a - b, en = cc - b;
                    const double ls = es.norm(), ln = en.norm();
                    if (ls == 0 || ln == 0) continue;
                    es /= ls, en /= ln;
                    const Vec3 bis = es + en, m = OpenMesh::cross(es, en);
                    Vec3 q = OpenMesh::cross(bis, m);
                    const double lq = q.norm();
                    if (lq < 1e-9) continue; // straight or folded wedge: no bisector plane
                    q /= lq;
                    const double w = 1 + OpenMesh::dot(es, en);
                    sum += w * (x - OpenMesh::dot(x - b, q) * q);
                    wsum += w;
                }
                if (!(wsum > 0)) continue;
                const Vec3 raw = sum / wsum - x;
                const auto& d = damping[v];
                Vec3 disp(0, 0, 0);
                for (int e = 0; e < 3; ++e) {
                    const Vec3 axis(d[3 * e], d[3 * e + 1], d[3 * e + 2]);
                    disp += d[9 + e] * OpenMesh::dot(raw, axis) * axis;
                }
                // The ring before the move.
                oldNormal.resize(k);
                Vec3 around(0, 0, 0);
                bool good = true; // every triangle at or above 1.25: its exact worst is not needed
                for (int i = 0; i < k; ++i) {
                    const Vec3& b = pos_[rv[i]];
                    const Vec3& cc = pos_[rv[(i + 1) % k]];
                    oldNormal[i] = faceCross(x, b, cc);
                    around += oldNormal[i];
                    good = good && AngleScale::within(x, b, cc, good125);
                }
                double oldQ = std::numeric_limits<double>::max();
                if (!good)
                    for (int i = 0; i < k; ++i) oldQ = std::min(oldQ, scale_.triangle(x, pos_[rv[i]], pos_[rv[(i + 1) % k]]));
                const double need = std::min(oldQ, 1.25);
                // Where the ring is poor, the tangential centroid move competes with the
                // angle-based one and the best valid step wins.
                Vec3 centroid(0, 0, 0);
                for (int i = 0; i < k; ++i) centroid += pos_[rv[i]];
                const double la = around.norm();
                const Vec3 nrm = la > 0 ? around / la : around;
                Vec3 tangential = centroid / k - x;
                tangential -= OpenMesh::dot(tangential, nrm) * nrm;
                const int candidates = oldQ < 1.25 ? 2 : 1;
                // Whether moving v to y keeps every ring triangle's normal within the turn
                // limit; with one candidate also at 1.25, else *quality gets the ring's worst.
                auto acceptable = [&](const Vec3& y, double* quality) {
                    double newQ = std::numeric_limits<double>::max();
                    for (int i = 0; i < k; ++i) {
                        const Vec3& b = pos_[rv[i]];
                        const Vec3& cc = pos_[rv[(i + 1) % k]];
                        const Vec3 nn = faceCross(y, b, cc);
                        const double l0 = oldNormal[i].norm(), l1 = nn.norm();
                        bool ok;
                        if (!(l1 > 0)) ok = false;
                        else if (l0 > 1e-6 * (b - cc).sqrnorm()) ok = OpenMesh::dot(nn, oldNormal[i]) >= turnCos * l0 * l1;
                        else ok = OpenMesh::dot(nn, around) > 0; // sliver before: its normal means nothing
                        if (!ok) return false;
                        if (candidates == 1) {
                            if (!AngleScale::within(y, b, cc, good125)) return false;
                        } else {
                            newQ = std::min(newQ, scale_.triangle(y, b, cc));
                        }
                    }
                    *quality = candidates == 1 ? need : newQ; // one candidate: passed the bound test
                    return true;
                };
                double bestQ = -1;
                Vec3 best = x;
                for (int cand = 0; cand < candidates; ++cand) {
                    const Vec3& dir = cand == 0 ? disp : tangential;
                    for (double step : {1.0, 0.5, 0.25}) {
                        const Vec3 y = onInput(x + step * dir);
                        double newQ = 0;
                        if (acceptable(y, &newQ) && newQ >= need && newQ > bestQ) {
                            bestQ = newQ, best = y;
                            // One candidate: the first step that keeps every triangle at 1.25 wins.
                            if (candidates == 1) break;
                        }
                    }
                }
                if (bestQ >= 0) {
                    pos_[v] = best;
                    moved[v] = 1;
                }
            }
        });
    }
    std::size_t count = 0;
    for (int v = 0; v < n; ++v) count += moved[v];
    return count;
}

double Improver::volume() const
{
    // Per-face terms, then a fixed-order sum: the same bits for any thread count.
    std::vector<double> terms(faces_.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, faces_.size()), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i < r.end(); ++i) {
            const auto& f = faces_[i];
            terms[i] = OpenMesh::dot(pos_[f[0]], OpenMesh::cross(pos_[f[1]], pos_[f[2]])) / 6;
        }
    });
    double v = 0;
    for (double t : terms) v += t;
    return v;
}

/// Offsets every vertex along its normal by the same distance (V0 - V) / area: the
/// first-order volume correction that changes the shape least; repeated to converge.
void Improver::restoreVolume(double target)
{
    const int n = static_cast<int>(pos_.size());
    std::vector<Vec3> normal(n);
    for (int round = 0; round < 4; ++round) {
        const double v = volume();
        const double slack = volumeSlack_ >= 0 ? volumeSlack_ : 0.1 * o_.volumeTolerance * std::fabs(target);
        if (std::fabs(v - target) <= slack) return;
        std::vector<double> areas(n);
        tbb::parallel_for(tbb::blocked_range<int>(0, n), [&](const tbb::blocked_range<int>& r) {
            for (int u = r.begin(); u < r.end(); ++u) {
                if (frozenAt(u)) continue; // stays: neither moves nor counts
                const int k = ringStart_[u + 1] - ringStart_[u];
                Vec3 s(0, 0, 0);
                for (int i = 0; i < k; ++i)
                    s += faceCross(pos_[u], pos_[ring_[ringStart_[u] + i]], pos_[ring_[ringStart_[u] + (i + 1) % k]]);
                const double len = s.norm();
                normal[u] = len > 0 ? s / len : s;
                areas[u] = len / 6; // a third of the ring's area, roughly
            }
        });
        double area = 0;
        for (double a : areas) area += a;
        if (!(area > 0)) return;
        const double t = (target - v) / area;
        tbb::parallel_for(tbb::blocked_range<int>(0, n), [&](const tbb::blocked_range<int>& r) {
            for (int u = r.begin(); u < r.end(); ++u)
                if (!frozenAt(u)) pos_[u] += t * normal[u];
        });
    }
}

double Improver::minQuality(double* minAngle, double* maxAngle) const
{
    struct Acc {
        double q = std::numeric_limits<double>::max(), lo = kPi, hi = 0;
    };
    const auto acc = tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, mesh_.n_faces()), Acc{},
        [&](const tbb::blocked_range<std::size_t>& r, Acc a) {
            for (std::size_t i = r.begin(); i < r.end(); ++i) {
                const FH f(static_cast<int>(i));
                if (mesh_.status(f).deleted()) continue;
                auto it = mesh_.cfv_iter(f);
                if (frozenInput_) { // a piece's frozen faces are another piece's work
                    const VH u0 = *it, u1 = *++it, u2 = *++it;
                    if (frozen(u0) && frozen(u1) && frozen(u2)) continue;
                    it = mesh_.cfv_iter(f);
                }
                const Vec3 p0 = P(*it), p1 = P(*++it), p2 = P(*++it);
                a.q = std::min(a.q, scale_.triangle(p0, p1, p2));
                triangleAngles(p0, p1, p2, a.lo, a.hi);
            }
            return a;
        },
        [](Acc a, const Acc& b) { // min / max: exact, so the result ignores the split
            a.q = std::min(a.q, b.q), a.lo = std::min(a.lo, b.lo), a.hi = std::max(a.hi, b.hi);
            return a;
        });
    if (minAngle) *minAngle = acc.lo / kDeg;
    if (maxAngle) *maxAngle = acc.hi / kDeg;
    return acc.q;
}

std::vector<std::pair<int, int>> Improver::intersectingPairs() const
{
    TriangleMesh m;
    m.vertices = pos_;
    m.triangles.assign(faces_.begin(), faces_.end());
    return findSelfIntersections(m);
}

/// Checks pos_ (with the current rings) for more intersecting pairs than the input had and
/// clears them by moving the vertices of the intersecting triangles, then of growing rings
/// around them, back to prev_. Returns false (and leaves pos_ / mesh_ untouched beyond the
/// reverts) when 6 rounds do not clear them; the caller then rolls back to good_.
bool Improver::repairIntersections(ImproveReport& report)
{
    std::vector<std::pair<int, int>> pairs = intersectingPairs();
    if (pairs.size() <= allowedIntersections_) {
        intersections_ = pairs.size();
        return true;
    }
    const std::size_t found = pairs.size();
    const int n = static_cast<int>(pos_.size());
    std::vector<char> reverted(n, 0), seen(n, 0);
    std::vector<int> layer, next, touched;
    std::size_t count = 0;
    for (int round = 0; round < 10; ++round) {
        // Seeds: the vertices of every intersecting triangle, grown by \c round rings;
        // after 4 rounds of reverts (which cannot undo a flip or collapse) damped
        // Laplacian steps of the seeds and their rings untangle what is left.
        const bool relax = round >= 4;
        const int grow = relax ? 1 : round;
        layer.clear();
        for (const auto& [i, j] : pairs)
            for (int t : {i, j})
                for (int v : faces_[static_cast<std::size_t>(t)])
                    if (!seen[v]) seen[v] = 1, layer.push_back(v), touched.push_back(v);
        std::vector<int> all = layer;
        for (int r = 0; r < grow; ++r) {
            next.clear();
            for (int v : layer)
                for (int i = ringStart_[v]; i < ringStart_[v + 1]; ++i) {
                    const int u = ring_[i];
                    if (!seen[u]) seen[u] = 1, next.push_back(u), touched.push_back(u);
                }
            all.insert(all.end(), next.begin(), next.end());
            layer.swap(next);
        }
        for (int v : touched) seen[v] = 0;
        touched.clear();
        if (relax) {
            std::vector<Vec3> target(all.size());
            for (std::size_t i = 0; i < all.size(); ++i) {
                const int v = all[i];
                Vec3 centroid(0, 0, 0);
                for (int j = ringStart_[v]; j < ringStart_[v + 1]; ++j) centroid += pos_[ring_[j]];
                target[i] = 0.5 * (pos_[v] + centroid / (ringStart_[v + 1] - ringStart_[v]));
            }
            for (std::size_t i = 0; i < all.size(); ++i) {
                const int v = all[i];
                if (frozenAt(v)) continue;
                pos_[v] = target[i];
                if (!reverted[v]) reverted[v] = 1, ++count;
            }
        } else
        for (int v : all) {
            const Vec3 p = mesh_.property(prev_, VH(v));
            if (!(pos_[v] == p)) {
                pos_[v] = p;
                if (!reverted[v]) reverted[v] = 1, ++count;
            }
        }
        pairs = intersectingPairs();
        if (pairs.size() <= allowedIntersections_) {
            for (VH v : mesh_.vertices()) mesh_.set_point(v, pos_[v.idx()]);
            report.intersectionRepairs += found - pairs.size();
            report.verticesReverted += count;
            intersections_ = pairs.size();
            return true;
        }
    }
    return false;
}

ImproveReport Improver::run()
{
    ImproveReport report;
    const auto t0 = std::chrono::steady_clock::now();
    minQuality(&report.minAngleBefore, &report.maxAngleBefore);
    buildRings();
    report.volumeBefore = volume();

    if (o_.refine) report.edgesSplit = refinePass();
    if (o_.refine) buildRings(); // else the rings above are the input's
    if (o_.repairSelfIntersections || o_.stayOnInput) {
        input_ = std::make_unique<TriangleMesh>();
        input_->vertices = pos_;
        input_->triangles.assign(faces_.begin(), faces_.end());
    }
    // The moves need the input's tree from the first iteration on.
    if (o_.stayOnInput) inputTree_ = std::make_unique<TriangleBvh>(*input_);
    if (o_.repairSelfIntersections) {
        // The input's count is needed only at the end: it runs beside the iterations, whose
        // topology passes leave all but one core idle. Its tree is kept for the departure
        // (up to kKeepInputTreeTriangles).
        const TriangleBvh* sharedTree = inputTree_.get();
        auto inputCount = std::async(std::launch::async, [this, sharedTree] {
            std::unique_ptr<TriangleBvh> ownTree;
            if (!sharedTree) ownTree = std::make_unique<TriangleBvh>(*input_);
            std::vector<std::pair<int, int>> pairs = findSelfIntersections(*input_, sharedTree ? *sharedTree : *ownTree);
            const std::size_t count = pairs.size();
            if (frozenInput_) inputPairs_ = std::move(pairs);
            // Else freed now, not after the iterations.
            if (ownTree && keepsInput(o_) && input_->triangles.size() <= kKeepInputTreeTriangles) inputTree_ = std::move(ownTree);
            return count;
        });
        // The start to come back to: the input rebuilt, or after refinement a copy (an
        // OpenMesh copy costs 0.5 s on a million triangles, a rebuild as much; both only
        // when the iterations are redone).
        if (o_.refine) good_ = mesh_;
        // Optimistic first: checking after every iteration costs a quarter of the run, and
        // on most surfaces no iteration adds an intersection. When the end result has more
        // than the input, the guard's repair is tried on it; only when that fails are the
        // iterations redone from the start, each one checked and repaired (the result is
        // then exactly that of always checking).
        ImproveReport start = report;
        iterate(report, false);
        const std::size_t found = intersectingPairs().size();
        allowedIntersections_ = intersections_ = inputCount.get();
        start.selfIntersectionsBefore = report.selfIntersectionsBefore = allowedIntersections_;
        ImproveReport repaired = report;
        if (found <= allowedIntersections_) {
            intersections_ = found;
        } else if (o_.repairAtTheEnd && repairIntersections(repaired)) {
            // The new pairs cleared where they are, by reverts to where the last iteration
            // began and relaxation, as the guard does after an iteration.
            report = repaired;
            report.repairedAtTheEnd = true;
        } else {
            if (o_.refine) mesh_ = good_;
            else build(source_), good_ = mesh_;
            buildRings();
            report = start;
            report.checkedEachIteration = true;
            iterate(report, true);
        }
    } else {
        iterate(report, false);
    }
    releaseInput();
    report.selfIntersections = intersections_;
    report.volumeAfter = volume();
    report.targetMet = minQuality(&report.minAngleAfter, &report.maxAngleAfter) >= 1;
    report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return report;
}

void Improver::iterate(ImproveReport& report, bool guard)
{
    const double targetVolume = report.volumeBefore;
    auto syncToMesh = [&] {
        for (VH v : mesh_.vertices()) mesh_.set_point(v, pos_[v.idx()]);
    };
    // Undoes the iteration (or final pass) when its intersections cannot be cleared.
    auto guardStep = [&]() {
        if (!guard || repairIntersections(report)) {
            if (guard) good_ = mesh_;
            return true;
        }
        mesh_ = good_;
        buildRings();
        ++report.intersectionRollbacks;
        return false;
    };
    double coarsenEdge = o_.coarsenEdgeLength;
    if (o_.coarsen && !(coarsenEdge > 0)) {
        double sum = 0;
        for (EH e : mesh_.edges()) sum += mesh_.calc_edge_length(e);
        coarsenEdge = 2 * sum / static_cast<double>(mesh_.n_edges());
    }
    bool coarsening = o_.coarsen;
    rememberPositions(); // the end repair's reverts need positions even when no iteration runs
    for (int iter = 0; iter < o_.maxIterations; ++iter) {
        if (!coarsening && iter >= o_.minIterations && minQuality() >= 1) break;
        if (iter > 0) rememberPositions(); // also unguarded: the end repair reverts to the last iteration's start
        // Short for the neighbourhood first; later any needle edge the smoothing left.
        report.collapses += collapseNeedles(iter < 3 ? 0.4 : 2.0);
        if (iter >= 3 && iter + 3 < o_.maxIterations) {
            const std::size_t before = mesh_.n_vertices();
            report.capSplits += splitCaps();
            rememberPositions(before); // new vertices: where they were made
        }
        report.flips += flipPass();
        if (coarsening) {
            const std::size_t removed = coarsenPass(coarsenEdge);
            report.verticesRemoved += removed;
            coarsening = removed > 0;
            report.flips += flipPass();
        }
        buildRings();
        report.verticesMoved += smoothPass();
        if (o_.preserveVolume) restoreVolume(targetVolume);
        syncToMesh();
        ++report.iterations;
        if (!guardStep()) break;
    }
    // Moves end each iteration; flips (which only raise quality) get the last word.
    if (guard) rememberPositions(); // unguarded, the end repair reverts to the last iteration's start
    report.flips += flipPass();
    buildRings();
    if (o_.preserveVolume) restoreVolume(targetVolume);
    syncToMesh();
    guardStep();
}

void Improver::output(TriangleMesh& mesh, bool withMarkers, std::vector<int>* origin)
{
    collectGarbage(mesh_, prev_, marker_);
    mesh.vertices.resize(mesh_.n_vertices());
    for (VH v : mesh_.vertices()) mesh.vertices[v.idx()] = P(v);
    if (origin) {
        origin->assign(mesh_.n_vertices(), -1);
        if (frozenInput_)
            for (VH v : mesh_.vertices()) (*origin)[static_cast<std::size_t>(v.idx())] = mesh_.property(origin_, v);
    }
    mesh.triangles.clear();
    mesh.markers.clear();
    for (FH f : mesh_.faces()) {
        auto it = mesh_.cfv_iter(f);
        const int a = (it++)->idx(), b = (it++)->idx(), c = it->idx();
        mesh.triangles.push_back({a, b, c});
        if (withMarkers) mesh.markers.push_back(mesh_.property(marker_, f));
    }
}

} // namespace

ImproveReport improveMesh(TriangleMesh& mesh, const ImproveOptions& options)
{
    validateSurface(mesh, options.subject);
    if (options.maxIterations < 0 || !(options.targetMinAngleDeg > 0) ||
        !(options.targetMaxAngleDeg > options.targetMinAngleDeg) || !(options.targetMaxAngleDeg < 180))
        throw Error(options.subject, "improve needs 0 < min angle < max angle < 180 degrees and iterations >= 0");
    if (options.slabs < 0) throw Error(options.subject, "improve needs a slab count >= 0 (0: automatic)");
    const int slabs = improveSlabCount(options, mesh.triangles.size());
    if (slabs > 1) return improveMeshInSlabs(mesh, options, slabs);
    // The input's surface for the departure: the guard's, with the tree it built beside the
    // iterations, or else a copy here.
    std::unique_ptr<TriangleMesh> input;
    std::unique_ptr<TriangleBvh> inputTree;
    if (options.measureDeparture && !keepsInput(options)) input = std::make_unique<TriangleMesh>(submesh(mesh, {})); // the used vertices
    ImproveReport report;
    { // the half-edge meshes are freed before the result's tree is built
        Improver improver(mesh, options);
        report = improver.run();
        improver.output(mesh, !mesh.markers.empty());
        if (!input) improver.takeInput(input, inputTree);
    }
    if (options.checkSelfIntersections && options.repairSelfIntersections) {
        report.targetMet = report.targetMet && report.selfIntersections == 0; // checked by the guard
    } else if (options.checkSelfIntersections) {
        const auto t0 = std::chrono::steady_clock::now();
        report.selfIntersections = findSelfIntersections(mesh).size();
        report.targetMet = report.targetMet && report.selfIntersections == 0;
        report.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    if (options.measureDeparture) {
        std::unique_ptr<TriangleBvh> resultTree;
        tbb::parallel_invoke([&] { if (!inputTree) inputTree = std::make_unique<TriangleBvh>(*input); },
                             [&] { resultTree = std::make_unique<TriangleBvh>(mesh); });
        tbb::parallel_invoke([&] { report.inputToResult = surfaceDeparture(*input, *resultTree); },
                             [&] { report.resultToInput = surfaceDeparture(mesh, *inputTree); },
                             [&] { report.inputWrinkles = wrinkleArea(*input, *resultTree); });
    }
    return report;
}

ImproveReport improveMeshPiece(ImproveMeshPiece& piece, const ImproveOptions& options)
{
    if (piece.frozen.size() != piece.mesh.vertices.size())
        throw Error(options.subject, "internal: a piece needs a frozen flag for each vertex");
    if (options.coarsen && !(options.coarsenEdgeLength > 0))
        throw Error(options.subject, "internal: a piece's coarsening needs the surface's edge length");
    ImproveOptions o = options;
    o.measureDeparture = false;
    ImproveReport report;
    TriangleMesh result;
    {
        Improver improver(piece.mesh, o, &piece.frozen);
        improver.setVolumeSlack(piece.volumeSlack);
        report = improver.run();
        piece.inputIntersections = improver.takeInputPairs();
        improver.output(result, !piece.mesh.markers.empty(), &piece.origin);
    }
    piece.mesh = std::move(result);
    return report;
}

} // namespace myomesh
