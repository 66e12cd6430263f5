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
/// seeds, segment
std::vector<Command> addSegmentCommands(CLI::App& app, CommonFlags& flags);

} // namespace myomesh::cli
