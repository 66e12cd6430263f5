// Every writer on a full disk: exit 1, a message naming the file, the destination as it was
// and no temporary file left. The full disk is a file-size limit (RLIMIT_FSIZE through
// bash's ulimit, SIGXFSZ ignored): writes past it fail with EFBIG, as they fail with ENOSPC
// on a full filesystem, and no root or mount is needed.
#include "test_support.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

using namespace myomesh::test;
namespace fs = std::filesystem;

namespace {

/// Runs `myomesh ARGS` with writes limited to \p kib KiB per file.
CommandResult runWithFileSizeLimit(const std::string& args, int kib)
{
    return runShell("bash -c \"trap '' XFSZ; ulimit -f " + std::to_string(kib) + "; exec '" + MYOMESH_BINARY + "' " +
                    args + "\"");
}

/// The fixture's inputs, made once: a small EM phantom, its labels and a closed surface.
class FullDisk : public ::testing::Test {
protected:
    static void SetUpTestSuite()
    {
        inputs_ = new ScratchDir;
        const CommandResult p = runMyomesh("phantom em --out " + inputs_->path() + " --seed 2 --quiet");
        ASSERT_EQ(p.exitCode, 0) << p.err;
        const CommandResult s = runMyomesh("pack " + inputs_->file("labels.vdb") + " --label 1 -o " +
                                           inputs_->file("tt.pqr") + " --quiet");
        ASSERT_EQ(s.exitCode, 0) << s.err;
        const CommandResult d = runMyomesh("density " + inputs_->file("tt.pqr") + " -o " + inputs_->file("tt.vdb") +
                                           " --quiet");
        ASSERT_EQ(d.exitCode, 0) << d.err;
        const CommandResult m = runMyomesh("surface " + inputs_->file("tt.vdb") + " -o " + inputs_->file("tt.off") +
                                           " --quiet");
        ASSERT_EQ(m.exitCode, 0) << m.err;
    }
    static void TearDownTestSuite()
    {
        delete inputs_;
        inputs_ = nullptr;
    }

    /// Runs a command that writes \p output under an 8 KiB limit and checks the contract.
    void expectFullDiskError(const std::string& command, const std::string& output)
    {
        SCOPED_TRACE(command);
        const std::string old = "the file as it was\n";
        std::ofstream(output, std::ios::binary) << old;
        const CommandResult r = runWithFileSizeLimit(command + " --quiet", 8);
        EXPECT_EQ(r.exitCode, 1) << r.out << r.err;
        EXPECT_NE(r.err.find("myomesh: error: " + output + ": cannot write"), std::string::npos) << r.err;
        EXPECT_EQ(readFileBytes(output), old);
        EXPECT_EQ(temporaryFilesIn(fs::path(output).parent_path().string()).size(), 0u);
    }

    static ScratchDir* inputs_;
    ScratchDir out_;
};

ScratchDir* FullDisk::inputs_ = nullptr;

} // namespace

TEST_F(FullDisk, VolumeWriters)
{
    for (const char* ext : {".vdb", ".mrc", ".tif", ".raw"})
        expectFullDiskError("convert " + inputs_->file("image.mrc") + " " + out_.file(std::string("image") + ext),
                            out_.file(std::string("image") + ext));
}

TEST_F(FullDisk, MeshWriters)
{
    for (const char* ext : {".off", ".obj", ".ply", ".stl", ".vtk", ".mdl"})
        expectFullDiskError("convert " + inputs_->file("tt.off") + " " + out_.file(std::string("tt") + ext),
                            out_.file(std::string("tt") + ext));
}

TEST_F(FullDisk, ModelAndSegmentationWriters)
{
    expectFullDiskError("pack " + inputs_->file("labels.vdb") + " --label 1 -o " + out_.file("tt.pqr"),
                        out_.file("tt.pqr"));
    expectFullDiskError("density " + inputs_->file("tt.pqr") + " -o " + out_.file("density.vdb"),
                        out_.file("density.vdb"));
    expectFullDiskError("enhance " + inputs_->file("image.mrc") + " -o " + out_.file("enhanced.vdb"),
                        out_.file("enhanced.vdb"));
}

TEST_F(FullDisk, TetrahedralMeshWriters)
{
    for (const char* ext : {".vtu", ".msh", ".xml", ".mcsf"})
        expectFullDiskError("tetmesh " + inputs_->file("tt.off") + " -o " + out_.file(std::string("tt") + ext) +
                                " --bound-sphere 2 --hole 1",
                            out_.file(std::string("tt") + ext));
}

TEST_F(FullDisk, JsonOnStdoutThatCannotBeWrittenIsAnError)
{
    // --json into /dev/full (every write fails with ENOSPC): not exit 0 with a lost report.
    const CommandResult r = runShell("'" + std::string(MYOMESH_BINARY) + "' quality " + inputs_->file("tt.off") +
                                     " --json --quiet > /dev/full");
    EXPECT_EQ(r.exitCode, 1) << r.err;
    EXPECT_NE(r.err.find("myomesh: error: (stdout): cannot write"), std::string::npos) << r.err;
}
