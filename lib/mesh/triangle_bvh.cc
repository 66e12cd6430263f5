#include "mesh/triangle_bvh.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include <algorithm>
#include <cmath>

namespace myomesh {

namespace {

/// Squared distance from \p p to the segment [a, b]; \p q receives the nearest point.
double segmentDistanceSquared(const Vec3& p, const Vec3& a, const Vec3& b, Vec3& q)
{
    const Vec3 ab = b - a;
    const double len2 = ab.sqrnorm();
    const double t = len2 > 0 ? std::clamp(OpenMesh::dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
    q = a + t * ab;
    return (p - q).sqrnorm();
}

/// Squared distance from \p p to the closed triangle (a, b, c); \p q receives the nearest
/// point. Inside the triangle's prism it is the distance to the plane; outside, the
/// nearest point lies on an edge that faces p, one whose opposite barycentric weight is
/// negative. A degenerate triangle is its three edges.
double triangleDistanceSquared(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c, Vec3& q)
{
    const Vec3 n = OpenMesh::cross(b - a, c - a);
    const double n2 = n.sqrnorm();
    bool edge[3] = {true, true, true}; // bc, ca, ab
    if (n2 > 0) {
        // Weights (times n2) of p's projection: triple products with n ignore p's height.
        const Vec3 pa = a - p, pb = b - p, pc = c - p;
        const double wa = OpenMesh::dot(n, OpenMesh::cross(pb, pc));
        const double wb = OpenMesh::dot(n, OpenMesh::cross(pc, pa));
        const double wc = OpenMesh::dot(n, OpenMesh::cross(pa, pb));
        if (wa >= 0 && wb >= 0 && wc >= 0) {
            const double h = OpenMesh::dot(p - a, n);
            q = p - (h / n2) * n;
            return h * h / n2;
        }
        edge[0] = wa < 0, edge[1] = wb < 0, edge[2] = wc < 0;
    }
    const Vec3* ends[3][2] = {{&b, &c}, {&c, &a}, {&a, &b}};
    double best = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 3; ++k) {
        if (!edge[k]) continue;
        Vec3 r;
        const double d2 = segmentDistanceSquared(p, *ends[k][0], *ends[k][1], r);
        if (d2 < best) best = d2, q = r;
    }
    return best;
}

} // namespace

TriangleBvh::TriangleBvh(const TriangleMesh& mesh) : mesh_(&mesh)
{
    const std::size_t n = mesh.triangles.size();
    boxes_.resize(n);
    std::vector<BuildItem> items(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            const Triangle& t = mesh.triangles[i];
            Box b;
            for (int k = 0; k < 3; ++k) b.lo[k] = b.hi[k] = mesh.vertices[std::size_t(t[0])][k];
            for (int c = 1; c < 3; ++c)
                for (int k = 0; k < 3; ++k) {
                    const double x = mesh.vertices[std::size_t(t[std::size_t(c)])][k];
                    b.lo[k] = std::min(b.lo[k], x);
                    b.hi[k] = std::max(b.hi[k], x);
                }
            boxes_[i] = b;
            items[i].triangle = int(i);
            for (int k = 0; k < 3; ++k) items[i].centre[k] = float(b.lo[k] + b.hi[k]);
        }
    });
    order_.resize(n);
    if (n == 0) return;
    nodes_.resize(nodeCount(n));
    build(items, 0, 0, int(n));
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1 << 14), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t k = r.begin(); k != r.end(); ++k) order_[k] = items[k].triangle;
    });
}

/// Nodes of the subtree over \p n triangles (depends on n only; memoized).
std::size_t TriangleBvh::nodeCount(std::size_t n)
{
    if (n <= std::size_t(kLeafSize)) return 1;
    auto it = counts_.find(n);
    if (it != counts_.end()) return it->second;
    const std::size_t c = 1 + nodeCount(n / 2) + nodeCount(n - n / 2);
    counts_[n] = c;
    return c;
}

