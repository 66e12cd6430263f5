// AtomicOutput and the checked writes: a write that fails (here: past a file size limit,
// which fails with EFBIG as a full disk fails with ENOSPC) throws an Error naming the file and
// leaves the destination as it was with no temporary file; SIGINT, SIGTERM and SIGHUP remove
// the temporary files being written; the next AtomicOutput removes a dead process's.
#include "test_support.h"

#include "core/atomic_output.h"
#include "core/error.h"

#include <gtest/gtest.h>

#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

namespace {

using myomesh::AtomicOutput;
using myomesh::Error;
using myomesh::test::ScratchDir;
using myomesh::test::readFileBytes;
using myomesh::test::temporaryFilesIn;
namespace fs = std::filesystem;

/// Lowers this process's file size limit (soft; restored on destruction) with SIGXFSZ ignored,
/// as main() of myomesh ignores it.
class FileSizeLimit {
public:
    explicit FileSizeLimit(rlim_t bytes)
    {
        previousHandler_ = std::signal(SIGXFSZ, SIG_IGN);
        getrlimit(RLIMIT_FSIZE, &previous_);
        rlimit limit = previous_;
        limit.rlim_cur = bytes;
        EXPECT_EQ(setrlimit(RLIMIT_FSIZE, &limit), 0);
    }
    ~FileSizeLimit()
    {
        setrlimit(RLIMIT_FSIZE, &previous_);
        std::signal(SIGXFSZ, previousHandler_);
    }

private:
    rlimit previous_{};
    void (*previousHandler_)(int) = nullptr;
};

/// A pid that was a process and is no longer (a reaped child).
pid_t deadPid()
{
    const pid_t pid = fork();
    if (pid == 0) _exit(0);
    int status = 0;
    waitpid(pid, &status, 0);
    return pid;
}

TEST(AtomicOutput, CommitReplacesTheFileAndLeavesNoTemporary)
{
    ScratchDir dir;
    const std::string path = dir.file("a.txt");
    myomesh::writeFileAtomically(path, "first\n");
    EXPECT_EQ(readFileBytes(path), "first\n");
    myomesh::writeFileAtomically(path, "second\n");
    EXPECT_EQ(readFileBytes(path), "second\n");
    myomesh::writeFileAtomically(dir.file("empty.txt"), "");
    EXPECT_TRUE(fs::exists(dir.file("empty.txt")));
    EXPECT_EQ(fs::file_size(dir.file("empty.txt")), 0u);
    {
        AtomicOutput out(dir.file("b.txt"));
        std::ofstream(out.temporaryPath()) << "not committed";
    }
    EXPECT_FALSE(fs::exists(dir.file("b.txt")));
    EXPECT_EQ(temporaryFilesIn(dir.path()).size(), 0u);
}

TEST(AtomicOutput, AFailedWriteNamesTheFileAndKeepsTheDestination)
{
    ScratchDir dir;
    const std::string path = dir.file("out.txt");
    myomesh::writeFileAtomically(path, "the old content\n");
    const std::string big(64 * 1024, 'x');
    {
        FileSizeLimit limit(16 * 1024);
        try {
            myomesh::writeFileAtomically(path, big);
            ADD_FAILURE() << "no error past the file size limit";
        } catch (const Error& e) {
            EXPECT_EQ(e.subject(), path);
            EXPECT_NE(e.problem().find("cannot write: "), std::string::npos) << e.problem();
            EXPECT_NE(e.problem().find(std::strerror(EFBIG)), std::string::npos) << e.problem();
        }
        // The same through std::ofstream and closeStreamChecked, and through a C stream.
        try {
            AtomicOutput out(path);
            std::ofstream f(out.temporaryPath(), std::ios::binary);
            f << big;
            myomesh::closeStreamChecked(f, path);
            out.commit();
            ADD_FAILURE() << "closeStreamChecked missed the failed write";
        } catch (const Error& e) {
            EXPECT_EQ(e.subject(), path);
            EXPECT_NE(e.problem().find(std::strerror(EFBIG)), std::string::npos) << e.problem();
        }
        try {
            AtomicOutput out(path);
            std::ofstream f(out.temporaryPath(), std::ios::binary);
            f << big;
            myomesh::checkStreamWritten(f, path);
            ADD_FAILURE() << "checkStreamWritten missed the failed write";
        } catch (const Error& e) {
            EXPECT_NE(e.problem().find("cannot write: "), std::string::npos) << e.problem();
        }
        try {
            AtomicOutput out(path);
            std::FILE* f = std::fopen(out.temporaryPath().c_str(), "wb");
            ASSERT_NE(f, nullptr);
            std::fwrite(big.data(), 1, big.size(), f);
            myomesh::closeFileChecked(f, path);
            ADD_FAILURE() << "closeFileChecked missed the failed write";
        } catch (const Error& e) {
            EXPECT_NE(e.problem().find(std::strerror(EFBIG)), std::string::npos) << e.problem();
        }
    }
    EXPECT_EQ(readFileBytes(path), "the old content\n");
    EXPECT_EQ(temporaryFilesIn(dir.path()).size(), 0u);
    // A write that fits is fine under the same limit.
    {
        FileSizeLimit limit(16 * 1024);
        std::ofstream f(dir.file("small.txt"));
        f << "small\n";
        EXPECT_NO_THROW(myomesh::closeStreamChecked(f, dir.file("small.txt")));
    }
}

TEST(AtomicOutput, CommitWithoutATemporaryFileFailsAndKeepsTheDestination)
{
    ScratchDir dir;
    const std::string path = dir.file("out.txt");
    myomesh::writeFileAtomically(path, "kept\n");
    AtomicOutput out(path);
    try {
        out.commit();
        ADD_FAILURE() << "commit without a temporary file";
    } catch (const Error& e) {
        EXPECT_EQ(e.subject(), path);
        EXPECT_NE(e.problem().find("cannot write: "), std::string::npos);
    }
    EXPECT_EQ(readFileBytes(path), "kept\n");
}

TEST(AtomicOutput, StaleTemporariesOfDeadProcessesAreRemoved)
{
    ScratchDir dir;
    const pid_t dead = deadPid();
    const std::string stale = dir.file(".a.vdb.tmp-" + std::to_string(dead) + "-3");
    const std::string staleOther = dir.file(".b.vdb.tmp-" + std::to_string(dead) + "-0");
    const std::string alive = dir.file(".a.vdb.tmp-" + std::to_string(getppid()) + "-0");
    const std::string notOurs = dir.file(".a.vdb.tmp-x-0");
    for (const std::string& p : {stale, staleOther, alive, notOurs}) std::ofstream(p) << "half";
    { // the next output of the same file removes that file's stale temporaries only
        AtomicOutput out(dir.file("a.vdb"));
        EXPECT_FALSE(fs::exists(stale));
        EXPECT_TRUE(fs::exists(staleOther));
        EXPECT_TRUE(fs::exists(alive)); // its process is running
        EXPECT_TRUE(fs::exists(notOurs));
    }
    // `run` removes those of any file in its folder.
    EXPECT_EQ(myomesh::removeStaleTemporaries(dir.path()), 1);
    EXPECT_FALSE(fs::exists(staleOther));
    EXPECT_TRUE(fs::exists(alive));
}

TEST(AtomicOutput, SignalsRemoveTheTemporaryFilesBeingWritten)
{
    for (const int sig : {SIGINT, SIGTERM, SIGHUP}) {
        ScratchDir dir;
        int ready[2];
        ASSERT_EQ(pipe(ready), 0);
        const pid_t pid = fork();
        ASSERT_GE(pid, 0);
        if (pid == 0) {
            close(ready[0]);
            myomesh::installInterruptCleanup();
            AtomicOutput a(dir.file("a.vdb"));
            AtomicOutput b(dir.file("b.vdb"));
            std::ofstream(a.temporaryPath()) << "half of a";
            std::ofstream(b.temporaryPath()) << "half of b";
            const char c = 'r';
            if (write(ready[1], &c, 1) != 1) _exit(2);
            for (;;) pause();
        }
        close(ready[1]);
        char c = 0;
        ASSERT_EQ(read(ready[0], &c, 1), 1);
        close(ready[0]);
        EXPECT_EQ(temporaryFilesIn(dir.path()).size(), 2u);
        kill(pid, sig);
        int status = 0;
        ASSERT_EQ(waitpid(pid, &status, 0), pid);
        // It still dies of the signal (its parent sees why), without its temporary files.
        EXPECT_TRUE(WIFSIGNALED(status)) << sig;
        if (WIFSIGNALED(status)) {
            EXPECT_EQ(WTERMSIG(status), sig);
        }
        EXPECT_EQ(temporaryFilesIn(dir.path()).size(), 0u) << sig;
        EXPECT_FALSE(fs::exists(dir.file("a.vdb")));
    }
}

TEST(AtomicOutput, ForwardedSignalsGoToTheChildAndAreRemembered)
{
    int ready[2];
    ASSERT_EQ(pipe(ready), 0);
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        // A `run` stand-in with its stage: the stage dies of the signal, `run` goes on.
        close(ready[0]);
        myomesh::installInterruptCleanup();
        const pid_t stage = fork();
        if (stage == 0) {
            for (;;) pause();
        }
        myomesh::forwardSignalsTo(stage);
        const char c = 'r';
        if (write(ready[1], &c, 1) != 1) _exit(2);
        int status = 0;
        while (waitpid(stage, &status, 0) < 0 && errno == EINTR) {
        }
        myomesh::forwardSignalsTo(0);
        const bool stageKilled = WIFSIGNALED(status) && WTERMSIG(status) == SIGTERM;
        _exit(stageKilled && myomesh::interruptingSignal() == SIGTERM ? 42 : 1);
    }
    close(ready[1]);
    char c = 0;
    ASSERT_EQ(read(ready[0], &c, 1), 1);
    close(ready[0]);
    kill(pid, SIGTERM);
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 42);
}

} // namespace
