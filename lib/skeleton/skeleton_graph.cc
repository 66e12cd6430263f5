#include "skeleton/skeleton_graph.h"

#include "skeleton/voxel_set.h"

#include <openvdb/math/Mat3.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace myomesh {
namespace {

using openvdb::Coord;
using openvdb::Vec3d;
using skeleton_detail::VoxelSet;

/// Gaussian smoothing along a polyline; the window is symmetric and shrinks near the ends,
/// so the ends stay where they are and a straight run stays straight.
std::vector<Vec3d> smoothAlongPath(const std::vector<Vec3d>& p, double sigma)
{
    if (sigma <= 0.0 || p.size() < 3) return p;
    const int reach = int(std::ceil(3.0 * sigma)), n = int(p.size());
    std::vector<double> weight(reach + 1);
    for (int k = 0; k <= reach; ++k) weight[k] = std::exp(-0.5 * k * k / (sigma * sigma));
    std::vector<Vec3d> out(p);
    for (int i = 1; i + 1 < n; ++i) {
        const int w = std::min({reach, i, n - 1 - i});
        Vec3d sum = weight[0] * p[i];
        double total = weight[0];
        for (int k = 1; k <= w; ++k) {
            sum += weight[k] * (p[i - k] + p[i + k]);
            total += 2.0 * weight[k];
        }
        out[i] = sum / total;
    }
    return out;
}

/// The l1 trend filter of a digital curve (Kim, Koh, Boyd and Gorinevsky 2009, with the
/// vector norm of each second difference, so it does not depend on the axes): the points x
/// minimising 1/2 sum |x_i - p_i|^2 + lambda sum |x_(i-1) - 2 x_i + x_(i+1)|, ends pinned.
/// The penalty is the total turning of the curve, so the fit is piecewise straight with few
/// kinks: the staircase and the one-voxel wobble of a thinned path go (their turning is large
/// and local), a bend stays (its turning is paid once, wherever it is), and a smooth arc is
/// not pulled inwards (its total turning does not change as it shrinks). Solved by
/// iteratively reweighted least squares: each step is a pentadiagonal symmetric positive
/// definite system, solved by banded Cholesky for the three coordinates together.
std::vector<Vec3d> fitTrendL1(const std::vector<Vec3d>& p, double lambda)
{
    const int n = int(p.size());
    if (n < 3 || !(lambda > 0.0)) return p;
    const int m = n - 2; // unknowns: the interior points x_1 .. x_(n-2)
    constexpr double kEps = 0.05;          // |second difference| floor, in the units of p
    constexpr double kConverged = 1e-7;    // largest change of a point between two steps
    constexpr int kMaxSteps = 200;
    std::vector<Vec3d> x(p);
    std::vector<double> weight(n, lambda); // per second difference, centred at 1 .. n-2
    std::vector<double> d0(m), d1(m), d2(m); // the band of A = I + D^T W D: (i,i), (i,i+1), (i,i+2)
    std::vector<double> l0(m), l1(m), l2(m);  // L of A = L L^T: diagonal and two sub-diagonals
    std::vector<Vec3d> rhs(m), y(m);
    for (int step = 0; step < kMaxSteps; ++step) {
        std::fill(d0.begin(), d0.end(), 1.0);
        std::fill(d1.begin(), d1.end(), 0.0);
        std::fill(d2.begin(), d2.end(), 0.0);
        for (int i = 0; i < m; ++i) rhs[i] = p[i + 1];
        static const double c[3] = {1.0, -2.0, 1.0};
        for (int j = 1; j <= n - 2; ++j) {
            const double w = weight[j];
            for (int a = 0; a < 3; ++a) {
                const int ia = j - 1 + a; // point index
                if (ia == 0 || ia == n - 1) continue;
                for (int b = 0; b < 3; ++b) {
                    const int ib = j - 1 + b;
                    if (ib == 0 || ib == n - 1) {
                        rhs[ia - 1] -= w * c[a] * c[b] * p[ib];
                    } else if (ib == ia) {
                        d0[ia - 1] += w * c[a] * c[b];
                    } else if (ib == ia + 1) {
                        d1[ia - 1] += w * c[a] * c[b];
                    } else if (ib == ia + 2) {
                        d2[ia - 1] += w * c[a] * c[b];
                    }
                }
            }
        }
        // Banded Cholesky, then the two triangular solves.
        std::fill(l1.begin(), l1.end(), 0.0);
        std::fill(l2.begin(), l2.end(), 0.0);
        for (int i = 0; i < m; ++i) {
            if (i >= 2) l2[i] = d2[i - 2] / l0[i - 2];
            if (i >= 1) l1[i] = (d1[i - 1] - (i >= 2 ? l2[i] * l1[i - 1] : 0.0)) / l0[i - 1];
            l0[i] = std::sqrt(d0[i] - l1[i] * l1[i] - l2[i] * l2[i]);
        }
        for (int i = 0; i < m; ++i) {
            Vec3d s = rhs[i];
            if (i >= 1) s -= l1[i] * y[i - 1];
            if (i >= 2) s -= l2[i] * y[i - 2];
            y[i] = s / l0[i];
        }
        double change = 0.0;
        for (int i = m - 1; i >= 0; --i) {
            Vec3d s = y[i];
            if (i + 1 < m) s -= l1[i + 1] * x[i + 2];
            if (i + 2 < m) s -= l2[i + 2] * x[i + 3];
            const Vec3d xi = s / l0[i];
            change = std::max(change, (xi - x[i + 1]).length());
            x[i + 1] = xi;
        }
        for (int j = 1; j <= n - 2; ++j)
            weight[j] = lambda / std::max(kEps, (x[j - 1] - 2.0 * x[j] + x[j + 1]).length());
        if (step > 0 && change < kConverged) break;
    }
    return x;
}

struct Tracer {
    const openvdb::BoolGrid& grid;
    const SkeletonGraphOptions& options;
    VoxelSet set;
    std::vector<Coord> coords;
    std::vector<std::uint32_t> neighbourStart, neighbours;
    std::vector<int> component;
    int components = 0;

