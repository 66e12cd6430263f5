#include "tetmesh/tetrahedralize.h"
#include "tetmesh/tet_mesh_warnings.h"

#include "core/error.h"
#include "mesh/mesh_quality.h"
#include "mesh/shape_meshes.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/parallel_sort.h>
#include <tetgen.h>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <malloc.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <exception>
#include <limits>
#include <map>
#include <new>
#include <numeric>
#include <set>
#include <sstream>
#include <thread>
#include <unordered_map>

namespace myomesh {

// ---------------------------------------------------------------------------------------
// Report

double tetrahedronVolume(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d)
{
    return OpenMesh::dot(b - a, OpenMesh::cross(c - a, d - a)) / 6.0;
}

std::array<double, 6> dihedralAngles(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d)
{
    const Vec3 p[4] = {a, b, c, d};
    // Outward unit normal of the face opposite vertex i.
    Vec3 n[4];
    for (int i = 0; i < 4; ++i) {
        const Vec3& u = p[(i + 1) % 4];
        const Vec3& v = p[(i + 2) % 4];
        const Vec3& w = p[(i + 3) % 4];
        Vec3 m = OpenMesh::cross(v - u, w - u);
        if (OpenMesh::dot(m, p[i] - u) > 0) m = -m;
        const double len = m.norm();
        n[i] = len > 0 ? m / len : Vec3(0, 0, 0);
    }
    static const int edges[6][2] = {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};
    std::array<double, 6> angles{};
    for (int e = 0; e < 6; ++e) {
        int k = -1, l = -1; // the two faces that meet at edge e are those opposite the other two vertices
        for (int v = 0; v < 4; ++v)
            if (v != edges[e][0] && v != edges[e][1]) (k < 0 ? k : l) = v;
        const double c = std::clamp(-OpenMesh::dot(n[k], n[l]), -1.0, 1.0);
        angles[e] = std::acos(c);
    }
    return angles;
}

namespace {

/// Fixed blocks of tetrahedra for the parallel scans: their partial results are combined
/// in block order, so sums are the same for any thread count.
constexpr std::size_t kTetBlock = 1 << 14;

std::size_t tetBlocks(const TetMesh& mesh) { return (mesh.tetrahedra.size() + kTetBlock - 1) / kTetBlock; }

} // namespace

TetMeshReport computeTetMeshReport(const TetMesh& mesh, double minDihedralBoundDeg)
{
    TetMeshReport r;
    r.points = mesh.points.size();
    r.tetrahedra = mesh.tetrahedra.size();
    r.faces = mesh.faces.size();
    r.dihedralHistogram.assign(180, 0);
    r.minDihedralDeg = r.tetrahedra ? 180.0 : 0.0;
    r.maxDihedralDeg = 0.0;
    struct Partial {
        double volume = 0, minDeg = 180, maxDeg = 0;
        std::size_t belowBound = 0;
        std::array<std::size_t, 180> histogram{};
        std::map<int, TetRegionReport> regions;
    };
    std::vector<Partial> partials(tetBlocks(mesh));
    const double toDeg = 180.0 / M_PI;
    tbb::parallel_for(std::size_t(0), partials.size(), [&](std::size_t b) {
        Partial& p = partials[b];
        const std::size_t end = std::min(mesh.tetrahedra.size(), (b + 1) * kTetBlock);
        for (std::size_t t = b * kTetBlock; t < end; ++t) {
            const Tetrahedron& tet = mesh.tetrahedra[t];
            const Vec3 &a = mesh.points[tet[0]], &bb = mesh.points[tet[1]], &c = mesh.points[tet[2]], &d = mesh.points[tet[3]];
            const double volume = tetrahedronVolume(a, bb, c, d);
            const int id = t < mesh.regions.size() ? mesh.regions[t] : 0;
            TetRegionReport& region = p.regions[id];
            region.id = id;
            ++region.tetrahedra;
            region.volume += volume;
            p.volume += volume;
            const auto angles = dihedralAngles(a, bb, c, d);
            for (double angle : angles) {
                const double deg = angle * toDeg;
                p.minDeg = std::min(p.minDeg, deg);
                p.maxDeg = std::max(p.maxDeg, deg);
                ++p.histogram[std::min<std::size_t>(179, static_cast<std::size_t>(std::max(0.0, deg)))];
            }
            // As the sliver smoothing counts them.
            p.belowBound += *std::min_element(angles.begin(), angles.end()) * (180.0 / M_PI) < minDihedralBoundDeg;
        }
    });
    std::map<int, TetRegionReport> regions;
    for (const Partial& p : partials) {
        r.volume += p.volume;
        r.minDihedralDeg = std::min(r.minDihedralDeg, p.minDeg);
        r.maxDihedralDeg = std::max(r.maxDihedralDeg, p.maxDeg);
        r.tetrahedraBelowBound += p.belowBound;
        for (std::size_t k = 0; k < 180; ++k) r.dihedralHistogram[k] += p.histogram[k];
        for (const auto& [id, part] : p.regions) {
            TetRegionReport& region = regions[id];
            region.id = id;
            region.tetrahedra += part.tetrahedra;
            region.volume += part.volume;
        }
    }
    for (const auto& [id, region] : regions) r.regions.push_back(region);
    r.minDihedralBoundDeg = std::max(0.0, minDihedralBoundDeg);
    return r;
}

nlohmann::json tetMeshReportJson(const TetMeshReport& report)
{
    nlohmann::json j;
    j["tetrahedra"] = report.tetrahedra;
    j["points"] = report.points;
    j["faces"] = report.faces;
    j["min_dihedral_deg"] = report.minDihedralDeg;
    j["max_dihedral_deg"] = report.maxDihedralDeg;
    j["volume"] = report.volume;
    nlohmann::json regions = nlohmann::json::array();
    for (const TetRegionReport& r : report.regions)
        regions.push_back({{"id", r.id}, {"tetrahedra", r.tetrahedra}, {"volume", r.volume}});
    j["regions"] = regions;
    j["dihedral_histogram"] = report.dihedralHistogram;
    j["seconds"] = report.seconds;
    j["smoothing"] = {{"below_before", report.smoothedBelow}, {"moves", report.smoothedMoves},
                      {"remaining_below", report.smoothedRemaining}, {"bound_deg", report.dihedralBoundDeg},
                      {"rounds_undone", report.smoothedRoundsUndone}, {"seconds", report.smoothSeconds}};
    j["below_min_dihedral"] = {{"bound_deg", report.minDihedralBoundDeg}, {"tetrahedra", report.tetrahedraBelowBound}};
    return j;
}

Warnings tetMeshWarnings(const TetMeshReport& report, const std::string& subject)
{
    Warnings warnings;
    if (!(report.minDihedralBoundDeg > 0) || report.tetrahedraBelowBound == 0) return warnings;
    auto formatted = [](const char* format, double value) {
        char text[64];
        std::snprintf(text, sizeof text, format, value);
        return std::string(text);
    };
    std::string m = std::to_string(report.tetrahedraBelowBound) + " of " + std::to_string(report.tetrahedra) +
                    " tetrahedra have dihedral angles below the bound of " + formatted("%g", report.minDihedralBoundDeg) +
                    " deg (the smallest " + formatted("%.3g", report.minDihedralDeg) + " deg)";
    if (report.dihedralBoundDeg > 0) {
        m += "; the sliver smoothing took the count from " + std::to_string(report.smoothedBelow) + " to " +
             std::to_string(report.smoothedRemaining);
        if (report.smoothedRoundsUndone > 0)
            m += " (" + std::to_string(report.smoothedRoundsUndone) + " round undone: it raised the count)";
    } else {
        m += "; the sliver smoothing was off";
    }
    m += "; TetGen's bound is not guaranteed next to the input surfaces: improve their triangles first (myomesh "
         "improve), or ask for a lower --min-dihedral";
    warnings.push_back({subject, m});
    return warnings;
}

// ---------------------------------------------------------------------------------------
// Sliver smoothing

namespace {

double minDihedralDeg(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d)
{
    const auto angles = dihedralAngles(a, b, c, d);
    return *std::min_element(angles.begin(), angles.end()) * (180.0 / M_PI);
}

/// The limits a vertex move must keep in its star.
struct StarLimits {
    double maxVolume = 0, maxDihedralDeg = 180;
};

StarLimits starLimits(const TetMesh& mesh, const std::vector<int>& star)
{
    StarLimits l;
    l.maxDihedralDeg = 0;
    for (int t : star) {
        const Tetrahedron& q = mesh.tetrahedra[t];
        const Vec3 &a = mesh.points[q[0]], &b = mesh.points[q[1]], &c = mesh.points[q[2]], &d = mesh.points[q[3]];
        l.maxVolume = std::max(l.maxVolume, tetrahedronVolume(a, b, c, d));
        const auto angles = dihedralAngles(a, b, c, d);
        l.maxDihedralDeg = std::max(l.maxDihedralDeg, *std::max_element(angles.begin(), angles.end()) * (180.0 / M_PI));
    }
    return l;
}

/// The smallest dihedral angle of the tetrahedra in \p star with vertex \p v at \p p;
/// -1 when one of them is not positive, is larger than the star's largest was (so volume
/// bounds that held still hold) or has a larger dihedral angle than the star had.
double starQuality(const TetMesh& mesh, const std::vector<int>& star, int v, const Vec3& p, const StarLimits& limits)
{
    double q = 180.0;
    for (int t : star) {
        Vec3 x[4];
        for (int k = 0; k < 4; ++k) {
            const int w = mesh.tetrahedra[t][k];
            x[k] = w == v ? p : mesh.points[w];
        }
        // Relative to the edge lengths, so flat tetrahedra are rejected whatever the scale.
        const double l = std::max({(x[1] - x[0]).sqrnorm(), (x[2] - x[0]).sqrnorm(), (x[3] - x[0]).sqrnorm()});
        const double volume = tetrahedronVolume(x[0], x[1], x[2], x[3]);
        if (!(volume > 1e-12 * l * std::sqrt(l)) || volume > limits.maxVolume) return -1.0;
        const auto angles = dihedralAngles(x[0], x[1], x[2], x[3]);
        if (*std::max_element(angles.begin(), angles.end()) * (180.0 / M_PI) > limits.maxDihedralDeg) return -1.0;
        q = std::min(q, *std::min_element(angles.begin(), angles.end()) * (180.0 / M_PI));
    }
    return q;
}

/// True when the faces opposite \p v in its star form a closed surface (every edge in two
/// of them) and the star lies in one region: v is an interior vertex that may move.
bool movable(const TetMesh& mesh, const std::vector<int>& star, int v)
{
    std::map<std::pair<int, int>, int> edges;
    const int region = mesh.regions[star[0]];
    for (int t : star) {
        if (mesh.regions[t] != region) return false;
        int link[3], n = 0;
        for (int w : mesh.tetrahedra[t])
            if (w != v) link[n++] = w;
        if (n != 3) return false;
        for (int e = 0; e < 3; ++e) {
            const int a = link[e], b = link[(e + 1) % 3];
            ++edges[{std::min(a, b), std::max(a, b)}];
        }
    }
    for (const auto& [edge, count] : edges)
        if (count != 2) return false;
    return true;
}

} // namespace

void recordSliverSmoothing(TetMeshReport& report, const SliverSmoothing& smoothing, double boundDeg)
{
    report.smoothedBelow = smoothing.below;
    report.smoothedMoves = smoothing.moved;
    report.smoothedRemaining = smoothing.remaining;
    report.smoothedRoundsUndone = smoothing.roundsUndone;
    report.smoothSeconds = smoothing.seconds;
    report.dihedralBoundDeg = boundDeg;
}

SliverSmoothing improveSmallDihedrals(TetMesh& mesh, double targetDeg)
{
    const auto start = std::chrono::steady_clock::now();
    SliverSmoothing result;
    if (targetDeg <= 0 || mesh.tetrahedra.empty()) return result;
    // The tetrahedra below the target, in order, and the largest angle: in parallel by blocks.
    std::vector<std::vector<int>> badIn(tetBlocks(mesh));
    std::vector<double> maxIn(badIn.size(), 0.0);
    tbb::parallel_for(std::size_t(0), badIn.size(), [&](std::size_t b) {
        const std::size_t end = std::min(mesh.tetrahedra.size(), (b + 1) * kTetBlock);
        for (std::size_t t = b * kTetBlock; t < end; ++t) {
            const Tetrahedron& q = mesh.tetrahedra[t];
            const auto angles = dihedralAngles(mesh.points[q[0]], mesh.points[q[1]], mesh.points[q[2]], mesh.points[q[3]]);
            maxIn[b] = std::max(maxIn[b], *std::max_element(angles.begin(), angles.end()) * (180.0 / M_PI));
            if (*std::min_element(angles.begin(), angles.end()) * (180.0 / M_PI) < targetDeg) badIn[b].push_back(static_cast<int>(t));
        }
    });
    std::vector<int> bad;
    for (const std::vector<int>& part : badIn) bad.insert(bad.end(), part.begin(), part.end());
    const double meshMaxDeg = *std::max_element(maxIn.begin(), maxIn.end()); // no move makes an angle larger than the mesh's largest
    result.below = bad.size();
    if (bad.empty()) {
        result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        return result;
    }

    // Vertex -> tetrahedra, for the vertices of the bad tetrahedra only (one pass each time,
    // looking vertices up in an array: a hash lookup per corner took seconds on 10 M tetrahedra).
    std::unordered_map<int, std::vector<int>> stars;
    std::vector<int> slot(mesh.points.size(), -1);
    auto addStars = [&](const std::vector<int>& tets) {
        std::vector<std::pair<int, std::vector<int>>> fresh;
        for (int t : tets)
            for (int v : mesh.tetrahedra[t])
                if (slot[v] < 0 && !stars.count(v)) {
                    slot[v] = static_cast<int>(fresh.size());
                    fresh.emplace_back(v, std::vector<int>());
                }
        if (fresh.empty()) return;
        for (std::size_t t = 0; t < mesh.tetrahedra.size(); ++t)
            for (int v : mesh.tetrahedra[t])
                if (slot[v] >= 0) fresh[slot[v]].second.push_back(static_cast<int>(t));
        for (auto& [v, star] : fresh) {
            slot[v] = -1;
            stars.emplace(v, std::move(star));
        }
    };
    addStars(bad);
    std::unordered_map<int, bool> canMove;
    // Search directions: a cube's 6 face and 8 corner directions, normalized.
    std::vector<Vec3> directions;
    for (int x = -1; x <= 1; ++x)
        for (int y = -1; y <= 1; ++y)
            for (int z = -1; z <= 1; ++z)
                if (std::abs(x) + std::abs(y) + std::abs(z) == 1 || (x && y && z)) directions.push_back(Vec3(x, y, z).normalized());

    auto badNow = [&](int t) {
        const Tetrahedron& q = mesh.tetrahedra[t];
        return minDihedralDeg(mesh.points[q[0]], mesh.points[q[1]], mesh.points[q[2]], mesh.points[q[3]]) < targetDeg;
    };
    // Moves v to where its star's smallest dihedral angle is largest; true when it moved.
    // Reads the points of v's star only and writes v's.
    auto moveVertex = [&](int v) {
        const std::vector<int>& star = stars.find(v)->second;
        Vec3 p = mesh.points[v];
        StarLimits limits = starLimits(mesh, star);
        limits.maxDihedralDeg = std::max(limits.maxDihedralDeg, meshMaxDeg);
        double best = starQuality(mesh, star, v, p, limits);
        double shortest = std::numeric_limits<double>::infinity();
        for (int u : star)
            for (int w : mesh.tetrahedra[u])
                if (w != v) shortest = std::min(shortest, (mesh.points[w] - p).norm());
        // Pattern search: the best of the 14 steps, halving the step when none helps
        // (a bounded effort per vertex: many slivers are asked for at large targets).
        double step = 0.25 * shortest;
        for (int evaluations = 0; step > shortest / 64 && evaluations < 210;) {
            Vec3 bestP = p;
            double bestQ = best;
            for (const Vec3& d : directions) {
                const Vec3 candidate = p + d * step;
                const double q = starQuality(mesh, star, v, candidate, limits);
                ++evaluations;
                if (q > bestQ) { bestQ = q; bestP = candidate; }
            }
            if (bestQ > best) { best = bestQ; p = bestP; }
            else step *= 0.5;
        }
        if (p == mesh.points[v]) return false;
        mesh.points[v] = p;
        return true;
    };
    std::vector<char> locked(mesh.points.size(), 0), done(mesh.points.size(), 0);
    // The states the rounds began from: the tetrahedra below the target, the moves made so
    // far and the positions the round changed (to go back to the best should the rounds
    // end with more below the target than there were).
    struct Begun {
        std::vector<int> bad;
        std::size_t moved = 0;
        std::vector<std::pair<int, Vec3>> saved;
    };
    std::vector<Begun> begun;
    for (int round = 0; round < 3 && !bad.empty(); ++round) {
        // The (tetrahedron, vertex) pairs in order, as a sequential sweep would meet them: a
        // vertex moves once a round, for the first of its tetrahedra still bad by then.
        struct Candidate {
            int tet, vertex;
        };
        std::vector<Candidate> pending;
        Begun state{bad, result.moved, {}};
        for (int t : bad)
            for (int v : mesh.tetrahedra[t]) {
                auto it = canMove.find(v);
                if (it == canMove.end()) it = canMove.emplace(v, movable(mesh, stars[v], v)).first;
                if (it->second) pending.push_back({t, v}), state.saved.emplace_back(v, mesh.points[v]);
            }
        begun.push_back(std::move(state));
        // In waves: each takes, in order, the pairs whose vertex shares no tetrahedron with
        // one taken before it in the wave (the rest wait for the next), so its moves read
        // and write disjoint points and run in parallel; the waves depend on the order only.
        std::vector<Candidate> wave, rest;
        std::vector<int> lockedNow;
        while (!pending.empty()) {
            wave.clear(), rest.clear();
            for (const Candidate& c : pending) {
                if (done[c.vertex]) continue;
                if (locked[c.vertex]) {
                    rest.push_back(c);
                    continue;
                }
                wave.push_back(c);
                for (int u : stars.find(c.vertex)->second)
                    for (int w : mesh.tetrahedra[u])
                        if (!locked[w]) locked[w] = 1, lockedNow.push_back(w);
            }
            for (int w : lockedNow) locked[w] = 0;
            lockedNow.clear();
            std::vector<char> movedIn(wave.size(), 0);
            tbb::parallel_for(tbb::blocked_range<std::size_t>(0, wave.size(), 16), [&](const tbb::blocked_range<std::size_t>& r) {
                for (std::size_t i = r.begin(); i < r.end(); ++i) {
                    if (!badNow(wave[i].tet)) continue; // another vertex's move mended it
                    done[wave[i].vertex] = 1;
                    movedIn[i] = moveVertex(wave[i].vertex);
                }
            });
            for (char m : movedIn) result.moved += m;
            pending.swap(rest);
        }
        for (int t : bad)
            for (int v : mesh.tetrahedra[t]) done[v] = 0;
        // Tetrahedra of moved stars may now be below the target (never below their star's old minimum).
        std::vector<int> next;
        std::set<int> seen;
        for (int t : bad)
            for (int v : mesh.tetrahedra[t])
                for (int u : stars[v])
                    if (seen.insert(u).second && badNow(u)) next.push_back(u);
        if (next.size() >= bad.size() && round > 0) { bad = std::move(next); break; }
        bad = std::move(next);
        addStars(bad);
    }
    if (bad.size() > result.below) {
        // More below the target than before: back to the state with the fewest (the latest
        // of those), undoing the rounds after it in reverse (within a round a vertex saved
        // twice had the same position both times). Never taken where the smoothing helps.
        std::size_t best = begun.size(); // the end
        for (std::size_t k = begun.size(); k-- > 0;)
            if (begun[k].bad.size() < (best == begun.size() ? bad.size() : begun[best].bad.size())) best = k;
        for (std::size_t k = begun.size(); k-- > best;)
            for (const auto& [v, p] : begun[k].saved) mesh.points[v] = p;
        result.roundsUndone = begun.size() - best;
        result.moved = begun[best].moved;
        bad = std::move(begun[best].bad);
    }
    result.remaining = bad.size(); // only tetrahedra of moved stars changed
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return result;
}

// ---------------------------------------------------------------------------------------
// Input checks and the PLC

double windingNumber(const TriangleMesh& mesh, const Vec3& p)
{
    // Van Oosterom-Strackee solid angles, summed over the triangles.
    double total = 0;
    for (const Triangle& t : mesh.triangles) {
        const Vec3 a = mesh.vertices[t[0]] - p, b = mesh.vertices[t[1]] - p, c = mesh.vertices[t[2]] - p;
        const double la = a.norm(), lb = b.norm(), lc = c.norm();
        const double numerator = OpenMesh::dot(a, OpenMesh::cross(b, c));
        const double denominator = la * lb * lc + OpenMesh::dot(a, b) * lc + OpenMesh::dot(a, c) * lb + OpenMesh::dot(b, c) * la;
        total += 2.0 * std::atan2(numerator, denominator);
    }
    return total / (4.0 * M_PI);
}

namespace {

std::string surfaceName(const TetrahedralizeOptions& options, std::size_t i)
{
    if (i >= options.surfaces.size()) return options.bound == BoundingDomain::Box ? "bounding box" : "bounding sphere";
    return options.surfaces[i].name.empty() ? "surface " + std::to_string(i + 1) : options.surfaces[i].name;
}

std::string listPairs(const std::vector<std::pair<int, int>>& pairs, std::size_t shown = 5)
{
    std::ostringstream s;
    for (std::size_t k = 0; k < pairs.size() && k < shown; ++k)
        s << (k ? ", " : "") << "(" << pairs[k].first << ", " << pairs[k].second << ")";
    if (pairs.size() > shown) s << ", ...";
    return s.str();
}

/// Throws unless every directed edge has exactly one opposite partner: closed, manifold
/// and consistently oriented. Also rejects degenerate triangles and bad indices.
void checkClosedManifold(const TriangleMesh& mesh, const std::string& name)
{
    if (mesh.triangles.size() < 4) throw Error(name, "a closed surface needs at least 4 triangles");
    const int n = static_cast<int>(mesh.vertices.size());
    for (const Vec3& v : mesh.vertices)
        if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2]))
            throw Error(name, "non-finite vertex coordinates");
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        const Triangle& tri = mesh.triangles[t];
        for (int v : tri)
            if (v < 0 || v >= n) throw Error(name, "triangle " + std::to_string(t) + " has a vertex index out of range");
        if (tri[0] == tri[1] || tri[1] == tri[2] || tri[2] == tri[0])
            throw Error(name, "triangle " + std::to_string(t) + " repeats a vertex");
        const Vec3 normal = OpenMesh::cross(mesh.vertices[tri[1]] - mesh.vertices[tri[0]], mesh.vertices[tri[2]] - mesh.vertices[tri[0]]);
        if (!(normal.sqrnorm() > 0)) throw Error(name, "triangle " + std::to_string(t) + " has zero area");
    }
    // Directed edges sorted by (from, to), then by where a scan in triangle order meets them:
    // a repeated one is non-manifold or inconsistently oriented, one without its opposite
    // is a boundary edge (a sort, in parallel: a hash map took 0.4 s on 258 k triangles).
    struct DirectedEdge {
        std::uint64_t key;
        int triangle, corner;
        bool operator<(const DirectedEdge& o) const
        {
            return key != o.key ? key < o.key : triangle != o.triangle ? triangle < o.triangle : corner < o.corner;
        }
    };
    auto key = [](int a, int b) { return (static_cast<std::uint64_t>(a) << 32) | static_cast<std::uint32_t>(b); };
    std::vector<DirectedEdge> directed(3 * mesh.triangles.size());
    tbb::parallel_for(std::size_t(0), mesh.triangles.size(), [&](std::size_t t) {
        const Triangle& tri = mesh.triangles[t];
        for (int e = 0; e < 3; ++e) directed[3 * t + e] = {key(tri[e], tri[(e + 1) % 3]), static_cast<int>(t), e};
    });
    tbb::parallel_sort(directed.begin(), directed.end());
    // The repeat a scan in triangle order meets first: the smallest second entry of a group.
    const DirectedEdge* repeat = nullptr;
    for (std::size_t i = 1; i < directed.size(); ++i)
        if (directed[i].key == directed[i - 1].key && (i < 2 || directed[i - 2].key != directed[i].key) &&
            (!repeat || std::make_pair(directed[i].triangle, directed[i].corner) < std::make_pair(repeat->triangle, repeat->corner)))
            repeat = &directed[i];
    if (repeat) {
        const DirectedEdge& first = *(repeat - 1);
        const int a = static_cast<int>(repeat->key >> 32), b = static_cast<int>(repeat->key & 0xffffffffu);
        throw Error(name, "edge (" + std::to_string(a) + ", " + std::to_string(b) + ") of triangles " + std::to_string(first.triangle) +
                              " and " + std::to_string(repeat->triangle) + " is non-manifold or the two are oriented inconsistently");
    }
    std::size_t open = 0;
    std::string first;
    for (const DirectedEdge& d : directed) {
        const int a = static_cast<int>(d.key >> 32), b = static_cast<int>(d.key & 0xffffffffu);
        const DirectedEdge opposite{key(b, a), -1, -1};
        const auto it = std::lower_bound(directed.begin(), directed.end(), opposite);
        if (it != directed.end() && it->key == opposite.key) continue;
        if (!open++) first = "edge (" + std::to_string(a) + ", " + std::to_string(b) + ") of triangle " + std::to_string(d.triangle);
    }
    if (open) throw Error(name, "the surface is not closed: " + std::to_string(open) + " boundary edges, e.g. " + first);
    // Consistent and closed, but TetGen would take an inside-out surface's region for its outside.
    const double volume = enclosedVolume(mesh);
    if (!(volume > 0))
        throw Error(name, "the surface is inside out (its triangles face inwards: enclosed volume " +
                              std::to_string(volume) + "); flip the triangles' orientation");
}

} // namespace

