// improveMeshInSlabs: improveMesh of a surface too large for one half-edge mesh, one slab
// at a time (see ImproveOptions::slabs).
//
// Round one improves each slab with the vertices within a margin of its cuts frozen; round
// two improves a window around each cut, whose middle round one left frozen, with
// everything beyond the window's own margin frozen. The margin is wider than any edge the
// passes make, so what a piece changes lies inside it, and its guard sees every triangle
// its moves could reach. The pieces run in three batches (the even slabs, the odd slabs,
// the windows), those of a batch side by side on the surface the batches before left.
#include "mesh/improve_mesh_piece.h"

#include "core/error.h"
#include "core/progress.h"
#include "mesh/mesh_quality.h"
#include "mesh/surface_departure.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/parallel_reduce.h>
#include <tbb/partitioner.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace myomesh {
namespace {

constexpr std::size_t kOneRunTriangles = 8000000;
constexpr std::size_t kSlabTriangles = 4000000;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

/// The whole surface while its pieces are improved: a piece's triangles die and its result
/// is appended; the vertices it froze keep their indices.
struct Surface {
    TriangleMesh mesh;
    std::vector<char> alive; ///< per triangle
};

struct AngleRange {
    double lo = kInf, hi = 0; // degrees
};

AngleRange angleRange(const TriangleMesh& mesh)
{
    auto angle = [](const Vec3& u, const Vec3& v) { return std::atan2(OpenMesh::cross(u, v).norm(), OpenMesh::dot(u, v)); };
    return tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, mesh.triangles.size()), AngleRange{},
        [&](const tbb::blocked_range<std::size_t>& r, AngleRange a) {
            for (std::size_t i = r.begin(); i < r.end(); ++i) {
                const Triangle& t = mesh.triangles[i];
                const Vec3 &p = mesh.vertices[std::size_t(t[0])], &q = mesh.vertices[std::size_t(t[1])],
                           &s = mesh.vertices[std::size_t(t[2])];
                const double A = angle(q - p, s - p), B = angle(s - q, p - q), C = 3.14159265358979323846 - A - B;
                a.lo = std::min({a.lo, A * kRadToDeg, B * kRadToDeg, C * kRadToDeg});
                a.hi = std::max({a.hi, A * kRadToDeg, B * kRadToDeg, C * kRadToDeg});
            }
            return a;
        },
        [](AngleRange a, const AngleRange& b) { // min / max: exact, whatever the split
            a.lo = std::min(a.lo, b.lo), a.hi = std::max(a.hi, b.hi);
            return a;
        });
}

/// Mean and longest edge length (each edge of a closed surface counted from both sides).
std::pair<double, double> edgeLengths(const TriangleMesh& mesh)
{
    struct Acc {
        double sum = 0, longest = 0;
    };
    // Fixed chunks summed in order: the same rounding for any thread count.
    constexpr std::size_t kChunk = 1 << 16;
    const std::size_t chunks = (mesh.triangles.size() + kChunk - 1) / kChunk;
    std::vector<Acc> acc(chunks);
    tbb::parallel_for(std::size_t(0), chunks, [&](std::size_t c) {
        const std::size_t end = std::min(mesh.triangles.size(), (c + 1) * kChunk);
        for (std::size_t i = c * kChunk; i < end; ++i)
            for (int k = 0; k < 3; ++k) {
                const Triangle& t = mesh.triangles[i];
                const double len = (mesh.vertices[std::size_t(t[(k + 1) % 3])] - mesh.vertices[std::size_t(t[k])]).norm();
                acc[c].sum += len, acc[c].longest = std::max(acc[c].longest, len);
            }
    });
    double sum = 0, longest = 0;
    for (const Acc& a : acc) sum += a.sum, longest = std::max(longest, a.longest);
    return {sum / (3.0 * double(mesh.triangles.size())), longest};
}

/// Self-intersecting pairs of \p mesh, counted slab by slab: a pair belongs to the slab of
/// the lowest coordinate of its six vertices along \p axis, and both its triangles have a
/// vertex within \p reach (the longest edge) above it, so a tree of the slab's triangles
/// reaching \p reach beyond it finds every pair the slab owns.
std::size_t countSelfIntersectionsInSlabs(const TriangleMesh& mesh, int axis, const std::vector<double>& cuts, double reach)
{
    std::size_t count = 0;
    for (std::size_t k = 0; k <= cuts.size(); ++k) {
        const double lo = k == 0 ? -kInf : cuts[k - 1], hi = k == cuts.size() ? kInf : cuts[k];
        const TriangleMesh part = submesh(mesh, trianglesAcross(mesh, axis, lo, hi + reach));
        if (part.triangles.empty()) continue;
        auto lowest = [&](int i) {
            const Triangle& t = part.triangles[std::size_t(i)];
            return std::min({part.vertices[std::size_t(t[0])][axis], part.vertices[std::size_t(t[1])][axis],
                             part.vertices[std::size_t(t[2])][axis]});
        };
        for (const auto& [i, j] : findSelfIntersections(part)) {
            const double owner = std::min(lowest(i), lowest(j));
            count += owner >= lo && owner < hi;
        }
    }
    return count;
}

} // namespace