    Tracer(const openvdb::BoolGrid& g, const SkeletonGraphOptions& o) : grid(g), options(o), set(g)
    {
        const std::uint64_t n = set.computeRanks();
        coords.reserve(n);
        set.forEach([&](const Coord& c) { coords.push_back(c); });
        neighbourStart.assign(n + 1, 0);
        std::vector<std::uint32_t> configs(n);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i)
                configs[i] = set.neighbourhood(coords[i]) & ~skeleton_detail::kCentreBit;
        });
        for (std::size_t i = 0; i < n; ++i) neighbourStart[i + 1] = neighbourStart[i] + skeleton_detail::popcount64(configs[i]);
        neighbours.resize(neighbourStart[n]);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                std::uint32_t k = neighbourStart[i];
                for (std::uint32_t m = configs[i]; m; m &= m - 1) {
                    const int b = __builtin_ctz(m);
                    neighbours[k++] = set.rank(coords[i] + Coord(b % 3 - 1, b / 3 % 3 - 1, b / 9 - 1));
                }
            }
        });
        // 26-components, numbered in voxel order.
        component.assign(n, -1);
        std::vector<std::uint32_t> stack;
        for (std::size_t s = 0; s < n; ++s) {
            if (component[s] >= 0) continue;
            component[s] = components;
            stack.assign(1, std::uint32_t(s));
            while (!stack.empty()) {
                const std::uint32_t v = stack.back();
                stack.pop_back();
                for (std::uint32_t k = neighbourStart[v]; k < neighbourStart[v + 1]; ++k)
                    if (component[neighbours[k]] < 0) component[neighbours[k]] = components, stack.push_back(neighbours[k]);
            }
            ++components;
        }
    }

    std::size_t size() const { return coords.size(); }
    int degree(std::uint32_t v) const { return int(neighbourStart[v + 1] - neighbourStart[v]); }
    Vec3d world(std::uint32_t v) const { return grid.transform().indexToWorld(coords[v].asVec3d()); }

    /// Nodes and branches, with \p junction marking the junction voxels.
    void trace(const std::vector<char>& junction, SkeletonGraph& g) const
    {
        const std::size_t n = size();
        std::vector<int> nodeOf(n, -1);
        std::vector<char> visited(n, 0);
        std::vector<std::uint32_t> stack;
        auto addNode = [&](NodeKind kind, std::uint32_t v) {
            SkeletonNode node;
            node.kind = kind;
            node.component = component[v];
            g.nodes.push_back(node);
            return int(g.nodes.size()) - 1;
        };
        for (std::uint32_t v = 0; v < n; ++v) {
            if (nodeOf[v] >= 0) continue;
            if (junction[v]) {
                const int id = addNode(NodeKind::Junction, v);
                nodeOf[v] = id;
                stack.assign(1, v);
                while (!stack.empty()) {
                    const std::uint32_t u = stack.back();
                    stack.pop_back();
                    g.nodes[id].voxels.push_back(coords[u]);
                    for (std::uint32_t k = neighbourStart[u]; k < neighbourStart[u + 1]; ++k) {
                        const std::uint32_t w = neighbours[k];
                        if (junction[w] && nodeOf[w] < 0) nodeOf[w] = id, stack.push_back(w);
                    }
                }
                std::sort(g.nodes[id].voxels.begin(), g.nodes[id].voxels.end());
                Vec3d sum(0.0);
                for (const Coord& c : g.nodes[id].voxels) sum += grid.transform().indexToWorld(c.asVec3d());
                g.nodes[id].positionNm = sum / double(g.nodes[id].voxels.size());
            } else if (degree(v) <= 1) {
                const int id = addNode(degree(v) == 0 ? NodeKind::Isolated : NodeKind::Tip, v);
                nodeOf[v] = id;
                g.nodes[id].voxels.push_back(coords[v]);
                g.nodes[id].positionNm = world(v);
            }
        }
        // Walks from node voxel `from` into its neighbour `first` along path voxels.
        auto walk = [&](int node0, std::uint32_t from, std::uint32_t first) {
            SkeletonBranch b;
            b.node0 = node0;
            std::uint32_t prev = from, cur = first;
            int end = -1;
            if (nodeOf[cur] >= 0) end = nodeOf[cur];
            while (end < 0) {
                visited[cur] = 1;
                b.voxels.push_back(coords[cur]);
                std::uint32_t next = prev;
                for (std::uint32_t k = neighbourStart[cur]; k < neighbourStart[cur + 1]; ++k)
                    if (neighbours[k] != prev) next = neighbours[k];
                if (nodeOf[next] >= 0) end = nodeOf[next];
                else if (visited[next]) end = node0; // cannot happen for degree-2 paths; stay safe
                else prev = cur, cur = next;
            }
            b.node1 = end;
            b.component = g.nodes[node0].component;
            g.branches.push_back(std::move(b));
        };
        const int realNodes = int(g.nodes.size());
        for (int id = 0; id < realNodes; ++id) {
            for (const Coord& c : std::vector<Coord>(g.nodes[id].voxels)) {
                const std::uint32_t v = set.rank(c);
                for (std::uint32_t k = neighbourStart[v]; k < neighbourStart[v + 1]; ++k) {
                    const std::uint32_t u = neighbours[k];
                    if (nodeOf[u] == id) continue;
                    if (nodeOf[u] >= 0) {
                        if (v < u) walk(id, v, u); // two node voxels side by side: one branch
                    } else if (!visited[u]) {
                        walk(id, v, u);
                    }
                }
            }
        }
        // Isolated loops: what is left are degree-2 voxels in components without nodes.
        for (std::uint32_t v = 0; v < n; ++v) {
            if (visited[v] || nodeOf[v] >= 0) continue;
            const int id = addNode(NodeKind::CyclePoint, v);
            nodeOf[v] = id;
            g.nodes[id].voxels.push_back(coords[v]);
            g.nodes[id].positionNm = world(v);
            walk(id, v, neighbours[neighbourStart[v]]);
        }
        // Types, and tip-first order.
        for (auto& b : g.branches) {
            const NodeKind k0 = g.nodes[b.node0].kind, k1 = g.nodes[b.node1].kind;
            if (k0 == NodeKind::CyclePoint) b.type = BranchType::Cycle;
            else if (k0 == NodeKind::Tip && k1 == NodeKind::Tip) b.type = BranchType::TipTip;
            else if (k0 == NodeKind::Junction && k1 == NodeKind::Junction) b.type = BranchType::JunctionJunction;
            else {
                b.type = BranchType::TipJunction;
                if (k0 != NodeKind::Tip) std::swap(b.node0, b.node1), std::reverse(b.voxels.begin(), b.voxels.end());
            }
        }
    }
};

