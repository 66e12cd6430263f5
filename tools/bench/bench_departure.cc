// Benchmark of surfaceDeparture (the nearest point of a surface to each vertex of another,
// as improve measures its result against its input): both directions between two meshes,
// each with the tree built once, printed as one JSON object.
// Usage: bench_departure A B (any mesh files readMesh takes, e.g. an isosurface and its
// improved surface)
#include "bench_common.h"

#include "mesh/mesh_file.h"
#include "mesh/surface_departure.h"
#include "mesh/triangle_bvh.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <iostream>

using namespace myomesh;
using namespace myomesh::bench;

int main(int argc, char** argv)
{
    if (argc != 3) {
        std::cerr << "usage: bench_departure A B\n";
        return 2;
    }
    const TriangleMesh a = readMesh(argv[1]), b = readMesh(argv[2]);
    nlohmann::json out;
    auto direction = [&](const TriangleMesh& from, const TriangleMesh& to, const char* name) {
        auto t0 = std::chrono::steady_clock::now();
        const TriangleBvh tree(to);
        const double build = secondsSince(t0);
        t0 = std::chrono::steady_clock::now();
        const SurfaceDeparture d = surfaceDeparture(from, tree);
        const double query = secondsSince(t0);
        out[name] = {{"vertices", from.vertices.size()}, {"triangles", to.triangles.size()}, {"tree_seconds", build},
                     {"query_seconds", query}, {"queries_per_second", double(from.vertices.size()) / query},
                     {"mean", d.mean}, {"p99", d.p99}, {"max", d.max}};
    };
    direction(a, b, "a_to_b");
    direction(b, a, "b_to_a");
    std::cout << out.dump(2) << "\n";
    return 0;
}