int automaticImproveSlabCount(std::size_t triangles)
{
    if (triangles <= kOneRunTriangles) return 1;
    return static_cast<int>((triangles + kSlabTriangles - 1) / kSlabTriangles);
}

int improveSlabCount(const ImproveOptions& options, std::size_t triangles)
{
    return options.slabs == 0 ? automaticImproveSlabCount(triangles) : options.slabs;
}

ImproveReport improveMeshInSlabs(TriangleMesh& mesh, const ImproveOptions& options, int slabCount)
{
    const auto t0 = std::chrono::steady_clock::now();
    auto phaseStart = t0;
    const auto phaseEnds = [&](ImproveReport& report, const char* name) {
        const auto now = std::chrono::steady_clock::now();
        report.phaseSeconds.emplace_back(name, std::chrono::duration<double>(now - phaseStart).count());
        phaseStart = now;
    };
    // The input as the result will be measured against it: its used vertices only.
    std::vector<char> used(mesh.vertices.size(), 0);
    for (const Triangle& t : mesh.triangles)
        for (int v : t) used[std::size_t(v)] = 1;
    const bool allUsed = std::find(used.begin(), used.end(), 0) == used.end();
    std::vector<char>().swap(used);
    TriangleMesh usedInput;
    if (!allUsed) usedInput = submesh(mesh, {});
    const TriangleMesh& input = allUsed ? mesh : usedInput;
    const std::size_t inputTriangles = input.triangles.size();

    // The axis, the cuts at quantiles of every 16th vertex, the margin.
    Vec3 lo(kInf, kInf, kInf), hi(-kInf, -kInf, -kInf);
    for (const Vec3& p : input.vertices) lo.minimize(p), hi.maximize(p);
    const Vec3 extent = hi - lo;
    const int axis = extent[0] >= extent[1] && extent[0] >= extent[2] ? 0 : extent[1] >= extent[2] ? 1 : 2;
    const auto [meanEdge, longestEdge] = edgeLengths(input);
    ImproveOptions pieceOptions = options;
    pieceOptions.slabs = 1;
    if (options.coarsen && !(options.coarsenEdgeLength > 0)) pieceOptions.coarsenEdgeLength = 2 * meanEdge;
    const double margin = std::max({8 * meanEdge, 2 * longestEdge, options.coarsen ? 2 * pieceOptions.coarsenEdgeLength : 0.0,
                                    options.refine ? 2 * options.refineEdgeLength : 0.0});
    std::vector<double> sample;
    for (std::size_t v = 0; v < input.vertices.size(); v += 16) sample.push_back(input.vertices[v][axis]);
    std::sort(sample.begin(), sample.end());
    // A slab must hold its own frozen bands and half of the windows around its cuts.
    std::vector<double> cuts;
    for (int j = 1; j < slabCount; ++j) {
        const double c = sample[std::size_t(j) * sample.size() / std::size_t(slabCount)];
        if (c - (cuts.empty() ? lo[axis] : cuts.back()) >= 8 * margin && hi[axis] - c >= 8 * margin) cuts.push_back(c);
    }
    if (cuts.empty()) {
        ImproveOptions whole = options;
        whole.slabs = 1;
        return improveMesh(mesh, whole);
    }

    ImproveReport report;
    report.slabs = int(cuts.size()) + 1;
    report.slabAxis = axis;
    report.slabCuts = cuts;
    report.slabMargin = margin;
    {
        const AngleRange before = angleRange(input);
        report.minAngleBefore = before.lo, report.maxAngleBefore = before.hi;
    }
    report.volumeBefore = enclosedVolume(input);

    Surface s;
    s.mesh = input;
    s.alive.assign(s.mesh.triangles.size(), 1);
    if (!options.measureDeparture) { // the input is not needed again
        usedInput = TriangleMesh();
        if (allUsed) mesh = TriangleMesh();
    }
    const bool withMarkers = !s.mesh.markers.empty();

    // A piece improves the surface's triangles with a vertex in [low, high], those in
    // (freeLow, freeHigh) free; round one counts the input's intersecting pairs owned by
    // [ownLow, ownHigh).
    struct PieceBounds {
        double low, high, freeLow, freeHigh;
        bool own;
        double ownLow, ownHigh;
    };
    struct PieceRun {
        std::vector<std::size_t> taken; ///< its triangles in the surface
        ImproveMeshPiece piece;
        std::vector<int> globalOf; ///< per piece input vertex, its index in the surface
        ImproveReport report;
    };
    auto x = [&](int v) { return s.mesh.vertices[std::size_t(v)][axis]; };
    auto takeTriangles = [&](const PieceBounds& b) {
        auto inWindow = [&](int v) { return x(v) >= b.low && x(v) <= b.high; };
        const std::vector<Triangle>& triangles = s.mesh.triangles;
        std::vector<char> take(triangles.size(), 0);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, triangles.size()), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i < r.end(); ++i) {
                const Triangle& t = triangles[i];
                take[i] = s.alive[i] && (inWindow(t[0]) || inWindow(t[1]) || inWindow(t[2]));
            }
        });
        std::vector<std::size_t> taken;
        for (std::size_t i = 0; i < take.size(); ++i)
            if (take[i]) taken.push_back(i);
        return taken;
    };
    // Reads the surface only, so the pieces of a batch run side by side.
    auto improvePiece = [&](const PieceBounds& b, PieceRun& run) {
        std::vector<char> take(s.mesh.triangles.size(), 0);
        for (std::size_t i : run.taken) take[i] = 1;
        run.piece.mesh = submesh(s.mesh, take, &run.globalOf);
        std::vector<char>().swap(take);
        for (const Vec3& p : run.piece.mesh.vertices) run.piece.frozen.push_back(!(p[axis] > b.freeLow && p[axis] < b.freeHigh));
        run.piece.volumeSlack = 0.1 * options.volumeTolerance * std::fabs(report.volumeBefore) * double(run.taken.size()) /
            double(inputTriangles);
        run.report = improveMeshPiece(run.piece, pieceOptions);
    };
    // The result in place of the piece: frozen vertices by their index, the others new.
    auto splice = [&](const PieceBounds& b, PieceRun& run) {
        const ImproveReport& r = run.report;
        ImproveMeshPiece& piece = run.piece;
        std::vector<Vec3>& vertices = s.mesh.vertices;
        std::vector<Triangle>& triangles = s.mesh.triangles;
        report.largestPieceTriangles = std::max(report.largestPieceTriangles, run.taken.size());
        report.iterations = std::max(report.iterations, r.iterations);
        report.flips += r.flips;
        report.collapses += r.collapses;
        report.capSplits += r.capSplits;
        report.verticesRemoved += r.verticesRemoved;
        report.edgesSplit += r.edgesSplit;
        report.verticesMoved += r.verticesMoved;
        report.intersectionRepairs += r.intersectionRepairs;
        report.verticesReverted += r.verticesReverted;
        report.intersectionRollbacks += r.intersectionRollbacks;
        report.checkedEachIteration = report.checkedEachIteration || r.checkedEachIteration;
        report.repairedAtTheEnd = report.repairedAtTheEnd || r.repairedAtTheEnd;
        if (b.own)
            for (const auto& [i, j] : piece.inputIntersections) {
                double owner = kInf;
                for (std::size_t t : {run.taken[std::size_t(i)], run.taken[std::size_t(j)]})
                    for (int v : triangles[t]) owner = std::min(owner, x(v));
                report.selfIntersectionsBefore += owner >= b.ownLow && owner < b.ownHigh;
            }
        std::vector<int> target(piece.mesh.vertices.size());
        std::size_t frozenKept = 0;
        for (std::size_t l = 0; l < target.size(); ++l) {
            const int o = piece.origin[l];
            if (o >= 0 && piece.frozen[std::size_t(o)]) {
                target[l] = run.globalOf[std::size_t(o)];
                if (!(vertices[std::size_t(target[l])] == piece.mesh.vertices[l]))
                    throw Error(options.subject, "internal: a frozen vertex of a slab moved");
                ++frozenKept;
            } else {
                target[l] = int(vertices.size());
                vertices.push_back(piece.mesh.vertices[l]);
            }
        }
        if (frozenKept != std::size_t(std::count(piece.frozen.begin(), piece.frozen.end(), 1)))
            throw Error(options.subject, "internal: a frozen vertex of a slab was removed");
        for (std::size_t i : run.taken) s.alive[i] = 0;
        for (std::size_t i = 0; i < piece.mesh.triangles.size(); ++i) {
            const Triangle& t = piece.mesh.triangles[i];
            triangles.push_back({target[std::size_t(t[0])], target[std::size_t(t[1])], target[std::size_t(t[2])]});
            s.alive.push_back(1);
            if (withMarkers) s.mesh.markers.push_back(piece.mesh.markers[i]);
        }
        if (vertices.size() > std::size_t(std::numeric_limits<int>::max()))
            throw Error(options.subject, "too many vertices for improve in slabs");
    };

    // Three batches: the even slabs, the odd slabs, the windows. The pieces of a batch share
    // no triangle (their cuts are at least 8 margins apart), so each sees the surface as the
    // batches before left it, and they run side by side: a piece's serial passes leave a core
    // idle. Each is isolated, so a thread waiting inside one never starts another (at most
    // one piece a thread in memory). Spliced in order, the result does not depend on the
    // thread count.
    const std::size_t k = cuts.size();
    std::vector<std::vector<PieceBounds>> batches(3);
    for (std::size_t j = 0; j <= k; ++j) {
        const double below = j == 0 ? -kInf : cuts[j - 1], above = j == k ? kInf : cuts[j];
        batches[j % 2].push_back({below - margin, above + margin, below + margin, above - margin, true, below, above});
    }
    for (double c : cuts) batches[2].push_back({c - 3 * margin, c + 3 * margin, c - 2 * margin, c + 2 * margin, false, 0, 0});
    phaseEnds(report, "prepare");
    {
        Progress progress("improve: " + std::to_string(k + 1) + " slabs and " + std::to_string(k) + " windows", 2 * k + 1);
        std::mutex progressMutex;
        for (const std::vector<PieceBounds>& batch : batches) {
            std::vector<PieceRun> runs(batch.size());
            std::vector<char> claimed(s.mesh.triangles.size(), 0);
            for (std::size_t i = 0; i < batch.size(); ++i) {
                runs[i].taken = takeTriangles(batch[i]);
                for (std::size_t t : runs[i].taken) {
                    if (claimed[t]) throw Error(options.subject, "internal: two pieces of a batch share a triangle");
                    claimed[t] = 1;
                }
            }
            std::vector<char>().swap(claimed);
            tbb::parallel_for(
                tbb::blocked_range<std::size_t>(0, batch.size(), 1),
                [&](const tbb::blocked_range<std::size_t>& r) {
                    for (std::size_t i = r.begin(); i < r.end(); ++i) {
                        if (!runs[i].taken.empty()) tbb::this_task_arena::isolate([&] { improvePiece(batch[i], runs[i]); });
                        const std::lock_guard<std::mutex> lock(progressMutex);
                        progress.advance();
                    }
                },
                tbb::simple_partitioner());
            for (std::size_t i = 0; i < batch.size(); ++i) {
                if (!runs[i].taken.empty()) splice(batch[i], runs[i]);
                runs[i] = PieceRun(); // freed as it is spliced
            }
        }
    }

    phaseEnds(report, "pieces");
    // The result: the live triangles and the vertices they use, in order.
    TriangleMesh result = submesh(s.mesh, s.alive);
    s = Surface();

    report.volumeAfter = enclosedVolume(result);
    const AngleRange after = angleRange(result);
    report.minAngleAfter = after.lo, report.maxAngleAfter = after.hi;
    report.targetMet = after.lo >= options.targetMinAngleDeg && after.hi <= options.targetMaxAngleDeg;
    phaseEnds(report, "result");
    if (options.checkSelfIntersections || options.repairSelfIntersections) {
        report.selfIntersections = countSelfIntersectionsInSlabs(result, axis, cuts, edgeLengths(result).second);
        if (options.checkSelfIntersections) report.targetMet = report.targetMet && report.selfIntersections == 0;
        phaseEnds(report, "self_intersections");
    }
    report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (options.measureDeparture) {
        // Side by side: each direction's slab loop has serial parts (the parts' submeshes).
        tbb::parallel_invoke([&] { report.inputToResult = surfaceDepartureInSlabs(input, result, axis, cuts, margin); },
                             [&] { report.resultToInput = surfaceDepartureInSlabs(result, input, axis, cuts, margin); });
        phaseEnds(report, "departure");
    }
    mesh = std::move(result);
    return report;
}

} // namespace myomesh
