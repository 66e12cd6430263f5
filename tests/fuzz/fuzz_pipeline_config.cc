// libFuzzer target: the pipeline configuration parser (readPipelineConfig), then what `run`
// does with an accepted configuration before it starts a stage: the manifest's JSON
// (pipelineConfigJson) and every stage's arguments and input files. All of it must work or
// throw myomesh::Error naming the configuration. An accepted configuration must also keep
// its values (a skip_unless_label label is the one written) and its run-folder paths
// inside the run folder (no "@file" option or output that, normalized, starts with "..").
#include "fuzz_support.h"
#include "pipeline/pipeline_config.h"

#include <filesystem>
#include <fstream>

namespace {

void checkInsideRunFolder(const std::string& arg, const std::string& runDir, const std::string& path)
{
    if (arg.rfind(runDir + "/", 0) != 0) return; // not a run-folder file
    const std::filesystem::path rel = std::filesystem::path(arg.substr(runDir.size() + 1)).lexically_normal();
    if (!rel.empty() && *rel.begin() == "..")
        myomesh_fuzz::contractBroken(path + ": run-folder path '" + arg + "' leaves the run folder");
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    using namespace myomesh_fuzz;
    fuzzOneFile(data, size, ".json", [](const std::string& path) {
        const myomesh::PipelineConfig config = myomesh::readPipelineConfig(path);
        nlohmann::json original;
        std::ifstream(path) >> original; // as readPipelineConfig reads it (trailing text is left unread)
        (void)myomesh::pipelineConfigJson(config).dump(2);
        const std::string runDir = "/nonexistent/run";
        for (std::size_t i = 0; i < config.stages.size(); ++i) {
            const myomesh::StageSpec& stage = config.stages[i];
            for (const std::string& arg : myomesh::stageArguments(stage, config, runDir))
                checkInsideRunFolder(arg, runDir, path);
            (void)myomesh::stageInputFiles(stage);
            if (stage.skipUnlessLabel && original["stages"][i]["skip_unless_label"]["label"] != stage.skipUnlessLabel->label)
                contractBroken(path + ": skip_unless_label " + original["stages"][i]["skip_unless_label"]["label"].dump() +
                               " read as " + std::to_string(stage.skipUnlessLabel->label));
        }
    });
    return 0;
}
