// myomesh surface, improve and quality: isosurfaces, their quality improvement and the
// quality report (paper sections 2.4 and 4.1-4.2).
#include "commands.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "core/progress.h"
#include "mesh/extract_surface.h"
#include "mesh/fade_density_near_mesh.h"
#include "mesh/improve_mesh.h"
#include "mesh/improve_warnings.h"
#include "mesh/mesh_file.h"
#include "mesh/mesh_quality.h"
#include "mesh/orient_mesh.h"
#include "mesh/surface_topology_warnings.h"
#include "mesh/voxelize_mesh.h"
#include "skeleton/betti_numbers.h"
#include "skeleton/read_mask.h"

#include <tbb/parallel_invoke.h>

#include <chrono>
#include <cstdio>
#include <future>
#include <iostream>
#include <memory>

namespace myomesh::cli {

namespace {

double secondsSince(std::chrono::steady_clock::time_point t)
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

void checkMeshOutput(const std::string& path)
{
    if (!isMeshPath(path)) throw Error(path, "not a surface mesh extension (.off .obj .ply .stl .vtk .mdl)");
    checkWritableOutput(path);
}

/// The export options of the commands that write meshes (as `convert`'s).
struct MeshExportArgs {
    std::string units = "nm";
    bool plyDouble = false;
};

void addMeshExportOptions(CLI::App& app, MeshExportArgs& e)
{
    app.add_option("--units", e.units, "Length unit of the written coordinates (um for Blender and Houdini; MDL is always um)")
        ->check(CLI::IsMember({"nm", "um", "mm", "m"}))
        ->capture_default_str();
    app.add_flag("--ply-double", e.plyDouble, "PLY output: double coordinates (default float, which more readers take)");
}

MeshWriteOptions meshWriteOptions(const std::string& surfaceName, const MeshExportArgs& e)
{
    MeshWriteOptions o;
    o.provenance = processProvenance();
    if (!surfaceName.empty()) o.surfaceName = surfaceName;
    o.unit = e.units;
    o.plyDouble = e.plyDouble;
    return o;
}

std::string volumeText(const MeshQuality& q);

void printQualityText(const MeshQuality& q, const char* label, bool intersectionsCounted = true)
{
    const std::string intersections =
        intersectionsCounted ? std::to_string(q.selfIntersections) + " self-intersections" : "self-intersections not counted";
    std::fprintf(stderr,
                 "%s%zu vertices, %zu triangles; angles %.2f to %.2f deg (%zu below 15, %zu above 150); "
                 "%zu boundary, %zu non-manifold, %zu inconsistently oriented edges; %s; %zu components, genus %ld; "
                 "area %.6g nm^2, volume %s\n",
                 label, q.vertices, q.triangles, q.minAngleDeg, q.maxAngleDeg, q.anglesBelow15, q.anglesAbove150,
                 q.boundaryEdges, q.nonmanifoldEdges, q.inconsistentEdges, intersections.c_str(), q.components, q.genus,
                 q.area, volumeText(q).c_str());
}

/// The volume for the text report: "n/a" with the reason where it is no enclosed volume.
std::string volumeText(const MeshQuality& q)
{
    const std::string unavailable = volumeUnavailableReason(q);
    if (!unavailable.empty()) return "n/a (" + unavailable + ")";
    char text[48];
    std::snprintf(text, sizeof text, "%.6g nm^3", q.volume);
    return text;
}

/// improve --reorient: the input oriented consistently and outward before it is improved;
/// the counts on stderr, what could not be fixed as warnings.
void reorientBeforeImproving(TriangleMesh& mesh, const std::string& input)
{
    const OrientReport r = orientMesh(mesh, input);
    reportWarnings(orientWarnings(r, input));
    if (!isQuiet())
        std::cerr << "reoriented " << input << ": " << r.flippedTriangles << " of " << r.triangles
                  << " triangles flipped; " << r.flippedComponents << " of " << r.components
                  << " components turned outward, " << r.voidComponents << " voids, " << r.openComponents << " open, "
                  << r.nonOrientableComponents << " not orientable\n";
}

struct SurfaceArgs {
    std::string input, output, name, outside, mask;
    int maskLabel = -1;
    std::optional<double> iso, targetVolume;
    double adaptivity = 0.0, minComponentFraction = 1e-2;
    bool keepVoids = false, noFit = false, noIntersections = false;
    MeshExportArgs exportAs;
};

void runSurface(const SurfaceArgs& a, const CommonFlags& flags)
{
    checkMeshOutput(a.output);
    const auto start = std::chrono::steady_clock::now();
    ReadOptions read;
    read.valueType = VolumeValueType::Float;
    const VolumePtr volume = readVolume(a.input, read);
    const auto density = openvdb::gridPtrCast<openvdb::FloatGrid>(volume);
    if (!density) throw Error(a.input, "not a float density grid");
    FadeNearMeshReport faded;
    if (!a.outside.empty()) faded = fadeDensityNearMesh(*density, readMesh(a.outside), {}, a.outside);
    SurfaceOptions o;
    o.isovalue = a.iso;
    o.adaptivity = a.adaptivity;
    o.minComponentFraction = a.minComponentFraction;
    o.removeVoids = !a.keepVoids;
    o.subject = a.input;
    o.targetVolume = a.targetVolume;
    if (!o.targetVolume && !a.iso && !a.noFit)
        if (auto meta = density->getMetadata<openvdb::DoubleMetadata>("target_volume_nm3")) o.targetVolume = meta->value();
    SurfaceReport report;
    const TriangleMesh mesh = extractSurface(*density, o, &report);
    MeshQualityOptions quality;
    quality.selfIntersections = !a.noIntersections;
    MeshQuality q;
    // The writer is sequential: the quality report runs beside it.
    tbb::parallel_invoke([&] { writeMesh(a.output, mesh, meshWriteOptions(a.name, a.exportAs)); }, [&] { q = computeMeshQuality(mesh, quality); });
    nlohmann::json j = qualityJson(q);
    if (a.noIntersections) j.erase("self_intersections");
    if (!a.mask.empty()) {
        // The genus a closed surface of the mask's solid must have: the mask's b1.
        const BettiNumbers maskBetti = computeBettiNumbers(*readMask(a.mask, a.maskLabel));
        j["mask_betti"] = maskBetti.asArray();
        reportWarnings(surfaceTopologyWarnings(q, maskBetti.b1, a.output, a.mask));
    }
    j["output"] = a.output;
    j["isovalue"] = report.isovalue;
    j["initial_isovalue"] = report.initialIsovalue;
    j["meshings"] = report.meshings;
    j["removed_components"] = report.removedComponents;
    j["removed_voids"] = report.removedVoids;
    j["removed_volume"] = report.removedVolume;
    if (!a.outside.empty()) {
        j["outside"] = a.outside;
        j["outside_faded_voxels"] = faded.fadedVoxels;
        j["outside_zeroed_voxels"] = faded.zeroedVoxels;
    }
    j["seconds"] = secondsSince(start);
    if (flags.json) printJson(j);
    else if (!isQuiet()) {
        std::cerr << "wrote " << a.output << " (isovalue " << report.isovalue << "; removed " << report.removedComponents
                  << " small components and " << report.removedVoids << " voids)\n";
        printQualityText(q, "", !a.noIntersections);
    }
}

nlohmann::json departureJson(const SurfaceDeparture& d)
{
    return {{"mean", d.mean}, {"p99", d.p99}, {"max", d.max}};
}

struct ImproveArgs {
    std::string input, output, name;
    ImproveOptions options;
    double coarsenEdge = -1.0, refineEdge = 0.0;
    std::vector<double> region;
    bool noVolume = false, reorient = false;
    MeshExportArgs exportAs;
};

void runImprove(ImproveArgs a, const CommonFlags& flags)
{
    checkMeshOutput(a.output);
    const auto start = std::chrono::steady_clock::now();
    TriangleMesh mesh = readMesh(a.input);
    if (a.reorient) reorientBeforeImproving(mesh, a.input);
    const double readSeconds = secondsSince(start);
    // The self-intersections before and after are those the improvement's guard counts
    // (each a full pass over the triangles: not done twice).
    MeshQualityOptions noIntersections;
    noIntersections.selfIntersections = false;
    // The input's quality on a copy beside the improvement, whose validation and half-edge
    // mesh building leave a core idle (the copy freed when measured). A surface improved in
    // slabs is measured first instead: the copy and the two edge sorts at once would double
    // the peak that the slabs bound (8.6 instead of about 5 GB for a cell's 55 M triangles).
    const bool inSlabs = improveSlabCount(a.options, mesh.triangles.size()) > 1;
    std::future<MeshQuality> beforeQuality;
    if (inSlabs) {
        std::promise<MeshQuality> measured;
        measured.set_value(computeMeshQuality(mesh, noIntersections));
        beforeQuality = measured.get_future();
    } else {
        beforeQuality = std::async(std::launch::async, [input = mesh, noIntersections]() mutable {
            const TriangleMesh measured = std::move(input);
            return computeMeshQuality(measured, noIntersections);
        });
    }
    a.options.subject = a.input;
    a.options.preserveVolume = !a.noVolume;
    if (a.coarsenEdge >= 0.0) {
        a.options.coarsen = true;
        a.options.coarsenEdgeLength = a.coarsenEdge;
    }
    if (a.refineEdge > 0.0) {
        a.options.refine = true;
        a.options.refineEdgeLength = a.refineEdge;
    }
    if (!a.region.empty()) {
        if (a.region.size() != 6) throw Error("--refine-region", "expected XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX in nm");
        a.options.refineInRegion = true;
        a.options.regionMin = Vec3(a.region[0], a.region[1], a.region[2]);
        a.options.regionMax = Vec3(a.region[3], a.region[4], a.region[5]);
    }
    const double beforeImproving = secondsSince(start);
    const ImproveReport report = improveMesh(mesh, a.options);
    const double afterImproving = secondsSince(start);
    MeshQuality before = beforeQuality.get();
    before.selfIntersections = report.selfIntersectionsBefore;
    MeshQuality after;
    tbb::parallel_invoke([&] { writeMesh(a.output, mesh, meshWriteOptions(a.name, a.exportAs)); },
                         [&] { after = computeMeshQuality(mesh, noIntersections); });
    after.selfIntersections = report.selfIntersections;
    reportWarnings(improveWarnings(before, after, a.options, &report));
    nlohmann::json j;
    j["output"] = a.output;
    j["before"] = qualityJson(before);
    j["after"] = qualityJson(after);
    j["quality"] = j["after"];
    j["iterations"] = report.iterations;
    j["flips"] = report.flips;
    j["collapses"] = report.collapses;
    j["vertices_removed"] = report.verticesRemoved;
    j["edges_split"] = report.edgesSplit;
    j["cap_splits"] = report.capSplits;
    j["self_intersections_before"] = report.selfIntersectionsBefore;
    j["intersection_repairs"] = report.intersectionRepairs;
    j["vertices_reverted"] = report.verticesReverted;
    j["intersection_rollbacks"] = report.intersectionRollbacks;
    j["checked_each_iteration"] = report.checkedEachIteration;
    j["repaired_at_the_end"] = report.repairedAtTheEnd;
    j["target_met"] = report.targetMet;
    if (report.slabs > 1)
        j["slabs"] = {{"count", report.slabs},
                      {"axis", std::string(1, "xyz"[report.slabAxis])},
                      {"cuts_nm", report.slabCuts},
                      {"margin_nm", report.slabMargin},
                      {"largest_piece_triangles", report.largestPieceTriangles}};
    // Where the time went: reading; the input's quality (beside the improvement unless in
    // slabs); improving (the slabs' phases); writing beside the result's quality.
    nlohmann::json phases = nlohmann::json::object();
    phases["read"] = readSeconds;
    if (inSlabs) phases["input_quality"] = beforeImproving - readSeconds;
    phases["improve"] = afterImproving - beforeImproving;
    for (const auto& [name, seconds] : report.phaseSeconds) phases["improve_" + name] = seconds;
    phases["write_and_quality"] = secondsSince(start) - afterImproving;
    j["phase_seconds"] = phases;
    j["volume_change"] = before.volume != 0.0 ? after.volume / before.volume - 1.0 : 0.0;
    j["departure_nm"] = {{"input_to_result", departureJson(report.inputToResult)},
                         {"result_to_input", departureJson(report.resultToInput)}};
    if (report.inputWrinkles)
        j["input_wrinkles"] = {{"area_share", report.inputWrinkles->share}, {"mean_tilt_deg", report.inputWrinkles->meanTiltDeg}};
    j["vertices_per_second"] = report.seconds > 0.0 ? double(before.vertices) * report.iterations / report.seconds : 0.0;
    j["seconds"] = secondsSince(start);
    if (flags.json) printJson(j);
    else if (!isQuiet()) {
        printQualityText(before, "before: ");
        printQualityText(after, "after:  ");
        const SurfaceDeparture &in = report.inputToResult, &out = report.resultToInput;
        std::fprintf(stderr,
                     "departure: input to result mean %.2f nm, p99 %.2f, max %.2f; "
                     "result to input mean %.2f nm, p99 %.2f, max %.2f\n",
                     in.mean, in.p99, in.max, out.mean, out.p99, out.max);
        std::cerr << "wrote " << a.output << (report.targetMet ? "" : " (the angle target was not met)") << "\n";
    }
}

struct QualityArgs {
    std::string input, histogramPrefix;
    bool skipIntersections = false;
};

void runQuality(const QualityArgs& a, const CommonFlags& flags)
{
    if (!a.histogramPrefix.empty()) {
        checkWritableOutput(a.histogramPrefix + "angles.csv");
    }
    const TriangleMesh mesh = readMesh(a.input);
    MeshQualityOptions o;
    o.selfIntersections = !a.skipIntersections;
    const MeshQuality q = computeMeshQuality(mesh, o);
    reportWarnings(meshQualityWarnings(q, a.input));
    if (!a.histogramPrefix.empty()) {
        writeAngleHistogramCsv(a.histogramPrefix + "angles.csv", q, processProvenance());
        writeAngleHistogramSvg(a.histogramPrefix + "angles.svg", q, "Triangle angles of " + a.input);
    }
    if (flags.json) {
        nlohmann::json j;
        j["input"] = a.input;
        j["quality"] = qualityJson(q);
        printJson(j);
    } else {
        printQualityText(q, "");
    }
}

struct VoxelizeArgs {
    std::string input, output;
    double voxelSizeNm = 0.0;
};

void runVoxelize(const VoxelizeArgs& a, const CommonFlags& flags)
{
    volumeFormatOf(a.output);
    checkWritableOutput(a.output);
    const TriangleMesh mesh = readMesh(a.input);
    const auto mask = voxelizeMesh(mesh, a.voxelSizeNm, a.input);
    writeVolume(*mask, a.output);
    const double voxelVolume = a.voxelSizeNm * a.voxelSizeNm * a.voxelSizeNm;
    nlohmann::json j{{"output", a.output},
                     {"active_voxels", mask->tree().activeVoxelCount()},
                     {"voxel_volume_nm3", double(mask->tree().activeVoxelCount()) * voxelVolume},
                     {"mesh_volume_nm3", enclosedVolume(mesh)}};
    if (flags.json) printJson(j);
    else if (!isQuiet()) std::cerr << "wrote " << a.output << ": " << j["active_voxels"] << " voxels\n";
}

} // namespace

nlohmann::json meshInfoJson(const std::string& path)
{
    const MeshQuality q = computeMeshQuality(readMesh(path));
    nlohmann::json j = qualityJson(q);
    j["quality"] = qualityJson(q);
    j["file"] = path;
    return j;
}

std::vector<Command> addMeshCommands(CLI::App& app, CommonFlags& flags)
{
    auto s = std::make_shared<SurfaceArgs>();
    CLI::App* surface = app.add_subcommand("surface", "Isosurface of a density as a closed, oriented triangle mesh");
    surface->add_option("DENSITY", s->input, "Density volume (from `myomesh density`, or any float volume with --iso)")->required();
    surface->add_option("-o,--output", s->output, "Mesh (.off .obj .ply .stl .vtk .mdl)")->required();
    surface->add_option("--iso", s->iso, "Isovalue (default: the one the density records)");
    surface->add_option("--adaptivity", s->adaptivity, "Mesh adaptivity in [0, 1] (0: uniform)")->capture_default_str();
    surface->add_option("--min-component", s->minComponentFraction, "Remove components below this fraction of the largest's volume")
        ->capture_default_str();
    surface->add_flag("--keep-voids", s->keepVoids, "Keep interior voids (components of negative volume)");
    surface->add_option("--target-volume", s->targetVolume, "Refine the isovalue until the mesh encloses this volume (nm^3)");
    surface->add_flag("--no-fit", s->noFit, "Ignore the target volume the density records (from density --fit-to)");
    surface->add_option("--name", s->name, "Surface name (MDL object, VTK title)");
    addMeshExportOptions(*surface, s->exportAs);
    surface->add_option("--mask", s->mask, "Voxel mask the surface models: warn when the surface's genus is not the mask's tunnel count");
    surface->add_option("--mask-label", s->maskLabel, "Label of the mask's foreground in a label volume");
    surface->add_flag("--no-self-intersections", s->noIntersections,
                      "Skip the self-intersection count (left out of the JSON); improve counts them on its input");
    surface->add_option("--outside", s->outside,
                        "Keep the surface clear of this closed surface mesh: the density fades to 0 inside it and "
                        "within 1.5 voxels of it (unchanged beyond 2.5)");
    addCommonFlags(*surface, flags);

    auto i = std::make_shared<ImproveArgs>();
    CLI::App* improve = app.add_subcommand("improve", "Feature-preserving quality improvement of a closed surface mesh");
    improve->add_option("MESH", i->input, "Closed, oriented, manifold surface mesh")->required();
    improve->add_option("-o,--output", i->output, "Improved mesh")->required();
    improve->add_option("--iterations", i->options.maxIterations, "Iteration cap")->capture_default_str();
    improve->add_option("--min-iterations", i->options.minIterations, "Iterations run even when the target is met")->capture_default_str();
    improve->add_flag("--stay-on-input", i->options.stayOnInput,
                      "Keep the vertices on the input surface (departs less; the angle targets are harder to meet)");
    improve->add_option("--min-angle", i->options.targetMinAngleDeg, "Target minimum angle (deg)")->capture_default_str();
    improve->add_option("--max-angle", i->options.targetMaxAngleDeg, "Target maximum angle (deg)")->capture_default_str();
    improve->add_option("--feature-angle", i->options.featureAngleDeg, "Ridges (dihedral beyond this, deg) are kept")->capture_default_str();
    improve->add_option("--coarsen", i->coarsenEdge, "Coarsen flat dense regions up to this edge length in nm (0: twice the mean edge)")
        ->expected(0, 1)->default_str("0");
    improve->add_option("--coarsen-flatness", i->options.coarsenFlatnessDeg, "Coarsening: flatness threshold (deg)")->capture_default_str();
    improve->add_option("--refine", i->refineEdge, "Split edges longer than this (nm)");
    improve->add_option("--refine-region", i->region, "Refine only in this box: XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX (nm)")->delimiter(',');
    improve->add_flag("--no-volume", i->noVolume, "Do not restore the enclosed volume");
    improve->add_flag("--reorient", i->reorient,
                      "First orient the triangles consistently, each closed component outward (voids inward)");
    improve->add_option("--slabs", i->options.slabs,
                        "Improve in this many slabs across the longest axis, so the memory follows a slab "
                        "(0: one up to 8 M triangles, else one per 4 M)")
        ->capture_default_str()
        ->check(CLI::NonNegativeNumber);
    improve->add_option("--name", i->name, "Surface name (MDL object, VTK title)");
    addMeshExportOptions(*improve, i->exportAs);
    addCommonFlags(*improve, flags);

    auto q = std::make_shared<QualityArgs>();
    CLI::App* quality = app.add_subcommand("quality", "Quality report of a surface mesh");
    quality->add_option("MESH", q->input, "Surface mesh")->required();
    quality->add_option("--histogram", q->histogramPrefix, "Write the angle histogram as PREFIXangles.csv and PREFIXangles.svg");
    quality->add_flag("--no-self-intersections", q->skipIntersections, "Skip the self-intersection test");
    addCommonFlags(*quality, flags);

    auto v = std::make_shared<VoxelizeArgs>();
    CLI::App* voxelize = app.add_subcommand("voxelize", "Voxel mask of a closed surface mesh (voxels whose centres lie inside)");
    voxelize->add_option("MESH", v->input, "Closed surface mesh")->required();
    voxelize->add_option("-o,--output", v->output, "Mask volume (.vdb: bool grid named mask; .tif .mrc: 0/1)")->required();
    voxelize->add_option("--voxel-size", v->voxelSizeNm, "Voxel size in nm")->required();
    addCommonFlags(*voxelize, flags);

    return {{surface, [s, &flags] { runSurface(*s, flags); }},
            {voxelize, [v, &flags] { runVoxelize(*v, flags); }},
            {improve, [i, &flags] { runImprove(*i, flags); }},
            {quality, [q, &flags] { runQuality(*q, flags); }}};
}

} // namespace myomesh::cli
