// myomesh: from 3D microscopy of heart muscle cells to measurements and meshes.
// Parses the command line, sets threads and verbosity, runs one subcommand, and turns
// errors into the contract's messages and exit codes (docs/cli.md).
#include "cli_common.h"
#include "commands.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/provenance.h"

#include <myomesh/version.h>

#include <tbb/global_control.h>

#include <cerrno>
#include <iostream>
#include <memory>

namespace myomesh::cli {

std::vector<Command> addAllCommands(CLI::App& app, CommonFlags& flags)
{
    std::vector<Command> commands = {
        addInfoCommand(app, flags),
        addConvertCommand(app, flags),
        addPhantomCommand(app, flags),
        addIsovalueCommand(app, flags),
        addSkeletonCommand(app, flags),
        addCompareNetworkCommand(app, flags),
    };
    for (auto& c : addPreprocessCommands(app, flags)) commands.push_back(c);
    for (auto& c : addSegmentCommands(app, flags)) commands.push_back(c);
    for (auto& c : addModelCommands(app, flags)) commands.push_back(c);
    for (auto& c : addMeshCommands(app, flags)) commands.push_back(c);
    commands.push_back(addTetmeshCommand(app, flags));
    return commands;
}

/// What an error that names no file is about: the running command's first positional
/// argument (its input), else the command's name.
std::string subjectOf(const Command* command)
{
    if (!command) return "myomesh";
    for (const CLI::Option* opt : command->app->get_options())
        if (opt->get_positional() && opt->count() > 0 && !opt->results().empty()) return opt->results().front();
    return command->app->get_name();
}

int runMyomesh(int argc, const char* const* argv)
{
    setProcessCommandLine(argc, argv);

    CLI::App app{"myomesh: 3D microscopy of heart muscle cells to measurements and simulation-ready meshes"};
    app.set_version_flag("--version", std::string("myomesh ") + kVersion);
    app.require_subcommand(1);
    app.fallthrough(false);

    CommonFlags flags;
    std::vector<Command> commands = addAllCommands(app, flags);
    commands.push_back(addRunCommand(app, flags));

    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int code = app.exit(e);
        return code == 0 ? 0 : 2;
    }

    setQuiet(flags.quiet);
    // A reader's guesses (no voxel size, no units, several grids) join the command's warnings.
    setWarningSink([](const Warning& w) { reportWarnings({w}); });
    std::unique_ptr<tbb::global_control> threadLimit;
    if (flags.threads > 0)
        threadLimit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, flags.threads);

    const Command* running = nullptr;
    try {
        for (const auto& command : commands) {
            if (!command.app->parsed()) continue;
            running = &command;
            rejectNonFiniteNumbers(*command.app);
            processProvenance().parameters = optionsAsJson(*command.app);
            command.run();
        }
        // --json goes to stdout: a report that could not be written is an error, not exit 0.
        std::cout.flush();
        if (!std::cout) throw Error("(stdout)", "cannot write: " + systemErrorMessage(errno));
        const Warnings& warnings = reportedWarnings();
        if (flags.strict && !warnings.empty())
            throw Error("--strict", std::to_string(warnings.size()) + " warning" + (warnings.size() == 1 ? "" : "s") +
                                        ", the first: " + warnings.front().subject + ": " + warnings.front().message);
    } catch (const Interrupted& e) {
        std::cerr << "myomesh: " << e.what() << std::endl;
        return 128 + e.signal();
    } catch (const Error& e) {
        // The library says "(input)" for a problem of the data it was given: the command's
        // input file is what the user can act on.
        const std::string subject = e.subject() == "(input)" ? subjectOf(running) : e.subject();
        std::cerr << "myomesh: error: " << subject << ": " << e.problem() << std::endl;
        return 1;
    } catch (const std::bad_alloc&) {
        std::cerr << "myomesh: error: " << subjectOf(running) << ": out of memory" << std::endl;
        return 1;
    } catch (const std::exception& e) {
        // Errors from OpenVDB or the standard library name no file: the command's input does.
        std::cerr << "myomesh: error: " << subjectOf(running) << ": " << e.what() << std::endl;
        return 1;
    }
    return 0;
}

} // namespace myomesh::cli

int main(int argc, char** argv)
{
    // SIGINT, SIGTERM and SIGHUP remove the temporary files of the outputs being written; a
    // file size limit makes writes fail with EFBIG (an error naming the file) instead of
    // killing the program with SIGXFSZ.
    myomesh::installInterruptCleanup();
    return myomesh::cli::runMyomesh(argc, argv);
}
