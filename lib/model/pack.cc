#include "model/pack.h"

#include "core/error.h"
#include "core/leaf_list.h"
#include "core/volume.h"
#include "skeleton/skeleton_graph.h"

#include <openvdb/tools/Morphology.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace myomesh {

using openvdb::Coord;
using openvdb::Vec3d;

namespace {

double smallestVoxelSize(const Vec3d& voxel) { return std::min({voxel.x(), voxel.y(), voxel.z()}); }

} // namespace

PseudoMolecule packBoundary(const openvdb::BoolGrid& mask, const BoundaryPackingOptions& options,
                            const std::string& subject)
{
    if (!(options.depthVoxels > 0.0) || !std::isfinite(options.depthVoxels)) throw Error("--depth", "must be > 0");
    if (!(options.radiusVoxels > 0.0) || !std::isfinite(options.radiusVoxels)) throw Error("--radius", "must be > 0");
    const Vec3d voxel = voxelSizeNm(mask);
    const double s = smallestVoxelSize(voxel);
    const double h = options.depthVoxels * s;
    // Voxels deeper than h + s cannot be on the layer: erode them away and search the rest.
    const double reachNm = h + 1.5 * s;
    const Coord reach(int(std::ceil(reachNm / voxel.x())), int(std::ceil(reachNm / voxel.y())),
                      int(std::ceil(reachNm / voxel.z())));
    // Erosion below ignores tiles, so work on voxels only.
    openvdb::BoolTree voxels(mask.tree());
    voxels.voxelizeActiveTiles();
    openvdb::BoolTree interior(voxels);
    openvdb::tools::erodeActiveValues(interior, std::max({reach.x(), reach.y(), reach.z()}) - 1,
                                      openvdb::tools::NN_FACE_EDGE_VERTEX, openvdb::tools::IGNORE_TILES);
    openvdb::BoolTree band(voxels);
    band.topologyDifference(interior);

    const auto leaves = constLeaves(band);
    std::vector<std::vector<Sphere>> perLeaf(leaves.size());
    std::vector<double> depthSum(leaves.size(), 0.0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.size()), [&](const tbb::blocked_range<std::size_t>& r) {
        auto acc = mask.getConstAccessor();
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            for (auto it = leaves[i]->cbeginValueOn(); it; ++it) {
                const Coord c = it.getCoord();
                double best = std::numeric_limits<double>::infinity();
                for (int dz = -reach.z(); dz <= reach.z(); ++dz)
                    for (int dy = -reach.y(); dy <= reach.y(); ++dy)
                        for (int dx = -reach.x(); dx <= reach.x(); ++dx) {
                            const Vec3d d(dx * voxel.x(), dy * voxel.y(), dz * voxel.z());
                            const double dist = d.length();
                            if (dist >= best || dist > reachNm) continue;
                            if (acc.isValueOn(c.offsetBy(dx, dy, dz))) continue;
                            best = dist;
                        }
                const double depth = best - 0.5 * s;
                if (std::abs(depth - h) <= 0.5 * s && !(depth - h == 0.5 * s)) {
                    perLeaf[i].push_back({mask.indexToWorld(c), options.radiusVoxels * s});
                    depthSum[i] += depth;
                }
            }
        }
    });
    PseudoMolecule molecule;
    molecule.residueName = "BND";
    double total = 0.0;
    for (std::size_t i = 0; i < leaves.size(); ++i) {
        molecule.spheres.insert(molecule.spheres.end(), perLeaf[i].begin(), perLeaf[i].end());
        total += depthSum[i];
    }
    if (molecule.spheres.empty())
        throw Error(subject, "no object voxel lies " + std::to_string(options.depthVoxels) +
                                 " voxels deep: the object is too thin for this --depth");
    IsovalueParams p;
    p.shape = BlobShape::Sheet;
    p.radius = options.radiusVoxels * s;
    p.spacing = s;
    // The layer's actual mean depth (axis-aligned faces put it half a voxel shallower than
    // oblique ones), so the isosurface lands on the segmented boundary.
    p.offset = total / double(molecule.spheres.size());
    p.blobbyness = options.blobbyness;
    molecule.isovalueParams = p;
    return molecule;
}

