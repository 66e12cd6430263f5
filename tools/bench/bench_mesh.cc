// Benchmark of the meshing stage, one run, printed as one JSON object (tools/bench/run_mesh.sh
// puts it beside VTK's flying edges and prints the tables):
//   rasterization: rasterizeDensity on 1 and 2 threads against a dense single-thread
//     reference (a float array over the bounding box, every sphere adding its Gaussian to
//     every voxel within the same cutoff), results compared to 1e-5;
//   surface: extractSurface (and volumeToMesh alone) on the same densities, which are also
//     written as dense raw float32 for the peer;
//   improve: improveMesh on 1 and 2 threads on single-TT.off and on a ~100k-vertex
//     isosurface of the chain.
// Inputs: label 1 (the T-tubule) of the EM phantom's labels.vdb, through packBoundary; a
// synthetic boundary-packed tube shell of >= 1e6 spheres.
//
// Usage: bench_mesh --labels labels.vdb --work DIR [--mesh single-TT.off] [--shell-length NM]
#include "bench_common.h"

#include "core/progress.h"
#include "core/volume.h"
#include "mesh/extract_surface.h"
#include "mesh/improve_mesh.h"
#include "mesh/mesh_file.h"
#include "mesh/mesh_quality.h"
#include "model/pack.h"
#include "model/rasterize_density.h"

#include <nlohmann/json.hpp>
#include <openvdb/tools/VolumeToMesh.h>
#include <tbb/global_control.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>

using namespace myomesh;
using namespace myomesh::bench;
using openvdb::Coord;
using openvdb::Vec3d;

namespace {

/// Label \p label of an Int32 label grid as a mask with the same transform.
openvdb::BoolGrid::Ptr labelMask(const std::string& path, int label)
{
    openvdb::io::File file(path);
    file.open();
    auto base = file.readGrid(file.beginName().gridName());
    file.close();
    auto labels = openvdb::gridPtrCast<openvdb::Int32Grid>(base);
    if (!labels) throw std::runtime_error(path + ": not an int32 label grid");
    auto mask = openvdb::BoolGrid::create(false);
    mask->setTransform(labels->transform().copy());
    mask->setName("mask");
    auto acc = mask->getAccessor();
    for (auto it = labels->cbeginValueOn(); it; ++it)
        if (*it == label) acc.setValueOn(it.getCoord(), true);
    return mask;
}

/// One 1-nm sphere per 1-nm voxel centre on the layer |r - R| < 0.5 of a tube along x
/// (what packBoundary gives for a tube of radius R + 2.5 at depth 2): 2 pi R L spheres.
PseudoMolecule tubeShell(double R, double length)
{
    PseudoMolecule m;
    const int n = int(std::ceil(R + 1));
    for (int x = 0; x < int(length); ++x)
        for (int y = -n; y <= n; ++y)
            for (int z = -n; z <= n; ++z)
                if (std::abs(std::hypot(double(y), double(z)) - R) < 0.5) m.spheres.push_back({Vec3d(x, y, z), 1.0});
    IsovalueParams p;
    p.shape = BlobShape::Sheet;
    p.radius = 1.0;
    p.spacing = 1.0;
    p.offset = 2.0;
    m.isovalueParams = p;
    return m;
}

/// The straightforward reference: a dense float array (z fastest) over the cutoff boxes'
/// bounding box; the same cutoff boxes and distance test as rasterizeDensity.
struct DenseDensity {
    Coord lo, dims;
    std::vector<float> values;
    std::uint64_t updates = 0;
    float at(const Coord& c) const
    {
        return values[(std::size_t(c.x() - lo.x()) * dims.y() + (c.y() - lo.y())) * dims.z() + (c.z() - lo.z())];
    }
};

DenseDensity denseDensity(const PseudoMolecule& m, double voxel, double B, double cutoffRadii)
{
    DenseDensity d;
    Coord lo(std::numeric_limits<int>::max()), hi(std::numeric_limits<int>::min());
    for (const Sphere& s : m.spheres) {
        const Vec3d c = s.centerNm / voxel;
        const double rc = cutoffRadii * s.radiusNm / voxel;
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], int(std::ceil(c[a] - rc)));
            hi[a] = std::max(hi[a], int(std::floor(c[a] + rc)));
        }
    }
    d.lo = lo;
    d.dims = hi - lo + Coord(1);
    d.values.assign(std::size_t(d.dims.x()) * d.dims.y() * d.dims.z(), 0.0f);
    for (const Sphere& s : m.spheres) {
        const Vec3d c = s.centerNm / voxel;
        const double inv = voxel * voxel / (s.radiusNm * s.radiusNm);
        const double rc = cutoffRadii * s.radiusNm / voxel, rc2 = cutoffRadii * cutoffRadii / inv;
        for (int x = int(std::ceil(c.x() - rc)); x <= int(std::floor(c.x() + rc)); ++x)
            for (int y = int(std::ceil(c.y() - rc)); y <= int(std::floor(c.y() + rc)); ++y) {
                const double dxy2 = (x - c.x()) * (x - c.x()) + (y - c.y()) * (y - c.y());
                if (dxy2 > rc2) continue;
                float* row = &d.values[(std::size_t(x - lo.x()) * d.dims.y() + (y - lo.y())) * d.dims.z() - lo.z()];
                for (int z = int(std::ceil(c.z() - rc)); z <= int(std::floor(c.z() + rc)); ++z) {
                    const double d2 = dxy2 + (z - c.z()) * (z - c.z());
                    if (d2 > rc2) continue;
                    row[z] += float(std::exp(B * (d2 * inv - 1.0)));
                    ++d.updates;
                }
            }
    }
    return d;
}

