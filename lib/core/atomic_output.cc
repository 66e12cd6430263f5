#include "core/atomic_output.h"

#include "core/error.h"

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <dirent.h>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <signal.h>
#include <unistd.h>

namespace myomesh {

namespace fs = std::filesystem;

// ------------------------------------------------------------------ the registry of live temporaries

namespace {

// Fixed storage, so that the signal handler reads it without allocating or locking. A slot
// is free (0), being filled (1), live (2) or being removed by the handler (3).
constexpr int kSlots = 128;
constexpr std::size_t kPathBytes = 4096;
struct Slot {
    std::atomic<int> state{0};
    char path[kPathBytes];
};
Slot slots[kSlots];
static_assert(std::atomic<int>::is_always_lock_free, "the signal handler needs lock-free atomics");

std::atomic<pid_t> forwardTo{0};
std::atomic<int> forwardedSignal{0};
static_assert(std::atomic<pid_t>::is_always_lock_free, "the signal handler needs lock-free atomics");

int registerTemporary(const std::string& path)
{
    if (path.size() + 1 > kPathBytes) return -1; // left for removeStaleTemporaries
    for (int i = 0; i < kSlots; ++i) {
        int expected = 0;
        if (slots[i].state.compare_exchange_strong(expected, 1, std::memory_order_acquire)) {
            std::memcpy(slots[i].path, path.c_str(), path.size() + 1);
            slots[i].state.store(2, std::memory_order_release);
            return i;
        }
    }
    return -1;
}

void unregisterTemporary(int slot)
{
    if (slot < 0) return;
    int expected = 2;
    // State 3: the handler is removing the file on another thread, and the process dies next.
    while (!slots[slot].state.compare_exchange_weak(expected, 0, std::memory_order_acq_rel)) {
        if (expected != 2 && expected != 3) return;
        if (expected == 3) ::usleep(1000);
        expected = 2;
    }
}

extern "C" void interruptHandler(int sig)
{
    const int savedErrno = errno;
    const pid_t child = forwardTo.load();
    if (child > 0) {
        // `run` waiting for a stage: the stage cleans up and ends, then `run` stops.
        forwardedSignal.store(sig);
        ::kill(child, sig);
        errno = savedErrno;
        return;
    }
    removeLiveTemporaries();
    struct sigaction action {};
    action.sa_handler = SIG_DFL;
    sigemptyset(&action.sa_mask);
    ::sigaction(sig, &action, nullptr);
    // Delivered with the default action (death) once this handler returns and unblocks it.
    ::raise(sig);
    errno = savedErrno;
}

std::string writeErrorText(int err) { return "cannot write: " + (err != 0 ? systemErrorMessage(err) : std::string("write failed")); }

void syncFolder(const fs::path& folder)
{
    const int fd = ::open(folder.empty() ? "." : folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) return;
    ::fsync(fd); // the rename is done: a folder that cannot be synced (EINVAL) keeps it anyway
    ::close(fd);
}

bool parseTemporaryName(const std::string& entry, std::string& name, pid_t& pid)
{
    if (entry.size() < 2 || entry[0] != '.') return false;
    const std::size_t tmp = entry.rfind(".tmp-");
    if (tmp == std::string::npos || tmp < 2) return false;
    const std::string tail = entry.substr(tmp + 5);
    const std::size_t dash = tail.find('-');
    if (dash == 0 || dash == std::string::npos || dash + 1 == tail.size() || dash > 9) return false;
    for (std::size_t i = 0; i < tail.size(); ++i)
        if (i != dash && (tail[i] < '0' || tail[i] > '9')) return false;
    const long value = std::stol(tail.substr(0, dash));
    if (value <= 0) return false;
    pid = pid_t(value);
    name = entry.substr(1, tmp - 1);
    return true;
}

} // namespace

void removeLiveTemporaries() noexcept
{
    for (int i = 0; i < kSlots; ++i) {
        int expected = 2;
        if (slots[i].state.compare_exchange_strong(expected, 3)) ::unlink(slots[i].path);
    }
}

void installInterruptCleanup()
{
    struct sigaction action {};
    action.sa_handler = interruptHandler;
    sigemptyset(&action.sa_mask);
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&action.sa_mask, sig);
    action.sa_flags = SA_RESTART;
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) ::sigaction(sig, &action, nullptr);
    std::signal(SIGXFSZ, SIG_IGN);
}

void forwardSignalsTo(pid_t child) { forwardTo.store(child); }

int interruptingSignal() { return forwardedSignal.load(); }

Interrupted::Interrupted(int signal)
    : signal_(signal)
    , message_(std::string("interrupted by ") + (strsignal(signal) ? strsignal(signal) : "a signal"))
{
}

// ------------------------------------------------------------------ stale temporaries

