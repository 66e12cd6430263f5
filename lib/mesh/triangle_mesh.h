#pragma once
/// \file triangle_mesh.h
/// The surface mesh of myomesh: an indexed triangle list with coordinates in nm.
/// Readers, writers, the quality report and TetGen input work on it; quality improvement
/// converts it to an OpenMesh half-edge mesh and back (inside mesh/improve_mesh.cc).
#include <OpenMesh/Core/Geometry/VectorT.hh>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace myomesh {

using Vec3 = OpenMesh::Vec3d;
using Triangle = std::array<int, 3>;

/// Triangles wind counter-clockwise seen from outside, so normals point out of the
/// enclosed volume. \c markers is empty or holds one integer per triangle (a surface id,
/// carried into TetGen face markers and MCell surface regions).
struct TriangleMesh {
    std::vector<Vec3> vertices;
    std::vector<Triangle> triangles;
    std::vector<int> markers;

    std::size_t vertexCount() const { return vertices.size(); }
    std::size_t triangleCount() const { return triangles.size(); }
    bool empty() const { return triangles.empty(); }
};

/// Appends \p other to \p mesh (indices shifted). When either side has markers the
/// result has them, with 0 for the triangles of the side that had none.
void appendMesh(TriangleMesh& mesh, const TriangleMesh& other);

/// The triangles i of \p mesh with keep[i] (every one when \p keep is empty), in order, with
/// their markers and the vertices they use, in index order; \p originalVertex, when given,
/// receives each of those vertices' index in \p mesh.
TriangleMesh submesh(const TriangleMesh& mesh, const std::vector<char>& keep, std::vector<int>* originalVertex = nullptr);

/// Per triangle of \p mesh: whether its extent along \p axis meets [lo, hi] (a mask for submesh).
std::vector<char> trianglesAcross(const TriangleMesh& mesh, int axis, double lo, double hi);

/// Throws Error(\p subject) naming the first triangle with a vertex index out of range.
void checkTriangleIndices(const TriangleMesh& mesh, const std::string& subject = "mesh");

} // namespace myomesh