Vec3 seedInside(const TriangleMesh& mesh, const std::vector<const TriangleMesh*>& excluded, const std::string& name)
{
    std::vector<std::pair<double, int>> byArea;
    byArea.reserve(mesh.triangles.size());
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        const Triangle& tri = mesh.triangles[t];
        byArea.emplace_back(OpenMesh::cross(mesh.vertices[tri[1]] - mesh.vertices[tri[0]], mesh.vertices[tri[2]] - mesh.vertices[tri[0]]).norm(), static_cast<int>(t));
    }
    const std::size_t tries = std::min<std::size_t>(32, byArea.size());
    std::partial_sort(byArea.begin(), byArea.begin() + tries, byArea.end(), std::greater<>());
    for (double step : {0.1, 0.01, 0.001}) {
        for (std::size_t k = 0; k < tries; ++k) {
            const Triangle& tri = mesh.triangles[byArea[k].second];
            const Vec3 &a = mesh.vertices[tri[0]], &b = mesh.vertices[tri[1]], &c = mesh.vertices[tri[2]];
            const Vec3 centroid = (a + b + c) / 3.0;
            const Vec3 normal = OpenMesh::cross(b - a, c - a).normalized();
            // A step a fraction of the triangle's shortest edge keeps the point off its neighbours.
            const double h = step * std::min({(b - a).norm(), (c - b).norm(), (a - c).norm()});
            for (double side : {-1.0, 1.0}) {
                const Vec3 q = centroid + normal * (side * h);
                if (std::abs(windingNumber(mesh, q)) < 0.5) continue;
                bool clear = true;
                for (const TriangleMesh* other : excluded)
                    if (std::abs(windingNumber(*other, q)) >= 0.5) { clear = false; break; }
                if (clear) return q;
            }
        }
    }
    throw Error(name, "cannot place a region seed inside the surface (nested surfaces too close to it)");
}