void measureBranch(SkeletonBranch& b, const SkeletonGraph& g, const openvdb::BoolGrid& grid, double sigma, double lambda)
{
    b.pointsNm.clear();
    b.pointsNm.push_back(g.nodes[b.node0].positionNm);
    for (const Coord& c : b.voxels) b.pointsNm.push_back(grid.transform().indexToWorld(c.asVec3d()));
    b.pointsNm.push_back(g.nodes[b.node1].positionNm);
    b.smoothedNm = smoothAlongPath(b.pointsNm, sigma);
    b.voxelPathLengthNm = polylineLength(b.pointsNm);
    // The fit is done in index space, where the digitisation is the same along every axis.
    std::vector<Vec3d> index(b.pointsNm.size());
    for (std::size_t i = 0; i < index.size(); ++i) index[i] = grid.transform().worldToIndex(b.pointsNm[i]);
    std::vector<Vec3d> fitted = fitTrendL1(index, lambda);
    for (Vec3d& q : fitted) q = grid.transform().indexToWorld(q);
    b.lengthNm = polylineLength(fitted);
    b.euclideanLengthNm = b.type == BranchType::Cycle ? 0.0 : (b.pointsNm.back() - b.pointsNm.front()).length();
    double weighted = 0.0;
    for (std::size_t i = 1; i < b.smoothedNm.size(); ++i) {
        const Vec3d d = b.smoothedNm[i] - b.smoothedNm[i - 1];
        weighted += d.length() * angleToAxisDeg(d, g.longAxis);
    }
    const double smoothedLength = polylineLength(b.smoothedNm);
    b.meanOrientationDeg = smoothedLength > 0.0 ? weighted / smoothedLength : 0.0;
}

} // namespace

