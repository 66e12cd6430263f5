// Links the installed myomesh::mesh: the quality report of a sphere, one line.
#include "mesh/mesh_quality.h"
#include "mesh/shape_meshes.h"

#include <myomesh/version.h>

#include <cstdio>

int main()
{
    const myomesh::TriangleMesh sphere = myomesh::sphereMesh(myomesh::Vec3(0, 0, 0), 10.0, 3);
    const myomesh::MeshQuality q = myomesh::computeMeshQuality(sphere);
    std::printf("myomesh %s: %zu triangles, genus %ld, %zu self-intersections, area %.3f nm^2\n", myomesh::kVersion,
                q.triangles, q.genus, q.selfIntersections, q.area);
    return 0;
}