namespace {

void boundingBox(const std::vector<TetSurface>& surfaces, Vec3& lo, Vec3& hi)
{
    const double inf = std::numeric_limits<double>::infinity();
    lo = Vec3(inf, inf, inf);
    hi = Vec3(-inf, -inf, -inf);
    for (const TetSurface& s : surfaces)
        for (const Vec3& v : s.mesh.vertices) {
            lo.minimize(v);
            hi.maximize(v);
        }
}

} // namespace

void checkTetgenPlcCrossings(const TetgenPlc& plc, const TetrahedralizeOptions& options)
{
    // Self-intersections and crossings in one pass over all surfaces together.
    const std::size_t n = options.surfaces.size();
    const TriangleMesh all{plc.points, plc.facets, {}};
    const std::vector<std::pair<int, int>> hits = findSelfIntersections(all);
    if (hits.empty()) return;
    // Facets come surface by surface (the bound last): a facet's triangle number in its
    // surface counts from the surface's first facet.
    std::vector<int> firstFacet(n + 1, 0);
    for (std::size_t t = plc.facetSurface.size(); t-- > 0;) firstFacet[plc.facetSurface[t]] = static_cast<int>(t);
    std::map<std::pair<std::size_t, std::size_t>, std::vector<std::pair<int, int>>> bySurfaces;
    for (auto [a, b] : hits) {
        std::size_t sa = plc.facetSurface[a], sb = plc.facetSurface[b];
        int ta = a - firstFacet[sa], tb = b - firstFacet[sb];
        if (sa > sb) { std::swap(sa, sb); std::swap(ta, tb); }
        bySurfaces[{sa, sb}].emplace_back(ta, tb);
    }
    const auto& [surfaces, pairs] = *bySurfaces.begin();
    const std::string count = std::to_string(pairs.size()) + " intersecting pairs of triangles: " + listPairs(pairs);
    if (surfaces.first == surfaces.second)
        throw Error(surfaceName(options, surfaces.first), "the surface intersects itself, " + count);
    if (surfaces.second == n)
        throw Error(surfaceName(options, surfaces.first), "crosses the " + surfaceName(options, n) + " (enlarge the bound), " + count);
    throw Error(surfaceName(options, surfaces.first), "crosses " + surfaceName(options, surfaces.second) + " (triangles of the first, then the second), " + count);
}

