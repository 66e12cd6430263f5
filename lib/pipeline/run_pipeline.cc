#include "pipeline/run_pipeline.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/provenance.h"
#include "core/warnings.h"
#include "io/volume_file.h"

#include <tbb/task_arena.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <future>
#include <map>
#include <optional>
#include <set>
#include <sys/stat.h>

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

void writeJsonFile(const std::string& path, const json& j) { writeFileAtomically(path, j.dump(2) + "\n"); }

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

std::string skipUnlessLabelReason(const SkipUnlessLabel& condition, const std::string& labelFile)
{
    // OpenVDB frees a tree with a parallel loop. In an arena of one thread TBB starts no
    // workers in `run`, whose stages would otherwise have to exec a fresh myomesh, not fork.
    tbb::task_arena serial(1);
    bool found = false;
    serial.execute([&] {
        const VolumePtr labels = readVolume(labelFile); // a label grid stays as it is
        visitVolume(*labels, [&](const auto& grid) {
            for (auto it = grid.cbeginValueOn(); it && !found; ++it) found = double(*it) == double(condition.label);
        });
    });
    if (found) return "";
    return condition.file + " has no voxel of label " + std::to_string(condition.label) +
           (condition.name.empty() ? "" : " (" + condition.name + ")");
}

namespace {

std::string nowIso8601()
{
    const std::time_t t = std::time(nullptr);
    char text[32];
    std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
    return text;
}

std::string signalName(int sig)
{
    switch (sig) {
    case SIGINT: return "SIGINT";
    case SIGTERM: return "SIGTERM";
    case SIGHUP: return "SIGHUP";
    default: return "signal " + std::to_string(sig);
    }
}

/// What identifies a file's version cheaply: its size and modification time (null: missing).
json fileStamp(const std::string& path)
{
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) return nullptr;
    return {{"size", (long long)st.st_size}, {"mtime_ns", (long long)st.st_mtim.tv_sec * 1000000000LL + (long long)st.st_mtim.tv_nsec}};
}

/// What a stage's result depends on: the myomesh version, its command line (run-folder paths
/// written $RUN, so a moved folder resumes too), the stamps of the files it reads, and the
/// checksum of the pipeline's input when it reads that.
json stageFingerprint(const StageSpec& asRun, const PipelineConfig& config, const std::string& inputChecksum, const std::string& dir)
{
    std::string line = asRun.command;
    for (const std::string& a : stageArguments(asRun, config, "$RUN")) line += " " + a;
    json inputs = json::object();
    for (const std::string& f : stageInputFiles(asRun)) inputs[f] = fileStamp(dir + "/" + f);
    bool readsInput = false;
    for (const std::string& in : asRun.inputs) {
        if (in == "$input") readsInput = true;
        else if (!in.empty() && in[0] == '/') inputs[in] = fileStamp(in);
    }
    for (const auto& [key, value] : asRun.options.items()) {
        if (!value.is_string()) continue;
        const std::string v = value.get<std::string>();
        if (v == "$input") readsInput = true;
        else if (!v.empty() && v[0] == '/') inputs[v] = fileStamp(v);
    }
    json fingerprint{{"myomesh_version", processProvenance().version}, {"command_line", line}, {"inputs", inputs}};
    if (readsInput) fingerprint["input_checksum_fnv1a64"] = inputChecksum;
    return fingerprint;
}

/// The stamps of the files a stage wrote.
json stageOutputStamps(const StageSpec& asRun, const std::string& dir)
{
    json outputs = json::object();
    for (const std::string& f : stageOutputFiles(asRun)) outputs[f] = fileStamp(dir + "/" + f);
    return outputs;
}

/// Whether \p previous (a stage's `<stage>.json`) is a finished run of the stage with this
/// fingerprint whose outputs are still as it wrote them.
bool isUpToDate(const json& previous, const json& fingerprint, const StageSpec& asRun, const std::string& dir)
{
    if (!previous.is_object() || previous.contains("skipped") || !previous.contains("fingerprint") ||
        previous["fingerprint"] != fingerprint || !previous.contains("outputs") || !previous["outputs"].is_object())
        return false;
    const json& outputs = previous["outputs"];
    for (const std::string& f : stageOutputFiles(asRun))
        if (!outputs.contains(f)) return false;
    if (!asRun.output.empty() && outputs[asRun.output].is_null()) return false;
    for (const auto& [f, stamp] : outputs.items())
        if (fileStamp(dir + "/" + f) != stamp) return false;
    return true;
}

/// Why a stage's output is missing from this run: the reason, and the stage that was skipped.
struct SkippedOutput {
    std::string reason, stage;
};

