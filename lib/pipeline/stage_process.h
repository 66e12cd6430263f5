#pragma once
/// \file stage_process.h
/// Runs one pipeline stage in a child process, so a crash in the stage is a clear error and
/// its wall time, CPU time and peak memory are its own. The child is either a fork that calls
/// the stage's entry point directly (the libraries are loaded already, which saves about 0.1 s
/// a stage) or, once this process has started threads of its own (TBB workers would not
/// survive a fork), a fresh executable.
///
/// Interruptions: the child dies with its parent (PR_SET_PDEATHSIG, so even a SIGKILL of the
/// parent leaves no orphan writing into the run folder); SIGINT, SIGTERM and SIGHUP that the
/// parent receives while the child runs are passed on to it (core's forwardSignalsTo, with
/// installInterruptCleanup's handler) and reported in StageRun::interruptedBy.
#include "pipeline/run_pipeline.h"

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace myomesh {

struct StageProcessOptions {
    /// The child's command line, argv[0] included (`myomesh segment in.vdb -o out.vdb --json`).
    std::vector<std::string> argv;
    /// What the child execs when it does not run childMain: this program by default.
    std::string executable = "/proc/self/exe";
    std::string logPath;    ///< receives the child's stderr (its last "myomesh: error: " line is the error)
    std::string stdoutPath; ///< receives its stdout, read back as the JSON result, then removed
    /// Run in the forked child instead of an exec, with argv; its return value is the exit
    /// status. Only called while this process has exactly forkableThreads threads: a fork of
    /// a process with other threads is only safe to exec. Empty: always exec.
    std::function<int(int argc, const char* const* argv)> childMain;
    /// The threads that a fork may leave behind (processThreadCount() before any work started:
    /// libraries such as log4cplus, through OpenVDB, start a few idle ones when loaded).
    std::size_t forkableThreads = 0;
};

/// Runs the child of \p options and waits for it; returns its exit status (128 + signal
/// when it was killed, with the error "crashed (<signal name>)"), wall time, CPU time (user
/// plus system, its own and that of the children it waited for), peak resident memory, its
/// stdout parsed as JSON when it exited 0 (null otherwise or when not JSON), and the signal
/// forwarded to it, if any.
/// \param options what to run and where its output goes
/// \throws Error("run", ...) when the child cannot be started or waited for
StageRun runStageProcess(const StageProcessOptions& options);

/// The number of threads of this process, from /proc/self/task (0 if unknown).
std::size_t processThreadCount();

/// The last "myomesh: error: " line of \p logPath without that prefix ("" when none).
std::string lastErrorLine(const std::string& logPath);

} // namespace myomesh
