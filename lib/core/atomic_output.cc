#include "core/atomic_output.h"

#include "core/error.h"

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <unistd.h>

namespace myomesh {

namespace fs = std::filesystem;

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
    std::string name = "." + target.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-" +
        std::to_string(counter++);
    temporaryPath_ = (folder / name).string();
}

AtomicOutput::~AtomicOutput()
{
    if (!committed_) std::remove(temporaryPath_.c_str());
}

void AtomicOutput::commit()
{
    if (std::rename(temporaryPath_.c_str(), path_.c_str()) != 0) {
        int err = errno;
        std::remove(temporaryPath_.c_str());
        throw Error(path_, "cannot write: " + systemErrorMessage(err));
    }
    committed_ = true;
}

} // namespace myomesh
