// myomesh run: the whole method as one command, from a configuration file or one of the
// paper's two recipes (docs/pipeline.md). Each stage runs in a child process, so a crash in
// one stage is a clear error and its time and peak memory are its own. The child is a fork
// that runs the stage's subcommand directly (the libraries are loaded already, which saves
// about 0.1 s a stage); once this process has started threads of its own (TBB workers would
// not survive a fork) it execs a fresh myomesh instead. That is the case for the last stage,
// beside which a thread draws the report's figures.
//
// Interruptions: the stage dies with `run` (PR_SET_PDEATHSIG, so even a SIGKILL of `run`
// leaves no orphan writing into the folder); SIGINT, SIGTERM and SIGHUP that `run` receives
// while a stage runs are passed on to the stage, whose handler removes its temporary files,
// then `run` records the interrupted stage in the manifest and exits with 128 + the signal.
// The same command afterwards resumes from the first stage that is not up to date.
#include "commands.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "core/progress.h"
#include "pipeline/pipeline_config.h"
#include "pipeline/run_pipeline.h"
#include "pipeline/write_report.h"

#include <chrono>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <signal.h>
#include <sstream>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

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

std::string lastErrorLine(const std::string& logPath)
{
    std::ifstream f(logPath);
    std::string line, last;
    while (std::getline(f, line))
        if (line.rfind("myomesh: error: ", 0) == 0) last = line.substr(16);
    return last;
}

/// The number of threads of this process (0 if unknown).
std::size_t threadCount()
{
    std::error_code error;
    std::size_t threads = 0;
    for (auto it = std::filesystem::directory_iterator("/proc/self/task", error);
         !error && it != std::filesystem::directory_iterator(); it.increment(error))
        ++threads;
    return error ? 0 : threads;
}

/// Threads that libraries start when they are loaded (log4cplus, through OpenVDB, starts a
/// few idle ones); a forked child never uses them.
std::size_t loadTimeThreads = 0;

StageRun runChild(const std::vector<std::string>& argv, const std::string& logPath, const std::string& stdoutPath)
{
    StageRun run;
    const std::size_t threads = threadCount();
    const bool inProcess = threads != 0 && threads == loadTimeThreads;
    std::cout.flush();
    std::cerr.flush();
    std::fflush(nullptr);
    const auto start = std::chrono::steady_clock::now();
    const pid_t parent = getpid();
    const pid_t pid = fork();
    if (pid < 0) throw Error("run", std::string("cannot start a stage: ") + std::strerror(errno));
    if (pid == 0) {
        // Dies with `run` (the setting survives the exec); `run` may be gone already.
        prctl(PR_SET_PDEATHSIG, SIGTERM);
        if (getppid() != parent) _exit(128 + SIGTERM);
        const int log = open(logPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const int out = open(stdoutPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (log < 0 || out < 0) _exit(127);
        dup2(out, 1);
        dup2(log, 2);
        std::vector<char*> cargv;
        for (const std::string& a : argv) cargv.push_back(const_cast<char*>(a.c_str()));
        cargv.push_back(nullptr);
        if (inProcess) {
            const int code = runMyomesh(int(argv.size()), cargv.data());
            std::cout.flush();
            std::cerr.flush();
            std::fflush(nullptr);
            _exit(code); // not exit(): the parent's atexit handlers and static objects are not ours
        }
        execv("/proc/self/exe", cargv.data());
        _exit(127);
    }
    forwardSignalsTo(pid);
    int status = 0;
    struct rusage usage {};
    // Wait for the stage's end without reaping it, so that the pid the handler signals is
    // still the stage's; then stop forwarding and reap it.
    siginfo_t info {};
    while (waitid(P_PID, id_t(pid), &info, WEXITED | WNOWAIT) < 0 && errno == EINTR) {
    }
    forwardSignalsTo(0);
    pid_t waited;
    while ((waited = wait4(pid, &status, 0, &usage)) < 0 && errno == EINTR) {
    }
    const int waitError = errno;
    run.interruptedBy = interruptingSignal();
    if (waited < 0) throw Error("run", std::string("lost a stage: ") + std::strerror(waitError));
    run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    run.peakMemoryMiB = double(usage.ru_maxrss) / 1024.0;
    const auto secondsOf = [](const timeval& t) { return double(t.tv_sec) + 1e-6 * double(t.tv_usec); };
    run.cpuSeconds = secondsOf(usage.ru_utime) + secondsOf(usage.ru_stime);
    if (WIFSIGNALED(status)) {
        run.exitCode = 128 + WTERMSIG(status);
        run.errorMessage = std::string("crashed (") + strsignal(WTERMSIG(status)) + ")";
    } else {
        run.exitCode = WEXITSTATUS(status);
        if (run.exitCode != 0) run.errorMessage = lastErrorLine(logPath);
    }
    std::ifstream f(stdoutPath);
    std::stringstream text;
    text << f.rdbuf();
    try {
        if (run.exitCode == 0) run.result = nlohmann::json::parse(text.str());
    } catch (const nlohmann::json::exception&) {
        run.result = nullptr;
    }
    std::filesystem::remove(stdoutPath);
    return run;
}

void runRun(const RunArgs& a, const CommonFlags& flags)
{
    namespace fs = std::filesystem;
    loadTimeThreads = threadCount();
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
        return runChild(argv, logPath, logPath + ".stdout");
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
