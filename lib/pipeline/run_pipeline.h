#pragma once
/// \file run_pipeline.h
/// Runs a pipeline's stages in order in a run folder and writes `manifest.json`: the
/// myomesh version, the configuration, the input's checksum, and per stage its command
/// line, exit status, wall time, peak memory and the stage's own JSON result. A stage's
/// result is kept in `<stage>.json` in the folder, so rerunning one stage (or the stages
/// from one on) reuses the earlier stages' files and results.
#include "pipeline/pipeline_config.h"
#include "pipeline/report_figures.h"

#include <nlohmann/json.hpp>

#include <functional>
#include <string>
#include <vector>

namespace myomesh {

/// What running one stage gave.
struct StageRun {
    int exitCode = 0;
    double seconds = 0.0;
    double peakMemoryMiB = 0.0;
    double cpuSeconds = 0.0;  ///< user plus system time of the stage and the children it waited for
    nlohmann::json result;    ///< the stage's --json output (null when it failed)
    std::string errorMessage; ///< its last error line when it failed
    int interruptedBy = 0;    ///< the signal (SIGINT, SIGTERM, SIGHUP) that `run` received and passed on to the stage, or 0
};

/// Runs `myomesh <command> <arguments...>`; \p logPath receives the stage's stderr.
using StageRunner = std::function<StageRun(const StageSpec& stage, const std::vector<std::string>& arguments,
                                           const std::string& logPath)>;

struct RunPipelineOptions {
    std::string runDir;
    std::vector<std::string> onlyStages; ///< run just these (the others' results are read from the folder)
    std::string fromStage;               ///< run this stage and the ones after it
    bool quiet = false;
    /// Without onlyStages and fromStage: a stage whose `<stage>.json` records the same command
    /// line, the same inputs (size and modification time of each run-folder file it reads, the
    /// checksum of the pipeline's input) and outputs that are still as it left them is up to
    /// date and not run again, so an interrupted or failed run resumes where it stopped.
    bool resume = true;
    /// A stage whose result has warnings ends the run as a failed stage (before any mesh is
    /// made from a doubtful segmentation).
    bool strict = false;
};

/// Runs the stages in order and returns the manifest (also written to runDir/manifest.json).
/// The warnings in the stages' results are printed as each stage ends and gathered in the
/// manifest's "warnings" ({stage, subject, message}); with RunPipelineOptions::strict the
/// first stage with warnings is the failed stage.
/// A stage that fails ends the run: the manifest then has "failed_stage" {name, error, log}
/// and the earlier stages' files stay. A skipped stage (skip_unless_label, or it reads a
/// skipped stage's output) gets "skipped": the reason, and a `<stage>.json` that says so; its
/// earlier output and log are removed. A stage run without an optional input lists it in
/// "dropped_inputs". A stage that is up to date (RunPipelineOptions::resume) gets "rerun": false
/// and "up_to_date": true. A stage's `<stage>.json` is removed before it runs, so a stage
/// that fails or is interrupted is never taken for done. When a stage comes back with
/// StageRun::interruptedBy, the run stops there: the manifest then has "interrupted"
/// {signal, stage, stage_finished} (and the stage "interrupted": the signal when it did not
/// finish). Stale temporary files of dead processes in the run folder are removed first.
/// Throws Error for problems found before any stage runs.
/// \p figures, when given, receives the report's figures (writeReportFigures): drawn on a
/// thread of this process beside the last stage run when the figures do not read its output
/// (TetGen, in the presets, leaves a core idle), else after the stages. A runner that forks
/// must then exec for that stage (a fork of a process with threads is only safe to exec).
nlohmann::json runPipeline(const PipelineConfig& config, const RunPipelineOptions& options, const StageRunner& runner,
                           std::vector<ReportFigure>* figures = nullptr);

/// Why a stage's skip_unless_label condition skips it ("labels.vdb has no voxel of label 2
/// (jsr)"), or "" when \p labelFile (the condition's file in the run folder) has such a
/// voxel. Reads the file serially, so `run` starts no threads of its own (its stages are
/// forks, which need that). Throws Error(labelFile, ...).
std::string skipUnlessLabelReason(const SkipUnlessLabel& condition, const std::string& labelFile);

/// Writes \p j (indented) to \p path atomically; throws Error(path, ...).
void writeJsonFile(const std::string& path, const nlohmann::json& j);

/// The JSON in \p path, or null when the file is missing or not JSON.
nlohmann::json readJsonFile(const std::string& path);

/// FNV-1a 64-bit checksum of a file, as 16 hex digits.
std::string fileChecksum(const std::string& path);

} // namespace myomesh