/// Largest |grid - dense| / max(1, |dense|) over the dense box (float sums of many terms
/// differ from the grid's double sums in the last bits); infinite when the grid has values
/// outside the box.
double maxDifference(const openvdb::FloatGrid& grid, const DenseDensity& dense)
{
    double worst = 0.0;
    auto acc = grid.getConstAccessor();
    for (int x = 0; x < dense.dims.x(); ++x)
        for (int y = 0; y < dense.dims.y(); ++y)
            for (int z = 0; z < dense.dims.z(); ++z) {
                const Coord c = dense.lo + Coord(x, y, z);
                const double v = dense.at(c);
                worst = std::max(worst, std::abs(double(acc.getValue(c)) - v) / std::max(1.0, std::abs(v)));
            }
    const openvdb::CoordBBox box(dense.lo, dense.lo + dense.dims - Coord(1));
    if (!box.isInside(grid.evalActiveVoxelBoundingBox())) worst = std::numeric_limits<double>::infinity();
    return worst;
}

/// The grid as dense raw float32 (x fastest, as VTK's image data) over its active box.
nlohmann::json writeDenseRaw(const openvdb::FloatGrid& grid, const std::string& path)
{
    const openvdb::CoordBBox box = grid.evalActiveVoxelBoundingBox();
    const Coord dims = box.dim();
    std::vector<float> v(std::size_t(dims.x()) * dims.y() * dims.z());
    auto acc = grid.getConstAccessor();
    std::size_t k = 0;
    for (int z = box.min().z(); z <= box.max().z(); ++z)
        for (int y = box.min().y(); y <= box.max().y(); ++y)
            for (int x = box.min().x(); x <= box.max().x(); ++x) v[k++] = acc.getValue(Coord(x, y, z));
    std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * 4));
    const double voxel = grid.voxelSize().x();
    return {{"path", path}, {"dims", {dims.x(), dims.y(), dims.z()}}, {"spacing", voxel},
            {"origin", {box.min().x() * voxel, box.min().y() * voxel, box.min().z() * voxel}}};
}

nlohmann::json rasterizationRow(const PseudoMolecule& m, const DensityOptions& options, openvdb::FloatGrid::Ptr& grid)
{
    nlohmann::json r;
    r["spheres"] = m.spheres.size();
    DensityReport report;
    for (int threads : {1, 2}) {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
        grid.reset();
        const auto t0 = std::chrono::steady_clock::now();
        grid = rasterizeDensity(m, options, &report);
        const double s = secondsSince(t0);
        r["seconds_" + std::to_string(threads) + "t"] = s;
    }
    r["voxel_updates"] = report.sphereVoxelVisits;
    r["active_voxels"] = report.activeVoxels;
    r["grid_bytes"] = grid->memUsage();
    const double B = grid->metaValue<double>("blobbyness");
    const auto t0 = std::chrono::steady_clock::now();
    const DenseDensity dense = denseDensity(m, options.voxelSizeNm, B, report.cutoffRadii);
    r["dense_seconds"] = secondsSince(t0);
    r["dense_updates"] = dense.updates;
    r["dense_bytes"] = dense.values.size() * sizeof(float);
    r["max_relative_difference"] = maxDifference(*grid, dense);
    return r;
}

nlohmann::json surfaceRow(const openvdb::FloatGrid& density, const std::string& rawPath)
{
    nlohmann::json r;
    const double iso = density.metaValue<double>("isovalue");
    r["isovalue"] = iso;
    r["dense"] = writeDenseRaw(density, rawPath);
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1); // the peer runs on one thread
    SurfaceOptions options;
    options.isovalue = iso;
    auto t0 = std::chrono::steady_clock::now();
    const TriangleMesh mesh = extractSurface(density, options);
    r["extract_surface_seconds"] = secondsSince(t0);
    r["triangles"] = mesh.triangleCount();
    r["vertices"] = mesh.vertexCount();
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> tris;
    std::vector<openvdb::Vec4I> quads;
    t0 = std::chrono::steady_clock::now();
    openvdb::tools::volumeToMesh(density, points, tris, quads, iso, 0.0);
    r["volume_to_mesh_seconds"] = secondsSince(t0);
    r["volume_to_mesh_triangles"] = tris.size() + 2 * quads.size();
    return r;
}

