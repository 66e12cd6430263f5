// myomesh info FILE: header and statistics of a volume.
#include "commands.h"

#include "mesh/mesh_file.h"

#include "core/error.h"
#include "core/volume_statistics.h"

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

namespace myomesh::cli {

namespace {

struct InfoArgs {
    std::string path;
    VolumeInputFlags input;
};

nlohmann::json metadataJson(const openvdb::GridBase& grid)
{
    nlohmann::json j = nlohmann::json::object();
    for (auto m = grid.beginMeta(); m != grid.endMeta(); ++m) j[m->first] = m->second->str();
    return j;
}

void runInfo(const InfoArgs& args, const CommonFlags& flags)
{
    if (!isVolumePath(args.path) && isMeshPath(args.path)) {
        nlohmann::json j = meshInfoJson(args.path);
        j["kind"] = "mesh";
        if (flags.json) {
            printJson(j);
            return;
        }
        std::printf("%s\n", args.path.c_str());
        for (const char* key : {"vertices", "triangles", "min_angle_deg", "max_angle_deg", "angles_below_15", "angles_above_150",
                                "boundary_edges", "nonmanifold_edges", "self_intersections", "components", "genus", "area", "volume"})
            std::printf("  %-18s %s\n", key, j[key].dump().c_str());
        return;
    }
    VolumePtr grid = readVolume(args.path, args.input.toReadOptions());
    const VolumeStatistics stats = computeVolumeStatistics(*grid);
    const openvdb::CoordBBox box = volumeIndexBox(*grid);
    const openvdb::Coord dims = box.empty() ? openvdb::Coord(0) : box.dim();
    std::string dtype = valueTypeName(*grid);
    if (auto s = grid->getMetadata<openvdb::StringMetadata>(meta::kSourceDtype)) dtype = s->value();

    nlohmann::json j;
    j["file"] = args.path;
    j["kind"] = "volume";
    j["dims"] = {dims.x(), dims.y(), dims.z()};
    j["index_min"] = {box.min().x(), box.min().y(), box.min().z()};
    j["voxel_size_nm"] = vec3Json(voxelSizeNm(*grid));
    j["origin_nm"] = vec3Json(originNm(*grid));
    j["dtype"] = dtype;
    j["value_type"] = valueTypeName(*grid);
    j["grid_name"] = grid->getName();
    j["grid_class"] = openvdb::GridBase::gridClassToString(grid->getGridClass());
    j["min"] = stats.min;
    j["max"] = stats.max;
    j["mean"] = stats.mean;
    j["std"] = stats.stddev;
    j["active_voxels"] = stats.activeVoxels;
    j["total_voxels"] = std::uint64_t(dims.x()) * std::uint64_t(dims.y()) * std::uint64_t(dims.z());
    j["memory_bytes"] = grid->memUsage();
    j["metadata"] = metadataJson(*grid);
    if (flags.json) {
        printJson(j);
        return;
    }
    const openvdb::Vec3d vs = voxelSizeNm(*grid), org = originNm(*grid);
    std::printf("%s\n", args.path.c_str());
    std::printf("  dims          %d x %d x %d (index from %d,%d,%d)\n", dims.x(), dims.y(), dims.z(), box.min().x(),
                box.min().y(), box.min().z());
    std::printf("  voxel size    %g x %g x %g nm\n", vs[0], vs[1], vs[2]);
    std::printf("  origin        %g, %g, %g nm\n", org[0], org[1], org[2]);
    std::printf("  dtype         %s (grid: %s, '%s', %s)\n", dtype.c_str(), valueTypeName(*grid).c_str(),
                grid->getName().c_str(), openvdb::GridBase::gridClassToString(grid->getGridClass()).c_str());
    std::printf("  values        min %g  max %g  mean %g  std %g\n", stats.min, stats.max, stats.mean, stats.stddev);
    std::printf("  active voxels %llu of %llu\n", (unsigned long long)stats.activeVoxels,
                (unsigned long long)j["total_voxels"].get<std::uint64_t>());
    std::printf("  memory        %.1f MB\n", double(grid->memUsage()) / 1e6);
    for (auto m = grid->beginMeta(); m != grid->endMeta(); ++m) {
        std::string v = m->second->str();
        if (v.size() > 200) v = v.substr(0, 200) + "...";
        std::printf("  %-13s %s\n", m->first.c_str(), v.c_str());
    }
}

} // namespace

Command addInfoCommand(CLI::App& app, CommonFlags& flags)
{
    auto args = std::make_shared<InfoArgs>();
    CLI::App* sub = app.add_subcommand("info", "Header and statistics of a volume, or the quality of a surface mesh");
    sub->add_option("FILE", args->path, "Volume file (.vdb .mrc .map .rec .tif .tiff .raw)")->required();
    addVolumeInputFlags(*sub, args->input);
    addCommonFlags(*sub, flags);
    return {sub, [args, &flags] { runInfo(*args, flags); }};
}

} // namespace myomesh::cli
