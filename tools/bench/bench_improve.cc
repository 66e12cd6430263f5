// Benchmark of improveMesh: vertices per second on 1 and 2 threads, angles before/after.
// Usage: bench_improve [single-TT.off]
//   a noisy staircase sphere (~100k vertices: the boundary faces of a voxel ball, jittered)
//   and, when given, a real OFF mesh.
#include "mesh/improve_mesh.h"
#include "mesh/mesh_quality.h"

#include <tbb/global_control.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>
#include <unordered_map>
#include <vector>

using namespace myomesh;

namespace {

/// Boundary faces of the voxel ball |c - center| < radius (unit voxels), two triangles
/// each, vertices jittered uniformly by +-jitter.
TriangleMesh noisyStaircaseSphere(double radius, double jitter, unsigned seed)
{
    const int n = static_cast<int>(std::ceil(2 * radius)) + 2;
    const double c = 0.5 * n;
    auto in = [&](int i, int j, int k) {
        const double x = i + 0.5 - c, y = j + 0.5 - c, z = k + 0.5 - c;
        return i >= 0 && j >= 0 && k >= 0 && i < n && j < n && k < n && x * x + y * y + z * z < radius * radius;
    };
    TriangleMesh mesh;
    std::unordered_map<long, int> corner;
    auto vertex = [&](int i, int j, int k) {
        const long key = (static_cast<long>(k) * (n + 1) + j) * (n + 1) + i;
        auto [it, fresh] = corner.emplace(key, static_cast<int>(mesh.vertices.size()));
        if (fresh) mesh.vertices.emplace_back(i, j, k);
        return it->second;
    };
    for (int k = 0; k < n; ++k)
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                if (!in(i, j, k)) continue;
                for (int a = 0; a < 3; ++a)
                    for (int s : {-1, 1}) {
                        int nb[3] = {i, j, k};
                        nb[a] += s;
                        if (in(nb[0], nb[1], nb[2])) continue;
                        const int b = (a + 1) % 3, cc = (a + 2) % 3;
                        int q[4][3];
                        for (auto& p : q) p[0] = i, p[1] = j, p[2] = k, p[a] += s > 0;
                        q[1][b] += 1, q[2][b] += 1, q[2][cc] += 1, q[3][cc] += 1;
                        int v[4];
                        for (int t = 0; t < 4; ++t) v[t] = vertex(q[t][0], q[t][1], q[t][2]);
                        if (s < 0) std::swap(v[1], v[3]);
                        mesh.triangles.push_back({v[0], v[1], v[2]});
                        mesh.triangles.push_back({v[0], v[2], v[3]});
                    }
            }
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-jitter, jitter);
    for (Vec3& p : mesh.vertices) p += Vec3(u(rng), u(rng), u(rng));
    return mesh;
}

bool readOff(const std::string& path, TriangleMesh& mesh)
{
    std::ifstream in(path);
    std::string magic;
    std::size_t nv = 0, nf = 0, ne = 0;
    if (!(in >> magic >> nv >> nf >> ne) || magic != "OFF") return false;
    mesh.vertices.resize(nv);
    for (Vec3& p : mesh.vertices) in >> p[0] >> p[1] >> p[2];
    mesh.triangles.resize(nf);
    for (Triangle& t : mesh.triangles) {
        int k = 0;
        in >> k >> t[0] >> t[1] >> t[2];
        if (k != 3) return false;
    }
    return static_cast<bool>(in);
}

void run(const char* name, const TriangleMesh& input, int threads)
{
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    TriangleMesh mesh = input;
    ImproveOptions options;
    options.subject = name;
    const ImproveReport r = improveMesh(mesh, options);
    const std::size_t crossingsBefore = findSelfIntersections(input).size();
    std::printf("%-16s %7d %9zu %9zu %5d %8.3f %10.0f %6.1f %6.1f %7.1f %7.1f %+9.4f%% %4zu %4zu %s\n", name, threads,
                input.vertices.size(), mesh.vertices.size(), r.iterations, r.seconds,
                input.vertices.size() / r.seconds, r.minAngleBefore, r.minAngleAfter, r.maxAngleBefore,
                r.maxAngleAfter, 100 * (r.volumeAfter - r.volumeBefore) / r.volumeBefore, crossingsBefore,
                r.selfIntersections, r.targetMet ? "yes" : "no");
}

} // namespace

int main(int argc, char** argv)
{
    std::printf("%-16s %7s %9s %9s %5s %8s %10s %6s %6s %7s %7s %10s %4s %4s %s\n", "mesh", "threads", "V in", "V out", "iter",
                "seconds", "V in/s", "min0", "min1", "max0", "max1", "volume", "SI0", "SI1", "target");
    const TriangleMesh sphere = noisyStaircaseSphere(72, 0.25, 1);
    for (int threads : {1, 2}) run("staircase-sphere", sphere, threads);
    if (argc > 1) {
        TriangleMesh real;
        if (!readOff(argv[1], real)) {
            std::fprintf(stderr, "bench_improve: cannot read %s as a triangle OFF file\n", argv[1]);
            return 1;
        }
        for (int threads : {1, 2}) run("single-TT", real, threads);
    }
    return 0;
}
