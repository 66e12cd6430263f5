#include "mesh/triangle_intersection.h"

#include "mesh/orient3d.h"

#include <algorithm>
#include <cmath>

namespace myomesh {

namespace {

inline int orient(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d)
{
    return exactOrient3d(a.data(), b.data(), c.data(), d.data());
}

/// A point projected onto the coordinate plane that drops axis \p axis.
struct Point2 {
    double u, v;
};
inline Point2 project(const Vec3& p, int axis) { return {p[(axis + 1) % 3], p[(axis + 2) % 3]}; }

/// Exact sign of the 2D orientation det[a-c; b-c], evaluated as an exact orient3d of
/// lifted points: rows (a-c, 0), (b-c, 0), (0, 0, 1).
inline int orient2(const Point2& a, const Point2& b, const Point2& c)
{
    const double A[3] = {a.u, a.v, 0}, B[3] = {b.u, b.v, 0}, C[3] = {c.u, c.v, 1}, D[3] = {c.u, c.v, 0};
    return exactOrient3d(A, B, C, D);
}

/// The axis to drop so that non-degenerate triangle (a, b, c) keeps a non-zero area in
/// projection; tried in the order of its normal's largest component.
int projectionAxis(const Vec3& a, const Vec3& b, const Vec3& c)
{
    const Vec3 n = OpenMesh::cross(b - a, c - a);
    int axes[3] = {0, 1, 2};
    std::sort(axes, axes + 3, [&](int i, int j) { return std::fabs(n[i]) > std::fabs(n[j]); });
    for (int k : axes)
        if (orient2(project(a, k), project(b, k), project(c, k)) != 0) return k;
    return axes[0];
}

inline bool between(double a, double b, double x) { return std::min(a, b) <= x && x <= std::max(a, b); }

/// \p p lies on segment [a, b], given that the three are collinear.
inline bool onSegment(const Point2& a, const Point2& b, const Point2& p)
{
    return between(a.u, b.u, p.u) && between(a.v, b.v, p.v);
}

/// Closed segments [a, b] and [c, d] in the plane meet.
bool segmentsIntersect2(const Point2& a, const Point2& b, const Point2& c, const Point2& d)
{
    const int d1 = orient2(c, d, a), d2 = orient2(c, d, b), d3 = orient2(a, b, c), d4 = orient2(a, b, d);
    if (d1 * d2 < 0 && d3 * d4 < 0) return true;
    return (d1 == 0 && onSegment(c, d, a)) || (d2 == 0 && onSegment(c, d, b)) || (d3 == 0 && onSegment(a, b, c)) ||
        (d4 == 0 && onSegment(a, b, d));
}

/// \p p lies in the closed non-degenerate triangle (a, b, c), of either orientation.
bool pointInTriangle2(const Point2& p, const Point2& a, const Point2& b, const Point2& c)
{
    const int s0 = orient2(a, b, p), s1 = orient2(b, c, p), s2 = orient2(c, a, p);
    const bool pos = s0 > 0 || s1 > 0 || s2 > 0, neg = s0 < 0 || s1 < 0 || s2 < 0;
    return !(pos && neg);
}

bool segmentTriangle2(const Point2& a, const Point2& b, const Point2 t[3])
{
    if (pointInTriangle2(a, t[0], t[1], t[2]) || pointInTriangle2(b, t[0], t[1], t[2])) return true;
    for (int k = 0; k < 3; ++k)
        if (segmentsIntersect2(a, b, t[k], t[(k + 1) % 3])) return true;
    return false;
}

/// Coplanar closed triangles meet: a vertex of one inside the other or two edges crossing.
bool coplanarTrianglesIntersect(const Vec3& p1, const Vec3& q1, const Vec3& r1, const Vec3& p2, const Vec3& q2,
                                const Vec3& r2)
{
    const int axis = projectionAxis(p1, q1, r1);
    const Point2 s[3] = {project(p1, axis), project(q1, axis), project(r1, axis)};
    const Point2 t[3] = {project(p2, axis), project(q2, axis), project(r2, axis)};
    for (int k = 0; k < 3; ++k)
        if (pointInTriangle2(s[k], t[0], t[1], t[2]) || pointInTriangle2(t[k], s[0], s[1], s[2])) return true;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            if (segmentsIntersect2(s[i], s[(i + 1) % 3], t[j], t[(j + 1) % 3])) return true;
    return false;
}

// Guigue-Devillers, with p1 alone on its side of the plane of T2 and T2 permuted so that
// p2 is alone on its side of the plane of T1: the triangles meet iff the intervals they cut
// on the line of the two planes overlap, decided by two orientation tests.
bool checkMinMax(const Vec3& p1, const Vec3& q1, const Vec3& r1, const Vec3& p2, const Vec3& q2, const Vec3& r2)
{
    if (orient(p2, p1, q2, q1) > 0) return false;
    if (orient(p2, r1, r2, p1) > 0) return false;
    return true;
}

bool triTri3d(const Vec3& p1, const Vec3& q1, const Vec3& r1, const Vec3& p2, const Vec3& q2, const Vec3& r2,
              int dp2, int dq2, int dr2, const Vec3& o1, const Vec3& o2, const Vec3& o3, const Vec3& o4,
              const Vec3& o5, const Vec3& o6)
{
    if (dp2 > 0) {
        if (dq2 > 0) return checkMinMax(p1, r1, q1, r2, p2, q2);
        if (dr2 > 0) return checkMinMax(p1, r1, q1, q2, r2, p2);
        return checkMinMax(p1, q1, r1, p2, q2, r2);
    }
    if (dp2 < 0) {
        if (dq2 < 0) return checkMinMax(p1, q1, r1, r2, p2, q2);
        if (dr2 < 0) return checkMinMax(p1, q1, r1, q2, r2, p2);
        return checkMinMax(p1, r1, q1, p2, q2, r2);
    }
    if (dq2 < 0) {
        if (dr2 >= 0) return checkMinMax(p1, r1, q1, q2, r2, p2);
        return checkMinMax(p1, q1, r1, p2, q2, r2);
    }
    if (dq2 > 0) {
        if (dr2 > 0) return checkMinMax(p1, r1, q1, p2, q2, r2);
        return checkMinMax(p1, q1, r1, q2, r2, p2);
    }
    if (dr2 > 0) return checkMinMax(p1, q1, r1, r2, p2, q2);
    if (dr2 < 0) return checkMinMax(p1, r1, q1, r2, p2, q2);
    return coplanarTrianglesIntersect(o1, o2, o3, o4, o5, o6);
}

} // namespace

int orient3dSign(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d)
{
    return orient(a, b, c, d);
}

bool isDegenerateTriangle(const Vec3& a, const Vec3& b, const Vec3& c)
{
    // Collinear in 3D iff collinear in all three coordinate projections.
    for (int axis = 0; axis < 3; ++axis)
        if (orient2(project(a, axis), project(b, axis), project(c, axis)) != 0) return false;
    return true;
}

bool trianglesIntersect(const Vec3& p1, const Vec3& q1, const Vec3& r1, const Vec3& p2, const Vec3& q2,
                        const Vec3& r2)
{
    // Signs of T1's vertices against the plane of T2, and the reverse.
    const int dp1 = orient(p2, q2, p1, r2), dq1 = orient(p2, q2, q1, r2), dr1 = orient(p2, q2, r1, r2);
    if (dp1 * dq1 > 0 && dp1 * dr1 > 0) return false;
    const int dp2 = orient(p1, q1, p2, r1), dq2 = orient(p1, q1, q2, r1), dr2 = orient(p1, q1, r2, r1);
    if (dp2 * dq2 > 0 && dp2 * dr2 > 0) return false;

    // Rotate T1 so that its first vertex is alone on its side of the plane of T2 (T2 is
    // reflected when T1's lone vertex is on the negative side).
    auto go = [&](const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d, const Vec3& e, const Vec3& f, int sd,
                  int se, int sf) { return triTri3d(a, b, c, d, e, f, sd, se, sf, p1, q1, r1, p2, q2, r2); };
    if (dp1 > 0) {
        if (dq1 > 0) return go(r1, p1, q1, p2, r2, q2, dp2, dr2, dq2);
        if (dr1 > 0) return go(q1, r1, p1, p2, r2, q2, dp2, dr2, dq2);
        return go(p1, q1, r1, p2, q2, r2, dp2, dq2, dr2);
    }
    if (dp1 < 0) {
        if (dq1 < 0) return go(r1, p1, q1, p2, q2, r2, dp2, dq2, dr2);
        if (dr1 < 0) return go(q1, r1, p1, p2, q2, r2, dp2, dq2, dr2);
        return go(p1, q1, r1, p2, r2, q2, dp2, dr2, dq2);
    }
    if (dq1 < 0) {
        if (dr1 >= 0) return go(q1, r1, p1, p2, r2, q2, dp2, dr2, dq2);
        return go(p1, q1, r1, p2, q2, r2, dp2, dq2, dr2);
    }
    if (dq1 > 0) {
        if (dr1 > 0) return go(p1, q1, r1, p2, r2, q2, dp2, dr2, dq2);
        return go(q1, r1, p1, p2, q2, r2, dp2, dq2, dr2);
    }
    if (dr1 > 0) return go(r1, p1, q1, p2, q2, r2, dp2, dq2, dr2);
    if (dr1 < 0) return go(r1, p1, q1, p2, r2, q2, dp2, dr2, dq2);
    return coplanarTrianglesIntersect(p1, q1, r1, p2, q2, r2);
}

bool segmentIntersectsTriangle(const Vec3& a, const Vec3& b, const Vec3& t0, const Vec3& t1, const Vec3& t2)
{
    const int oa = orient(t0, t1, t2, a), ob = orient(t0, t1, t2, b);
    if (oa * ob > 0) return false;
    if (oa == 0 && ob == 0) {
        const int axis = projectionAxis(t0, t1, t2);
        const Point2 t[3] = {project(t0, axis), project(t1, axis), project(t2, axis)};
        return segmentTriangle2(project(a, axis), project(b, axis), t);
    }
    // The segment crosses the plane; the crossing is inside iff the line passes all three
    // edges on the same side.
    const int s0 = orient(a, b, t0, t1), s1 = orient(a, b, t1, t2), s2 = orient(a, b, t2, t0);
    const bool pos = s0 > 0 || s1 > 0 || s2 > 0, neg = s0 < 0 || s1 < 0 || s2 < 0;
    return !(pos && neg);
}

bool meshTrianglesIntersect(const std::vector<Vec3>& v, const Triangle& s, const Triangle& t)
{
    int inT[3], shared = 0; // inT[i]: position in t of s[i], or -1
    for (int i = 0; i < 3; ++i) {
        inT[i] = -1;
        for (int j = 0; j < 3; ++j)
            if (s[std::size_t(i)] == t[std::size_t(j)]) inT[i] = j;
        shared += inT[i] >= 0;
    }
    auto P = [&](int idx) -> const Vec3& { return v[std::size_t(idx)]; };
    if (shared == 0)
        return trianglesIntersect(P(s[0]), P(s[1]), P(s[2]), P(t[0]), P(t[1]), P(t[2]));
    if (shared == 3) return true; // the same triangle twice
    if (shared == 1) {
        // s = (p, a, b), t = (p, c, d). Their intersection is convex and contains p; it is
        // more than p iff edge ab meets t or edge cd meets s.
        int i = 0;
        while (inT[i] < 0) ++i;
        const int j = inT[i];
        const Vec3& p = P(s[std::size_t(i)]);
        const Vec3& a = P(s[std::size_t((i + 1) % 3)]);
        const Vec3& b = P(s[std::size_t((i + 2) % 3)]);
        const Vec3& c = P(t[std::size_t((j + 1) % 3)]);
        const Vec3& d = P(t[std::size_t((j + 2) % 3)]);
        if (orient(p, a, b, c) * orient(p, a, b, d) > 0) return false; // t touches the plane of s only at p
        if (orient(p, c, d, a) * orient(p, c, d, b) > 0) return false;
        return segmentIntersectsTriangle(a, b, p, c, d) || segmentIntersectsTriangle(c, d, p, a, b);
    }
    // Shared edge pq, s = (p, q, a), t = (p, q, b): non-coplanar triangles meet only in pq;
    // coplanar ones overlap iff a and b lie on the same side of pq.
    int i = 0;
    while (inT[i] >= 0) ++i; // the vertex of s not in t
    int j = 0;
    while (t[std::size_t(j)] == s[0] || t[std::size_t(j)] == s[1] || t[std::size_t(j)] == s[2]) ++j;
    const Vec3& a = P(s[std::size_t(i)]);
    const Vec3& p = P(s[std::size_t((i + 1) % 3)]);
    const Vec3& q = P(s[std::size_t((i + 2) % 3)]);
    const Vec3& b = P(t[std::size_t(j)]);
    if (orient(p, q, a, b) != 0) return false;
    const int axis = projectionAxis(p, q, a);
    const Point2 p2 = project(p, axis), q2 = project(q, axis);
    return orient2(p2, q2, project(a, axis)) * orient2(p2, q2, project(b, axis)) > 0;
}

} // namespace myomesh
