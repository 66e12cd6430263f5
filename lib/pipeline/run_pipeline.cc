#include "pipeline/run_pipeline.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/provenance.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>

namespace myomesh {

using nlohmann::json;

std::string fileChecksum(const std::string& path)
{
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) throw Error(path, "cannot open: " + systemErrorMessage(errno));
    std::uint64_t h = 1469598103934665603ULL;
    unsigned char buffer[1 << 16];
    std::size_t n;
    while ((n = std::fread(buffer, 1, sizeof buffer, f)) > 0)
        for (std::size_t i = 0; i < n; ++i) h = (h ^ buffer[i]) * 1099511628211ULL;
    std::fclose(f);
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016llx", (unsigned long long)h);
    return hex;
}

void writeJsonFile(const std::string& path, const json& j)
{
    AtomicOutput out(path);
    {
        std::ofstream f(out.temporaryPath());
        f << j.dump(2) << "\n";
        if (!f) throw Error(path, "cannot write");
    }
    out.commit();
}

json readJsonFile(const std::string& path)
{
    std::ifstream f(path);
    if (!f) return nullptr;
    try {
        json j;
        f >> j;
        return j;
    } catch (const json::exception&) {
        return nullptr;
    }
}

namespace {

std::string nowIso8601()
{
    const std::time_t t = std::time(nullptr);
    char text[32];
    std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
    return text;
}

} // namespace

json runPipeline(const PipelineConfig& config, const RunPipelineOptions& options, const StageRunner& runner)
{
    namespace fs = std::filesystem;
    const std::string& dir = options.runDir;
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec || !fs::is_directory(dir)) throw Error(dir, "cannot create the run folder: " + ec.message());
    checkWritableOutput(dir + "/manifest.json");
    for (const std::string& name : options.onlyStages)
        if (std::none_of(config.stages.begin(), config.stages.end(), [&](const StageSpec& s) { return s.name == name; }))
            throw Error("--stage", "no stage named '" + name + "'");
    std::size_t first = 0;
    if (!options.fromStage.empty()) {
        auto it = std::find_if(config.stages.begin(), config.stages.end(), [&](const StageSpec& s) { return s.name == options.fromStage; });
        if (it == config.stages.end()) throw Error("--from", "no stage named '" + options.fromStage + "'");
        first = std::size_t(it - config.stages.begin());
    }
    auto selected = [&](std::size_t i) {
        if (!options.onlyStages.empty())
            return std::find(options.onlyStages.begin(), options.onlyStages.end(), config.stages[i].name) != options.onlyStages.end();
        return i >= first;
    };
    // Inputs of a partial run must already be in the folder.
    for (std::size_t i = 0; i < config.stages.size(); ++i) {
        if (!selected(i)) continue;
        for (const std::string& f : stageInputFiles(config.stages[i])) {
            bool madeNow = false;
            for (std::size_t k = 0; k < i; ++k) madeNow |= selected(k) && config.stages[k].output == f;
            if (!madeNow && !fs::exists(dir + "/" + f))
                throw Error(dir + "/" + f, "missing: stage '" + config.stages[i].name + "' reads it; run the earlier stages first");
        }
    }
    if (!config.input.empty() && !fs::exists(config.input)) throw Error(config.input, "cannot open: No such file or directory");

    json manifest;
    manifest["myomesh_version"] = processProvenance().version;
    manifest["command"] = processProvenance().commandLine;
    manifest["configuration"] = pipelineConfigJson(config);
    manifest["started"] = nowIso8601();
    if (!config.input.empty()) {
        manifest["input"] = config.input;
        manifest["input_checksum_fnv1a64"] = fileChecksum(config.input);
    }
    manifest["stages"] = json::array();
    const auto start = std::chrono::steady_clock::now();
    for (std::size_t i = 0; i < config.stages.size(); ++i) {
        const StageSpec& stage = config.stages[i];
        const std::string resultPath = dir + "/" + stage.name + ".json";
        json entry{{"name", stage.name}, {"command", stage.command}};
        const std::vector<std::string> args = stageArguments(stage, config, dir);
        std::string line = "myomesh " + stage.command;
        for (const std::string& a : args) line += " " + a;
        entry["command_line"] = line;
        if (!stage.output.empty()) entry["output"] = stage.output;
        if (!selected(i)) {
            json previous = readJsonFile(resultPath);
            entry["rerun"] = false;
            if (!previous.is_null()) {
                entry["seconds"] = previous.value("seconds_wall", 0.0);
                entry["peak_memory_mib"] = previous.value("peak_memory_mib", 0.0);
                entry["result"] = previous.value("result", json());
            }
            manifest["stages"].push_back(entry);
            continue;
        }
        if (!options.quiet) note("[" + std::to_string(i + 1) + "/" + std::to_string(config.stages.size()) + "] " + stage.name + ": " + line);
        const std::string logPath = dir + "/" + stage.name + ".log";
        StageRun run = runner(stage, args, logPath);
        if (run.exitCode != 0) {
            // Keep what the earlier stages made: the manifest says which stage failed and why.
            entry["exit_code"] = run.exitCode;
            entry["error"] = (run.errorMessage.empty() ? "failed with exit status " + std::to_string(run.exitCode) : run.errorMessage);
            entry["log"] = logPath;
            entry["seconds"] = run.seconds;
            entry["peak_memory_mib"] = run.peakMemoryMiB;
            manifest["stages"].push_back(entry);
            manifest["failed_stage"] = {{"name", stage.name}, {"error", entry["error"]}, {"log", logPath}};
            break;
        }
        entry["seconds"] = run.seconds;
        entry["peak_memory_mib"] = run.peakMemoryMiB;
        entry["result"] = run.result;
        writeJsonFile(resultPath, {{"seconds_wall", run.seconds}, {"peak_memory_mib", run.peakMemoryMiB}, {"result", run.result}});
        manifest["stages"].push_back(entry);
    }
    manifest["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    manifest["finished"] = nowIso8601();
    writeJsonFile(dir + "/manifest.json", manifest);
    return manifest;
}

} // namespace myomesh
