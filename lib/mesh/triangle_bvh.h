#pragma once
/// \file triangle_bvh.h
/// A bounding-volume hierarchy of the triangles of a mesh: the triangles whose boxes
/// overlap a box (the candidate pairs of findSelfIntersections), and the point of the
/// surface nearest a query point (exact point-triangle distances, subtrees pruned by the
/// distance to their boxes). Built in parallel; the tree, and so every answer, depends on
/// the mesh only, not on the number of threads.
#include "mesh/triangle_mesh.h"

#include <algorithm>
#include <array>
#include <cstddef>
#include <limits>
#include <map>
#include <vector>

namespace myomesh {

/// Median splits along the widest extent of the triangles' box centres, down to leaves of
/// at most kLeafSize triangles; nodes are stored depth first (a node's left child follows
/// it). Keeps a reference to the mesh, which must outlive the tree unchanged.
class TriangleBvh {
public:
    static constexpr int kLeafSize = 4;

    struct Box {
        double lo[3], hi[3];
        void extend(const Box& o)
        {
            for (int k = 0; k < 3; ++k) {
                lo[k] = std::min(lo[k], o.lo[k]);
                hi[k] = std::max(hi[k], o.hi[k]);
            }
        }
        /// Closed boxes: touching boxes overlap, as touching triangles intersect.
        bool overlaps(const Box& o) const
        {
            return lo[0] <= o.hi[0] && o.lo[0] <= hi[0] && lo[1] <= o.hi[1] && o.lo[1] <= hi[1] &&
                lo[2] <= o.hi[2] && o.lo[2] <= hi[2];
        }
        /// Squared distance from \p p to the box (0 inside).
        double distanceSquared(const Vec3& p) const
        {
            double d2 = 0;
            for (int k = 0; k < 3; ++k) {
                const double below = lo[k] - p[k], above = p[k] - hi[k];
                const double gap = below > 0 ? below : (above > 0 ? above : 0.0);
                d2 += gap * gap;
            }
            return d2;
        }
    };

    /// The answer of nearest().
    struct Nearest {
        Vec3 point{0, 0, 0}; ///< the nearest point of the surface
        int triangle = -1;   ///< the triangle it lies on (-1: the mesh has no triangles)
        double distance = std::numeric_limits<double>::infinity();
    };

    explicit TriangleBvh(const TriangleMesh& mesh);

    const TriangleMesh& mesh() const { return *mesh_; }
    const Box& box(int triangle) const { return boxes_[std::size_t(triangle)]; }
    /// The triangles in leaf order: neighbours in space are mostly neighbours here.
    const std::vector<int>& order() const { return order_; }

    /// Calls \p visit(j) for every triangle j whose box overlaps \p query.
    template <typename Visit>
    void query(const Box& query, Visit&& visit) const
    {
        if (nodes_.empty()) return;
        int stack[128];
        int top = 0;
        stack[top++] = 0;
        while (top > 0) {
            const Node& node = nodes_[std::size_t(stack[--top])];
            if (!node.box.overlaps(query)) continue;
            if (node.count > 0) {
                for (int k = node.begin; k < node.begin + node.count; ++k) {
                    const int j = order_[std::size_t(k)];
                    if (boxes_[std::size_t(j)].overlaps(query)) visit(j);
                }
            } else {
                stack[top++] = node.right;
                stack[top++] = int(&node - nodes_.data()) + 1;
            }
        }
    }

    /// The point of any triangle nearest \p p (the first found of equally near ones, in a
    /// fixed traversal order: the same answer on every call). Degenerate triangles count as
    /// their edges.
    Nearest nearest(const Vec3& p) const;

private:
    struct Node {
        Box box;
        int begin = 0, count = 0, right = 0;
    };

    /// A triangle while the tree is built: its box centre (twice, in floats: the splits need
    /// no more) beside its index, so the median selections read memory in order.
    struct BuildItem {
        float centre[3];
        int triangle;
    };

    std::size_t nodeCount(std::size_t n);
    std::size_t countOf(std::size_t n) const { return n <= std::size_t(kLeafSize) ? 1 : counts_.at(n); }
    void build(std::vector<BuildItem>& items, int index, int b, int e);

    const TriangleMesh* mesh_;
    std::vector<Box> boxes_;
    std::vector<int> order_;
    std::vector<Node> nodes_;
    std::map<std::size_t, std::size_t> counts_;
};

} // namespace myomesh
