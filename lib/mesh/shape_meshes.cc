#include "mesh/shape_meshes.h"

#include <cmath>
#include <map>
#include <utility>

namespace myomesh {

TriangleMesh sphereMesh(const Vec3& center, double radius, int subdivisions)
{
    const double t = (1.0 + std::sqrt(5.0)) / 2.0;
    std::vector<Vec3> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                           {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                           {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
    std::vector<Triangle> f = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11},
                               {1, 5, 9}, {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                               {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8}, {3, 8, 9},
                               {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
    for (Vec3& p : v) p.normalize();
    for (int s = 0; s < subdivisions; ++s) {
        std::map<std::pair<int, int>, int> midpoint;
        auto mid = [&](int a, int b) {
            const auto key = std::make_pair(std::min(a, b), std::max(a, b));
            auto it = midpoint.find(key);
            if (it != midpoint.end()) return it->second;
            v.push_back((v[a] + v[b]).normalized());
            return midpoint[key] = static_cast<int>(v.size()) - 1;
        };
        std::vector<Triangle> next;
        next.reserve(f.size() * 4);
        for (const Triangle& tri : f) {
            const int ab = mid(tri[0], tri[1]), bc = mid(tri[1], tri[2]), ca = mid(tri[2], tri[0]);
            next.push_back({tri[0], ab, ca});
            next.push_back({tri[1], bc, ab});
            next.push_back({tri[2], ca, bc});
            next.push_back({ab, bc, ca});
        }
        f.swap(next);
    }
    TriangleMesh mesh;
    mesh.vertices.reserve(v.size());
    for (const Vec3& p : v) mesh.vertices.push_back(center + radius * p);
    mesh.triangles = std::move(f);
    return mesh;
}

TriangleMesh torusMesh(const Vec3& center, double majorRadius, double minorRadius,
                       int majorSegments, int minorSegments)
{
    TriangleMesh mesh;
    const double twoPi = 2.0 * M_PI;
    for (int i = 0; i < majorSegments; ++i) {
        const double u = twoPi * i / majorSegments;
        for (int j = 0; j < minorSegments; ++j) {
            const double w = twoPi * j / minorSegments;
            const double rho = majorRadius + minorRadius * std::cos(w);
            mesh.vertices.push_back(center + Vec3(rho * std::cos(u), rho * std::sin(u), minorRadius * std::sin(w)));
        }
    }
    auto index = [&](int i, int j) { return (i % majorSegments) * minorSegments + (j % minorSegments); };
    for (int i = 0; i < majorSegments; ++i)
        for (int j = 0; j < minorSegments; ++j) {
            const int a = index(i, j), b = index(i + 1, j), c = index(i + 1, j + 1), d = index(i, j + 1);
            mesh.triangles.push_back({a, b, c});
            mesh.triangles.push_back({a, c, d});
        }
    return mesh;
}

TriangleMesh boxMesh(const Vec3& lo, const Vec3& hi)
{
    TriangleMesh mesh;
    for (int k = 0; k < 8; ++k)
        mesh.vertices.push_back(Vec3(k & 1 ? hi[0] : lo[0], k & 2 ? hi[1] : lo[1], k & 4 ? hi[2] : lo[2]));
    // Two triangles per face, counter-clockwise seen from outside.
    const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& q : quads) {
        mesh.triangles.push_back({q[0], q[1], q[2]});
        mesh.triangles.push_back({q[0], q[2], q[3]});
    }
    return mesh;
}

} // namespace myomesh
