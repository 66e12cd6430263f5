#include "mesh/extract_surface.h"

#include "core/error.h"
#include "mesh/mesh_topology.h"

#include <openvdb/tools/VolumeToMesh.h>

#include <cmath>

namespace myomesh {

namespace {

TriangleMesh meshAt(const openvdb::FloatGrid& density, double iso, const SurfaceOptions& options, SurfaceReport& rep);

double enclosed(const TriangleMesh& mesh)
{
    double v = 0.0;
    for (const Triangle& t : mesh.triangles) v += (mesh.vertices[t[0]] | (mesh.vertices[t[1]] % mesh.vertices[t[2]])) / 6.0;
    return v;
}

} // namespace

TriangleMesh extractSurface(const openvdb::FloatGrid& density, const SurfaceOptions& options, SurfaceReport* report)
{
    const std::string& subject = options.subject;
    if (density.tree().activeVoxelCount() == 0) throw Error(subject, "the density grid has no active voxels");
    double iso = 0.0;
    if (options.isovalue) {
        iso = *options.isovalue;
    } else if (auto meta = density.getMetadata<openvdb::DoubleMetadata>("isovalue")) {
        iso = meta->value();
    } else {
        throw Error(subject, "no isovalue: the grid records none (it was not made by `myomesh density` from a packing); give --iso");
    }
    if (!std::isfinite(iso)) throw Error(subject, "the isovalue is not finite");
    if (!(options.adaptivity >= 0.0 && options.adaptivity <= 1.0)) throw Error("--adaptivity", "must be in [0, 1]");
    float lo = 0.0f, hi = 0.0f;
    // Deprecated in OpenVDB 10 for tools::minMax; kept so that the range (and the error
    // message quoting it) stays the same.
    OPENVDB_NO_DEPRECATION_WARNING_BEGIN
    density.evalMinMax(lo, hi);
    OPENVDB_NO_DEPRECATION_WARNING_END
    const float background = density.background();
    lo = std::min(lo, background);
    hi = std::max(hi, background);
    if (!(iso > lo && iso < hi))
        throw Error(subject, "isovalue " + std::to_string(iso) + " is outside the density's range [" + std::to_string(lo) +
                                 ", " + std::to_string(hi) + "]: no surface");

    SurfaceReport rep;
    rep.initialIsovalue = iso;
    TriangleMesh mesh = meshAt(density, iso, options, rep);
    rep.meshings = 1;
    if (options.targetVolume) {
        const double target = *options.targetVolume;
        if (!(target > 0.0)) throw Error(subject, "the target volume must be > 0");
        if (!(iso > 0.0)) throw Error(subject, "refining towards a target volume needs a positive isovalue (a density)");
        // Volume falls as the isovalue rises; secant steps in log(isovalue).
        double x0 = std::log(iso), v0 = enclosed(mesh);
        double x1 = x0 + (v0 > target ? 0.05 : -0.05);
        for (int k = 0; k < 7 && std::abs(v0 / target - 1.0) > options.volumeTolerance; ++k) {
            const double t1 = std::exp(x1);
            if (!(t1 > lo && t1 < hi)) break;
            SurfaceReport trial;
            TriangleMesh candidate = meshAt(density, t1, options, trial);
            ++rep.meshings;
            const double v1 = enclosed(candidate);
            const double slope = (v1 - v0) / (x1 - x0);
            x0 = x1;
            v0 = v1;
            trial.initialIsovalue = rep.initialIsovalue;
            trial.meshings = rep.meshings;
            rep = trial;
            mesh = std::move(candidate);
            if (!(slope < 0.0)) break;
            x1 = x0 + std::clamp((target - v0) / slope, -0.5, 0.5);
        }
    }
    if (report) *report = rep;
    return mesh;
}

namespace {

TriangleMesh meshAt(const openvdb::FloatGrid& density, double iso, const SurfaceOptions& options, SurfaceReport& rep)
{
    const std::string& subject = options.subject;
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> triangles;
    std::vector<openvdb::Vec4I> quads;
    openvdb::tools::volumeToMesh(density, points, triangles, quads, iso, options.adaptivity);

    TriangleMesh mesh;
    mesh.vertices.reserve(points.size());
    for (const auto& p : points) mesh.vertices.emplace_back(p.x(), p.y(), p.z());
    mesh.triangles.reserve(triangles.size() + 2 * quads.size());
    // Reversed windings: volumeToMesh's inside is below the isovalue, ours above.
    for (const auto& t : triangles) mesh.triangles.push_back({int(t[0]), int(t[2]), int(t[1])});
    for (const auto& q : quads) {
        const Vec3 &a = mesh.vertices[q[0]], &b = mesh.vertices[q[1]], &c = mesh.vertices[q[2]], &d = mesh.vertices[q[3]];
        if ((a - c).sqrnorm() <= (b - d).sqrnorm()) {
            mesh.triangles.push_back({int(q[0]), int(q[2]), int(q[1])});
            mesh.triangles.push_back({int(q[0]), int(q[3]), int(q[2])});
        } else {
            mesh.triangles.push_back({int(q[1]), int(q[0]), int(q[3])});
            mesh.triangles.push_back({int(q[1]), int(q[3]), int(q[2])});
        }
    }
    rep.isovalue = iso;
    rep.weldedVertices = weldIdenticalVertices(mesh);
    rep.degenerateTriangles = removeDegenerateTriangles(mesh);
    removeUnusedVertices(mesh);
    if (mesh.triangles.empty()) throw Error(subject, "the isosurface at " + std::to_string(iso) + " is empty");

    // Stray blobs and voids: drop components far smaller than the largest.
    int count = 0;
    const std::vector<int> component = triangleComponents(mesh, &count);
    std::vector<double> volume(count, 0.0);
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        const Triangle& f = mesh.triangles[t];
        volume[component[t]] += (mesh.vertices[f[0]] | (mesh.vertices[f[1]] % mesh.vertices[f[2]])) / 6.0;
    }
    double total = 0.0, largest = 0.0;
    for (double v : volume) {
        total += v;
        largest = std::max(largest, std::abs(v));
    }
    if (total < 0.0) { // a grid whose values fall outwards of the object (a level set): flip
        flipOrientation(mesh);
        for (double& v : volume) v = -v;
    }
    std::vector<bool> drop(count, false);
    for (int c = 0; c < count; ++c) {
        if (std::abs(volume[c]) < options.minComponentFraction * largest) {
            drop[c] = true;
            ++rep.removedComponents;
        } else if (options.removeVoids && volume[c] < 0.0) {
            drop[c] = true;
            ++rep.removedVoids;
        }
        if (drop[c]) rep.removedVolume += std::abs(volume[c]);
    }
    if (rep.removedComponents + rep.removedVoids > 0) {
        TriangleMesh kept;
        kept.vertices = std::move(mesh.vertices);
        for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
            if (!drop[component[t]]) kept.triangles.push_back(mesh.triangles[t]);
        removeUnusedVertices(kept);
        mesh = std::move(kept);
    }
    if (mesh.triangles.empty()) throw Error(subject, "the isosurface at " + std::to_string(iso) + " has only voids or stray pieces");
    return mesh;
}

} // namespace

} // namespace myomesh
