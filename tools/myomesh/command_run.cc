// myomesh run: the whole method as one command, from a configuration file or one of the
// paper's two recipes (docs/pipeline.md). Each stage runs in a child process
// (lib/pipeline/stage_process.h): a fork that runs the stage's subcommand through
// runMyomesh, or, once this process has started threads of its own, a fresh myomesh. That is
// the case for the last stage, beside which a thread draws the report's figures.
//
// Interruptions: SIGINT, SIGTERM and SIGHUP that `run` receives while a stage runs are passed
// on to the stage, whose handler removes its temporary files, then `run` records the
// interrupted stage in the manifest and exits with 128 + the signal. The same command
// afterwards resumes from the first stage that is not up to date.
#include "commands.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "core/progress.h"
#include "pipeline/pipeline_config.h"
#include "pipeline/run_pipeline.h"
#include "pipeline/stage_process.h"
#include "pipeline/write_report.h"

#include <filesystem>
#include <iostream>
#include <memory>

namespace myomesh::cli {

namespace {

struct RunArgs {
    std::string source, output, preset;
    std::vector<std::string> stages;
    std::string from;
    std::vector<double> voxelSize;
    std::vector<std::string> set;
};

/// Parses a stage's arguments with the real subcommand parsers, so a bad option, a wrong
/// type or a missing value fails before any stage runs.
void checkStageArguments(const StageSpec& stage, const std::vector<std::string>& args)
{
    CLI::App app;
    CommonFlags flags;
    const std::vector<Command> commands = addAllCommands(app, flags);
    std::vector<std::string> argv = {"myomesh", stage.command};
    argv.insert(argv.end(), args.begin(), args.end());
    std::vector<const char*> cargv;
    for (const std::string& a : argv) cargv.push_back(a.c_str());
    try {
        app.parse(int(cargv.size()), cargv.data());
    } catch (const CLI::ParseError& e) {
        throw Error("stage " + stage.name + " (" + stage.command + ")", e.what());
    }
}

void runRun(const RunArgs& a, const CommonFlags& flags)
{
    namespace fs = std::filesystem;
    // Threads that libraries start when they are loaded; a forked child never uses them.
    const std::size_t loadTimeThreads = processThreadCount();
    PipelineConfig config;
    if (!a.preset.empty()) {
        config = presetPipeline(a.preset, fs::absolute(a.source).lexically_normal().string());
    } else {
        config = readPipelineConfig(a.source);
        // A relative input is relative to the configuration file.
        if (!config.input.empty() && fs::path(config.input).is_relative())
            config.input = (fs::absolute(a.source).parent_path() / config.input).lexically_normal().string();
    }
    if (!a.voxelSize.empty()) {
        const openvdb::Vec3d v = voxelSizeFromList(a.voxelSize, "--voxel-size");
        config.inputVoxelSizeNm = {v.x(), v.y(), v.z()};
    }
    setStageOptions(config, a.set);
    const std::string dir = fs::absolute(a.output).lexically_normal().string();
    for (const StageSpec& stage : config.stages) checkStageArguments(stage, stageArguments(stage, config, dir));

    RunPipelineOptions options;
    options.runDir = dir;
    options.onlyStages = a.stages;
    options.fromStage = a.from;
    options.quiet = isQuiet();
    options.strict = flags.strict;
    const auto runner = [&](const StageSpec& stage, const std::vector<std::string>& args, const std::string& logPath) {
        std::vector<std::string> argv = {"myomesh", stage.command};
        argv.insert(argv.end(), args.begin(), args.end());
        argv.push_back("--json");
        if (flags.threads > 0) {
            argv.push_back("--threads");
            argv.push_back(std::to_string(flags.threads));
        }
        StageProcessOptions process;
        process.argv = argv;
        process.logPath = logPath;
        process.stdoutPath = logPath + ".stdout";
        process.childMain = runMyomesh;
        process.forkableThreads = loadTimeThreads;
        return runStageProcess(process);
    };
    std::vector<ReportFigure> figures;
    nlohmann::json manifest = runPipeline(config, options, runner, &figures);
    if (manifest.contains("interrupted")) {
        // The manifest says where the run stopped; the same command resumes there.
        if (!isQuiet())
            std::cerr << "myomesh: run: interrupted in stage " << manifest["interrupted"]["stage"].get<std::string>()
                      << "; the same command resumes from there\n";
        throw Interrupted(manifest["interrupted"]["signal_number"].get<int>());
    }
    // Printed by runPipeline as the stages ended; kept for --json and --strict.
    Warnings stageWarnings;
    for (const auto& w : manifest.value("warnings", nlohmann::json::array()))
        stageWarnings.push_back({"stage " + w["stage"].get<std::string>() + ": " + w["subject"].get<std::string>(),
                                 w["message"].get<std::string>()});
    recordWarnings(stageWarnings);
    manifest["key_numbers"] = pipelineKeyNumbers(manifest, dir);
    try {
        writeJsonFile(dir + "/manifest.json", manifest);
    } catch (const Error&) {
        // runPipeline's manifest (naming the failed stage) stays; that stage's error is reported.
        if (!manifest.contains("failed_stage")) throw;
    }
    std::string report;
    try {
        report = writePipelineReport(manifest, dir, &figures);
    } catch (const Error& e) {
        // After a failed stage that stage's error is the one to report.
        if (!manifest.contains("failed_stage")) throw;
        report = "not written: " + std::string(e.what());
    }
    if (manifest.contains("failed_stage")) {
        const nlohmann::json& f = manifest["failed_stage"];
        throw Error("stage " + f["name"].get<std::string>(),
                    f["error"].get<std::string>() + " (log: " + f["log"].get<std::string>() + "; the report of the stages before it: " + report + ")");
    }
    if (flags.json) {
        nlohmann::json j = manifest["key_numbers"];
        j["report"] = report;
        j["manifest"] = dir + "/manifest.json";
        j["seconds"] = manifest["seconds"];
        printJson(j);
    } else if (!isQuiet()) {
        std::cerr << "report: " << report << "\n";
    }
    if (!flags.json) std::cout << report << "\n";
}

} // namespace

Command addRunCommand(CLI::App& app, CommonFlags& flags)
{
    auto a = std::make_shared<RunArgs>();
    CLI::App* sub = app.add_subcommand("run", "The whole pipeline: a configuration file, or --preset em-dyad|lm-network INPUT");
    sub->add_option("CONFIG_OR_INPUT", a->source, "Configuration (.json), or with --preset the input volume")->required();
    sub->add_option("-o,--output", a->output, "Run folder: every intermediate, the meshes, manifest.json, report.md")->required();
    sub->add_option("--preset", a->preset, "em-dyad (sections 3.1, 4.1-4.2) or lm-network (3.2, 4.3)")
        ->check(CLI::IsMember({"em-dyad", "lm-network"}));
    sub->add_option("--stage", a->stages, "Rerun only these stages from the files in the run folder")->delimiter(',');
    sub->add_option("--from", a->from, "Rerun from this stage on (without --stage or --from, stages that are up to date are not rerun)");
    sub->add_option("--set", a->set, "Change a stage's option: STAGE.OPTION=VALUE (repeatable; VALUE null removes it)");
    sub->add_option("--voxel-size", a->voxelSize, "Voxel size of the input in nm, X,Y,Z or one value (for files that do not store it)")
        ->delimiter(',')->expected(1, 3);
    addCommonFlags(*sub, flags);
    return {sub, [a, &flags] { runRun(*a, flags); }};
}

} // namespace myomesh::cli