double polylineLength(const std::vector<Vec3d>& p)
{
    double length = 0.0;
    for (std::size_t k = 1; k < p.size(); ++k) length += (p[k] - p[k - 1]).length();
    return length;
}

const char* nodeKindName(NodeKind kind)
{
    switch (kind) {
    case NodeKind::Tip: return "tip";
    case NodeKind::Junction: return "junction";
    case NodeKind::Isolated: return "isolated";
    case NodeKind::CyclePoint: return "cycle_point";
    }
    return "?";
}

const char* branchTypeName(BranchType type)
{
    switch (type) {
    case BranchType::TipTip: return "tip-tip";
    case BranchType::TipJunction: return "tip-junction";
    case BranchType::JunctionJunction: return "junction-junction";
    case BranchType::Cycle: return "cycle";
    }
    return "?";
}

double angleToAxisDeg(const Vec3d& d, const Vec3d& unitAxis)
{
    const double length = d.length();
    if (length <= 0.0) return 0.0;
    const double c = std::min(1.0, std::abs(d.dot(unitAxis)) / length);
    return std::acos(c) * 180.0 / M_PI;
}

Vec3d principalAxis(const openvdb::BoolGrid& mask)
{
    // Per-leaf sums in parallel, added in leaf order: the same result for any thread count.
    std::vector<const openvdb::BoolTree::LeafNodeType*> leaves;
    for (auto leaf = mask.tree().cbeginLeaf(); leaf; ++leaf) leaves.push_back(&*leaf);
    struct Sums { double n = 0, s[3] = {0, 0, 0}, ss[6] = {0, 0, 0, 0, 0, 0}; };
    std::vector<Sums> sums(leaves.size() + 1);
    auto add = [&](Sums& a, const Vec3d& p) {
        a.n += 1;
        for (int i = 0; i < 3; ++i) a.s[i] += p[i];
        a.ss[0] += p[0] * p[0], a.ss[1] += p[0] * p[1], a.ss[2] += p[0] * p[2];
        a.ss[3] += p[1] * p[1], a.ss[4] += p[1] * p[2], a.ss[5] += p[2] * p[2];
    };
    // Relative to one voxel of the grid, so the sums stay well conditioned.
    Vec3d ref(0.0);
    if (!leaves.empty()) ref = mask.transform().indexToWorld(leaves.front()->origin().asVec3d());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.size()), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i)
            for (auto v = leaves[i]->cbeginValueOn(); v; ++v)
                add(sums[i], mask.transform().indexToWorld(v.getCoord().asVec3d()) - ref);
    });
    auto it = mask.tree().cbeginValueOn();
    it.setMaxDepth(it.getLeafDepth() - 1); // tiles only, not every voxel
    for (; it; ++it)
        if (!it.isVoxelValue()) {
            openvdb::CoordBBox box;
            it.getBoundingBox(box);
            for (auto c = box.begin(); c; ++c) add(sums.back(), mask.transform().indexToWorld((*c).asVec3d()) - ref);
        }
    Sums t;
    for (const Sums& s : sums) {
        t.n += s.n;
        for (int i = 0; i < 3; ++i) t.s[i] += s.s[i];
        for (int i = 0; i < 6; ++i) t.ss[i] += s.ss[i];
    }
    if (t.n < 2) return Vec3d(1, 0, 0);
    const Vec3d m(t.s[0] / t.n, t.s[1] / t.n, t.s[2] / t.n);
    openvdb::math::Mat3d cov(t.ss[0] / t.n - m[0] * m[0], t.ss[1] / t.n - m[0] * m[1], t.ss[2] / t.n - m[0] * m[2],
                             t.ss[1] / t.n - m[0] * m[1], t.ss[3] / t.n - m[1] * m[1], t.ss[4] / t.n - m[1] * m[2],
                             t.ss[2] / t.n - m[0] * m[2], t.ss[4] / t.n - m[1] * m[2], t.ss[5] / t.n - m[2] * m[2]);
    openvdb::math::Mat3d q;
    Vec3d eigen;
    openvdb::math::diagonalizeSymmetricMatrix(cov, q, eigen);
    int best = 0;
    for (int i = 1; i < 3; ++i)
        if (eigen[i] > eigen[best]) best = i;
    Vec3d axis(q(0, best), q(1, best), q(2, best));
    axis.normalize();
    int big = 0;
    for (int i = 1; i < 3; ++i)
        if (std::abs(axis[i]) > std::abs(axis[big])) big = i;
    return axis[big] < 0.0 ? -axis : axis;
}

