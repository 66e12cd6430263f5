#pragma once
/// \file collect_garbage.h
/// collectGarbage: OpenMesh's garbage collection with the same result, in parallel.
#include <OpenMesh/Core/Mesh/Handles.hh>
#include <OpenMesh/Core/Utils/BaseProperty.hh>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstddef>
#include <initializer_list>
#include <utility>
#include <vector>

namespace myomesh {

namespace collect_garbage_detail {

/// The moves of OpenMesh's compaction of n elements (ArrayKernel::garbage_collection): from
/// both ends, the first deleted element and the last live one swap places until the
/// pointers meet. Returns the (destination, source) pairs, the source always at or beyond
/// the new size, and the new size.
template <typename IsDeleted>
std::vector<std::pair<int, int>> compactionMoves(int n, IsDeleted isDeleted, int& newSize)
{
    std::vector<std::pair<int, int>> moves;
    newSize = 0;
    if (n == 0) return moves;
    std::vector<char> deleted(static_cast<std::size_t>(n));
    tbb::parallel_for(tbb::blocked_range<int>(0, n), [&](const tbb::blocked_range<int>& r) {
        for (int i = r.begin(); i < r.end(); ++i) deleted[i] = isDeleted(i) ? 1 : 0;
    });
    int i0 = 0, i1 = n - 1;
    for (;;) {
        while (!deleted[i0] && i0 < i1) ++i0;
        while (deleted[i1] && i0 < i1) --i1;
        if (i0 >= i1) break;
        moves.push_back({i0, i1});
        deleted[i0] = 0, deleted[i1] = 1; // what the swap leaves
    }
    newSize = deleted[i0] ? i0 : i0 + 1;
    return moves;
}

/// The map from old to new indices of a compaction (identity but for the moved pairs).
inline std::vector<int> indexMap(int n, const std::vector<std::pair<int, int>>& moves)
{
    std::vector<int> map(static_cast<std::size_t>(n));
    tbb::parallel_for(tbb::blocked_range<int>(0, n), [&](const tbb::blocked_range<int>& r) {
        for (int i = r.begin(); i < r.end(); ++i) map[i] = i;
    });
    for (const auto& [to, from] : moves) map[from] = to, map[to] = from;
    return map;
}

template <typename Body>
void parallelOver(std::size_t n, Body body)
{
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i < r.end(); ++i) body(i);
    });
}

} // namespace collect_garbage_detail