TetgenPlc buildTetgenPlc(const TetrahedralizeOptions& options, bool checkCrossings)
{
    if (options.surfaces.empty()) throw Error(options.subject, "no input surfaces");
    const std::size_t n = options.surfaces.size();
    for (std::size_t i = 0; i < n; ++i) checkClosedManifold(options.surfaces[i].mesh, surfaceName(options, i));

    // The bound, as one more surface (index n).
    std::vector<const TriangleMesh*> meshes;
    for (const TetSurface& s : options.surfaces) meshes.push_back(&s.mesh);
    TriangleMesh boundMesh;
    if (options.bound != BoundingDomain::None) {
        Vec3 lo, hi;
        boundingBox(options.surfaces, lo, hi);
        const Vec3 center = (lo + hi) * 0.5;
        if (options.bound == BoundingDomain::Sphere) {
            if (!(options.boundFactor > 1.0)) throw Error("--bound-sphere", "the factor must be greater than 1");
            boundMesh = sphereMesh(center, options.boundFactor * 0.5 * (hi - lo).norm(), std::clamp(options.boundSubdivisions, 1, 7));
        } else {
            Vec3 bmin = options.boundBoxMin, bmax = options.boundBoxMax;
            if (!(bmin[0] < bmax[0] && bmin[1] < bmax[1] && bmin[2] < bmax[2])) {
                if (!(options.boundFactor > 1.0)) throw Error("--bound-box", "the factor must be greater than 1");
                const Vec3 half = (hi - lo) * (0.5 * options.boundFactor);
                bmin = center - half;
                bmax = center + half;
            }
            boundMesh = boxMesh(bmin, bmax);
        }
        meshes.push_back(&boundMesh);
    }

    TetgenPlc plc;
    for (std::size_t i = 0; i < meshes.size(); ++i) {
        const bool isBound = i == n;
        const TriangleMesh& m = *meshes[i];
        const int offset = static_cast<int>(plc.points.size());
        plc.points.insert(plc.points.end(), m.vertices.begin(), m.vertices.end());
        // Facets wound outward: flip a surface given with inward normals.
        const bool flip = enclosedVolume(m) < 0;
        for (std::size_t t = 0; t < m.triangles.size(); ++t) {
            Triangle tri = m.triangles[t];
            if (flip) std::swap(tri[1], tri[2]);
            plc.facets.push_back({tri[0] + offset, tri[1] + offset, tri[2] + offset});
            int marker = options.boundMarker;
            if (!isBound) {
                const TetSurface& s = options.surfaces[i];
                marker = s.marker ? s.marker : !s.mesh.markers.empty() ? s.mesh.markers[t] : static_cast<int>(i) + 2;
            }
            plc.facetMarkers.push_back(marker);
            plc.facetSurface.push_back(static_cast<int>(i));
        }
    }
    if (checkCrossings) checkTetgenPlcCrossings(plc, options);

    try {
        // Nesting: without crossings, a surface is inside another when one of its vertices is.
        std::vector<double> volumes(meshes.size());
        for (std::size_t i = 0; i < meshes.size(); ++i) volumes[i] = std::abs(enclosedVolume(*meshes[i]));
        std::vector<int> parent(n, -1);
        for (std::size_t i = 0; i < n; ++i) {
            const Vec3& probe = meshes[i]->vertices[meshes[i]->triangles[0][0]];
            for (std::size_t j = 0; j < n; ++j) {
                if (j == i || std::abs(windingNumber(*meshes[j], probe)) < 0.5) continue;
                if (parent[i] < 0 || volumes[j] < volumes[parent[i]]) parent[i] = static_cast<int>(j);
            }
            if (!boundMesh.empty() && std::abs(windingNumber(boundMesh, probe)) < 0.5)
                throw Error(surfaceName(options, i), "lies outside the " + surfaceName(options, n) + " (enlarge the bound)");
        }
        plc.parent = parent;
        auto childrenOf = [&](int p) {
            std::vector<const TriangleMesh*> c;
            for (std::size_t i = 0; i < n; ++i)
                if (parent[i] == p) c.push_back(meshes[i]);
            return c;
        };
        for (std::size_t i = 0; i < meshes.size(); ++i) {
            const bool isBound = i == n;
            const Vec3 seed = seedInside(*meshes[i], childrenOf(isBound ? -1 : static_cast<int>(i)), surfaceName(options, i));
            if (isBound) {
                plc.regions.push_back({seed, options.boundRegion, options.boundMaxVolume, static_cast<int>(i)});
            } else {
                const TetSurface& s = options.surfaces[i];
                if (s.interior == SurfaceInterior::Hole) plc.holes.push_back(seed);
                else plc.regions.push_back({seed, s.region ? s.region : static_cast<int>(i) + 2, s.maxVolume, static_cast<int>(i)});
            }
        }
    } catch (const Error&) {
        // Crossing surfaces are what makes the nesting fail: say so rather than the symptom.
        if (!checkCrossings) checkTetgenPlcCrossings(plc, options);
        throw;
    }
    return plc;
}

