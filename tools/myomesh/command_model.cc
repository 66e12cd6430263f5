// myomesh pack and density: pseudo-molecules and their Gaussian density (paper section 2.4).
#include "commands.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "core/progress.h"
#include "model/pack.h"
#include "model/pqr.h"
#include "model/rasterize_density.h"
#include "skeleton/read_mask.h"

#include <chrono>
#include <iostream>
#include <memory>

namespace myomesh::cli {

namespace {

double secondsSince(std::chrono::steady_clock::time_point t)
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

struct PackArgs {
    std::string input, output, mode = "boundary", packing = "voxels", shape = "line", maskPath;
    std::vector<double> voxelSize;
    int label = -1;
    double depthVoxels = 2.0, radiusVoxels = 1.0, radiusNm = 0.0, spacingNm = 0.0, offsetNm = 0.0, blobbyness = -0.5;
};

void runPack(const PackArgs& a, const CommonFlags& flags)
{
    checkWritableOutput(a.output);
    std::optional<openvdb::Vec3d> voxelSize;
    if (!a.voxelSize.empty()) voxelSize = voxelSizeFromList(a.voxelSize, "--voxel-size");
    const auto start = std::chrono::steady_clock::now();
    PseudoMolecule molecule;
    if (a.mode == "boundary") {
        const auto mask = readMask(a.input, a.label, voxelSize);
        BoundaryPackingOptions o;
        o.depthVoxels = a.depthVoxels;
        o.radiusVoxels = a.radiusNm > 0.0 ? a.radiusNm / voxelSizeNm(*mask).x() : a.radiusVoxels;
        o.blobbyness = a.blobbyness;
        molecule = packBoundary(*mask, o, a.input);
    } else {
        const auto skeleton = readMask(a.input, -1, voxelSize);
        openvdb::BoolGrid::Ptr mask;
        if (!a.maskPath.empty()) mask = readMask(a.maskPath, a.label, voxelSize);
        SkeletonPackingOptions o;
        o.packing = a.spacingNm > 0.0 || a.packing == "equal-spacing" ? SkeletonPacking::EqualSpacing : SkeletonPacking::Voxels;
        o.shape = a.shape == "sheet" ? BlobShape::Sheet : BlobShape::Line;
        const double voxel = voxelSizeNm(*skeleton).x();
        o.radiusNm = a.radiusNm > 0.0 ? a.radiusNm : a.radiusVoxels * voxel;
        o.spacingNm = a.spacingNm;
        o.offsetNm = a.offsetNm;
        o.blobbyness = a.blobbyness;
        molecule = packSkeleton(*skeleton, o, mask.get(), a.input);
        reportWarnings(sheetThicknessWarnings(molecule, mask && !(a.offsetNm > 0.0), a.input));
    }
    writePqr(a.output, molecule, processProvenance());
    nlohmann::json j;
    j["output"] = a.output;
    j["spheres"] = molecule.spheres.size();
    if (const auto& p = molecule.isovalueParams) {
        j["shape"] = p->shape == BlobShape::Sheet ? "sheet" : "line";
        j["radius_nm"] = p->radius;
        j["spacing_nm"] = p->spacing;
        j["offset_nm"] = p->offset;
    }
    j["seconds"] = secondsSince(start);
    if (flags.json) printJson(j);
    else if (!isQuiet()) std::cerr << "wrote " << a.output << ": " << molecule.spheres.size() << " spheres\n";
}

struct DensityArgs {
    std::string input, output, fitTo;
    int label = -1;
    DensityOptions options;
};

void runDensity(const DensityArgs& a, const CommonFlags& flags)
{
    volumeFormatOf(a.output);
    checkWritableOutput(a.output);
    const auto start = std::chrono::steady_clock::now();
    const PseudoMolecule molecule = readPqr(a.input);
    DensityReport report;
    auto grid = rasterizeDensity(molecule, a.options, &report, a.input);
    nlohmann::json j;
    if (!a.fitTo.empty()) {
        const auto mask = readMask(a.fitTo, a.label);
        const openvdb::Vec3d v = voxelSizeNm(*mask);
        const double maskVolume = double(mask->tree().activeVoxelCount()) * v.x() * v.y() * v.z();
        const double fitted = boundaryIsovalue(*grid, *mask, a.input);
        if (report.isovalue > 0.0) grid->insertMeta("isovalue_lattice", openvdb::DoubleMetadata(report.isovalue));
        grid->insertMeta("isovalue", openvdb::DoubleMetadata(fitted));
        grid->insertMeta("target_volume_nm3", openvdb::DoubleMetadata(maskVolume));
        j["isovalue_fitted"] = fitted;
        j["target_volume_nm3"] = maskVolume;
    }
    writeVolume(*grid, a.output);
    j["output"] = a.output;
    j["active_voxels"] = report.activeVoxels;
    j["spheres"] = molecule.spheres.size();
    j["cutoff_radii"] = report.cutoffRadii;
    j["voxel_size_nm"] = voxelSizeNm(*grid).x();
    if (report.isovalue > 0.0) {
        j["isovalue_lattice"] = report.isovalue;
        j["isovalue_closed_form"] = report.isovalueClosedForm;
    }
    j["seconds"] = secondsSince(start);
    if (flags.json) printJson(j);
    else if (!isQuiet())
        std::cerr << "wrote " << a.output << ": " << report.activeVoxels << " active voxels from " << molecule.spheres.size()
                  << " spheres\n";
}

} // namespace

std::vector<Command> addModelCommands(CLI::App& app, CommonFlags& flags)
{
    auto p = std::make_shared<PackArgs>();
    CLI::App* pack = app.add_subcommand("pack", "Sphere-packed pseudo-molecule of a mask (boundary) or a skeleton, as PQR");
    pack->add_option("INPUT", p->input, "Mask (boundary packing) or skeleton (skeleton packing) volume")->required();
    pack->add_option("-o,--output", p->output, "Spheres (.pqr; lengths in Angstrom, as molecular tools read them)")->required();
    pack->add_option("--mode", p->mode, "boundary: a layer at --depth inside the mask; skeleton: on the skeleton")
        ->check(CLI::IsMember({"boundary", "skeleton"}))->capture_default_str();
    pack->add_option("--depth", p->depthVoxels, "Boundary packing: layer depth h in voxels")->capture_default_str();
    CLI::Option* radius = pack->add_option("--radius", p->radiusVoxels, "Sphere radius r0 in voxels")->capture_default_str();
    pack->add_option("--radius-nm", p->radiusNm, "Sphere radius r0 in nm, whatever the voxel size (instead of --radius)")
        ->check(CLI::PositiveNumber)->excludes(radius);
    pack->add_option("--spacing", p->spacingNm, "Skeleton packing: spheres every SPACING nm along branches (default: one per voxel)");
    pack->add_option("--shape", p->shape, "Skeleton packing: line (curve skeleton) or sheet (surface skeleton)")
        ->check(CLI::IsMember({"line", "sheet"}))->capture_default_str();
    pack->add_option("--offset", p->offsetNm, "Skeleton packing: surface offset in nm (tube radius, half thickness)");
    pack->add_option("--mask", p->maskPath, "Skeleton packing: the thinned mask (gives the offset when --offset is not set)");
    pack->add_option("--label", p->label, "Use this label of a label volume");
    pack->add_option("--blobbyness", p->blobbyness, "Blobbyness B recorded for the isovalue")->capture_default_str();
    pack->add_option("--voxel-size", p->voxelSize, "Voxel size in nm, X,Y,Z or one value")->delimiter(',')->expected(1, 3);
    addCommonFlags(*pack, flags);

    auto d = std::make_shared<DensityArgs>();
    CLI::App* density = app.add_subcommand("density", "Gaussian density of a pseudo-molecule (paper eq. 3) as a sparse VDB");
    density->add_option("SPHERES", d->input, "Spheres (.pqr)")->required();
    density->add_option("-o,--output", d->output, "Density volume (.vdb: fog volume named density)")->required();
    density->add_option("--blobbyness", d->options.blobbyness, "B < 0 (when the PQR records none)")->capture_default_str();
    density->add_option("--voxel-size", d->options.voxelSizeNm, "Voxel size in nm (default: the sphere radius)");
    density->add_option("--tolerance", d->options.tolerance, "Relative field error allowed at the isosurface (sets the blob cutoff)")
        ->capture_default_str();
    density->add_option("--fit-to", d->fitTo, "Mask the spheres were packed in: record the isovalue through its boundary and its volume");
    density->add_option("--label", d->label, "With --fit-to: this label of a label volume");
    addCommonFlags(*density, flags);
    return {{pack, [p, &flags] { runPack(*p, flags); }}, {density, [d, &flags] { runDensity(*d, flags); }}};
}

} // namespace myomesh::cli