int removeStaleTemporaries(const std::string& folder, const std::string& name)
{
    DIR* dir = ::opendir(folder.empty() ? "." : folder.c_str());
    if (!dir) return 0;
    int removed = 0;
    const pid_t self = ::getpid();
    while (const dirent* e = ::readdir(dir)) {
        std::string entryName, fileName;
        pid_t pid = 0;
        entryName = e->d_name;
        if (!parseTemporaryName(entryName, fileName, pid)) continue;
        if (!name.empty() && fileName != name) continue;
        if (pid == self) continue;
        if (::kill(pid, 0) == -1 && errno == ESRCH) {
            const std::string p = (folder.empty() ? std::string(".") : folder) + "/" + entryName;
            if (::unlink(p.c_str()) == 0) ++removed;
        }
    }
    ::closedir(dir);
    return removed;
}

// ------------------------------------------------------------------ AtomicOutput

void checkWritableOutput(const std::string& path)
{
    if (path.empty()) throw Error("(output)", "empty output path");
    fs::path target(path);
    std::error_code ec;
    if (fs::is_directory(target, ec)) throw Error(path, "is a directory, expected a file path");
    fs::path folder = target.parent_path();
    if (folder.empty()) folder = ".";
    if (!fs::is_directory(folder, ec))
        throw Error(path, "cannot write: folder " + folder.string() + " does not exist");
    if (::access(folder.c_str(), W_OK) != 0)
        throw Error(path, "cannot write: " + systemErrorMessage(errno));
    if (fs::exists(target, ec) && ::access(target.c_str(), W_OK) != 0)
        throw Error(path, "cannot write: " + systemErrorMessage(errno));
}

AtomicOutput::AtomicOutput(std::string path)
    : path_(std::move(path))
{
    checkWritableOutput(path_);
    static std::atomic<unsigned> counter{0};
    fs::path target(path_);
    fs::path folder = target.parent_path();
    removeStaleTemporaries(folder.string(), target.filename().string());
    std::string name = "." + target.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-" +
        std::to_string(counter++);
    temporaryPath_ = (folder / name).string();
    slot_ = registerTemporary(temporaryPath_);
}

AtomicOutput::~AtomicOutput()
{
    if (!committed_) std::remove(temporaryPath_.c_str());
    unregisterTemporary(slot_);
}

void AtomicOutput::commit()
{
    try {
        syncFileToDisk(temporaryPath_);
    } catch (const Error& e) {
        std::remove(temporaryPath_.c_str());
        throw Error(path_, e.problem());
    }
    if (std::rename(temporaryPath_.c_str(), path_.c_str()) != 0) {
        int err = errno;
        std::remove(temporaryPath_.c_str());
        throw Error(path_, "cannot write: " + systemErrorMessage(err));
    }
    committed_ = true;
    unregisterTemporary(slot_);
    slot_ = -1;
    syncFolder(fs::path(path_).parent_path());
}

// ------------------------------------------------------------------ checked writes

void syncFileToDisk(const std::string& path)
{
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw Error(path, "cannot write: " + systemErrorMessage(errno));
    if (::fsync(fd) != 0) {
        const int err = errno;
        ::close(fd);
        // Filesystems that cannot sync (EINVAL) keep what was written.
        if (err != EINVAL) throw Error(path, "cannot write: " + systemErrorMessage(err));
        return;
    }
    if (::close(fd) != 0) throw Error(path, "cannot write: " + systemErrorMessage(errno));
}

void checkStreamWritten(std::ostream& stream, const std::string& path)
{
    // errno of a write that failed before is kept; a clean stream's flush reports its own.
    if (stream) errno = 0;
    stream.flush();
    if (!stream) throw Error(path, writeErrorText(errno));
}

void closeStreamChecked(std::ofstream& stream, const std::string& path)
{
    checkStreamWritten(stream, path);
    errno = 0;
    stream.close();
    if (!stream) throw Error(path, writeErrorText(errno));
}

void closeFileChecked(std::FILE* file, const std::string& path)
{
    if (!file) throw Error(path, "cannot write: " + systemErrorMessage(EBADF));
    const bool hadError = std::ferror(file) != 0;
    int err = hadError ? errno : 0;
    if (!hadError) errno = 0;
    const bool flushed = std::fflush(file) == 0 && !std::ferror(file);
    if (!flushed && err == 0) err = errno;
    errno = 0;
    const bool closed = std::fclose(file) == 0;
    if (!closed && err == 0) err = errno;
    if (hadError || !flushed || !closed) throw Error(path, writeErrorText(err));
}

void writeFileAtomically(const std::string& path, std::string_view bytes)
{
    AtomicOutput out(path);
    std::FILE* file = std::fopen(out.temporaryPath().c_str(), "wb");
    if (!file) throw Error(path, "cannot write: " + systemErrorMessage(errno));
    errno = 0;
    const std::size_t written = bytes.empty() ? 0 : std::fwrite(bytes.data(), 1, bytes.size(), file);
    if (written != bytes.size()) {
        const int err = errno;
        std::fclose(file);
        throw Error(path, writeErrorText(err));
    }
    closeFileChecked(file, path);
    out.commit();
}

} // namespace myomesh