std::string tetgenSwitches(const TetrahedralizeOptions& options, const TetgenPlc& plc)
{
    auto number = [](double v) {
        char buffer[64];
        std::snprintf(buffer, sizeof buffer, "%.9g", v);
        return std::string(buffer);
    };
    // One region without a volume bound: runTetgen labels it (and checks by volume).
    const bool attributes = plc.regions.size() != 1 || plc.regions[0].maxVolume > 0;
    std::string s = attributes ? "pzAQ" : "pzQ";
    if (!(options.minDihedralDeg >= 0 && options.minDihedralDeg < 70.5))
        throw Error("--min-dihedral", "must be between 0 and 70.5 degrees (a regular tetrahedron's angle)");
    if (!(options.optMaxDihedralDeg >= 0 && options.optMaxDihedralDeg < 180))
        throw Error("--opt-max-dihedral", "must be between 0 and 180 degrees");
    if (options.radiusEdgeRatio > 0) {
        s += "q" + number(options.radiusEdgeRatio);
        if (options.minDihedralDeg > 0) s += "/" + number(options.minDihedralDeg);
    } else if (options.minDihedralDeg > 0) {
        throw Error("--min-dihedral", "needs quality refinement (a radius-edge ratio > 0)");
    }
    if (!(options.maxVolume >= 0 && std::isfinite(options.maxVolume))) throw Error("--max-volume", "must be a positive number");
    const bool volumeBounds = options.maxVolume > 0 ||
        std::any_of(plc.regions.begin(), plc.regions.end(), [](const TetgenPlc::Region& r) { return r.maxVolume > 0; });
    // TetGen 1.5's optimization flips ignore volume bounds; with a lower target they flip
    // more and can leave tetrahedra above the bound, so -o/ only without volume bounds.
    if (options.optMaxDihedralDeg > 0 && !volumeBounds) s += "o/" + number(options.optMaxDihedralDeg);
    if (options.maxVolume > 0) s += "a" + number(options.maxVolume);
    if (std::any_of(plc.regions.begin(), plc.regions.end(), [](const TetgenPlc::Region& r) { return r.maxVolume > 0; }))
        s += "a";
    if (options.preserveSurface) s += "Y";
    s += options.extraSwitches;
    return s;
}

// ---------------------------------------------------------------------------------------
// TetGen in a child process

