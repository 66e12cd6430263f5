// Inputs that broke the readers (found by fuzzing): each must end in exit 1 with a message
// that names the file, or a correct result; never a crash, a huge allocation or silent
// garbage. Replays ../shared/data/bad/ and the project's own regression corpus
// (tests/fuzz/regression/<target>/) on the release build.
#include "test_support.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>

using namespace myomesh::test;
namespace fs = std::filesystem;

namespace {

/// The command that reads \p path with the reader its extension selects, or, for the
/// fuzz regression corpus, the reader of its target (its folder's name).
std::string readerCommand(const fs::path& path, const std::string& target = "")
{
    static const ScratchDir out;
    const std::string ext = path.extension().string(), file = "'" + path.string() + "'";
    static const std::set<std::string> meshes = {".off", ".obj", ".ply", ".stl", ".vtk"};
    if (target == "seeds_csv" || target == "seeds_json") {
        // Seeds are read against an image: a small LM phantom, made once.
        static const bool made =
            runMyomesh("phantom lm --out " + out.file("lm") + " --dims 24,24,8 --quiet").exitCode == 0;
        EXPECT_TRUE(made);
        return "segment " + out.file("lm/image.tif") + " --seeds " + file + " -o " + out.file("labels.vdb") + " --quiet";
    }
    if (target == "pipeline_config") return "run " + file + " -o " + out.file("run") + " --quiet";
    if (meshes.count(ext)) return "quality " + file + " --json --quiet";
    if (ext == ".pqr") return "density " + file + " -o " + out.file("density.vdb") + " --quiet";
    return "info " + file + " --json --quiet";
}

/// Runs the reader on \p path and checks the error contract: exit 0 with JSON, or exit 1 with
/// `myomesh: error: <path>: <problem>` (a non-empty problem).
void expectCleanOutcome(const fs::path& path, const std::string& target = "")
{
    SCOPED_TRACE(path.string());
    const CommandResult r = runMyomesh(readerCommand(path, target));
    ASSERT_TRUE(r.exitCode == 0 || r.exitCode == 1) << "exit " << r.exitCode << "\n" << r.err;
    if (r.exitCode == 1) {
        // The error is the last line (warnings about what the reader had to guess may come first).
        const std::string prefix = "myomesh: error: " + path.string() + ": ";
        const std::size_t line = r.err.rfind("myomesh: error: ");
        ASSERT_NE(line, std::string::npos) << r.err;
        EXPECT_TRUE(line == 0 || r.err[line - 1] == '\n') << r.err;
        EXPECT_EQ(r.err.compare(line, prefix.size(), prefix), 0) << r.err;
        EXPECT_GT(r.err.size(), line + prefix.size() + 1) << "no problem stated: " << r.err;
        EXPECT_EQ(r.err.find("std::"), std::string::npos) << "a standard library message: " << r.err;
    }
}

} // namespace

TEST(CliBadInputs, SharedReproducersGiveAClearErrorNamingTheFile)
{
    const std::string data = sharedDataDir();
    if (data.empty()) GTEST_SKIP() << "../shared/data is absent";
    const fs::path bad = fs::path(data) / "bad";
    if (!fs::is_directory(bad)) GTEST_SKIP() << bad << " is absent";
    std::size_t files = 0;
    for (const auto& entry : fs::directory_iterator(bad)) {
        if (!entry.is_regular_file()) continue;
        const CommandResult r = runMyomesh(readerCommand(entry.path()));
        SCOPED_TRACE(entry.path().string());
        // These files are all broken: none of them holds a usable volume or mesh.
        EXPECT_EQ(r.exitCode, 1) << r.out << r.err;
        expectCleanOutcome(entry.path());
        ++files;
    }
    EXPECT_GE(files, 15u);
}

TEST(CliBadInputs, RegressionCorpusKeepsTheErrorContract)
{
    const fs::path corpus = fs::path(MYOMESH_SOURCE_DIR) / "tests" / "fuzz" / "regression";
    if (!fs::is_directory(corpus)) GTEST_SKIP() << corpus << " is absent";
    for (const auto& entry : fs::recursive_directory_iterator(corpus)) {
        const fs::path& p = entry.path();
        const std::string target = p.parent_path().filename().string();
        // A raw reproducer is NAME.raw with its sidecar NAME.raw.json: read through the .raw.
        const bool sidecar = target == "raw" && p.extension() == ".json";
        if (entry.is_regular_file() && p.filename().string()[0] != '.' && p.extension() != ".md" && !sidecar)
            expectCleanOutcome(p, target);
    }
}

TEST(CliBadInputs, NonFiniteOptionValuesAreRejected)
{
    ScratchDir dir;
    {
        std::ofstream off(dir.file("tet.off"));
        off << "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
    }
    for (const std::string& args :
         {"improve " + dir.file("tet.off") + " -o " + dir.file("out.off") + " --coarsen nan",
          "tetmesh " + dir.file("tet.off") + " -o " + dir.file("out.vtu") + " --max-volume nan",
          "voxelize " + dir.file("tet.off") + " -o " + dir.file("out.vdb") + " --voxel-size nan"}) {
        SCOPED_TRACE(args);
        const CommandResult r = runMyomesh(args + " --quiet");
        EXPECT_EQ(r.exitCode, 1) << r.err;
        EXPECT_NE(r.err.find("not a finite number"), std::string::npos) << r.err;
    }
    EXPECT_FALSE(fileExists(dir.file("out.off")));
    EXPECT_FALSE(fileExists(dir.file("out.vtu")));
}

TEST(CliBadInputs, InsideOutSurfaceIsRejectedByTetmesh)
{
    ScratchDir dir;
    {
        // The tetrahedron of the test above with every triangle reversed: closed, consistent, inside out.
        std::ofstream off(dir.file("inverted.off"));
        off << "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 3 1\n3 0 2 3\n3 1 3 2\n";
    }
    const CommandResult r = runMyomesh("tetmesh " + dir.file("inverted.off") + " -o " + dir.file("out.vtu") + " --quiet");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.err.find("inside out"), std::string::npos) << r.err;
    EXPECT_FALSE(fileExists(dir.file("out.vtu")));
}
