#include "test_support.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

namespace myomesh::test {

namespace fs = std::filesystem;

ScratchDir::ScratchDir()
{
    std::random_device rd;
    for (int attempt = 0; attempt < 100; ++attempt) {
        fs::path p = fs::temp_directory_path() / ("myomesh-test-" + std::to_string(::getpid()) + "-" + std::to_string(rd()));
        if (fs::create_directory(p)) {
            path_ = p.string();
            return;
        }
    }
    throw std::runtime_error("cannot create a scratch folder");
}

ScratchDir::~ScratchDir()
{
    std::error_code ec;
    fs::remove_all(path_, ec);
}

std::string sharedDataDir()
{
    const char* env = std::getenv("MYOMESH_SHARED_DATA");
    std::string dir = env ? env : MYOMESH_SHARED_DATA;
    return fs::is_directory(dir) ? dir : std::string();
}

static std::string slurp(const std::string& path)
{
    std::ifstream in(path);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

CommandResult runMyomesh(const std::string& args)
{
    return runShell(std::string("'") + MYOMESH_BINARY + "' " + args);
}

CommandResult runShell(const std::string& command)
{
    ScratchDir scratch;
    const std::string out = scratch.file("stdout"), err = scratch.file("stderr");
    const std::string cmd = "{ " + command + "\n} >'" + out + "' 2>'" + err + "'";
    const int status = std::system(cmd.c_str());
    CommandResult r;
    r.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = slurp(out);
    r.err = slurp(err);
    return r;
}

bool fileExists(const std::string& path)
{
    return fs::exists(path);
}

std::string readFileBytes(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

std::vector<std::string> temporaryFilesIn(const std::string& folder)
{
    std::vector<std::string> found;
    for (const auto& e : fs::directory_iterator(folder))
        if (e.path().filename().string().find(".tmp-") != std::string::npos) found.push_back(e.path().filename().string());
    return found;
}

} // namespace myomesh::test