namespace {

/// The distance in nm from voxel c's centre to the nearest background voxel centre of \p mask
/// (searched up to \p maxVoxels away; 0 when none) and, through \p towards, the offset to the
/// first such voxel found in a fixed order.
double nearestBackgroundNm(const openvdb::BoolGrid& mask, const Coord& c, int maxVoxels, Vec3d* towards)
{
    const Vec3d h = mask.voxelSize();
    const double minH = std::min({h[0], h[1], h[2]});
    auto acc = mask.getConstAccessor();
    double best = std::numeric_limits<double>::max();
    for (int k = 1; k <= maxVoxels; ++k) {
        if (k * minH - 0.5 * minH > best) break; // a shell this far cannot hold anything closer
        // The shell at Chebyshev distance k.
        for (int dz = -k; dz <= k; ++dz)
            for (int dy = -k; dy <= k; ++dy)
                for (int dx = -k; dx <= k; ++dx) {
                    if (std::max({std::abs(dx), std::abs(dy), std::abs(dz)}) != k) continue;
                    const Coord n = c + Coord(dx, dy, dz);
                    if (acc.isValueOn(n) && acc.getValue(n)) continue;
                    const Vec3d d(dx * h[0], dy * h[1], dz * h[2]);
                    if (d.length() < best) {
                        best = d.length();
                        if (towards) *towards = d;
                    }
                }
    }
    return best == std::numeric_limits<double>::max() ? 0.0 : best;
}

} // namespace