/// What one stage does in this run.
struct StagePlan {
    std::string skipped;              ///< why the stage is skipped; empty when it runs
    bool undecided = false;           ///< (before the run) it reads a file whose stage may yet be skipped
    StageSpec asRun;                  ///< the stage without the optional inputs that skipped stages did not make
    std::vector<std::string> dropped; ///< those inputs
};

/// Decides one stage from what the stages before it did: skipped when it reads the output of
/// a skipped stage (other than an optional input, which is left out), when every input was
/// left out, or when its skip_unless_label condition says so; undecided when it reads a file
/// of an undecided stage. \p condition gives the condition's reason, "" (runs), or nullopt
/// (undecided: its file is rewritten before the stage).
StagePlan planStage(const StageSpec& stage, const std::map<std::string, SkippedOutput>& skippedOutputs,
                    const std::set<std::string>& undecidedOutputs,
                    const std::function<std::optional<std::string>(const SkipUnlessLabel&)>& condition)
{
    StagePlan plan;
    plan.asRun = stage;
    plan.asRun.inputs.clear();
    StageSpec required = stage;
    required.inputs.clear();
    for (const std::string& in : stage.inputs) {
        if (!isOptionalInput(in)) required.inputs.push_back(in);
        if (isOptionalInput(in) && skippedOutputs.count(inputFile(in))) plan.dropped.push_back(inputFile(in));
        else plan.asRun.inputs.push_back(in);
    }
    const std::vector<std::string> requiredFiles = stageInputFiles(required);
    for (const std::string& f : requiredFiles) {
        const auto skipped = skippedOutputs.find(f);
        if (skipped != skippedOutputs.end()) {
            plan.skipped = skipped->second.reason;
            return plan;
        }
    }
    if (plan.asRun.inputs.empty()) {
        plan.skipped = skippedOutputs.at(plan.dropped.front()).reason;
        return plan;
    }
    for (const std::string& f : requiredFiles)
        if (undecidedOutputs.count(f)) {
            plan.undecided = true;
            return plan;
        }
    if (stage.skipUnlessLabel) {
        const std::optional<std::string> reason = condition(*stage.skipUnlessLabel);
        if (!reason) plan.undecided = true;
        else plan.skipped = *reason;
    }
    return plan;
}

} // namespace

namespace {

/// The warnings of every stage's result (run now or earlier): [{stage, subject, message}].
json stageWarningsJson(const json& manifest)
{
    json all = json::array();
    for (const json& stage : manifest["stages"]) {
        if (!stage.contains("result") || !stage["result"].is_object()) continue;
        for (const Warning& w : warningsFromJson(stage["result"].value("warnings", json::array())))
            all.push_back({{"stage", stage["name"]}, {"subject", w.subject}, {"message", w.message}});
    }
    return all;
}

} // namespace

