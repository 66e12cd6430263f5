#pragma once
// The subcommands; each file command_<name>.cc registers one.
#include "cli_common.h"

namespace myomesh::cli {

Command addInfoCommand(CLI::App& app, CommonFlags& flags);
Command addConvertCommand(CLI::App& app, CommonFlags& flags);
Command addPhantomCommand(CLI::App& app, CommonFlags& flags);
Command addIsovalueCommand(CLI::App& app, CommonFlags& flags);
/// enhance, bilateral, diffuse, preprocess
std::vector<Command> addPreprocessCommands(CLI::App& app, CommonFlags& flags);
Command addSkeletonCommand(CLI::App& app, CommonFlags& flags);
Command addCompareNetworkCommand(CLI::App& app, CommonFlags& flags);
/// seeds, segment
std::vector<Command> addSegmentCommands(CLI::App& app, CommonFlags& flags);
/// pack, density
std::vector<Command> addModelCommands(CLI::App& app, CommonFlags& flags);
/// surface, voxelize, improve, quality
std::vector<Command> addMeshCommands(CLI::App& app, CommonFlags& flags);
Command addTetmeshCommand(CLI::App& app, CommonFlags& flags);
/// run: the whole pipeline from a configuration or a preset
Command addRunCommand(CLI::App& app, CommonFlags& flags);

/// Every subcommand but run (main.cc); run also uses it to check its stages' arguments.
std::vector<Command> addAllCommands(CLI::App& app, CommonFlags& flags);

/// The whole program: parses \p argv, runs one subcommand, returns the exit status (main.cc).
/// `run` calls it in forked children so that a stage costs no new process start-up.
int runMyomesh(int argc, const char* const* argv);

/// `info` of a surface mesh: the quality fields, also under "quality".
nlohmann::json meshInfoJson(const std::string& path);

} // namespace myomesh::cli
