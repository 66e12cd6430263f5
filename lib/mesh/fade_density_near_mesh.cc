#include "mesh/fade_density_near_mesh.h"

#include "core/error.h"

#include <openvdb/tools/MeshToVolume.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <cmath>
#include <vector>

namespace myomesh {

FadeNearMeshReport fadeDensityNearMesh(openvdb::FloatGrid& density, const TriangleMesh& mesh,
                                       const FadeNearMeshOptions& options, const std::string& subject)
{
    if (mesh.empty()) throw Error(subject, "the surface has no triangles");
    if (!(options.innerVoxels >= 0.0 && options.innerVoxels < options.outerVoxels) || !std::isfinite(options.outerVoxels))
        throw Error(subject, "the fade needs margins 0 <= inner < outer");

    std::vector<openvdb::Vec3s> points;
    points.reserve(mesh.vertices.size());
    const openvdb::math::Transform& xform = density.transform();
    for (const Vec3& v : mesh.vertices) points.emplace_back(float(v[0]), float(v[1]), float(v[2])); // world (nm)
    std::vector<openvdb::Vec3I> triangles;
    triangles.reserve(mesh.triangles.size());
    for (const Triangle& t : mesh.triangles) triangles.emplace_back(t[0], t[1], t[2]);
    const std::vector<openvdb::Vec4I> quads;
    // The band reaches past the outer margin outside; deeper inside, the sign fill gives
    // negative tiles, which weigh 0 as well.
    const float band = float(options.outerVoxels + 1.0);
    const openvdb::FloatGrid::Ptr sdf = openvdb::tools::meshToSignedDistanceField<openvdb::FloatGrid>(
        xform, points, triangles, quads, band, 1.0f);
    const double dx = xform.voxelSize()[0]; // the SDF is in world units of the density's voxels
    const double inner = options.innerVoxels * dx, outer = options.outerVoxels * dx;

    std::vector<openvdb::FloatGrid::TreeType::LeafNodeType*> leaves;
    density.tree().getNodes(leaves);
    struct Counts {
        std::uint64_t faded = 0, zeroed = 0;
    };
    const Counts total = tbb::parallel_reduce(
        tbb::blocked_range<size_t>(0, leaves.size()), Counts{},
        [&](const tbb::blocked_range<size_t>& r, Counts c) {
            auto acc = sdf->getConstAccessor();
            for (size_t i = r.begin(); i != r.end(); ++i)
                for (auto it = leaves[i]->beginValueOn(); it; ++it) {
                    const double d = acc.getValue(it.getCoord());
                    if (d >= outer || *it == 0.0f) continue;
                    const double w = d <= inner ? 0.0 : (d - inner) / (outer - inner);
                    it.setValue(float(double(*it) * w));
                    ++c.faded;
                    if (w == 0.0) ++c.zeroed;
                }
            return c;
        },
        [](Counts a, const Counts& b) {
            a.faded += b.faded;
            a.zeroed += b.zeroed;
            return a;
        });
    return {total.faded, total.zeroed};
}

} // namespace myomesh
