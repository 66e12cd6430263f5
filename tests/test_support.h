#pragma once
// Helpers shared by the tests: scratch folders, the real data folder, running the CLI.
#include <string>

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

} // namespace myomesh::test