namespace {

constexpr std::uint32_t kResultOk = 0x4b4f4754;    // "TGOK"
constexpr std::uint32_t kResultError = 0x52454754; // "TGER"
enum ChildError : std::int32_t { TetgenCode = 1, OutOfMemory = 2, Exception = 3 };
constexpr int kExitSendFailed = 120; // the child could not write its result

bool writeAll(int fd, const void* data, std::size_t size)
{
    const char* p = static_cast<const char*>(data);
    while (size > 0) {
        const ssize_t k = ::write(fd, p, size);
        if (k < 0 && errno == EINTR) continue;
        if (k <= 0) return false;
        p += k;
        size -= static_cast<std::size_t>(k);
    }
    return true;
}

template <typename T>
bool writeValue(int fd, const T& v) { return writeAll(fd, &v, sizeof v); }

int childResultFd = -1;

void writeChildError(std::int32_t kind, std::int32_t code, const std::string& message)
{
    const std::uint32_t length = static_cast<std::uint32_t>(message.size());
    (void)(writeValue(childResultFd, kResultError) && writeValue(childResultFd, kind) && writeValue(childResultFd, code) &&
           writeValue(childResultFd, length) && writeAll(childResultFd, message.data(), message.size()));
}

/// The child's std::terminate handler. TetGen throws its error code after freeing its
/// mesh, and unwinding would free it again in ~tetgenmesh (a crash); with no handler on
/// the stack nothing unwinds, and this reports the exception in flight.
[[noreturn]] void childTerminate()
{
    std::int32_t kind = Exception, code = 0;
    std::string message = "unknown exception";
    if (std::exception_ptr e = std::current_exception()) {
        try {
            std::rethrow_exception(e);
        } catch (int x) {
            kind = TetgenCode;
            code = x;
        } catch (const std::bad_alloc&) {
            kind = OutOfMemory;
        } catch (const std::exception& ex) {
            message = ex.what();
        } catch (...) {
        }
    }
    std::fflush(stdout);
    writeChildError(kind, code, message);
    ::_exit(0);
}

/// The child: fills tetgenio from the PLC, runs TetGen, streams the result to \p fd.
/// Deliberately without try/catch (see childTerminate).
[[noreturn]] void runChild(const TetgenPlc& plc, const std::string& switches, int fd, ChildFault fault)
{
    // No core files: a crashed TetGen's core is large and the error says what happened.
    const rlimit noCore{0, 0};
    ::setrlimit(RLIMIT_CORE, &noCore);
    childResultFd = fd;
    std::set_terminate(childTerminate);
    if (fault == ChildFault::Crash) ::raise(SIGSEGV);
    if (fault == ChildFault::Abort) std::abort();
    while (fault == ChildFault::Hang) ::pause();

    tetgenio in, out;
    in.firstnumber = 0;
    in.numberofpoints = static_cast<int>(plc.points.size());
    in.pointlist = new REAL[plc.points.size() * 3];
    for (std::size_t i = 0; i < plc.points.size(); ++i)
        for (int k = 0; k < 3; ++k) in.pointlist[3 * i + k] = plc.points[i][k];
    const std::size_t facetCount = plc.facets.size() + plc.polygonFacets.size();
    in.numberoffacets = static_cast<int>(facetCount);
    in.facetlist = new tetgenio::facet[facetCount];
    in.facetmarkerlist = new int[facetCount];
    for (std::size_t f = 0; f < plc.facets.size(); ++f) {
        tetgenio::facet& facet = in.facetlist[f];
        facet.numberofpolygons = 1;
        facet.polygonlist = new tetgenio::polygon[1];
        facet.numberofholes = 0;
        facet.holelist = nullptr;
        facet.polygonlist[0].numberofvertices = 3;
        facet.polygonlist[0].vertexlist = new int[3];
        for (int k = 0; k < 3; ++k) facet.polygonlist[0].vertexlist[k] = plc.facets[f][k];
        in.facetmarkerlist[f] = static_cast<int>(f) + 1; // maps each output face to its facet
    }
    for (std::size_t k = 0; k < plc.polygonFacets.size(); ++k) {
        const TetgenPlc::PolygonFacet& source = plc.polygonFacets[k];
        tetgenio::facet& facet = in.facetlist[plc.facets.size() + k];
        facet.numberofpolygons = static_cast<int>(source.polygons.size());
        facet.polygonlist = new tetgenio::polygon[source.polygons.size()];
        for (std::size_t p = 0; p < source.polygons.size(); ++p) {
            tetgenio::polygon& polygon = facet.polygonlist[p];
            polygon.numberofvertices = static_cast<int>(source.polygons[p].size());
            polygon.vertexlist = new int[source.polygons[p].size()];
            std::copy(source.polygons[p].begin(), source.polygons[p].end(), polygon.vertexlist);
        }
        facet.numberofholes = static_cast<int>(source.holes.size());
        facet.holelist = source.holes.empty() ? nullptr : new REAL[3 * source.holes.size()];
        for (std::size_t h = 0; h < source.holes.size(); ++h)
            for (int c = 0; c < 3; ++c) facet.holelist[3 * h + c] = source.holes[h][c];
        in.facetmarkerlist[plc.facets.size() + k] = static_cast<int>(plc.facets.size() + k) + 1;
    }
    in.numberofholes = static_cast<int>(plc.holes.size());
    if (!plc.holes.empty()) {
        in.holelist = new REAL[plc.holes.size() * 3];
        for (std::size_t h = 0; h < plc.holes.size(); ++h)
            for (int k = 0; k < 3; ++k) in.holelist[3 * h + k] = plc.holes[h][k];
    }
    in.numberofregions = static_cast<int>(plc.regions.size());
    if (!plc.regions.empty()) {
        in.regionlist = new REAL[plc.regions.size() * 5];
        for (std::size_t r = 0; r < plc.regions.size(); ++r) {
            for (int k = 0; k < 3; ++k) in.regionlist[5 * r + k] = plc.regions[r].point[k];
            in.regionlist[5 * r + 3] = plc.regions[r].id;
            in.regionlist[5 * r + 4] = plc.regions[r].maxVolume > 0 ? plc.regions[r].maxVolume : -1.0;
        }
    }
    std::vector<char> sw(switches.begin(), switches.end());
    sw.push_back('\0');
    ::tetrahedralize(sw.data(), &in, &out);
    std::fflush(stdout);

    const std::int64_t counts[5] = {out.numberofpoints, out.numberoftetrahedra, out.numberofcorners,
                                    out.numberoftetrahedronattributes, out.numberoftrifaces};
    bool ok = writeValue(fd, kResultOk) && writeAll(fd, counts, sizeof counts) &&
              writeAll(fd, out.pointlist, sizeof(REAL) * 3 * out.numberofpoints) &&
              writeAll(fd, out.tetrahedronlist, sizeof(int) * out.numberofcorners * out.numberoftetrahedra);
    if (ok && out.numberoftetrahedronattributes > 0)
        ok = writeAll(fd, out.tetrahedronattributelist, sizeof(REAL) * out.numberoftetrahedronattributes * out.numberoftetrahedra);
    if (ok && out.numberoftrifaces > 0) {
        ok = writeAll(fd, out.trifacelist, sizeof(int) * 3 * out.numberoftrifaces);
        std::vector<int> markers(out.numberoftrifaces, 0);
        if (out.trifacemarkerlist) std::copy(out.trifacemarkerlist, out.trifacemarkerlist + out.numberoftrifaces, markers.begin());
        ok = ok && writeAll(fd, markers.data(), sizeof(int) * markers.size());
    }
    ::close(fd);
    ::_exit(ok ? 0 : kExitSendFailed); // no destructors, no atexit handlers of the parent's copy
}

/// Closes every descriptor above stderr except \p keep.
void closeDescriptorsBut(int keep)
{
    auto closeFrom = [](unsigned first, unsigned last) {
        if (first > last) return;
        if (::close_range(first, last, 0) == 0) return;
        const long open = std::min(::sysconf(_SC_OPEN_MAX), 65536L); // no close_range: one by one
        for (long fd = first; fd <= std::min<long>(last, open); ++fd) ::close(static_cast<int>(fd));
    };
    closeFrom(3, static_cast<unsigned>(keep) - 1);
    closeFrom(static_cast<unsigned>(keep) + 1, ~0u);
}

std::string tetgenCodeMessage(int code)
{
    switch (code) {
    case 1: return "TetGen ran out of memory";
    case 2: return "TetGen hit an internal error";
    case 3: return "TetGen found intersecting input facets";
    case 4: return "TetGen found a very small input feature (below its tolerance)";
    case 5: return "TetGen found two very close input facets (try preserving the surface, -Y)";
    case 10: return "TetGen rejected the input";
    default: return "TetGen failed with error code " + std::to_string(code);
    }
}

/// The last non-empty line TetGen printed, for the error message.
std::string lastLine(const std::string& log)
{
    std::istringstream s(log);
    std::string line, last;
    while (std::getline(s, line)) {
        const auto b = line.find_first_not_of(" \t\r");
        if (b != std::string::npos) last = line.substr(b);
    }
    return last;
}

class Reader {
public:
    Reader(const std::vector<char>& data, const std::string& subject) : data_(data), subject_(subject) {}
    template <typename T>
    T value()
    {
        T v;
        bytes(&v, sizeof v);
        return v;
    }
    void bytes(void* to, std::size_t size)
    {
        if (size > data_.size() - pos_) throw Error(subject_, "TetGen's child process sent a truncated result");
        std::memcpy(to, data_.data() + pos_, size);
        pos_ += size;
    }

private:
    const std::vector<char>& data_;
    const std::string& subject_;
    std::size_t pos_ = 0;
};

/// The volume TetGen should mesh for the PLC's one region: inside the surface holding its
/// seed, less the surfaces nested directly in that one (holes, when there is no other region).
double singleRegionVolume(const TetgenPlc& plc)
{
    const int outer = plc.regions[0].surface;
    const int surfaces = static_cast<int>(plc.parent.size());
    double volume = 0;
    for (std::size_t f = 0; f < plc.facets.size(); ++f) {
        const int s = plc.facetSurface[f];
        const int parentOf = s < surfaces ? plc.parent[s] : -2; // the bound has no parent
        const bool inside = outer == surfaces ? parentOf == -1 : parentOf == outer;
        if (s != outer && !inside) continue;
        const Triangle& t = plc.facets[f];
        const double v = OpenMesh::dot(plc.points[t[0]], OpenMesh::cross(plc.points[t[1]], plc.points[t[2]])) / 6;
        volume += s == outer ? v : -v; // facets are wound outward of their surface
    }
    return volume;
}

} // namespace

