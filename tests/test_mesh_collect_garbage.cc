// collectGarbage against OpenMesh's own garbage collection: the same elements at the same
// indices, with the same connectivity, status and properties.
#include "mesh/collect_garbage.h"

#include "mesh/half_edge_mesh.h"
#include "mesh/shape_meshes.h"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <random>

using namespace myomesh;

namespace {

using Mesh = HalfEdgeMesh; // the improver's
using VH = OpenMesh::VertexHandle;
using HH = OpenMesh::HalfedgeHandle;
using EH = OpenMesh::EdgeHandle;
using FH = OpenMesh::FaceHandle;

struct Fixture {
    Mesh mesh;
    OpenMesh::VPropHandleT<OpenMesh::Vec3d> position;
    OpenMesh::FPropHandleT<int> marker;
};

/// A torus with numbered properties, then random collapses: deleted vertices, edges and
/// faces scattered over the arrays.
Fixture collapsedTorus(unsigned seed, double collapseFraction)
{
    Fixture x;
    x.mesh.add_property(x.position);
    x.mesh.add_property(x.marker);
    const TriangleMesh torus = torusMesh({0, 0, 0}, 100.0, 30.0, 96, 32);
    for (const Vec3& p : torus.vertices) x.mesh.add_vertex(p);
    for (const Triangle& t : torus.triangles) x.mesh.add_face(VH(t[0]), VH(t[1]), VH(t[2]));
    for (VH v : x.mesh.vertices()) x.mesh.property(x.position, v) = x.mesh.point(v) * 2.0;
    for (FH f : x.mesh.faces()) x.mesh.property(x.marker, f) = f.idx() % 7;
    std::mt19937 random(seed);
    const int target = int(collapseFraction * double(x.mesh.n_vertices()));
    for (int done = 0, tries = 0; done < target && tries < 100 * target; ++tries) {
        const HH h(int(random() % x.mesh.n_halfedges()));
        if (x.mesh.status(x.mesh.edge_handle(h)).deleted() || !x.mesh.is_collapse_ok(h)) continue;
        x.mesh.collapse(h);
        ++done;
    }
    return x;
}

void expectSameMesh(const Fixture& a, const Fixture& b)
{
    ASSERT_EQ(a.mesh.n_vertices(), b.mesh.n_vertices());
    ASSERT_EQ(a.mesh.n_edges(), b.mesh.n_edges());
    ASSERT_EQ(a.mesh.n_faces(), b.mesh.n_faces());
    for (VH v : a.mesh.all_vertices()) {
        ASSERT_EQ(a.mesh.point(v), b.mesh.point(v)) << "vertex " << v.idx();
        ASSERT_EQ(a.mesh.property(a.position, v), b.mesh.property(b.position, v)) << "vertex " << v.idx();
        ASSERT_EQ(a.mesh.halfedge_handle(v), b.mesh.halfedge_handle(v)) << "vertex " << v.idx();
        ASSERT_EQ(a.mesh.status(v).bits(), b.mesh.status(v).bits()) << "vertex " << v.idx();
    }
    for (HH h : a.mesh.all_halfedges()) {
        ASSERT_EQ(a.mesh.to_vertex_handle(h), b.mesh.to_vertex_handle(h)) << "halfedge " << h.idx();
        ASSERT_EQ(a.mesh.next_halfedge_handle(h), b.mesh.next_halfedge_handle(h)) << "halfedge " << h.idx();
        ASSERT_EQ(a.mesh.prev_halfedge_handle(h), b.mesh.prev_halfedge_handle(h)) << "halfedge " << h.idx();
        ASSERT_EQ(a.mesh.face_handle(h), b.mesh.face_handle(h)) << "halfedge " << h.idx();
        ASSERT_EQ(a.mesh.status(h).bits(), b.mesh.status(h).bits()) << "halfedge " << h.idx();
    }
    for (EH e : a.mesh.all_edges()) ASSERT_EQ(a.mesh.status(e).bits(), b.mesh.status(e).bits()) << "edge " << e.idx();
    for (FH f : a.mesh.all_faces()) {
        ASSERT_EQ(a.mesh.halfedge_handle(f), b.mesh.halfedge_handle(f)) << "face " << f.idx();
        ASSERT_EQ(a.mesh.property(a.marker, f), b.mesh.property(b.marker, f)) << "face " << f.idx();
        ASSERT_EQ(a.mesh.status(f).bits(), b.mesh.status(f).bits()) << "face " << f.idx();
    }
}

} // namespace

TEST(CollectGarbage, SameAsOpenMeshAfterRandomCollapses)
{
    for (const double fraction : {0.0, 0.05, 0.3, 0.6}) {
        SCOPED_TRACE(fraction);
        Fixture theirs = collapsedTorus(7, fraction);
        Fixture ours = theirs;
        const std::size_t deleted = std::count_if(theirs.mesh.vertices_begin(), theirs.mesh.vertices_end(), [&](VH v) {
            return theirs.mesh.status(v).deleted();
        });
        if (fraction > 0) {
            EXPECT_GT(deleted, 0u);
        }
        theirs.mesh.garbage_collection();
        tbb::task_arena(2).execute([&] { collectGarbage(ours.mesh, ours.position, ours.marker); });
        expectSameMesh(theirs, ours);
        // Still a valid closed mesh: every halfedge's next leaves from where it arrives.
        for (HH h : ours.mesh.halfedges())
            ASSERT_EQ(ours.mesh.to_vertex_handle(h), ours.mesh.from_vertex_handle(ours.mesh.next_halfedge_handle(h)));
    }
}

TEST(CollectGarbage, OtherPropertiesAreMovedToo)
{
    Fixture theirs = collapsedTorus(11, 0.2);
    theirs.mesh.request_face_normals(); // a property collectGarbage moves one by one
    theirs.mesh.update_face_normals();
    Fixture ours = theirs;
    theirs.mesh.garbage_collection();
    collectGarbage(ours.mesh, ours.position, ours.marker);
    expectSameMesh(theirs, ours);
    for (FH f : theirs.mesh.faces()) ASSERT_EQ(theirs.mesh.normal(f), ours.mesh.normal(f)) << "face " << f.idx();
}
