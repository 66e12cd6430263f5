// myomesh convert IN OUT: any supported volume format to any other.
#include "commands.h"

#include "mesh/mesh_file.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/volume_statistics.h"

#include <iostream>
#include <memory>

namespace myomesh::cli {

namespace {

struct ConvertArgs {
    std::string input, output;
    VolumeInputFlags in;
    std::string dtype, gridClass, gridName, meshName;
    std::string units = "nm"; ///< of the written coordinates (meshes) or transform (VDB)
    bool plyDouble = false;
};

void runConvert(const ConvertArgs& args, const CommonFlags& flags)
{
    if (isMeshPath(args.input) && !isVolumePath(args.input)) {
        if (!isMeshPath(args.output)) throw Error(args.output, "a surface mesh converts to .off .obj .ply .stl .vtk or .mdl");
        checkWritableOutput(args.output);
        MeshFileInfo info;
        const TriangleMesh mesh = readMesh(args.input, &info);
        MeshWriteOptions o;
        o.provenance = processProvenance();
        // The input's name goes on into the output (a class name through OBJ, PLY, MDL...).
        o.surfaceName = !args.meshName.empty() ? args.meshName : info.name;
        o.unit = args.units;
        o.plyDouble = args.plyDouble;
        writeMesh(args.output, mesh, o);
        if (flags.json) printJson({{"output", args.output}, {"vertices", mesh.vertexCount()}, {"triangles", mesh.triangleCount()}});
        else if (!isQuiet()) std::cerr << "wrote " << args.output << "\n";
        return;
    }
    // unknown output extension: fail before reading
    if (volumeFormatOf(args.output) != VolumeFormat::Vdb && args.units != "nm")
        throw Error("--units", "applies to meshes and VDB output (MRC is in Angstrom, TIFF and raw state nm)");
    checkWritableOutput(args.output);
    WriteOptions w;
    w.lengthUnit = args.units;
    if (!args.dtype.empty()) w.sampleType = parseSampleType(args.dtype);
    w.gridClass = args.gridClass;
    w.gridName = args.gridName;

    VolumePtr grid = readVolume(args.input, args.in.toReadOptions());
    writeVolume(*grid, args.output, w);

    const openvdb::CoordBBox box = volumeIndexBox(*grid);
    const openvdb::Coord dims = box.empty() ? openvdb::Coord(0) : box.dim();
    if (flags.json) {
        nlohmann::json j;
        j["output"] = args.output;
        j["input"] = args.input;
        j["dims"] = {dims.x(), dims.y(), dims.z()};
        j["voxel_size_nm"] = vec3Json(voxelSizeNm(*grid));
        j["active_voxels"] = grid->activeVoxelCount();
        printJson(j);
    } else if (!isQuiet()) {
        std::cerr << "wrote " << args.output << " (" << dims.x() << " x " << dims.y() << " x " << dims.z() << ")\n";
    }
}

} // namespace

Command addConvertCommand(CLI::App& app, CommonFlags& flags)
{
    auto args = std::make_shared<ConvertArgs>();
    CLI::App* sub = app.add_subcommand("convert", "Convert a volume or a surface mesh between formats (chosen by extension)");
    sub->add_option("IN", args->input, "Input volume or surface mesh")->required();
    sub->add_option("OUT", args->output, "Output volume (.vdb .mrc .map .rec .tif .tiff .raw) or mesh (.off .obj .ply .stl .vtk .mdl)")
        ->required();
    sub->add_option("--name", args->meshName,
                    "Meshes: the surface name (OBJ and MDL object, PLY/OFF comment, VTK title; default: the input's)");
    sub->add_option("--units", args->units,
                    "Length unit of the output's coordinates: meshes (not MDL, always um) and VDB transforms; um for "
                    "Blender and Houdini (1 um = 1 unit); recorded in the file")
        ->check(CLI::IsMember({"nm", "um", "mm", "m"}))
        ->capture_default_str();
    sub->add_flag("--ply-double", args->plyDouble, "PLY output: double coordinates (default float, which more readers take)");
    addVolumeInputFlags(*sub, args->in);
    sub->add_option("--dtype", args->dtype, "Output sample type for MRC/TIFF/raw (default: from the grid)");
    sub->add_option("--grid-class", args->gridClass, "VDB output grid class: fog or levelset")
        ->check(CLI::IsMember({"fog", "levelset"}));
    sub->add_option("--grid-name", args->gridName, "VDB output grid name (default: density, labels or mask)");
    addCommonFlags(*sub, flags);
    return {sub, [args, &flags] { runConvert(*args, flags); }};
}

} // namespace myomesh::cli