TetMesh runTetgen(const TetgenPlc& plc, const std::string& switches, double timeLimitSeconds,
                  const std::string& subject, ChildFault fault, TetgenRun* run,
                  const std::function<void()>& whileRunning)
{
    int result[2], log[2];
    if (::pipe(result) != 0) throw Error(subject, "cannot create a pipe: " + systemErrorMessage(errno));
    if (::pipe(log) != 0) {
        const int e = errno;
        ::close(result[0]);
        ::close(result[1]);
        throw Error(subject, "cannot create a pipe: " + systemErrorMessage(e));
    }
    std::fflush(nullptr); // else the child's copies of unflushed buffers could be written twice
    const auto start = std::chrono::steady_clock::now();
    const pid_t pid = ::fork();
    if (pid < 0) {
        const int e = errno;
        for (int fd : {result[0], result[1], log[0], log[1]}) ::close(fd);
        throw Error(subject, "cannot start TetGen's process: " + systemErrorMessage(e));
    }
    if (pid == 0) {
        ::close(result[0]);
        ::close(log[0]);
        ::dup2(log[1], STDOUT_FILENO);
        ::dup2(log[1], STDERR_FILENO);
        ::close(log[1]);
        // Nothing else stays open here: another thread's TetGen pipes (slabs run two at a
        // time) would otherwise not reach their end of file until this child exits.
        closeDescriptorsBut(result[1]);
        // TetGen allocates millions of small blocks: in the main malloc arena, grown in big
        // steps and never trimmed, rather than in a thread arena grown by mprotect a page
        // range at a time (about a tenth of its time on a VM).
        ::mallopt(M_ARENA_MAX, 1);
        ::mallopt(M_TOP_PAD, 64 << 20);
        ::mallopt(M_TRIM_THRESHOLD, 512 << 20);
        // A fresh thread has no exception handlers above it (the caller's, e.g. a test
        // framework's catch-all, would make TetGen's throw unwind; see childTerminate).
        std::thread worker([&] { runChild(plc, switches, result[1], fault); });
        worker.join();
        ::_exit(kExitSendFailed); // not reached: runChild exits
    }
    ::close(result[1]);
    ::close(log[1]);
    // A 1 MiB pipe (the default maximum; a failure leaves 64 KiB): 30 MB of tetrahedra come
    // in 30 rounds, not 500, each a switch between the processes.
    ::fcntl(result[0], F_SETPIPE_SZ, 1 << 20);
    if (whileRunning) {
        try {
            whileRunning();
        } catch (...) {
            ::kill(pid, SIGKILL);
            ::close(result[0]);
            ::close(log[0]);
            while (::waitpid(pid, nullptr, 0) < 0 && errno == EINTR) {}
            throw;
        }
    }

    // Read both pipes until they close (or the time runs out), then reap the child.
    std::vector<char> data;
    std::string output;
    bool timedOut = false;
    pollfd fds[2] = {{result[0], POLLIN, 0}, {log[0], POLLIN, 0}};
    int open = 2;
    std::vector<char> buffer(1 << 20);
    auto remainingMs = [&]() -> int {
        if (timeLimitSeconds <= 0) return -1;
        const double left = timeLimitSeconds - std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        return left <= 0 ? 0 : static_cast<int>(std::ceil(left * 1000.0));
    };
    while (open > 0) {
        const int wait = remainingMs();
        if (wait == 0) { timedOut = true; break; }
        const int ready = ::poll(fds, 2, wait);
        if (ready < 0) {
            if (errno == EINTR) continue;
            break;
        }
        if (ready == 0) continue; // the next remainingMs() reports the timeout
        for (int k = 0; k < 2; ++k) {
            if (fds[k].fd < 0 || !(fds[k].revents & (POLLIN | POLLHUP | POLLERR))) continue;
            const ssize_t got = ::read(fds[k].fd, buffer.data(), buffer.size());
            if (got < 0 && errno == EINTR) continue;
            if (got <= 0) {
                ::close(fds[k].fd);
                fds[k].fd = -1;
                --open;
            } else if (k == 0) {
                const std::size_t before = data.size();
                data.insert(data.end(), buffer.data(), buffer.data() + got);
                // Once the counts are in, room for the whole result: no regrowing (and
                // faulting in) of the buffer as 30 MB arrive.
                constexpr std::size_t kHeader = sizeof(std::uint32_t) + 5 * sizeof(std::int64_t);
                if (before < kHeader && data.size() >= kHeader) {
                    std::uint32_t tag;
                    std::int64_t c[5];
                    std::memcpy(&tag, data.data(), sizeof tag);
                    std::memcpy(c, data.data() + sizeof tag, sizeof c);
                    if (tag == kResultOk && c[0] >= 0 && c[1] >= 0 && c[2] >= 0 && c[3] >= 0 && c[4] >= 0 && c[0] < (1 << 30) &&
                        c[1] < (1 << 30) && c[2] <= 16 && c[3] <= 16 && c[4] < (1 << 30))
                        data.reserve(kHeader + std::size_t(c[0]) * 3 * sizeof(double) + std::size_t(c[1] * c[2]) * sizeof(int) +
                                     std::size_t(c[1] * c[3]) * sizeof(double) + std::size_t(c[4]) * 4 * sizeof(int));
                }
            } else {
                output.append(buffer.data(), static_cast<std::size_t>(got));
                if (output.size() > 8192) output.erase(0, output.size() - 8192);
            }
        }
    }
    for (const pollfd& p : fds)
        if (p.fd >= 0) ::close(p.fd);
    if (timedOut) ::kill(pid, SIGKILL);
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {}
    if (run) {
        run->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        run->switches = switches;
    }

    if (timedOut) {
        char limit[32];
        std::snprintf(limit, sizeof limit, "%g", timeLimitSeconds);
        throw Error(subject, std::string("TetGen did not finish within the time limit of ") + limit + " s");
    }
    const std::string printed = lastLine(output);
    const std::string said = printed.empty() ? "" : " (TetGen: " + printed + ")";
    if (WIFSIGNALED(status)) {
        const int sig = WTERMSIG(status);
        throw Error(subject, "TetGen crashed (signal " + std::to_string(sig) + ", " + ::strsignal(sig) + ")" +
                                 (sig == SIGKILL ? ", perhaps out of memory" : "") + said);
    }
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
        if (code == kExitSendFailed) throw Error(subject, "TetGen's child process could not send its result");
        // TetGen built without TETLIBRARY exits with its error code.
        throw Error(subject, tetgenCodeMessage(code) + said);
    }

    Reader reader(data, subject);
    const auto tag = reader.value<std::uint32_t>();
    if (tag == kResultError) {
        const auto kind = reader.value<std::int32_t>();
        const auto code = reader.value<std::int32_t>();
        std::string message(reader.value<std::uint32_t>(), '\0');
        reader.bytes(message.data(), message.size());
        if (kind == TetgenCode) throw Error(subject, tetgenCodeMessage(code) + said);
        if (kind == OutOfMemory) throw Error(subject, "TetGen ran out of memory");
        throw Error(subject, "TetGen failed: " + message);
    }
    if (tag != kResultOk) throw Error(subject, "TetGen's child process sent no result" + said);
    std::int64_t counts[5];
    reader.bytes(counts, sizeof counts);
    const std::int64_t np = counts[0], nt = counts[1], corners = counts[2], nattr = counts[3], nf = counts[4];
    if (corners != 4) throw Error(subject, "TetGen returned " + std::to_string(corners) + "-node tetrahedra");

    TetMesh mesh;
    std::vector<double> coords(static_cast<std::size_t>(3 * np));
    reader.bytes(coords.data(), coords.size() * sizeof(double));
    mesh.points.resize(static_cast<std::size_t>(np));
    for (std::int64_t i = 0; i < np; ++i) mesh.points[i] = Vec3(coords[3 * i], coords[3 * i + 1], coords[3 * i + 2]);
    mesh.tetrahedra.resize(static_cast<std::size_t>(nt));
    reader.bytes(mesh.tetrahedra.data(), mesh.tetrahedra.size() * sizeof(Tetrahedron));
    std::vector<double> attributes(static_cast<std::size_t>(nattr * nt));
    reader.bytes(attributes.data(), attributes.size() * sizeof(double));
    mesh.regions.assign(static_cast<std::size_t>(nt), 0);
    double meshVolume = 0;
    for (std::int64_t t = 0; t < nt; ++t) {
        Tetrahedron& tet = mesh.tetrahedra[t];
        for (int v : tet)
            if (v < 0 || v >= np) throw Error(subject, "TetGen returned a tetrahedron with a bad vertex index");
        const double volume = tetrahedronVolume(mesh.points[tet[0]], mesh.points[tet[1]], mesh.points[tet[2]], mesh.points[tet[3]]);
        if (volume < 0) std::swap(tet[2], tet[3]);
        meshVolume += std::abs(volume);
        if (nattr > 0) mesh.regions[t] = static_cast<int>(std::lround(attributes[nattr * t]));
    }
    if (switches.find('A') == std::string::npos && plc.regions.size() == 1) {
        const double expected = singleRegionVolume(plc);
        // The tetrahedra fill what the facets bound: equal but for rounding, far below any pocket.
        if (!(std::abs(meshVolume - expected) <= 1e-11 * expected)) {
            TetgenRun again;
            std::string withAttributes = switches;
            withAttributes.insert(switches.rfind("pz", 0) == 0 ? 2 : 0, "A"); // "pzAQ...", as tetgenSwitches writes it
            TetMesh labelled = runTetgen(plc, withAttributes, timeLimitSeconds, subject, fault, &again);
            if (run) run->seconds += again.seconds, run->switches = again.switches;
            return labelled;
        }
        std::fill(mesh.regions.begin(), mesh.regions.end(), plc.regions[0].id);
    }
    std::vector<Triangle> faces(static_cast<std::size_t>(nf));
    std::vector<int> facetIds(static_cast<std::size_t>(nf));
    reader.bytes(faces.data(), faces.size() * sizeof(Triangle));
    reader.bytes(facetIds.data(), facetIds.size() * sizeof(int));
    mesh.faces.reserve(faces.size());
    mesh.faceMarkers.reserve(faces.size());
    for (std::size_t f = 0; f < faces.size(); ++f) {
        Triangle tri = faces[f];
        for (int v : tri)
            if (v < 0 || v >= np) throw Error(subject, "TetGen returned a face with a bad vertex index");
        const int facet = facetIds[f] - 1;
        const int polygonFacet = facet - static_cast<int>(plc.facets.size());
        if (polygonFacet >= 0 && polygonFacet < static_cast<int>(plc.polygonFacets.size())) {
            mesh.faces.push_back(tri); // as TetGen wound it: a cut face has no outside
            mesh.faceMarkers.push_back(plc.polygonFacets[polygonFacet].marker);
            continue;
        }
        if (facet < 0 || facet >= static_cast<int>(plc.facets.size())) continue; // not on an input facet
        const Triangle& src = plc.facets[facet];
        const Vec3 srcNormal = OpenMesh::cross(plc.points[src[1]] - plc.points[src[0]], plc.points[src[2]] - plc.points[src[0]]);
        const Vec3 normal = OpenMesh::cross(mesh.points[tri[1]] - mesh.points[tri[0]], mesh.points[tri[2]] - mesh.points[tri[0]]);
        if (OpenMesh::dot(normal, srcNormal) < 0) std::swap(tri[1], tri[2]);
        mesh.faces.push_back(tri);
        mesh.faceMarkers.push_back(plc.facetMarkers[facet]);
    }
    return mesh;
}

