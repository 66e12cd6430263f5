#include "tetmesh/tetrahedralize_in_slabs.h"

#include "core/error.h"
#include "core/splitmix64.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstring>
#include <exception>
#include <limits>
#include <mutex>
#include <numeric>
#include <string>
#include <thread>
#include <unordered_map>
#include <unordered_set>

namespace myomesh {

namespace {

/// The faces TetGen makes on cut j carry kCutMarker + j (far below any user's marker).
constexpr int kCutMarker = std::numeric_limits<int>::min() + 1;

/// The PLC's triangles after the nudges and the splits along the cuts.
struct SplitSurface {
    std::vector<Vec3> points;
    std::vector<int> plane; ///< per point: the cut it lies on, -1 for none
    std::vector<Triangle> triangles;
    std::vector<int> marker, surface;
};

/// Splits every triangle that crosses the plane x[axis] = c into three, on both sides of it,
/// with one new point per crossed edge (the same for the two triangles of the edge).
void splitAlong(SplitSurface& s, int axis, double c, int j)
{
    std::unordered_map<std::uint64_t, int> cutOf;
    auto cutPoint = [&](int u, int v) {
        const int lo = std::min(u, v), hi = std::max(u, v);
        const std::uint64_t key = (std::uint64_t(lo) << 32) | std::uint32_t(hi);
        const auto it = cutOf.find(key);
        if (it != cutOf.end()) return it->second;
        const Vec3 p = s.points[lo], q = s.points[hi];
        Vec3 x = p + (q - p) * ((c - p[axis]) / (q[axis] - p[axis]));
        x[axis] = c;
        const int id = static_cast<int>(s.points.size());
        s.points.push_back(x);
        s.plane.push_back(j);
        cutOf.emplace(key, id);
        return id;
    };
    // In place: a crossing triangle becomes its first piece, the other two go to the end
    // (they lie on one side of this plane, so the scan need not see them).
    const std::size_t n = s.triangles.size();
    for (std::size_t t = 0; t < n; ++t) {
        const Triangle tri = s.triangles[t];
        bool below[3];
        int count = 0;
        for (int k = 0; k < 3; ++k) count += below[k] = s.points[tri[k]][axis] < c;
        if (count == 0 || count == 3) continue;
        const int marker = s.marker[t], surface = s.surface[t];
        auto add = [&](const Triangle& x) {
            s.triangles.push_back(x);
            s.marker.push_back(marker);
            s.surface.push_back(surface);
        };
        int k = 0; // the vertex alone on its side
        while (below[k] == below[(k + 1) % 3] || below[k] == below[(k + 2) % 3]) ++k;
        const int a = tri[k], b = tri[(k + 1) % 3], d = tri[(k + 2) % 3];
        const int p = cutPoint(a, b), q = cutPoint(a, d);
        s.triangles[t] = {a, p, q};
        // The quadrilateral p b d q, by its shorter diagonal.
        if ((s.points[p] - s.points[d]).sqrnorm() <= (s.points[b] - s.points[q]).sqrnorm()) {
            add({p, b, d});
            add({p, d, q});
        } else {
            add({p, b, q});
            add({q, b, d});
        }
    }
}

struct Point2 {
    double x, y;
};

bool insidePolygon(const std::vector<Point2>& polygon, const Point2& p)
{
    bool inside = false;
    for (std::size_t i = 0, j = polygon.size() - 1; i < polygon.size(); j = i++) {
        const Point2 &a = polygon[i], &b = polygon[j];
        if ((a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y)) inside = !inside;
    }
    return inside;
}

/// Points for TetGen's triangulation of a cut face: cell centres (jittered, so no four are
/// cocircular) of a quadtree refined near the loops' short edges, so their spacing grows
/// from the local edge length by about a factor two a cell; inside the outer loop and
/// outside the others, and at least about a cell from every loop.
std::vector<Point2> cutFacePoints(const std::vector<std::vector<Point2>>& loops, std::size_t outer)
{
    struct Edge {
        Point2 a, b;
        int level;
    };
    std::vector<Edge> edges;
    std::vector<double> inner, all;
    for (std::size_t l = 0; l < loops.size(); ++l)
        for (std::size_t i = 0; i < loops[l].size(); ++i) {
            const Point2 a = loops[l][i], b = loops[l][(i + 1) % loops[l].size()];
            const double length = std::hypot(b.x - a.x, b.y - a.y);
            edges.push_back({a, b, 0});
            (l == outer ? all : inner).push_back(length);
        }
    std::vector<double>& lengths = inner.empty() ? all : inner;
    if (lengths.empty()) return {};
    std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
    // The finest cell: 0.7 of the loops' median edge (finer cut faces leave fewer slivers on
    // the side that must keep them; 4 slabs of the paper-sized network: 135 tetrahedra below
    // 10 degrees against 320 with 1.0 and reach 2, for 9 % more tetrahedra).
    const double s0 = 0.7 * lengths[lengths.size() / 2];
    if (!(s0 > 0)) return {};
    Point2 lo{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
    Point2 hi{-lo.x, -lo.y};
    for (const Point2& p : loops[outer]) {
        lo = {std::min(lo.x, p.x), std::min(lo.y, p.y)};
        hi = {std::max(hi.x, p.x), std::max(hi.y, p.y)};
    }
    int top = 0;
    for (Edge& e : edges) {
        const double length = std::hypot(e.b.x - e.a.x, e.b.y - e.a.y);
        e.level = length > s0 ? std::min(40, static_cast<int>(std::floor(std::log2(length / s0)))) : 0;
        top = std::max(top, e.level);
    }
    const double extent = std::max(hi.x - lo.x, hi.y - lo.y);
    top = std::clamp(std::max(top, static_cast<int>(std::ceil(std::log2(extent / s0))) - 2), 0, 40);

    // Per level, the cells holding a loop (near) and those holding an edge shorter than the
    // level's cell (fine), from samples half the finest cell apart along every edge.
    auto key = [](std::int64_t i, std::int64_t j) {
        return (std::uint64_t(i + (std::int64_t(1) << 31)) << 32) | std::uint64_t(std::uint32_t(j + (std::int64_t(1) << 31)));
    };
    std::vector<std::unordered_set<std::uint64_t>> near(top + 1), fine(top + 1);
    for (const Edge& e : edges) {
        const double length = std::hypot(e.b.x - e.a.x, e.b.y - e.a.y);
        const int n = std::max(1, static_cast<int>(std::ceil(length / (0.5 * s0))));
        for (int t = 0; t <= n; ++t) {
            const double f = static_cast<double>(t) / n;
            const Point2 p{e.a.x + (e.b.x - e.a.x) * f, e.a.y + (e.b.y - e.a.y) * f};
            for (int k = 0; k <= top; ++k) {
                const double s = std::ldexp(s0, k);
                const std::uint64_t c = key(static_cast<std::int64_t>(std::floor((p.x - lo.x) / s)),
                                            static_cast<std::int64_t>(std::floor((p.y - lo.y) / s)));
                near[k].insert(c);
                if (k > e.level) fine[k].insert(c);
            }
        }
    }
    const int reach = 3; // cells: a coarser cell at least three of its own from a finer one
    auto nearCell = [&](const std::unordered_set<std::uint64_t>& cells, std::int64_t i, std::int64_t j) {
        for (int di = -reach; di <= reach; ++di)
            for (int dj = -reach; dj <= reach; ++dj)
                if (cells.count(key(i + di, j + dj))) return true;
        return false;
    };

    // Inside the domain: an odd number of loops above the point (a vertical ray), counted
    // over the edges of its strip.
    const double width = 8 * s0;
    const std::size_t strips = static_cast<std::size_t>(std::floor((hi.x - lo.x) / width)) + 1;
    std::vector<std::vector<int>> edgesIn(strips);
    auto stripOf = [&](double x) {
        return static_cast<std::size_t>(std::clamp(std::floor((x - lo.x) / width), 0.0, static_cast<double>(strips - 1)));
    };
    for (std::size_t e = 0; e < edges.size(); ++e)
        for (std::size_t i = stripOf(std::min(edges[e].a.x, edges[e].b.x)); i <= stripOf(std::max(edges[e].a.x, edges[e].b.x)); ++i)
            edgesIn[i].push_back(static_cast<int>(e));
    auto inDomain = [&](const Point2& p) {
        if (p.x <= lo.x || p.x >= hi.x || p.y <= lo.y || p.y >= hi.y) return false;
        int crossings = 0;
        for (int id : edgesIn[stripOf(p.x)]) {
            const Edge& e = edges[id];
            if ((e.a.x > p.x) != (e.b.x > p.x) && p.y < e.a.y + (p.x - e.a.x) * (e.b.y - e.a.y) / (e.b.x - e.a.x)) ++crossings;
        }
        return crossings % 2 == 1;
    };

    std::vector<Point2> points;
    const double topCell = std::ldexp(s0, top);
    std::vector<std::array<std::int64_t, 3>> stack;
    const std::int64_t nx = static_cast<std::int64_t>(std::ceil((hi.x - lo.x) / topCell));
    const std::int64_t ny = static_cast<std::int64_t>(std::ceil((hi.y - lo.y) / topCell));
    for (std::int64_t i = nx; i-- > 0;)
        for (std::int64_t j = ny; j-- > 0;) stack.push_back({top, i, j});
    while (!stack.empty()) {
        const auto [k, i, j] = stack.back();
        stack.pop_back();
        if (k > 0 && nearCell(fine[k], i, j)) {
            for (int c = 3; c >= 0; --c) stack.push_back({k - 1, 2 * i + (c & 1), 2 * j + (c >> 1)});
            continue;
        }
        if (nearCell(near[k], i, j)) continue;
        const double s = std::ldexp(s0, static_cast<int>(k));
        const std::uint64_t h = splitmix64(key(i, j) ^ (std::uint64_t(k) << 58));
        const double jx = (static_cast<double>(h & 0xffff) / 65535.0 - 0.5) * 0.3;
        const double jy = (static_cast<double>((h >> 16) & 0xffff) / 65535.0 - 0.5) * 0.3;
        const Point2 p{lo.x + (static_cast<double>(i) + 0.5 + jx) * s, lo.y + (static_cast<double>(j) + 0.5 + jy) * s};
        if (inDomain(p)) points.push_back(p);
    }
    return points;
}

/// One cut's face: its loops (split-surface points), the lumen point inside each loop of a
/// surface, and the points placed inside it.
struct CutFace {
    std::vector<std::vector<int>> loops;
    std::vector<Vec3> lumen;
    std::vector<Vec3> points;
};

/// \p below: the triangles of the slab below cut \p j, in order.
CutFace makeCutFace(const SplitSurface& s, const std::vector<int>& below, int j, int axis, double c, int boundSurface)
{
    const int ua = (axis + 1) % 3, va = (axis + 2) % 3;
    // The cut's edges, directed as the triangles below it have them.
    std::unordered_map<int, std::pair<int, int>> next; // from -> (to, triangle)
    std::vector<int> starts;
    for (int t : below) {
        const Triangle& tri = s.triangles[t];
        for (int e = 0; e < 3; ++e) {
            const int u = tri[e], v = tri[(e + 1) % 3];
            if (s.plane[u] == j && s.plane[v] == j) {
                next[u] = {v, t};
                starts.push_back(u);
            }
        }
    }
    CutFace face;
    std::vector<std::vector<Point2>> loops2;
    std::vector<int> loopSurface;
    std::unordered_set<int> used;
    for (int start : starts) {
        if (used.count(start)) continue;
        std::vector<int> loop;
        int triangle = -1;
        int u = start;
        do {
            const auto it = next.find(u);
            if (it == next.end() || !used.insert(u).second)
                throw Error("--slabs", "internal error: cut " + std::to_string(j + 1) + " has an open or branching loop");
            loop.push_back(u);
            triangle = it->second.second;
            u = it->second.first;
        } while (u != start);
        std::vector<Point2> loop2;
        for (int v : loop) loop2.push_back({s.points[v][ua], s.points[v][va]});
        loopSurface.push_back(s.surface[triangle]);
        face.loops.push_back(std::move(loop));
        loops2.push_back(std::move(loop2));
    }
    std::size_t outer = loops2.size();
    for (std::size_t l = 0; l < loops2.size(); ++l)
        if (loopSurface[l] == boundSurface) {
            if (outer != loops2.size()) throw Error("--slabs", "cut " + std::to_string(j + 1) + " crosses the bound twice");
            outer = l;
        }
    if (outer == loops2.size()) throw Error("--slabs", "cut " + std::to_string(j + 1) + " misses the bound");

    // A facet hole point inside each loop of a surface whose inside is lumen: just inside
    // the loop, off the midpoint of an edge. A loop can lie inside another (a cut along a
    // sheet of the surface), so the inside is lumen when an even number of loops hold it.
    std::vector<std::array<double, 4>> boxes; // per loop: min x, min y, max x, max y
    for (const std::vector<Point2>& loop : loops2) {
        std::array<double, 4> b{loop[0].x, loop[0].y, loop[0].x, loop[0].y};
        for (const Point2& p : loop) b = {std::min(b[0], p.x), std::min(b[1], p.y), std::max(b[2], p.x), std::max(b[3], p.y)};
        boxes.push_back(b);
    }
    auto loopsHolding = [&](const Point2& p) {
        int count = 0;
        for (std::size_t m = 0; m < loops2.size(); ++m)
            if (p.x >= boxes[m][0] && p.x <= boxes[m][2] && p.y >= boxes[m][1] && p.y <= boxes[m][3] && insidePolygon(loops2[m], p)) ++count;
        return count;
    };
    for (std::size_t l = 0; l < loops2.size(); ++l) {
        if (l == outer) continue;
        bool placed = false;
        for (double step : {0.3, 0.1, 0.03}) {
            for (std::size_t e = 0; e < loops2[l].size() && !placed; ++e) {
                const Point2 a = loops2[l][e], b = loops2[l][(e + 1) % loops2[l].size()];
                for (double side : {1.0, -1.0}) {
                    const Point2 p{0.5 * (a.x + b.x) - side * step * (b.y - a.y), 0.5 * (a.y + b.y) + side * step * (b.x - a.x)};
                    if (!insidePolygon(loops2[l], p)) continue;
                    placed = true;
                    if (loopsHolding(p) % 2 == 1) break; // an island of the domain
                    Vec3 x;
                    x[axis] = c;
                    x[ua] = p.x;
                    x[va] = p.y;
                    face.lumen.push_back(x);
                    break;
                }
            }
            if (placed) break;
        }
        if (!placed) throw Error("--slabs", "cannot place a point inside a cross-section of cut " + std::to_string(j + 1));
    }
    for (const Point2& p : cutFacePoints(loops2, outer)) {
        Vec3 x;
        x[axis] = c;
        x[ua] = p.x;
        x[va] = p.y;
        face.points.push_back(x);
    }
    return face;
}

struct CoordinateKey {
    std::array<std::uint64_t, 3> bits;
    bool operator==(const CoordinateKey& o) const { return bits == o.bits; }
};
struct CoordinateHash {
    std::size_t operator()(const CoordinateKey& k) const { return splitmix64(k.bits[0] ^ splitmix64(k.bits[1] ^ splitmix64(k.bits[2]))); }
};
CoordinateKey coordinateKey(const Vec3& p)
{
    CoordinateKey k;
    for (int i = 0; i < 3; ++i) std::memcpy(&k.bits[i], &p[i], sizeof(double));
    return k;
}

/// Runs \p job(s) for every slab s, \p concurrent at a time: the even slabs in order, and
/// each odd slab once the even slabs beside it, whose cut faces it meshes against, are done
/// (so no round of slabs waits for its slowest). Rethrows the first failure by slab; a slab
/// beside a failed one is not run.
template <typename Job>
void runSlabsWhenReady(int slabCount, int concurrent, const Job& job)
{
    enum class State { Waiting, Running, Done, Failed };
    std::vector<State> state(static_cast<std::size_t>(slabCount), State::Waiting);
    std::vector<std::exception_ptr> errors(static_cast<std::size_t>(slabCount));
    std::vector<int> order;
    for (int s = 0; s < slabCount; s += 2) order.push_back(s);
    for (int s = 1; s < slabCount; s += 2) order.push_back(s);
    std::mutex mutex;
    std::condition_variable changed;
    auto neighbours = [&](int s, State wanted, bool all) {
        bool any = false, every = true;
        for (int e : {s - 1, s + 1})
            if (e >= 0 && e < slabCount) {
                const bool is = state[std::size_t(e)] == wanted;
                any = any || is, every = every && is;
            }
        return all ? every : any;
    };
    auto worker = [&] {
        std::unique_lock<std::mutex> lock(mutex);
        for (;;) {
            int pick = -1;
            bool running = false;
            for (int s : order) {
                State& st = state[std::size_t(s)];
                running = running || st == State::Running;
                if (st != State::Waiting || pick >= 0) continue;
                if (s % 2 == 1 && neighbours(s, State::Failed, false)) st = State::Failed;
                else if (s % 2 == 0 || neighbours(s, State::Done, true)) pick = s;
            }
            if (pick < 0) {
                if (!running && std::none_of(state.begin(), state.end(), [](State st) { return st == State::Waiting; })) break;
                changed.wait(lock);
                continue;
            }
            state[std::size_t(pick)] = State::Running;
            lock.unlock();
            State outcome = State::Done;
            try {
                job(pick);
            } catch (...) {
                errors[std::size_t(pick)] = std::current_exception();
                outcome = State::Failed;
            }
            lock.lock();
            state[std::size_t(pick)] = outcome;
            changed.notify_all();
        }
        changed.notify_all();
    };
    std::vector<std::thread> threads;
    for (int t = 1; t < std::max(1, concurrent) && t < slabCount; ++t) threads.emplace_back(worker);
    worker();
    for (std::thread& t : threads) t.join();
    for (const std::exception_ptr& e : errors)
        if (e) std::rethrow_exception(e);
}

/// What tetrahedralizeInSlabs needs of the options; "" when they have it.
std::string slabsCannotTake(const TetrahedralizeOptions& options)
{
    if (!options.preserveSurface) return "needs --preserve-surface (the cut faces are kept as triangulated)";
    if (options.bound == BoundingDomain::None) return "needs a bound (--bound-sphere or --bound-box)";
    if (options.boundMaxVolume > 0) return "does not take a volume bound of the bound's region";
    for (const TetSurface& s : options.surfaces)
        if (s.interior != SurfaceInterior::Hole) return "needs every surface to be a hole (--hole), as in the lm-network preset";
    return "";
}

} // namespace

int automaticSlabCount(const TetrahedralizeOptions& options)
{
    if (!slabsCannotTake(options).empty()) return 1;
    std::size_t triangles = 0;
    for (const TetSurface& s : options.surfaces) triangles += s.mesh.triangles.size();
    constexpr std::size_t kOneRun = 1000000, kPerSlab = 500000;
    return triangles <= kOneRun ? 1 : static_cast<int>((triangles + kPerSlab - 1) / kPerSlab);
}

TetMesh tetrahedralizeInSlabs(const TetrahedralizeOptions& options, const SlabOptions& slabs, TetMeshReport* report,
                              TetgenRun* run, const TetrahedralizeSteps& steps, SlabReport* slabReport)
{
    const auto start = std::chrono::steady_clock::now();
    const bool automatic = slabs.slabs == 0;
    const int slabCount = automatic ? automaticSlabCount(options) : slabs.slabs;
    auto wholeRunReport = [&](const TetMesh& mesh) {
        if (!slabReport) return;
        *slabReport = SlabReport();
        slabReport->tetrahedra = {mesh.tetrahedra.size()};
    };
    if (automatic && slabCount == 1) {
        TetMesh mesh = tetrahedralizeSurfaces(options, report, run, steps);
        wholeRunReport(mesh);
        return mesh;
    }
    if (slabCount < 2) throw Error("--slabs", "needs at least 2 slabs (0: automatic)");
    if (const std::string cannot = slabsCannotTake(options); !cannot.empty()) throw Error("--slabs", cannot);
    if (!(slabs.nudgeFraction > 0 && slabs.nudgeFraction < 0.5)) throw Error("--slabs", "the nudge fraction must be in (0, 0.5)");

    const bool checkBefore = static_cast<bool>(steps.beforeTetgen);
    const TetgenPlc plc = buildTetgenPlc(options, checkBefore);
    const bool nested = std::any_of(plc.parent.begin(), plc.parent.end(), [](int p) { return p >= 0; });
    if (nested && !automatic) throw Error("--slabs", "needs surfaces that are not nested in one another");
    const std::string switches = tetgenSwitches(options, plc);
    if (steps.beforeTetgen) steps.beforeTetgen(plc, switches);
    if (nested) { // automatic: the whole run, as tetrahedralizeSurfaces does it
        TetgenRun ran;
        TetMesh mesh = runTetgen(plc, switches, options.timeLimitSeconds, options.subject, options.childFault, &ran,
                                 [&] { if (!checkBefore) checkTetgenPlcCrossings(plc, options); });
        if (run) *run = ran;
        finishTetMesh(mesh, options, ran, report, steps);
        wholeRunReport(mesh);
        return mesh;
    }
    const int boundSurface = static_cast<int>(options.surfaces.size());

    // The axis and the cuts: the surfaces' longest extent, at quantiles of their triangles.
    Vec3 lo(std::numeric_limits<double>::infinity()), hi(-std::numeric_limits<double>::infinity());
    for (std::size_t f = 0; f < plc.facets.size(); ++f)
        if (plc.facetSurface[f] != boundSurface)
            for (int k : plc.facets[f]) {
                lo.minimize(plc.points[k]);
                hi.maximize(plc.points[k]);
            }
    const Vec3 extent = hi - lo;
    const int axis = extent[0] >= extent[1] && extent[0] >= extent[2] ? 0 : extent[1] >= extent[2] ? 1 : 2;
    const int planes = slabCount - 1;
    std::vector<double> along; // the surface triangles' centroids on the axis
    for (std::size_t f = 0; f < plc.facets.size(); ++f)
        if (plc.facetSurface[f] != boundSurface) {
            const Triangle& t = plc.facets[f];
            along.push_back((plc.points[t[0]][axis] + plc.points[t[1]][axis] + plc.points[t[2]][axis]) / 3.0);
        }
    std::sort(along.begin(), along.end());
    // Near each quantile, the position that crosses the fewest triangles: between the
    // Z-disks' sheets of tubules rather than along one.
    std::vector<double> starts, ends;
    for (std::size_t f = 0; f < plc.facets.size(); ++f) {
        if (plc.facetSurface[f] == boundSurface) continue;
        const Triangle& t = plc.facets[f];
        starts.push_back(std::min({plc.points[t[0]][axis], plc.points[t[1]][axis], plc.points[t[2]][axis]}));
        ends.push_back(std::max({plc.points[t[0]][axis], plc.points[t[1]][axis], plc.points[t[2]][axis]}));
    }
    std::sort(starts.begin(), starts.end());
    std::sort(ends.begin(), ends.end());
    auto crossed = [&](double c) {
        return (std::lower_bound(starts.begin(), starts.end(), c) - starts.begin()) - (std::lower_bound(ends.begin(), ends.end(), c) - ends.begin());
    };
    std::vector<double> cuts;
    for (int j = 0; j < planes; ++j) {
        const double quantile = along[std::min(along.size() - 1, along.size() * static_cast<std::size_t>(j + 1) / static_cast<std::size_t>(slabCount))];
        const double window = 0.25 * extent[axis] / slabCount;
        double c = quantile;
        auto fewest = crossed(c);
        for (int k = 0; k <= 64; ++k) {
            const double candidate = quantile - window + 2 * window * k / 64;
            const auto crossings = crossed(candidate);
            if (crossings < fewest || (crossings == fewest && std::abs(candidate - quantile) < std::abs(c - quantile))) {
                fewest = crossings;
                c = candidate;
            }
        }
        if (!cuts.empty() && !(c > cuts.back())) throw Error("--slabs", "too many slabs for these surfaces");
        cuts.push_back(c);
    }

    // Vertices near a cut move away from it along the axis, so the split triangles have no
    // needles (a cut passes next to some vertex of hundreds of cross-sections).
    SplitSurface split;
    split.points = plc.points;
    split.plane.assign(plc.points.size(), -1);
    split.triangles = plc.facets;
    split.marker = plc.facetMarkers;
    split.surface = plc.facetSurface;
    std::vector<double> shortest(plc.points.size(), std::numeric_limits<double>::infinity());
    for (const Triangle& t : plc.facets)
        for (int e = 0; e < 3; ++e) {
            const double length = (plc.points[t[e]] - plc.points[t[(e + 1) % 3]]).norm();
            shortest[t[e]] = std::min(shortest[t[e]], length);
            shortest[t[(e + 1) % 3]] = std::min(shortest[t[(e + 1) % 3]], length);
        }
    // At most a quarter of the cuts' spacing: a vertex moved off one cut (the bound's edges
    // can be longer than a slab) must not land near the next, nor be moved again by it.
    double spacing = std::numeric_limits<double>::infinity();
    for (int j = 1; j < planes; ++j) spacing = std::min(spacing, cuts[j] - cuts[j - 1]);
    std::size_t nudged = 0;
    for (std::size_t i = 0; i < split.points.size(); ++i) {
        if (!std::isfinite(shortest[i])) continue;
        const double tolerance = std::min(slabs.nudgeFraction * shortest[i], 0.25 * spacing);
        const double x = split.points[i][axis];
        const auto above = std::lower_bound(cuts.begin(), cuts.end(), x);
        double c = above == cuts.end() ? cuts.back() : *above; // the nearest cut
        if (above != cuts.begin() && (above == cuts.end() || x - *(above - 1) < *above - x)) c = *(above - 1);
        const double d = x - c;
        if (std::abs(d) < tolerance) {
            split.points[i][axis] = c + (d >= 0 ? tolerance : -tolerance);
            ++nudged;
        }
    }
    for (int j = 0; j < planes; ++j) splitAlong(split, axis, cuts[j], j);
    std::vector<std::vector<int>> trianglesOf(slabCount); // by the centroid, in order
    for (std::size_t t = 0; t < split.triangles.size(); ++t) {
        const Triangle& tri = split.triangles[t];
        const double x = (split.points[tri[0]][axis] + split.points[tri[1]][axis] + split.points[tri[2]][axis]) / 3.0;
        trianglesOf[std::upper_bound(cuts.begin(), cuts.end(), x) - cuts.begin()].push_back(static_cast<int>(t));
    }
    std::vector<CutFace> faces(planes);
    for (int j = 0; j < planes; ++j) faces[j] = makeCutFace(split, trianglesOf[j], j, axis, cuts[j], boundSurface);

    // A slab's PLC: its triangles and, for an even slab, its cut faces as polygons with the
    // placed points; for an odd one, the triangles its even neighbours left there.
    std::vector<TetMesh> meshes(slabCount);
    std::vector<double> seconds(slabCount, 0.0);
    auto slabPlc = [&](int slab) {
        TetgenPlc p;
        std::unordered_map<int, int> local;
        auto localPoint = [&](int v) {
            const auto [it, fresh] = local.emplace(v, static_cast<int>(p.points.size()));
            if (fresh) p.points.push_back(split.points[v]);
            return it->second;
        };
        for (int t : trianglesOf[slab]) {
            const Triangle& tri = split.triangles[t];
            p.facets.push_back({localPoint(tri[0]), localPoint(tri[1]), localPoint(tri[2])});
            p.facetMarkers.push_back(split.marker[t]);
            p.facetSurface.push_back(split.surface[t]);
        }
        for (int j : {slab - 1, slab}) {
            if (j < 0 || j >= planes) continue;
            const int owner = j % 2 == 0 ? j : j + 1; // the even slab beside the cut
            if (owner == slab) {
                TetgenPlc::PolygonFacet facet;
                for (const std::vector<int>& loop : faces[j].loops) {
                    std::vector<int> polygon;
                    for (int v : loop) polygon.push_back(localPoint(v));
                    facet.polygons.push_back(std::move(polygon));
                }
                for (const Vec3& x : faces[j].points) {
                    facet.polygons.push_back({static_cast<int>(p.points.size())});
                    p.points.push_back(x);
                }
                facet.holes = faces[j].lumen;
                facet.marker = kCutMarker + j;
                p.polygonFacets.push_back(std::move(facet));
            } else {
                std::unordered_map<CoordinateKey, int, CoordinateHash> byCoordinates;
                for (std::size_t v = 0; v < p.points.size(); ++v)
                    if (p.points[v][axis] == cuts[j]) byCoordinates.emplace(coordinateKey(p.points[v]), static_cast<int>(v));
                const TetMesh& neighbour = meshes[owner];
                for (std::size_t f = 0; f < neighbour.faces.size(); ++f) {
                    if (neighbour.faceMarkers[f] != kCutMarker + j) continue;
                    Triangle tri;
                    for (int k = 0; k < 3; ++k) {
                        const Vec3& x = neighbour.points[neighbour.faces[f][k]];
                        const auto [it, fresh] = byCoordinates.emplace(coordinateKey(x), static_cast<int>(p.points.size()));
                        if (fresh) p.points.push_back(x);
                        tri[k] = it->second;
                    }
                    p.facets.push_back(tri);
                    p.facetMarkers.push_back(kCutMarker + j);
                    p.facetSurface.push_back(-1);
                }
            }
        }
        // The inside of a piece of surface that no cut opens needs a hole point.
        std::vector<int> parent(p.points.size());
        std::iota(parent.begin(), parent.end(), 0);
        auto find = [&](int v) {
            while (parent[v] != v) v = parent[v] = parent[parent[v]];
            return v;
        };
        for (std::size_t f = 0; f < p.facets.size(); ++f) {
            if (p.facetSurface[f] < 0 || p.facetSurface[f] == boundSurface) continue;
            for (int e = 1; e < 3; ++e) parent[find(p.facets[f][e])] = find(p.facets[f][0]);
        }
        std::vector<char> open(p.points.size(), 0);
        for (std::size_t v = 0; v < p.points.size(); ++v)
            if (std::binary_search(cuts.begin(), cuts.end(), p.points[v][axis])) open[find(static_cast<int>(v))] = 1;
        std::unordered_map<int, TriangleMesh> closed;
        std::vector<int> order;
        for (std::size_t f = 0; f < p.facets.size(); ++f) {
            if (p.facetSurface[f] < 0 || p.facetSurface[f] == boundSurface) continue;
            const int root = find(p.facets[f][0]);
            if (open[root]) continue;
            auto [it, fresh] = closed.try_emplace(root);
            if (fresh) order.push_back(root);
            it->second.triangles.push_back(p.facets[f]);
        }
        for (int root : order) {
            TriangleMesh& piece = closed[root];
            std::unordered_map<int, int> compact;
            for (Triangle& t : piece.triangles)
                for (int& v : t) {
                    const auto [it, fresh] = compact.emplace(v, static_cast<int>(piece.vertices.size()));
                    if (fresh) piece.vertices.push_back(p.points[v]);
                    v = it->second;
                }
            p.holes.push_back(seedInside(piece, {}, "slab " + std::to_string(slab + 1)));
        }
        return p;
    };
    auto meshSlab = [&](int slab, bool checkCrossings) {
        const TetgenPlc p = slabPlc(slab);
        TetgenRun ran;
        meshes[slab] = runTetgen(p, switches, options.timeLimitSeconds, options.subject, options.childFault, &ran,
                                 [&] { if (checkCrossings) checkTetgenPlcCrossings(plc, options); });
        seconds[slab] = ran.seconds;
    };
    runSlabsWhenReady(slabCount, slabs.concurrent, [&](int slab) { meshSlab(slab, slab == 0 && !checkBefore); });

    // Both sides of a cut must have the same faces there (TetGen kept them, -Y).
    for (int j = 0; j < planes; ++j) {
        auto faceSet = [&](const TetMesh& m) {
            std::vector<std::array<std::uint64_t, 9>> out;
            for (std::size_t f = 0; f < m.faces.size(); ++f) {
                if (m.faceMarkers[f] != kCutMarker + j) continue;
                std::array<CoordinateKey, 3> k3;
                for (int k = 0; k < 3; ++k) k3[k] = coordinateKey(m.points[m.faces[f][k]]);
                std::sort(k3.begin(), k3.end(), [](const CoordinateKey& a, const CoordinateKey& b) { return a.bits < b.bits; });
                std::array<std::uint64_t, 9> flat;
                for (int k = 0; k < 9; ++k) flat[k] = k3[k / 3].bits[k % 3];
                out.push_back(flat);
            }
            std::sort(out.begin(), out.end());
            return out;
        };
        if (faceSet(meshes[j]) != faceSet(meshes[j + 1]))
            throw Error(options.subject, "the slabs' meshes do not meet face to face at cut " + std::to_string(j + 1));
    }
    // Joined by the points on the cuts (the same doubles on both sides).
    TetMesh mesh;
    std::unordered_map<CoordinateKey, int, CoordinateHash> shared;
    std::size_t points = 0, tetrahedra = 0, faceCount = 0;
    for (const TetMesh& m : meshes) points += m.points.size(), tetrahedra += m.tetrahedra.size(), faceCount += m.faces.size();
    mesh.points.reserve(points);
    mesh.tetrahedra.reserve(tetrahedra);
    mesh.faces.reserve(faceCount);
    mesh.faceMarkers.reserve(faceCount);
    std::vector<std::size_t> slabTetrahedra;
    for (TetMesh& m : meshes) {
        slabTetrahedra.push_back(m.tetrahedra.size());
        std::vector<int> global(m.points.size());
        for (std::size_t v = 0; v < m.points.size(); ++v) {
            const Vec3& x = m.points[v];
            if (std::binary_search(cuts.begin(), cuts.end(), x[axis])) {
                const auto [it, fresh] = shared.emplace(coordinateKey(x), static_cast<int>(mesh.points.size()));
                if (fresh) mesh.points.push_back(x);
                global[v] = it->second;
            } else {
                global[v] = static_cast<int>(mesh.points.size());
                mesh.points.push_back(x);
            }
        }
        for (const Tetrahedron& t : m.tetrahedra) mesh.tetrahedra.push_back({global[t[0]], global[t[1]], global[t[2]], global[t[3]]});
        for (std::size_t f = 0; f < m.faces.size(); ++f) {
            if (m.faceMarkers[f] >= kCutMarker && m.faceMarkers[f] < kCutMarker + planes) continue; // inside now
            const Triangle& t = m.faces[f];
            mesh.faces.push_back({global[t[0]], global[t[1]], global[t[2]]});
            mesh.faceMarkers.push_back(m.faceMarkers[f]);
        }
        m = TetMesh();
    }
    mesh.regions.assign(mesh.tetrahedra.size(), options.boundRegion);

    // The tetrahedra must fill the bound less the surfaces (as split): else a piece was lost.
    double expected = 0, meshVolume = 0;
    for (std::size_t t = 0; t < split.triangles.size(); ++t) {
        const Triangle& tri = split.triangles[t];
        const double v = OpenMesh::dot(split.points[tri[0]], OpenMesh::cross(split.points[tri[1]], split.points[tri[2]])) / 6;
        expected += split.surface[t] == boundSurface ? v : -v;
    }
    for (const Tetrahedron& t : mesh.tetrahedra)
        meshVolume += tetrahedronVolume(mesh.points[t[0]], mesh.points[t[1]], mesh.points[t[2]], mesh.points[t[3]]);
    if (!(std::abs(meshVolume - expected) <= 1e-9 * std::abs(expected)))
        throw Error(options.subject, "the slabs' tetrahedra do not fill the domain (volume " + std::to_string(meshVolume) +
                                         " of " + std::to_string(expected) + " nm^3)");

    TetgenRun ran;
    ran.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    ran.switches = switches;
    if (run) *run = ran;
    if (slabReport) {
        slabReport->axis = axis;
        slabReport->cuts = cuts;
        slabReport->nudged = nudged;
        slabReport->cutFacePoints = 0;
        for (const CutFace& f : faces) slabReport->cutFacePoints += f.points.size();
        slabReport->tetrahedra = slabTetrahedra;
        slabReport->seconds = seconds;
    }
    finishTetMesh(mesh, options, ran, report, steps);
    return mesh;
}

} // namespace myomesh