nlohmann::json improveRow(const TriangleMesh& input)
{
    nlohmann::json r;
    r["vertices"] = input.vertexCount();
    for (int threads : {1, 2}) {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
        TriangleMesh mesh = input;
        ImproveOptions options;
        options.checkSelfIntersections = true;
        const auto t0 = std::chrono::steady_clock::now();
        const ImproveReport rep = improveMesh(mesh, options);
        const double s = secondsSince(t0);
        const std::string t = std::to_string(threads) + "t";
        r["seconds_" + t] = s;
        r["vertices_per_s_" + t] = double(input.vertexCount()) / s;
        r["iterations"] = rep.iterations;
        r["min_angle_before"] = rep.minAngleBefore;
        r["max_angle_before"] = rep.maxAngleBefore;
        r["min_angle_after"] = rep.minAngleAfter;
        r["max_angle_after"] = rep.maxAngleAfter;
        r["target_met"] = rep.targetMet;
    }
    return r;
}

} // namespace

int run(int argc, char** argv);

int main(int argc, char** argv)
{
    try {
        return run(argc, argv);
    } catch (const std::exception& e) {
        std::cerr << "bench_mesh: " << e.what() << "\n";
        return 1;
    }
}

int run(int argc, char** argv)
{
    std::string labelsPath, work, meshPath;
    double shellLength = 4200.0;
    for (int a = 1; a < argc; ++a) {
        if (!std::strcmp(argv[a], "--labels") && a + 1 < argc) labelsPath = argv[++a];
        else if (!std::strcmp(argv[a], "--work") && a + 1 < argc) work = argv[++a];
        else if (!std::strcmp(argv[a], "--mesh") && a + 1 < argc) meshPath = argv[++a];
        else if (!std::strcmp(argv[a], "--shell-length") && a + 1 < argc) shellLength = std::atof(argv[++a]);
    }
    if (labelsPath.empty() || work.empty()) {
        std::cerr << "usage: bench_mesh --labels labels.vdb --work DIR [--mesh single-TT.off] [--shell-length NM]\n";
        return 2;
    }
    openvdb::initialize();
    setQuiet(true);
    nlohmann::json out;

    // Inputs.
    const auto mask = labelMask(labelsPath, 1);
    const double maskVoxel = voxelSizeNm(*mask).x();
    const PseudoMolecule phantom = packBoundary(*mask, BoundaryPackingOptions{});
    const PseudoMolecule shell = tubeShell(40.0, shellLength);
    out["phantom"] = {{"mask_voxels", mask->activeVoxelCount()}, {"voxel_nm", maskVoxel}, {"spheres", phantom.spheres.size()}};
    out["shell"] = {{"radius_nm", 40.0}, {"length_nm", shellLength}, {"spheres", shell.spheres.size()}};

    // Rasterization; density voxels of half a sphere radius for the phantom, one radius
    // (1 nm) for the shell, whose dense reference box is then 0.13 GB.
    DensityOptions phantomDensity, shellDensity;
    phantomDensity.voxelSizeNm = 0.5 * maskVoxel;
    shellDensity.voxelSizeNm = 1.0;
    openvdb::FloatGrid::Ptr phantomGrid, shellGrid;
    out["rasterize"]["phantom"] = rasterizationRow(phantom, phantomDensity, phantomGrid);
    out["rasterize"]["shell"] = rasterizationRow(shell, shellDensity, shellGrid);

    // Surfaces (the peer contours the same dense arrays).
    out["surface"]["phantom"] = surfaceRow(*phantomGrid, work + "/phantom_density.raw");
    out["surface"]["shell"] = surfaceRow(*shellGrid, work + "/shell_density.raw");
    shellGrid.reset();

    // Improvement: single-TT.off and a chain isosurface of ~100k vertices (the phantom at
    // the density voxel that gives that many; the packing's isovalue: the tubule leaves the
    // field of view, so boundaryIsovalue has no boundary faces there).
    if (!meshPath.empty()) out["improve"]["single_tt"] = improveRow(readMesh(meshPath));
    const SurfaceOptions surface;
    const double v0 = double(extractSurface(*phantomGrid, surface).vertexCount());
    DensityOptions fine;
    fine.voxelSizeNm = phantomDensity.voxelSizeNm * std::sqrt(v0 / 1e5);
    const auto fineGrid = rasterizeDensity(phantom, fine);
    const TriangleMesh iso = extractSurface(*fineGrid, surface);
    out["improve"]["isosurface"] = improveRow(iso);
    out["improve"]["isosurface"]["density_voxel_nm"] = fine.voxelSizeNm;
    std::cout << out.dump(2) << std::endl;
    return 0;
}
