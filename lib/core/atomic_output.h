#pragma once
/// \file atomic_output.h
/// Writes an output file atomically: the writer fills a temporary file in the same
/// folder, and commit() syncs it to disk and renames it into place. A failed write
/// (exception before commit, a write, close or fsync error) leaves any existing file at the
/// target path untouched and removes the temporary file.
///
/// Temporary files are named `.NAME.tmp-PID-N`. While one exists its path is kept in a
/// fixed-size registry that the signal handler of installInterruptCleanup() reads: SIGINT,
/// SIGTERM and SIGHUP remove the live temporary files before the process dies. SIGKILL
/// cannot be caught: the next AtomicOutput for the same path (and `run` for its folder)
/// removes the temporary files of processes that are gone (removeStaleTemporaries).
#include <cstdio>
#include <exception>
#include <iosfwd>
#include <string>
#include <string_view>
#include <sys/types.h>

namespace myomesh {

class AtomicOutput {
public:
    /// Checks that the folder of \p path exists and is writable (throws Error otherwise),
    /// removes stale temporary files of \p path left by dead processes, and picks (and
    /// registers for the signal handler) a temporary path beside it.
    explicit AtomicOutput(std::string path);
    ~AtomicOutput();
    AtomicOutput(const AtomicOutput&) = delete;
    AtomicOutput& operator=(const AtomicOutput&) = delete;

    const std::string& path() const { return path_; }
    const std::string& temporaryPath() const { return temporaryPath_; }
    /// Syncs the temporary file to disk (fsync), renames it onto the target path and syncs
    /// the folder. An fsync or rename error throws Error(path, "cannot write: ...") after
    /// removing the temporary file; the target path then keeps what it had.
    void commit();

private:
    std::string path_;
    std::string temporaryPath_;
    int slot_ = -1; ///< the registry slot of temporaryPath_ (-1: not registered)
    bool committed_ = false;
};

/// Throws Error naming \p path if its folder does not exist or cannot be written.
/// Commands call it before doing any work, so a bad output path fails fast.
void checkWritableOutput(const std::string& path);

/// Writes \p bytes to \p path atomically: every write and the close checked, the file synced
/// to disk, then renamed into place. Throws Error(path, "cannot write: <reason>") and leaves
/// \p path as it was on any failure (a full disk, a file size limit, an I/O error).
void writeFileAtomically(const std::string& path, std::string_view bytes);

/// For writers that fill a std::ofstream (or any std::ostream): flushes \p stream and throws
/// Error(path, "cannot write: <strerror>") when the flush or any earlier write failed. Call
/// it after the last write, before AtomicOutput::commit().
void checkStreamWritten(std::ostream& stream, const std::string& path);

/// checkStreamWritten(), then closes \p stream and throws Error(path, "cannot write: ...")
/// when the close fails.
void closeStreamChecked(std::ofstream& stream, const std::string& path);

/// The same for a C stream: fflush, ferror and fclose checked (the file is closed in every
/// case); throws Error(path, "cannot write: <strerror>").
void closeFileChecked(std::FILE* file, const std::string& path);

/// fsyncs the file at \p path; throws Error(path, "cannot write: <strerror>").
void syncFileToDisk(const std::string& path);

/// Removes the temporary files `.NAME.tmp-PID-N` in \p folder whose process PID is gone
/// (kill(PID, 0) fails with ESRCH): those of the file \p name, or of any file when \p name
/// is empty. Errors are ignored. Returns how many it removed.
int removeStaleTemporaries(const std::string& folder, const std::string& name = "");

// ------------------------------------------------------------------ interruptions

/// Installs the handler of SIGINT, SIGTERM and SIGHUP (remove this process's live temporary
/// files, then die of the signal with its default action, or, while forwardSignalsTo() names
/// a child, send the signal to the child and remember it) and ignores SIGXFSZ, so that a
/// file size limit (RLIMIT_FSIZE) is a write error (EFBIG) and not a silent death.
void installInterruptCleanup();

/// While \p child is not 0 the handler forwards SIGINT, SIGTERM and SIGHUP to it instead of
/// ending this process (`run` waits for its stage, then stops). 0 stops forwarding.
void forwardSignalsTo(pid_t child);

/// The signal the handler forwarded since the start (0: none).
int interruptingSignal();

/// Removes this process's live temporary files. Async-signal-safe.
void removeLiveTemporaries() noexcept;

/// Thrown when a signal interrupted the work (the CLI exits with 128 + signal).
class Interrupted : public std::exception {
public:
    explicit Interrupted(int signal);
    int signal() const { return signal_; }
    const char* what() const noexcept override { return message_.c_str(); }

private:
    int signal_;
    std::string message_;
};

} // namespace myomesh
