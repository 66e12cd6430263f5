#include "pipeline/stage_process.h"

#include "core/atomic_output.h"
#include "core/error.h"

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

namespace myomesh {

std::string lastErrorLine(const std::string& logPath)
{
    std::ifstream f(logPath);
    std::string line, last;
    while (std::getline(f, line))
        if (line.rfind("myomesh: error: ", 0) == 0) last = line.substr(16);
    return last;
}

std::size_t processThreadCount()
{
    std::error_code error;
    std::size_t threads = 0;
    for (auto it = std::filesystem::directory_iterator("/proc/self/task", error);
         !error && it != std::filesystem::directory_iterator(); it.increment(error))
        ++threads;
    return error ? 0 : threads;
}

namespace {

/// In the child: dies with the parent, sends stdout and stderr to the files, then runs
/// childMain or execs. Never returns.
[[noreturn]] void becomeStage(const StageProcessOptions& options, pid_t parent, bool inProcess)
{
    // Dies with the parent (the setting survives the exec); the parent may be gone already.
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() != parent) _exit(128 + SIGTERM);
    const int log = open(options.logPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int out = open(options.stdoutPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (log < 0 || out < 0) _exit(127);
    dup2(out, 1);
    dup2(log, 2);
    std::vector<char*> cargv;
    for (const std::string& a : options.argv) cargv.push_back(const_cast<char*>(a.c_str()));
    cargv.push_back(nullptr);
    if (inProcess) {
        const int code = options.childMain(int(options.argv.size()), cargv.data());
        std::cout.flush();
        std::cerr.flush();
        std::fflush(nullptr);
        _exit(code); // not exit(): the parent's atexit handlers and static objects are not ours
    }
    execv(options.executable.c_str(), cargv.data());
    _exit(127);
}

/// Waits for \p pid while forwarding the parent's interrupting signals to it; returns its
/// wait status and resource usage.
int waitForStage(pid_t pid, struct rusage& usage)
{
    forwardSignalsTo(pid);
    // Wait for the stage's end without reaping it, so that the pid the handler signals is
    // still the stage's; then stop forwarding and reap it.
    siginfo_t info {};
    while (waitid(P_PID, id_t(pid), &info, WEXITED | WNOWAIT) < 0 && errno == EINTR) {
    }
    forwardSignalsTo(0);
    int status = 0;
    pid_t waited;
    while ((waited = wait4(pid, &status, 0, &usage)) < 0 && errno == EINTR) {
    }
    if (waited < 0) throw Error("run", std::string("lost a stage: ") + std::strerror(errno));
    return status;
}

} // namespace

StageRun runStageProcess(const StageProcessOptions& options)
{
    StageRun run;
    const std::size_t threads = processThreadCount();
    const bool inProcess = options.childMain && threads != 0 && threads == options.forkableThreads;
    // What is buffered now would be written twice, by the child too.
    std::cout.flush();
    std::cerr.flush();
    std::fflush(nullptr);
    const auto start = std::chrono::steady_clock::now();
    const pid_t parent = getpid();
    const pid_t pid = fork();
    if (pid < 0) throw Error("run", std::string("cannot start a stage: ") + std::strerror(errno));
    if (pid == 0) becomeStage(options, parent, inProcess);
    struct rusage usage {};
    const int status = waitForStage(pid, usage);
    run.interruptedBy = interruptingSignal();
    run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    run.peakMemoryMiB = double(usage.ru_maxrss) / 1024.0;
    const auto secondsOf = [](const timeval& t) { return double(t.tv_sec) + 1e-6 * double(t.tv_usec); };
    run.cpuSeconds = secondsOf(usage.ru_utime) + secondsOf(usage.ru_stime);
    if (WIFSIGNALED(status)) {
        run.exitCode = 128 + WTERMSIG(status);
        run.errorMessage = std::string("crashed (") + strsignal(WTERMSIG(status)) + ")";
    } else {
        run.exitCode = WEXITSTATUS(status);
        if (run.exitCode != 0) run.errorMessage = lastErrorLine(options.logPath);
    }
    std::ifstream f(options.stdoutPath);
    std::stringstream text;
    text << f.rdbuf();
    try {
        if (run.exitCode == 0) run.result = nlohmann::json::parse(text.str());
    } catch (const nlohmann::json::exception&) {
        run.result = nullptr;
    }
    f.close();
    std::filesystem::remove(options.stdoutPath);
    return run;
}

} // namespace myomesh
