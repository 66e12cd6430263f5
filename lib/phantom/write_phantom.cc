/// \file write_phantom.cc
/// Writes a phantom following the file contract of docs/cli.md. Every file is written
/// atomically, so an interrupted run never leaves a half-written file.
#include "phantom/phantom.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "core/provenance.h"
#include "io/sample_type.h"
#include "io/vdb.h"
#include "io/volume_file.h"

#include <filesystem>

namespace myomesh {

std::vector<std::string> writePhantom(const Phantom& phantom, const std::string& dir)
{
    namespace fs = std::filesystem;
    if (phantom.kind != "em" && phantom.kind != "lm")
        throw Error(dir, "unknown phantom kind '" + phantom.kind + "' (expected em or lm)");
    if (!phantom.image || !phantom.cleanImage || !phantom.labels)
        throw Error(dir, "incomplete phantom: image, clean image and labels are required");
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec || !fs::is_directory(dir)) throw Error(dir, "cannot create folder: " + ec.message());

    // MRC for the electron tomogram, TIFF for the light-microscopy stack, as the real data come.
    const std::string extension = phantom.kind == "em" ? ".mrc" : ".tif";
    const nlohmann::json files = {{"image", "image" + extension},
                                  {"image_clean", "image_clean" + extension},
                                  {"labels", "labels.vdb"},
                                  {"sdf", "sdf.vdb"},
                                  {"truth", "truth.json"}};
    auto pathOf = [&](const char* role) { return (fs::path(dir) / files[role].get<std::string>()).string(); };

    const WriteOptions options;
    std::vector<std::string> written;
    WriteOptions imageOptions = options;
    if (!phantom.imageSampleType.empty()) imageOptions.sampleType = parseSampleType(phantom.imageSampleType);
    writeVolume(*phantom.image, pathOf("image"), imageOptions);
    written.push_back(pathOf("image"));
    writeVolume(*phantom.cleanImage, pathOf("image_clean"), options);
    written.push_back(pathOf("image_clean"));
    writeVolume(*phantom.labels, pathOf("labels"), options);
    written.push_back(pathOf("labels"));
    const std::vector<openvdb::FloatGrid::Ptr> levelSets = signedDistanceLevelSets(phantom);
    std::vector<VolumeConstPtr> sdfs(levelSets.begin(), levelSets.end());
    writeVdbGrids(sdfs, pathOf("sdf"), options);
    written.push_back(pathOf("sdf"));

    nlohmann::json truth = phantom.truth;
    truth["files"] = files;
    truth["generator"] = nlohmann::json::parse(options.provenance.toJson());
    const std::string truthPath = pathOf("truth");
    writeFileAtomically(truthPath, truth.dump(2) + "\n");
    written.push_back(truthPath);
    return written;
}

} // namespace myomesh