TetMesh tetrahedralizeSurfaces(const TetrahedralizeOptions& options, TetMeshReport* report, TetgenRun* run,
                               const TetrahedralizeSteps& steps)
{
    const bool checkBefore = static_cast<bool>(steps.beforeTetgen);
    const TetgenPlc plc = buildTetgenPlc(options, checkBefore);
    const std::string switches = tetgenSwitches(options, plc);
    if (steps.beforeTetgen) steps.beforeTetgen(plc, switches);
    TetgenRun ran;
    TetMesh mesh = runTetgen(plc, switches, options.timeLimitSeconds, options.subject, options.childFault, &ran,
                             [&] { if (!checkBefore) checkTetgenPlcCrossings(plc, options); });
    if (run) *run = ran;
    finishTetMesh(mesh, options, ran, report, steps);
    return mesh;
}

void finishTetMesh(TetMesh& mesh, const TetrahedralizeOptions& options, const TetgenRun& ran, TetMeshReport* report,
                   const TetrahedralizeSteps& steps)
{
    if (mesh.tetrahedra.empty()) throw Error(options.subject, "TetGen produced no tetrahedra");
    SliverSmoothing smoothing;
    if (options.smoothSlivers) smoothing = improveSmallDihedrals(mesh, options.minDihedralDeg);
    TetMeshReport scan;
    // The report's scan is parallel and a writer typically sequential: side by side.
    tbb::parallel_invoke([&] { if (report) scan = computeTetMeshReport(mesh, options.minDihedralDeg); },
                         [&] { if (steps.besideReport) steps.besideReport(mesh, ran.switches); });
    if (report) {
        *report = std::move(scan);
        report->seconds = ran.seconds;
        recordSliverSmoothing(*report, smoothing, options.smoothSlivers ? options.minDihedralDeg : 0.0);
    }
}

} // namespace myomesh