void TriangleBvh::build(std::vector<BuildItem>& items, int index, int b, int e)
{
    Node& node = nodes_[std::size_t(index)];
    if (e - b <= kLeafSize) {
        node.begin = b;
        node.count = e - b;
        node.box = boxes_[std::size_t(items[std::size_t(b)].triangle)];
        for (int k = b + 1; k < e; ++k) node.box.extend(boxes_[std::size_t(items[std::size_t(k)].triangle)]);
        return;
    }
    // Split at the median centre along the widest extent of the centres.
    float lo[3], hi[3];
    for (int k = 0; k < 3; ++k) lo[k] = hi[k] = items[std::size_t(b)].centre[k];
    for (int i = b + 1; i < e; ++i)
        for (int k = 0; k < 3; ++k) {
            const float x = items[std::size_t(i)].centre[k];
            lo[k] = std::min(lo[k], x);
            hi[k] = std::max(hi[k], x);
        }
    int axis = 0;
    for (int k = 1; k < 3; ++k)
        if (hi[k] - lo[k] > hi[axis] - lo[axis]) axis = k;
    const int mid = b + (e - b) / 2;
    // Ties by index: the halves, and so the tree, depend on the mesh only.
    std::nth_element(items.begin() + b, items.begin() + mid, items.begin() + e, [axis](const BuildItem& x, const BuildItem& y) {
        return x.centre[axis] < y.centre[axis] || (x.centre[axis] == y.centre[axis] && x.triangle < y.triangle);
    });
    const int left = index + 1, right = index + 1 + int(countOf(std::size_t(mid - b)));
    node.count = 0;
    node.right = right;
    if (e - b > 32768) {
        tbb::parallel_invoke([&] { build(items, left, b, mid); }, [&] { build(items, right, mid, e); });
    } else {
        build(items, left, b, mid);
        build(items, right, mid, e);
    }
    node.box = nodes_[std::size_t(left)].box;
    node.box.extend(nodes_[std::size_t(right)].box);
}

TriangleBvh::Nearest TriangleBvh::nearest(const Vec3& p) const
{
    Nearest found;
    if (nodes_.empty()) return found;
    double best = std::numeric_limits<double>::infinity(); // squared
    struct Entry {
        int node;
        double d2; // squared distance to its box
    };
    Entry stack[128];
    int top = 0;
    stack[top++] = {0, nodes_[0].box.distanceSquared(p)};
    while (top > 0) {
        const Entry entry = stack[--top];
        if (entry.d2 >= best) continue; // the bound fell since it was pushed
        const Node& node = nodes_[std::size_t(entry.node)];
        if (node.count > 0) {
            for (int k = node.begin; k < node.begin + node.count; ++k) {
                const int j = order_[std::size_t(k)];
                if (boxes_[std::size_t(j)].distanceSquared(p) >= best) continue;
                const Triangle& t = mesh_->triangles[std::size_t(j)];
                Vec3 q;
                const double d2 = triangleDistanceSquared(p, mesh_->vertices[std::size_t(t[0])],
                                                          mesh_->vertices[std::size_t(t[1])],
                                                          mesh_->vertices[std::size_t(t[2])], q);
                if (d2 < best) best = d2, found.point = q, found.triangle = j;
            }
            continue;
        }
        // The nearer child is searched first: it usually lowers the bound enough to skip
        // the other.
        const Entry left{entry.node + 1, nodes_[std::size_t(entry.node + 1)].box.distanceSquared(p)};
        const Entry right{node.right, nodes_[std::size_t(node.right)].box.distanceSquared(p)};
        const Entry& nearer = left.d2 <= right.d2 ? left : right;
        const Entry& farther = left.d2 <= right.d2 ? right : left;
        if (farther.d2 < best) stack[top++] = farther;
        if (nearer.d2 < best) stack[top++] = nearer;
    }
    found.distance = std::sqrt(best);
    return found;
}

} // namespace myomesh
