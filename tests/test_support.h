#pragma once
// Helpers shared by the tests: scratch folders, the real data folder, running the CLI.
#include <string>
#include <vector>

namespace myomesh::test {

/// A fresh empty folder under the system temp dir, removed when the object dies.
class ScratchDir {
public:
    ScratchDir();
    ~ScratchDir();
    const std::string& path() const { return path_; }
    std::string file(const std::string& name) const { return path_ + "/" + name; }

private:
    std::string path_;
};

/// ../shared/data, or "" when absent (the test then calls GTEST_SKIP).
std::string sharedDataDir();

struct CommandResult {
    int exitCode = -1;
    std::string out, err;
};
/// Runs `myomesh ARGS` (the built binary) and captures stdout, stderr and the exit code.
CommandResult runMyomesh(const std::string& args);
/// Runs a /bin/sh command line and captures its stdout, stderr and exit code.
CommandResult runShell(const std::string& command);

bool fileExists(const std::string& path);

/// The bytes of \p path ("" when it cannot be read).
std::string readFileBytes(const std::string& path);

/// The hidden temporary files an AtomicOutput makes beside its target (.NAME.tmp-PID-N) in
/// \p folder, by name.
std::vector<std::string> temporaryFilesIn(const std::string& folder);

} // namespace myomesh::test
