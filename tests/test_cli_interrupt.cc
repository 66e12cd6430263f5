// `run` on a full disk and interrupted: a write past a file size limit (EFBIG, as ENOSPC on a
// full filesystem) ends the run with exit 1 and a message naming the file, commits no
// truncated output and leaves no temporary file; SIGINT, SIGTERM or SIGKILL in the middle of
// a stage leaves no orphan stage process and no stray temporary file, and the same command
// afterwards resumes from the first stage that is not up to date. Also: a configuration that
// names a file outside the run folder is rejected.
#include "test_support.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <csignal>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/resource.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include <vector>

namespace {

using myomesh::test::CommandResult;
using myomesh::test::runMyomesh;
using myomesh::test::ScratchDir;
using myomesh::test::readFileBytes;
using myomesh::test::temporaryFilesIn;
using nlohmann::json;
namespace fs = std::filesystem;

std::string q(const std::string& s) { return "'" + s + "'"; }

json readJson(const std::string& path)
{
    std::ifstream in(path);
    return json::parse(in, nullptr, false);
}

/// One EM phantom per test program.
const std::string& emImage()
{
    static ScratchDir dir;
    static const std::string image = [] {
        const CommandResult r = runMyomesh("phantom em --seed 1 --quiet --out " + q(dir.path()));
        EXPECT_EQ(r.exitCode, 0) << r.err;
        return dir.file("image.mrc");
    }();
    return image;
}

/// `myomesh ARGS` started in the background (its own process group), stderr to \p errPath,
/// with writes limited to \p fileSizeLimit bytes a file (0: no limit).
pid_t startMyomesh(const std::vector<std::string>& args, const std::string& errPath, rlim_t fileSizeLimit = 0)
{
    std::vector<std::string> argv = {MYOMESH_BINARY};
    argv.insert(argv.end(), args.begin(), args.end());
    std::vector<char*> cargv;
    for (std::string& a : argv) cargv.push_back(a.data());
    cargv.push_back(nullptr);
    const pid_t pid = fork();
    if (pid == 0) {
        setpgid(0, 0);
        const int err = ::open(errPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const int null = ::open("/dev/null", O_RDWR);
        if (err < 0 || null < 0) _exit(126);
        dup2(null, 0);
        dup2(null, 1);
        dup2(err, 2);
        if (fileSizeLimit > 0) {
            // main() ignores SIGXFSZ, so a write past the limit fails with EFBIG.
            rlimit limit{};
            getrlimit(RLIMIT_FSIZE, &limit);
            limit.rlim_cur = fileSizeLimit;
            if (setrlimit(RLIMIT_FSIZE, &limit) != 0) _exit(125);
        }
        execv(cargv[0], cargv.data());
        _exit(127);
    }
    return pid;
}

/// Waits for \p pid (at most \p seconds, then kills it); returns its wait status.
int waitFor(pid_t pid, double seconds = 120.0)
{
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    int status = 0;
    while (waitpid(pid, &status, WNOHANG) == 0) {
        if (std::chrono::steady_clock::now() > end) {
            ADD_FAILURE() << "still running after " << seconds << " s";
            kill(pid, SIGKILL);
            waitpid(pid, &status, 0);
            return status;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return status;
}

/// The state letter of /proc/PID/stat and the parent pid; false when there is no such process.
bool processState(pid_t pid, char& state, pid_t& parent)
{
    std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
    std::string text;
    if (!std::getline(f, text)) return false;
    const std::size_t close = text.rfind(')');
    if (close == std::string::npos || close + 4 > text.size()) return false;
    std::istringstream rest(text.substr(close + 2));
    rest >> state >> parent;
    return bool(rest);
}

/// Whether \p pid is a live process (not gone, not a zombie that no one reaps).
bool isAlive(pid_t pid)
{
    char state = 0;
    pid_t parent = 0;
    return processState(pid, state, parent) && state != 'Z' && state != 'X';
}

/// The live processes whose parent is \p pid.
std::vector<pid_t> childrenOf(pid_t pid)
{
    std::vector<pid_t> children;
    for (const auto& e : fs::directory_iterator("/proc")) {
        const std::string name = e.path().filename().string();
        if (name.find_first_not_of("0123456789") != std::string::npos) continue;
        char state = 0;
        pid_t parent = 0;
        const pid_t p = pid_t(std::stol(name));
        if (processState(p, state, parent) && parent == pid && state != 'Z' && state != 'X') children.push_back(p);
    }
    return children;
}

/// A pid that was a process and is no longer.
pid_t deadPid()
{
    const pid_t pid = fork();
    if (pid == 0) _exit(0);
    int status = 0;
    waitpid(pid, &status, 0);
    return pid;
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

TEST(CliRunFullDisk, AWriteThatDoesNotFitEndsTheRunAndTheRerunResumes)
{
    ScratchDir dir;
    const std::string out = dir.file("run");
    const std::vector<std::string> run = {"run", "--preset", "em-dyad", emImage(), "-o", out};
    const rlim_t limit = 1000 * 1024; // preprocessed.vdb is 1.6 MB, dyad.vtu 3.7 MB

    // The first stage's output does not fit: exit 1 naming it, nothing half-written committed.
    pid_t pid = startMyomesh(run, dir.file("err1"), limit);
    int status = waitFor(pid);
    ASSERT_TRUE(WIFEXITED(status)) << status;
    EXPECT_EQ(WEXITSTATUS(status), 1);
    std::string err = readFileBytes(dir.file("err1"));
    EXPECT_TRUE(contains(err, "myomesh: error: stage preprocess: " + out + "/preprocessed.vdb: ")) << err;
    EXPECT_TRUE(contains(err, std::strerror(EFBIG))) << err;
    EXPECT_FALSE(fs::exists(out + "/preprocessed.vdb"));
    EXPECT_FALSE(fs::exists(out + "/preprocess.json"));
    EXPECT_EQ(temporaryFilesIn(out), std::vector<std::string>{});
    json manifest = readJson(out + "/manifest.json");
    ASSERT_TRUE(manifest.is_object());
    EXPECT_EQ(manifest["failed_stage"]["name"], "preprocess");

    // Without the limit the same command completes.
    pid = startMyomesh(run, dir.file("err2"));
    status = waitFor(pid);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << readFileBytes(dir.file("err2"));
    manifest = readJson(out + "/manifest.json");
    ASSERT_EQ(manifest["stages"].size(), 14u);
    EXPECT_FALSE(manifest.contains("failed_stage"));
    const std::string mesh = readFileBytes(out + "/dyad.vtu");
    ASSERT_GT(mesh.size(), limit);

    // A changed last stage whose output does not fit: the earlier stages are up to date, the
    // mesh of the earlier run stays as it was.
    std::vector<std::string> changed = run;
    changed.insert(changed.end(), {"--set", "tetmesh.min-dihedral=11"});
    pid = startMyomesh(changed, dir.file("err3"), limit);
    status = waitFor(pid);
    ASSERT_TRUE(WIFEXITED(status)) << status;
    EXPECT_EQ(WEXITSTATUS(status), 1);
    err = readFileBytes(dir.file("err3"));
    EXPECT_TRUE(contains(err, "[13/14] jsr_mdl: up to date")) << err;
    EXPECT_TRUE(contains(err, "myomesh: error: stage tetmesh: " + out + "/dyad.vtu: ")) << err;
    EXPECT_TRUE(contains(err, std::strerror(EFBIG))) << err;
    EXPECT_TRUE(readFileBytes(out + "/dyad.vtu") == mesh) << "dyad.vtu changed";
    EXPECT_EQ(temporaryFilesIn(out), std::vector<std::string>{});
    EXPECT_EQ(readJson(out + "/manifest.json")["failed_stage"]["name"], "tetmesh");

    // The rerun without the limit runs tetmesh alone.
    pid = startMyomesh(changed, dir.file("err4"));
    status = waitFor(pid);
    err = readFileBytes(dir.file("err4"));
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << err;
    EXPECT_TRUE(contains(err, "[1/14] preprocess: up to date")) << err;
    EXPECT_TRUE(contains(err, "[14/14] tetmesh: myomesh tetmesh")) << err;
    manifest = readJson(out + "/manifest.json");
    for (std::size_t i = 0; i < 13; ++i) EXPECT_EQ(manifest["stages"][i].value("up_to_date", false), true) << i;
    EXPECT_FALSE(manifest["stages"][13].contains("up_to_date"));
    EXPECT_TRUE(manifest["stages"][13].contains("result"));

    // A stage whose output changed since it ran is redone, and so are the stages that read it.
    fs::last_write_time(out + "/jsr.off", fs::file_time_type::clock::now());
    pid = startMyomesh(changed, dir.file("err5"));
    status = waitFor(pid);
    err = readFileBytes(dir.file("err5"));
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << err;
    for (const char* upToDate : {"[10/14] jsr_surface: up to date", "[12/14] ttubule_mdl: up to date"})
        EXPECT_TRUE(contains(err, upToDate)) << upToDate << "\n" << err;
    for (const char* redone : {"[11/14] jsr_improve: myomesh", "[13/14] jsr_mdl: myomesh", "[14/14] tetmesh: myomesh"})
        EXPECT_TRUE(contains(err, redone)) << redone << "\n" << err;
}

/// Starts the em-dyad run, sends \p sig to it (to its process group when \p group, as a
/// terminal's Ctrl-C does) in the middle of stage \p stage (number \p index of 14), checks
/// that no stage process outlives it and that the stage wrote no \p output, then reruns the same command and checks that it
/// resumes with that stage.
void interruptAndResume(int sig, bool group, const std::string& stage, int index, const std::string& output)
{
    ScratchDir dir;
    const std::string out = dir.file("run");
    const std::vector<std::string> run = {"run", "--preset", "em-dyad", emImage(), "-o", out};
    const pid_t pid = startMyomesh(run, dir.file("err1"));
    // The stage has started when its log exists (the stage process opens it).
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    std::vector<pid_t> children;
    while (std::chrono::steady_clock::now() < end) {
        if (fs::exists(out + "/" + stage + ".log")) children = childrenOf(pid);
        if (!children.empty()) break;
        int status = 0;
        ASSERT_EQ(waitpid(pid, &status, WNOHANG), 0) << "the run ended before " << stage << ":\n" << readFileBytes(dir.file("err1"));
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    ASSERT_FALSE(children.empty()) << "no stage process for " << stage;
    std::this_thread::sleep_for(std::chrono::milliseconds(150)); // into the stage's work
    ASSERT_EQ(kill(group ? -pid : pid, sig), 0);
    const int status = waitFor(pid, 60);
    const std::string err = readFileBytes(dir.file("err1"));
    if (sig == SIGKILL) {
        EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << status;
    } else {
        ASSERT_TRUE(WIFEXITED(status)) << status << "\n" << err;
        EXPECT_EQ(WEXITSTATUS(status), 128 + sig) << err;
        EXPECT_TRUE(contains(err, "interrupted in stage " + stage)) << err;
        // The manifest says which stage was interrupted; the stages before it are done.
        const json manifest = readJson(out + "/manifest.json");
        ASSERT_TRUE(manifest.is_object());
        EXPECT_EQ(manifest["interrupted"]["stage"], stage);
        EXPECT_EQ(manifest["interrupted"]["signal_number"], sig);
        EXPECT_EQ(manifest["interrupted"]["stage_finished"], false);
        ASSERT_EQ(manifest["stages"].size(), std::size_t(index));
        EXPECT_TRUE(manifest["stages"][index - 1].contains("interrupted"));
        EXPECT_FALSE(manifest.contains("failed_stage"));
        EXPECT_EQ(temporaryFilesIn(out), std::vector<std::string>{});
    }
    // No orphan: the stage process ends with `run`, even after a SIGKILL (PR_SET_PDEATHSIG),
    // at once, not when its work is done: it wrote no output.
    const auto gone = std::chrono::steady_clock::now() + std::chrono::milliseconds(1000);
    for (pid_t child : children) {
        while (isAlive(child) && std::chrono::steady_clock::now() < gone)
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
        EXPECT_FALSE(isAlive(child)) << "stage process " << child << " outlived `run`";
    }
    for (pid_t child : children) {
        while (isAlive(child)) std::this_thread::sleep_for(std::chrono::milliseconds(10)); // an orphan's end
    }
    EXPECT_FALSE(fs::exists(out + "/" + output)) << "the interrupted stage's output";
    EXPECT_FALSE(fs::exists(out + "/" + stage + ".json")) << "an interrupted stage has no result";
    // A temporary file of a process killed with SIGKILL, removed by the next run.
    const std::string stale = out + "/.labels.vdb.tmp-" + std::to_string(deadPid()) + "-7";
    std::ofstream(stale) << "half a file";

    // The same command resumes: the stages before the interrupted one are not redone.
    const auto firstTime = fs::last_write_time(out + "/preprocessed.vdb");
    const pid_t again = startMyomesh(run, dir.file("err2"));
    const int againStatus = waitFor(again);
    const std::string err2 = readFileBytes(dir.file("err2"));
    ASSERT_TRUE(WIFEXITED(againStatus) && WEXITSTATUS(againStatus) == 0) << err2;
    EXPECT_TRUE(contains(err2, "[1/14] preprocess: up to date")) << err2;
    EXPECT_TRUE(contains(err2, "[" + std::to_string(index) + "/14] " + stage + ": myomesh ")) << err2;
    EXPECT_EQ(fs::last_write_time(out + "/preprocessed.vdb"), firstTime);
    const json manifest = readJson(out + "/manifest.json");
    ASSERT_EQ(manifest["stages"].size(), 14u);
    for (int i = 0; i < index - 1; ++i) EXPECT_EQ(manifest["stages"][i].value("up_to_date", false), true) << i;
    EXPECT_FALSE(manifest["stages"][index - 1].contains("up_to_date"));
    EXPECT_FALSE(manifest.contains("interrupted"));
    EXPECT_FALSE(fs::exists(stale));
    EXPECT_EQ(temporaryFilesIn(out), std::vector<std::string>{});
    for (const auto& e : fs::directory_iterator(out)) EXPECT_NE(e.path().extension(), ".stdout") << e.path();
}

TEST(CliRunInterrupted, SigintToTheProcessGroupInTheSegmentStage) { interruptAndResume(SIGINT, true, "segment", 2, "labels.vdb"); }

TEST(CliRunInterrupted, SigtermToRunInTheSegmentStage) { interruptAndResume(SIGTERM, false, "segment", 2, "labels.vdb"); }

// tetmesh runs in a fresh myomesh (exec), beside the thread that draws the figures.
TEST(CliRunInterrupted, SigkillOfRunInTheTetmeshStage) { interruptAndResume(SIGKILL, false, "tetmesh", 14, "dyad.vtu"); }

TEST(CliRunConfiguration, FilesAStageWritesMustStayInTheRunFolder)
{
    ScratchDir dir;
    auto config = [&](const std::string& name, const std::string& histogram) {
        std::ofstream f(dir.file(name));
        f << "{\"input\": \"" << emImage() << "\", \"stages\": ["
          << "{\"name\": \"smooth\", \"command\": \"bilateral\", \"inputs\": [\"$input\"], \"output\": \"b.vdb\"},"
          << "{\"name\": \"q\", \"command\": \"quality\", \"inputs\": [\"b.vdb\"], \"options\": {\"histogram\": " << histogram << "}}]}";
        return dir.file(name);
    };
    for (const char* bad : {"\"@../../x_\"", "\"@sub/../../x_\"", "\"/tmp/x_\"", "\"x_\"", "3"}) {
        const std::string out = dir.file("out");
        const CommandResult r = runMyomesh("run " + q(config("bad.json", bad)) + " -o " + q(out));
        EXPECT_EQ(r.exitCode, 1) << bad;
        EXPECT_TRUE(contains(r.err, "bad.json: stages[1].options.histogram: ")) << bad << ": " << r.err;
        EXPECT_FALSE(fs::exists(out + "/b.vdb")) << bad;
    }
    // --set is checked the same way, and no option may stand in for the stage's output.
    const std::string good = config("good.json", "\"@b_\"");
    for (const auto& [assignment, expected] : std::vector<std::pair<std::string, std::string>>{
             {"q.histogram=@../x_", "--set q.options.histogram: '@../x_' is outside the run folder"},
             {"smooth.output=/tmp/b.vdb", "--set smooth.options.output: "},
             {"smooth.o=../b.vdb", "--set smooth.options.o: "}}) {
        const CommandResult r = runMyomesh("run " + q(good) + " -o " + q(dir.file("set")) + " --set " + q(assignment));
        EXPECT_EQ(r.exitCode, 1) << assignment;
        EXPECT_TRUE(contains(r.err, expected)) << assignment << ": " << r.err;
        EXPECT_FALSE(fs::exists(dir.file("set/b.vdb"))) << assignment;
    }
    EXPECT_FALSE(fs::exists(dir.file("x_angles.csv")));
    EXPECT_FALSE(fs::exists(fs::path(dir.path()).parent_path() / "x_angles.csv"));
}

} // namespace