/// Removes the deleted vertices, edges and faces of an OpenMesh array-kernel \p mesh with
/// exactly the result of mesh.garbage_collection(): the same elements at the same indices,
/// so that passes that visit elements in index order do the same afterwards. OpenMesh moves
/// element by element, with a virtual call per property, and then remaps every handle, all
/// on one core; here the points, the status, \p vertexProperty and \p faceProperty are
/// moved and the handles remapped in parallel (other properties, such as the traits' empty
/// items, are moved one by one as OpenMesh does). Needs the vertex, halfedge, edge and face
/// status; without them it calls mesh.garbage_collection().
template <typename MeshT, typename VertexPropT, typename FacePropT>
void collectGarbage(MeshT& mesh, VertexPropT vertexProperty, FacePropT faceProperty)
{
    using namespace collect_garbage_detail;
    using VH = OpenMesh::VertexHandle;
    using HH = OpenMesh::HalfedgeHandle;
    using EH = OpenMesh::EdgeHandle;
    using FH = OpenMesh::FaceHandle;
    if (!mesh.has_vertex_status() || !mesh.has_edge_status() || !mesh.has_face_status() || !mesh.has_halfedge_status()) {
        mesh.garbage_collection();
        return;
    }
    int nV = 0, nE = 0, nF = 0;
    const auto vMoves = compactionMoves(int(mesh.n_vertices()), [&](int i) { return mesh.status(VH(i)).deleted(); }, nV);
    const auto eMoves = compactionMoves(int(mesh.n_edges()), [&](int i) { return mesh.status(EH(i)).deleted(); }, nE);
    const auto fMoves = compactionMoves(int(mesh.n_faces()), [&](int i) { return mesh.status(FH(i)).deleted(); }, nF);

    // The moves: a source lies at or beyond the new size, a destination before it.
    parallelOver(vMoves.size(), [&](std::size_t k) {
        const VH to(vMoves[k].first), from(vMoves[k].second);
        mesh.vertex(to) = mesh.vertex(from);
        mesh.set_point(to, mesh.point(from));
        mesh.status(to) = mesh.status(from);
        mesh.property(vertexProperty, to) = mesh.property(vertexProperty, from);
    });
    parallelOver(eMoves.size(), [&](std::size_t k) {
        const EH to(eMoves[k].first), from(eMoves[k].second);
        mesh.edge(to) = mesh.edge(from);
        mesh.status(to) = mesh.status(from);
        for (int s = 0; s < 2; ++s) mesh.status(mesh.halfedge_handle(to, s)) = mesh.status(mesh.halfedge_handle(from, s));
    });
    parallelOver(fMoves.size(), [&](std::size_t k) {
        const FH to(fMoves[k].first), from(fMoves[k].second);
        mesh.face(to) = mesh.face(from);
        mesh.status(to) = mesh.status(from);
        mesh.property(faceProperty, to) = mesh.property(faceProperty, from);
    });

    // Any other property: moved one by one (a source is never a destination, so in any order).
    auto moveOthers = [](auto begin, auto end, std::initializer_list<const OpenMesh::BaseProperty*> handled,
                         const std::vector<std::pair<int, int>>& moves, int perElement) {
        for (auto it = begin; it != end; ++it) {
            OpenMesh::BaseProperty* p = *it;
            if (!p || std::find(handled.begin(), handled.end(), p) != handled.end()) continue;
            for (const auto& [to, from] : moves)
                for (int s = 0; s < perElement; ++s) p->swap(perElement * to + s, perElement * from + s);
        }
    };
    moveOthers(mesh.vprops_begin(), mesh.vprops_end(),
               {&mesh.property(mesh.points_pph()), &mesh.property(mesh.vertex_status_pph()), &mesh.property(vertexProperty)},
               vMoves, 1);
    moveOthers(mesh.hprops_begin(), mesh.hprops_end(), {&mesh.property(mesh.halfedge_status_pph())}, eMoves, 2);
    moveOthers(mesh.eprops_begin(), mesh.eprops_end(), {&mesh.property(mesh.edge_status_pph())}, eMoves, 1);
    moveOthers(mesh.fprops_begin(), mesh.fprops_end(),
               {&mesh.property(mesh.face_status_pph()), &mesh.property(faceProperty)}, fMoves, 1);

    // The handles the kept elements hold, remapped.
    const std::vector<int> vMap = indexMap(int(mesh.n_vertices()), vMoves);
    const std::vector<int> fMap = indexMap(int(mesh.n_faces()), fMoves);
    const std::vector<int> eMap = indexMap(int(mesh.n_edges()), eMoves);
    auto newHalfedge = [&](HH h) { return HH(2 * eMap[h.idx() >> 1] + (h.idx() & 1)); };
    parallelOver(std::size_t(nV), [&](std::size_t v) {
        const HH h = mesh.halfedge_handle(VH(int(v)));
        if (h.is_valid()) mesh.set_halfedge_handle(VH(int(v)), newHalfedge(h));
    });
    // Each halfedge sets its own fields and the previous-halfedge field of its new next one,
    // which no other halfedge writes or reads here.
    parallelOver(2 * std::size_t(nE), [&](std::size_t i) {
        const HH h(static_cast<int>(i));
        mesh.set_vertex_handle(h, VH(vMap[mesh.to_vertex_handle(h).idx()]));
        mesh.set_next_halfedge_handle(h, newHalfedge(mesh.next_halfedge_handle(h)));
        const FH f = mesh.face_handle(h);
        if (f.is_valid()) mesh.set_face_handle(h, FH(fMap[f.idx()]));
    });
    parallelOver(std::size_t(nF), [&](std::size_t f) {
        mesh.set_halfedge_handle(FH(int(f)), newHalfedge(mesh.halfedge_handle(FH(int(f)))));
    });
    mesh.resize(std::size_t(nV), std::size_t(nE), std::size_t(nF));
}

} // namespace myomesh
