#pragma once
/// \file atomic_output.h
/// Writes an output file atomically: the writer fills a temporary file in the same
/// folder, and commit() renames it into place. A failed run (exception, crash before
/// commit) leaves any existing file at the target path untouched and removes the
/// temporary file.
#include <string>

namespace myomesh {

class AtomicOutput {
public:
    /// Checks that the folder of \p path exists and is writable (throws Error otherwise)
    /// and picks a temporary path beside it.
    explicit AtomicOutput(std::string path);
    ~AtomicOutput();
    AtomicOutput(const AtomicOutput&) = delete;
    AtomicOutput& operator=(const AtomicOutput&) = delete;

    const std::string& path() const { return path_; }
    const std::string& temporaryPath() const { return temporaryPath_; }
    /// Renames the temporary file onto the target path.
    void commit();

private:
    std::string path_;
    std::string temporaryPath_;
    bool committed_ = false;
};

/// Throws Error naming \p path if its folder does not exist or cannot be written.
/// Commands call it before doing any work, so a bad output path fails fast.
void checkWritableOutput(const std::string& path);

} // namespace myomesh