double localRadiusNm(const openvdb::BoolGrid& mask, const Coord& c, int maxVoxels)
{
    const Vec3d h = mask.voxelSize();
    const double minH = std::min({h[0], h[1], h[2]});
    double best = nearestBackgroundNm(mask, c, maxVoxels, nullptr);
    if (best == 0.0) best = (maxVoxels + 1) * minH;
    return std::max(0.0, best - 0.5 * minH);
}

double localHalfThicknessNm(const openvdb::BoolGrid& mask, const Coord& c, int maxVoxels)
{
    const Vec3d h = mask.voxelSize();
    const double minH = std::min({h[0], h[1], h[2]});
    Vec3d towards(0, 0, 0);
    const double best = nearestBackgroundNm(mask, c, maxVoxels, &towards);
    if (best == 0.0) return (maxVoxels + 0.5) * minH;
    // The other side: step away from the nearest background in half voxels until the background.
    auto acc = mask.getConstAccessor();
    const Vec3d u = towards / best;
    double other = (maxVoxels + 1) * minH;
    for (double t = 0.5 * minH; t <= maxVoxels * minH; t += 0.5 * minH) {
        const Vec3d p = c.asVec3d() - Vec3d(u[0] * t / h[0], u[1] * t / h[1], u[2] * t / h[2]);
        const Coord q(int(std::floor(p[0] + 0.5)), int(std::floor(p[1] + 0.5)), int(std::floor(p[2] + 0.5)));
        if (acc.isValueOn(q) && acc.getValue(q)) continue;
        const Coord d = q - c;
        other = Vec3d(d.x() * h[0], d.y() * h[1], d.z() * h[2]).length();
        break;
    }
    return 0.5 * (std::max(0.0, best - 0.5 * minH) + std::max(0.0, other - 0.5 * minH));
}

