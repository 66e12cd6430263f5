#pragma once
/// \file pipeline_config.h
/// A pipeline: the input file and a list of stages, each one `myomesh` subcommand with its
/// inputs, output and options. Stages read and write files in the run's folder, so any
/// stage can be rerun from the files the earlier ones left there.
///
/// The configuration is JSON (docs/pipeline.md):
///   { "input": "image.mrc", "input_voxel_size_nm": [56, 56, 200] (optional),
///     "stages": [ { "name": "segment", "command": "segment",
///                   "inputs": ["preprocessed.vdb"], "output": "labels.vdb",
///                   "options": { "preset": "em-dyad" } }, ... ] }
/// `inputs` are positional arguments ("$input" is the pipeline's input file; other relative
/// paths are files in the run folder); `options` become `--key value` (true: a bare flag,
/// false: left out, a list: one comma-separated value); option values that name files made
/// by an earlier stage are written as "@file".
///
/// A stage may be skipped: one with "skip_unless_label" when its label file has no voxel of
/// that label (the em-dyad recipe on data that cannot resolve a jSR), and then every stage
/// that reads a skipped stage's output. An input written "?file" is optional: the stage
/// runs without it when the stage that makes it was skipped.
#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

namespace myomesh {

/// "skip_unless_label": {"file": "labels.vdb", "label": 2, "name": "jsr"}: skip the stage
/// (and the ones that read its output) when \p file has no voxel of \p label.
struct SkipUnlessLabel {
    std::string file; ///< a label grid in the run folder, made by an earlier stage
    int label = 0;
    std::string name; ///< what the label is, for the messages (may be empty)
};

struct StageSpec {
    std::string name;                ///< unique within the pipeline
    std::string command;             ///< the myomesh subcommand
    std::vector<std::string> inputs; ///< positional inputs as written in the configuration ("?file": optional)
    std::string output;              ///< -o (a file in the run folder), may be empty
    nlohmann::json options = nlohmann::json::object();
    std::optional<SkipUnlessLabel> skipUnlessLabel;
};

struct PipelineConfig {
    std::string input;               ///< the pipeline's input file (absolute or as given)
    std::string preset;              ///< the preset it came from, if any
    /// Voxel size of the input in nm (x, y, z), for inputs that do not store it; passed as
    /// --voxel-size to the stages that read "$input". Empty: from the file.
    std::vector<double> inputVoxelSizeNm;
    std::vector<StageSpec> stages;
};

/// The subcommands a stage may run.
const std::vector<std::string>& pipelineCommands();

/// Parses and checks a configuration; errors name the key ("stages[2].options.iterations").
/// \p subject names the configuration file in errors.
PipelineConfig parsePipelineConfig(const nlohmann::json& config, const std::string& subject);

/// Reads a JSON configuration file.
PipelineConfig readPipelineConfig(const std::string& path);

/// The paper's two recipes: "em-dyad" (sections 3.1, 4.1-4.2) and "lm-network" (3.2, 4.3).
PipelineConfig presetPipeline(const std::string& preset, const std::string& input);

/// Applies `STAGE.OPTION=VALUE` assignments (run --set): VALUE is JSON where it parses as a
/// number, true/false or null (null removes the option, false drops a flag), a string
/// otherwise ("@file" for a run-folder file). Errors (subject "--set") name the assignment:
/// no '.' or '=', an unknown stage (with the stage names).
void setStageOptions(PipelineConfig& config, const std::vector<std::string>& assignments);

/// The configuration as JSON (for the manifest and for rerunning).
nlohmann::json pipelineConfigJson(const PipelineConfig& config);

/// The command-line arguments of a stage (after the subcommand), with "$input" and run-folder
/// files resolved against \p runDir.
std::vector<std::string> stageArguments(const StageSpec& stage, const PipelineConfig& config, const std::string& runDir);

/// The run-folder files a stage reads: its inputs (optional ones without the '?'), its
/// "@file" option values and its skip_unless_label file.
std::vector<std::string> stageInputFiles(const StageSpec& stage);

/// Whether a stage option names a file the stage writes (graph, branches, swc, arrival,
/// write-poly) or the prefix of files it writes (histograms, histogram). Their values must be
/// "@file" inside the run folder; parsePipelineConfig and setStageOptions reject others.
bool isOutputOption(const std::string& key);

/// The run-folder files a stage writes: its output and its output options' files (not the
/// prefixes' files).
std::vector<std::string> stageOutputFiles(const StageSpec& stage);

/// Whether a positional input is optional ("?file").
bool isOptionalInput(const std::string& input);

/// A positional input's file, without the '?' of an optional one.
std::string inputFile(const std::string& input);

} // namespace myomesh