PseudoMolecule packSkeleton(const openvdb::BoolGrid& skeleton, const SkeletonPackingOptions& options,
                            const openvdb::BoolGrid* mask, const std::string& subject)
{
    if (skeleton.tree().activeVoxelCount() == 0) throw Error(subject, "the skeleton has no voxels");
    if (options.radiusNm < 0.0 || options.spacingNm < 0.0 || options.offsetNm < 0.0)
        throw Error(subject, "radius, spacing and offset must be >= 0");
    const Vec3d voxel = voxelSizeNm(skeleton);
    const double s = smallestVoxelSize(voxel);
    const double r0 = options.radiusNm > 0.0 ? options.radiusNm : s;

    double offset = options.offsetNm;
    if (offset == 0.0) {
        if (!mask) throw Error(subject, "give the surface offset (tube radius or half thickness), or the mask it was thinned from");
        double sum = 0.0;
        std::uint64_t n = 0;
        // A sheet's skeleton voxel may sit half a voxel off its middle: measure both sides.
        for (auto it = skeleton.tree().cbeginValueOn(); it; ++it, ++n)
            sum += options.shape == BlobShape::Sheet ? localHalfThicknessNm(*mask, it.getCoord())
                                                     : localRadiusNm(*mask, it.getCoord());
        offset = sum / double(n);
    }

    PseudoMolecule molecule;
    molecule.residueName = options.shape == BlobShape::Sheet ? "SHT" : "TUB";
    IsovalueParams p;
    p.shape = options.shape;
    p.radius = r0;
    p.offset = offset;
    p.blobbyness = options.blobbyness;
    if (options.packing == SkeletonPacking::Voxels) {
        for (auto it = skeleton.tree().cbeginValueOn(); it; ++it)
            molecule.spheres.push_back({skeleton.indexToWorld(it.getCoord()), r0});
        // A sheet of voxels has 1/s^2 spheres per area; a 26-connected digital curve steps 1 to
        // sqrt(3) voxels, so its spacing is measured: skeleton length over sphere count.
        p.spacing = s;
        if (options.shape == BlobShape::Line) {
            const SkeletonGraph graph = buildSkeletonGraph(skeleton);
            double length = 0.0;
            for (const auto& b : graph.branches) length += b.voxelPathLengthNm;
            if (length > 0.0) p.spacing = length / double(molecule.spheres.size());
        }
    } else {
        if (options.shape == BlobShape::Sheet)
            throw Error(subject, "equal-spacing packing follows branches of a curve skeleton; use voxel packing for sheets");
        const double spacing = options.spacingNm > 0.0 ? options.spacingNm : r0;
        const SkeletonGraph graph = buildSkeletonGraph(skeleton);
        // Node positions once, then each branch's interior points.
        for (const SkeletonNode& node : graph.nodes) molecule.spheres.push_back({node.positionNm, r0});
        double length = 0.0, pieces = 0.0;
        for (const SkeletonBranch& branch : graph.branches) {
            const std::vector<Vec3d> points = resampleBranch(branch, spacing);
            for (std::size_t k = 1; k + 1 < points.size(); ++k) molecule.spheres.push_back({points[k], r0});
            for (std::size_t k = 1; k < points.size(); ++k) length += (points[k] - points[k - 1]).length();
            pieces += double(points.size() - 1);
        }
        p.spacing = pieces > 0.0 ? length / pieces : spacing;
    }
    molecule.isovalueParams = p;
    return molecule;
}

Warnings sheetThicknessWarnings(const PseudoMolecule& molecule, bool offsetMeasured, const std::string& subject)
{
    const auto& p = molecule.isovalueParams;
    if (!offsetMeasured || !p || p->shape != BlobShape::Sheet) return {};
    const double thickness = 2.0 * p->offset;
    if (thickness >= kMinSheetThicknessNm && thickness <= kMaxSheetThicknessNm) return {};
    char buffer[64];
    std::snprintf(buffer, sizeof buffer, "%.3g nm", thickness);
    return {{subject, std::string("the sheet is ") + buffer +
                          " thick (twice its local radius), outside the 5-40 nm of a junctional SR: the segmented "
                          "class is not a jSR cisterna (specks or a rim of one or two voxels measure about a voxel)"}};
}

} // namespace myomesh