json runPipeline(const PipelineConfig& config, const RunPipelineOptions& options, const StageRunner& runner,
                 std::vector<ReportFigure>* figures)
{
    namespace fs = std::filesystem;
    const std::string& dir = options.runDir;
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec || !fs::is_directory(dir)) throw Error(dir, "cannot create the run folder: " + ec.message());
    checkWritableOutput(dir + "/manifest.json");
    // What a killed run (SIGKILL, a power cut) left half-written.
    removeStaleTemporaries(dir);
    const bool resume = options.resume && options.onlyStages.empty() && options.fromStage.empty();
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
    // skip_unless_label answers by file and label; forgotten when a stage rewrites the file.
    std::map<std::string, std::map<int, std::string>> labelReasons;
    auto labelReason = [&](const SkipUnlessLabel& c) {
        std::map<int, std::string>& byLabel = labelReasons[c.file];
        auto it = byLabel.find(c.label);
        if (it == byLabel.end()) it = byLabel.emplace(c.label, skipUnlessLabelReason(c, dir + "/" + c.file)).first;
        return it->second;
    };
    // Inputs of a partial run must already be in the folder, unless their stage is skipped.
    // Which stages are skipped is known from the folder's files, except for conditions on a
    // file that a selected stage rewrites first: those are decided when the run gets there.
    {
        std::map<std::string, SkippedOutput> skipped;
        std::set<std::string> undecided, madeNow;
        for (std::size_t i = 0; i < config.stages.size(); ++i) {
            const StageSpec& stage = config.stages[i];
            const StagePlan plan = planStage(stage, skipped, undecided, [&](const SkipUnlessLabel& c) -> std::optional<std::string> {
                if (madeNow.count(c.file)) return std::nullopt;
                if (!fs::exists(dir + "/" + c.file)) return std::string(); // a missing input, reported below where it matters
                return labelReason(c);
            });
            if (selected(i) && plan.skipped.empty() && !plan.undecided)
                for (const std::string& f : stageInputFiles(plan.asRun))
                    if (!madeNow.count(f) && !undecided.count(f) && !fs::exists(dir + "/" + f))
                        throw Error(dir + "/" + f, "missing: stage '" + stage.name + "' reads it; run the earlier stages first");
            if (!stage.output.empty()) {
                if (plan.undecided) undecided.insert(stage.output);
                else if (!plan.skipped.empty()) skipped[stage.output] = {plan.skipped, stage.name};
                else if (selected(i)) madeNow.insert(stage.output);
            }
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
    const std::string inputChecksum = manifest.value("input_checksum_fnv1a64", std::string());
    manifest["stages"] = json::array();
    bool interrupted = false;
    std::future<std::vector<ReportFigure>> figuresDrawn;
    const auto start = std::chrono::steady_clock::now();
    const std::string count = std::to_string(config.stages.size());
    std::map<std::string, SkippedOutput> skipped;
    std::set<std::string> announced; // the skip reasons stderr has given
    for (std::size_t i = 0; i < config.stages.size(); ++i) {
        const StageSpec& stage = config.stages[i];
        const std::string resultPath = dir + "/" + stage.name + ".json";
        const std::string logPath = dir + "/" + stage.name + ".log";
        json entry{{"name", stage.name}, {"command", stage.command}};
        if (!stage.output.empty()) entry["output"] = stage.output;
        StagePlan plan;
        try {
            plan = planStage(stage, skipped, {}, [&](const SkipUnlessLabel& c) {
                // Missing only for a stage that is not rerun and was never run: it is not skipped.
                return fs::exists(dir + "/" + c.file) ? labelReason(c) : std::string();
            });
        } catch (const Error& e) {
            // An unreadable label file ends the run as a failed stage would.
            std::ofstream(logPath) << "myomesh: error: " << e.what() << "\n";
            entry["exit_code"] = 1;
            entry["error"] = e.what();
            entry["log"] = logPath;
            manifest["stages"].push_back(entry);
            manifest["failed_stage"] = {{"name", stage.name}, {"error", entry["error"]}, {"log", logPath}};
            break;
        }
        const std::vector<std::string> args = stageArguments(plan.asRun, config, dir);
        std::string line = "myomesh " + stage.command;
        for (const std::string& a : args) line += " " + a;
        entry["command_line"] = line;
        if (!plan.skipped.empty()) {
            entry["skipped"] = plan.skipped;
            if (!selected(i)) entry["rerun"] = false;
            manifest["stages"].push_back(entry);
            if (!stage.output.empty()) skipped[stage.output] = {plan.skipped, stage.name};
            if (!selected(i)) continue;
            // An output (or log) left by an earlier run on other data would be read as this run's.
            std::error_code ignored;
            if (!stage.output.empty()) fs::remove(dir + "/" + stage.output, ignored);
            fs::remove(logPath, ignored);
            labelReasons.erase(stage.output);
            writeJsonFile(resultPath, {{"skipped", plan.skipped}});
            if (!options.quiet && announced.insert(plan.skipped).second) {
                // One line for this stage and the later selected ones skipped for the same reason.
                std::string names = stage.name;
                std::map<std::string, SkippedOutput> later = skipped;
                for (std::size_t k = i + 1; k < config.stages.size(); ++k) {
                    const StagePlan p = planStage(config.stages[k], later, {}, [](const SkipUnlessLabel&) { return std::string(); });
                    if (p.skipped.empty()) continue;
                    if (!config.stages[k].output.empty()) later[config.stages[k].output] = {p.skipped, config.stages[k].name};
                    if (selected(k) && p.skipped == plan.skipped) names += ", " + config.stages[k].name;
                }
                note("[" + std::to_string(i + 1) + "/" + count + "] skipped " + names + ": " + plan.skipped);
            }
            continue;
        }
        if (!plan.dropped.empty()) entry["dropped_inputs"] = plan.dropped;
        if (!selected(i)) {
            json previous = readJsonFile(resultPath);
            entry["rerun"] = false;
            if (!previous.is_null()) {
                entry["seconds"] = previous.value("seconds_wall", 0.0);
                entry["peak_memory_mib"] = previous.value("peak_memory_mib", 0.0);
                if (previous.contains("cpu_seconds")) entry["cpu_seconds"] = previous["cpu_seconds"];
                entry["result"] = previous.value("result", json());
            }
            manifest["stages"].push_back(entry);
            continue;
        }
        const json fingerprint = stageFingerprint(plan.asRun, config, inputChecksum, dir);
        if (resume) {
            const json previous = readJsonFile(resultPath);
            if (isUpToDate(previous, fingerprint, plan.asRun, dir)) {
                entry["rerun"] = false;
                entry["up_to_date"] = true;
                entry["seconds"] = previous.value("seconds_wall", 0.0);
                entry["peak_memory_mib"] = previous.value("peak_memory_mib", 0.0);
                if (previous.contains("cpu_seconds")) entry["cpu_seconds"] = previous["cpu_seconds"];
                entry["result"] = previous.value("result", json());
                manifest["stages"].push_back(entry);
                if (!options.quiet) note("[" + std::to_string(i + 1) + "/" + count + "] " + stage.name + ": up to date");
                continue;
            }
        }
        if (!options.quiet) {
            std::string without;
            for (const std::string& f : plan.dropped) without += (without.empty() ? "" : ", ") + f + " (" + skipped.at(f).stage + " was skipped)";
            note("[" + std::to_string(i + 1) + "/" + count + "] " + stage.name + ": " + line + (without.empty() ? "" : "; without " + without));
        }
        bool lastRun = true;
        for (std::size_t k = i + 1; k < config.stages.size(); ++k) lastRun = lastRun && !selected(k);
        if (figures && lastRun && !figuresDrawn.valid() && !reportFiguresRead(stage.command))
            figuresDrawn = std::async(std::launch::async, [manifest, &dir] { return writeReportFigures(manifest, dir); });
        // Until it finishes, the stage has no result: a failed or interrupted stage is redone.
        {
            std::error_code ignored;
            fs::remove(resultPath, ignored);
        }
        StageRun run = runner(plan.asRun, args, logPath);
        if (run.interruptedBy != 0 && run.exitCode != 0) {
            // Its outputs are as they were (each is committed whole or not at all): a rerun redoes it.
            entry["interrupted"] = signalName(run.interruptedBy);
            entry["log"] = logPath;
            entry["seconds"] = run.seconds;
            manifest["stages"].push_back(entry);
            manifest["interrupted"] = {{"signal", signalName(run.interruptedBy)}, {"signal_number", run.interruptedBy},
                                       {"stage", stage.name}, {"stage_finished", false}};
            interrupted = true;
            break;
        }
        if (run.exitCode != 0) {
            // Keep what the earlier stages made: the manifest says which stage failed and why.
            entry["exit_code"] = run.exitCode;
            entry["error"] = (run.errorMessage.empty() ? "failed with exit status " + std::to_string(run.exitCode) : run.errorMessage);
            entry["log"] = logPath;
            entry["seconds"] = run.seconds;
            entry["peak_memory_mib"] = run.peakMemoryMiB;
            entry["cpu_seconds"] = run.cpuSeconds;
            manifest["stages"].push_back(entry);
            manifest["failed_stage"] = {{"name", stage.name}, {"error", entry["error"]}, {"log", logPath}};
            break;
        }
        entry["seconds"] = run.seconds;
        entry["peak_memory_mib"] = run.peakMemoryMiB;
        entry["cpu_seconds"] = run.cpuSeconds;
        entry["result"] = run.result;
        labelReasons.erase(stage.output);
        const Warnings stageWarnings = warningsFromJson(run.result.value("warnings", json::array()));
        for (const Warning& w : stageWarnings) printWarning({"stage " + stage.name + ": " + w.subject, w.message});
        writeJsonFile(resultPath, {{"seconds_wall", run.seconds}, {"cpu_seconds", run.cpuSeconds},
                                   {"peak_memory_mib", run.peakMemoryMiB}, {"result", run.result},
                                   {"fingerprint", fingerprint}, {"outputs", stageOutputStamps(plan.asRun, dir)}});
        manifest["stages"].push_back(entry);
        if (options.strict && !stageWarnings.empty()) {
            const std::string error = "--strict: " + std::to_string(stageWarnings.size()) + " warning" +
                                      (stageWarnings.size() == 1 ? "" : "s") + ", the first: " +
                                      stageWarnings.front().subject + ": " + stageWarnings.front().message;
            manifest["failed_stage"] = {{"name", stage.name}, {"error", error}, {"log", logPath}};
            break;
        }
        if (run.interruptedBy != 0) {
            manifest["interrupted"] = {{"signal", signalName(run.interruptedBy)}, {"signal_number", run.interruptedBy},
                                       {"stage", stage.name}, {"stage_finished", true}};
            interrupted = true;
            break;
        }
    }
    manifest["warnings"] = stageWarningsJson(manifest);
    manifest["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    manifest["finished"] = nowIso8601();
    writeJsonFile(dir + "/manifest.json", manifest);
    if (interrupted) return manifest; // no figures: the run stops as soon as it can
    if (figures) {
        try {
            *figures = figuresDrawn.valid() ? figuresDrawn.get() : writeReportFigures(manifest, dir);
        } catch (const Error&) {
            // After a failed stage that stage's error is the one to report, not a figure's.
            if (!manifest.contains("failed_stage")) throw;
        }
    }
    return manifest;
}

} // namespace myomesh