SkeletonGraph buildSkeletonGraph(const openvdb::BoolGrid& skeleton, const SkeletonGraphOptions& options)
{
    Tracer tracer(skeleton, options);
    const std::size_t n = tracer.size();
    std::vector<char> junction(n);
    for (std::uint32_t v = 0; v < n; ++v) junction[v] = tracer.degree(v) > 2;

    SkeletonGraph g;
    g.voxels = n;
    const double lambda = options.lengthFitPenaltyVoxels;
    g.components = tracer.components;
    g.voxelSizeNm = skeleton.voxelSize();
    if (options.longAxis) {
        g.longAxis = *options.longAxis;
        if (g.longAxis.length() <= 0.0) g.longAxis = Vec3d(1, 0, 0);
        g.longAxis.normalize();
    } else {
        g.longAxis = principalAxis(options.mask ? *options.mask : skeleton);
    }

    for (int round = 0;; ++round) {
        g.nodes.clear();
        g.branches.clear();
        tracer.trace(junction, g);
        for (auto& b : g.branches) measureBranch(b, g, skeleton, options.smoothingSteps, lambda);
        if (!(options.mergeJunctionsWithinNm > 0.0) || round >= 16) break;
        bool merged = false;
        for (const auto& b : g.branches)
            if (b.type == BranchType::JunctionJunction && b.node0 != b.node1 && b.lengthNm < options.mergeJunctionsWithinNm) {
                for (const Coord& c : b.voxels) junction[tracer.set.rank(c)] = 1;
                merged = true;
            }
        if (!merged) break;
    }

    if (options.mask) {
        const openvdb::BoolGrid& mask = *options.mask;
        // Radii of node voxels and branch points (mask index space = skeleton index space).
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, g.nodes.size()), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                const auto& vox = g.nodes[i].voxels;
                const Coord c = g.nodes[i].kind == NodeKind::Junction
                    ? Coord::round(skeleton.transform().worldToIndex(g.nodes[i].positionNm)) : vox.front();
                g.nodes[i].radiusNm = localRadiusNm(mask, c);
            }
        });
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, g.branches.size()), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                auto& b = g.branches[i];
                b.radiiNm.clear();
                b.radiiNm.push_back(g.nodes[b.node0].radiusNm);
                for (const Coord& c : b.voxels) b.radiiNm.push_back(localRadiusNm(mask, c));
                b.radiiNm.push_back(g.nodes[b.node1].radiusNm);
            }
        });
        if (options.extendTipsByRadius) {
            for (auto& b : g.branches) {
                for (int end = 0; end < 2; ++end) {
                    SkeletonNode& node = g.nodes[end == 0 ? b.node0 : b.node1];
                    if (node.kind != NodeKind::Tip || b.pointsNm.size() < 2) continue;
                    const std::size_t m = b.pointsNm.size();
                    const std::size_t inner = std::min<std::size_t>(3, m - 1);
                    const Vec3d tip = end == 0 ? b.pointsNm.front() : b.pointsNm.back();
                    Vec3d d = tip - (end == 0 ? b.pointsNm[inner] : b.pointsNm[m - 1 - inner]);
                    if (d.length() <= 0.0) continue;
                    d.normalize();
                    node.positionNm = tip + d * node.radiusNm;
                }
            }
            for (auto& b : g.branches) {
                auto radii = b.radiiNm;
                measureBranch(b, g, skeleton, options.smoothingSteps, lambda);
                b.radiiNm = radii;
            }
        }
    }
    return g;
}

std::vector<Vec3d> resampleBranch(const SkeletonBranch& branch, double spacingNm)
{
    const std::vector<Vec3d>& p = branch.smoothedNm.empty() ? branch.pointsNm : branch.smoothedNm;
    if (p.empty()) return {};
    const double length = polylineLength(p);
    const int pieces = std::max(1, int(std::lround(length / std::max(spacingNm, 1e-9))));
    std::vector<Vec3d> out;
    out.reserve(pieces + 1);
    out.push_back(p.front());
    std::size_t seg = 1;
    double walked = 0.0; // arc length at p[seg - 1]
    for (int k = 1; k < pieces; ++k) {
        const double target = length * k / pieces;
        while (seg + 1 < p.size() && walked + (p[seg] - p[seg - 1]).length() < target) {
            walked += (p[seg] - p[seg - 1]).length();
            ++seg;
        }
        const double segLength = (p[seg] - p[seg - 1]).length();
        const double t = segLength > 0.0 ? std::clamp((target - walked) / segLength, 0.0, 1.0) : 0.0;
        out.push_back(p[seg - 1] + t * (p[seg] - p[seg - 1]));
    }
    out.push_back(p.back());
    return out;
}

} // namespace myomesh
