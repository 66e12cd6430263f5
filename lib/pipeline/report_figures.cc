#include "pipeline/report_figures.h"

#include "core/error.h"
#include "io/volume_file.h"
#include "mesh/mesh_file.h"
#include "pipeline/figures.h"

#include <filesystem>
#include <map>

namespace myomesh {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

/// The run-folder output of the last stage running \p command whose output satisfies \p accept.
std::vector<std::pair<std::string, std::string>> stageOutputs(const json& manifest, const std::string& command)
{
    std::vector<std::pair<std::string, std::string>> outputs; // (stage name, file)
    for (const json& s : manifest["stages"])
        if (s["command"] == command && s.contains("output") && !s.contains("skipped")) outputs.emplace_back(s["name"], s["output"]);
    return outputs;
}

std::string surfaceNameOf(const json& manifest, const std::string& stage)
{
    for (const json& s : manifest["configuration"]["stages"])
        if (s["name"] == stage && s["options"].contains("name")) return s["options"]["name"];
    return stage;
}

} // namespace

bool reportFiguresRead(const std::string& command)
{
    return command == "preprocess" || command == "segment" || command == "surface" || command == "improve";
}

std::vector<ReportFigure> writeReportFigures(const json& manifest, const std::string& runDir)
{
    std::vector<ReportFigure> figures;
    const fs::path dir(runDir);
    // A slice of the image the segmentation saw, with the labels on top.
    std::string imagePath, labelsPath;
    for (const auto& [stage, file] : stageOutputs(manifest, "preprocess")) imagePath = (dir / file).string();
    for (const auto& [stage, file] : stageOutputs(manifest, "segment")) labelsPath = (dir / file).string();
    if (imagePath.empty() && manifest.contains("input")) imagePath = manifest["input"];
    if (!imagePath.empty() && fs::exists(imagePath)) {
        const std::string slicePath = (dir / "slice_z.png").string();
        try {
            ReadOptions read;
            read.valueType = VolumeValueType::Float;
            const auto image = openvdb::gridPtrCast<openvdb::FloatGrid>(readVolume(imagePath, read));
            openvdb::Int32Grid::Ptr labels;
            if (!labelsPath.empty() && fs::exists(labelsPath)) {
                ReadOptions l;
                l.valueType = VolumeValueType::Int32;
                labels = openvdb::gridPtrCast<openvdb::Int32Grid>(readVolume(labelsPath, l));
            }
            if (image) {
                SliceOptions o;
                writeSliceOverlayPng(slicePath, *image, labels.get(), o);
                std::string caption = "Middle z slice of " + fs::path(imagePath).filename().string();
                if (labels) {
                    caption += " with the segmentation (" + fs::path(labelsPath).filename().string() + ") overlaid:";
                    std::map<int, std::string> names;
                    for (auto it = labels->beginMeta(); it != labels->endMeta(); ++it)
                        if (it->first.rfind("class_", 0) == 0) names[std::atoi(it->first.c_str() + 6)] = it->second->str();
                    for (int label : labelsInSlice(*image, *labels, o))
                        if (label > 0)
                            caption += " " + (names.count(label) ? names[label] : "label " + std::to_string(label)) + " " +
                                       colourHex(labelColour(label)) + ";";
                }
                figures.push_back({"slice_z.png", caption});
            }
        } catch (const Error& e) {
            // A figure is a courtesy: an unreadable intermediate leaves it out, not the report.
            // A figure that cannot be written is an error, as any other write's.
            if (e.subject() == slicePath) throw;
        }
    }
    // The final surfaces: the improved meshes, else the raw isosurfaces.
    std::vector<std::pair<std::string, std::string>> meshes = stageOutputs(manifest, "improve");
    if (meshes.empty()) meshes = stageOutputs(manifest, "surface");
    std::vector<TriangleMesh> loaded;
    std::vector<std::string> names;
    for (const auto& [stage, file] : meshes) {
        const fs::path p = dir / file;
        if (!fs::exists(p) || !isMeshPath(p.string())) continue;
        try {
            loaded.push_back(readMesh(p.string()));
            names.push_back(surfaceNameOf(manifest, stage));
        } catch (const Error&) {
        }
    }
    if (!loaded.empty()) {
        std::vector<RenderedMesh> rendered;
        for (std::size_t i = 0; i < loaded.size(); ++i)
            rendered.push_back({&loaded[i], names[i], labelColour(int(i) + 1), 1.0});
        RenderOptions o;
        o.title = "Surfaces";
        writeMeshRenderingSvg((dir / "surfaces.svg").string(), rendered, o);
        std::string caption = "The surfaces:";
        for (std::size_t i = 0; i < names.size(); ++i) caption += " " + names[i] + ";";
        figures.push_back({"surfaces.svg", caption});
    }
    return figures;
}

} // namespace myomesh
