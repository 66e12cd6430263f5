#pragma once
/// \file half_edge_mesh.h
/// HalfEdgeMesh: the OpenMesh half-edge mesh that improve edits (double coordinates; status
/// flags on every element, which collapses need; previous-halfedge links, which keep
/// OpenMesh's walks around a face constant-time).
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

namespace myomesh {

struct HalfEdgeMeshTraits : OpenMesh::DefaultTraits {
    using Point = OpenMesh::Vec3d;
    using Normal = OpenMesh::Vec3d;
    VertexAttributes(OpenMesh::Attributes::Status);
    EdgeAttributes(OpenMesh::Attributes::Status);
    FaceAttributes(OpenMesh::Attributes::Status);
    HalfedgeAttributes(OpenMesh::Attributes::PrevHalfedge | OpenMesh::Attributes::Status);
};
using HalfEdgeMesh = OpenMesh::TriMesh_ArrayKernelT<HalfEdgeMeshTraits>;

} // namespace myomesh
