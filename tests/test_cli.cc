// The command line contract (docs/cli.md): --version, --help, exit codes, error form,
// --json fields, conversions, and nothing left behind by a failed run.
#include "mesh/mesh_file.h"
#include "mesh/shape_meshes.h"
#include "mesh/surface_departure.h"
#include "mrc_test_files.h"
#include "test_support.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <fstream>
#include <map>

using namespace myomesh::test;

namespace {

std::string makeSmallMrc(const ScratchDir& dir)
{
    MrcSpec s;
    s.nx = 10; s.ny = 8; s.nz = 6;
    s.cellA[0] = 35; s.cellA[1] = 28; s.cellA[2] = 42; // 0.35 x 0.35 x 0.7 nm
    std::vector<float> v(480);
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = float(i % 17);
    const std::string path = dir.file("small.mrc");
    writeMrcFile(path, s, v);
    return path;
}

} // namespace

TEST(Cli, VersionHelpAndUsageErrors)
{
    CommandResult r = runMyomesh("--version");
    EXPECT_EQ(r.exitCode, 0);
    EXPECT_EQ(r.out.rfind("myomesh ", 0), 0u);
    EXPECT_EQ(runMyomesh("--help").exitCode, 0);
    EXPECT_EQ(runMyomesh("info --help").exitCode, 0);
    EXPECT_EQ(runMyomesh("").exitCode, 2);
    EXPECT_EQ(runMyomesh("frobnicate").exitCode, 2);
    EXPECT_EQ(runMyomesh("info").exitCode, 2);
    EXPECT_EQ(runMyomesh("phantom xx --out /tmp/x").exitCode, 2);
}

TEST(Cli, InfoJsonFields)
{
    ScratchDir dir;
    const std::string mrc = makeSmallMrc(dir);
    CommandResult r = runMyomesh("info '" + mrc + "' --json");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["dims"], nlohmann::json::array({10, 8, 6}));
    EXPECT_NEAR(j["voxel_size_nm"][2].get<double>(), 0.7, 1e-6);
    EXPECT_EQ(j["dtype"], "float32");
    EXPECT_EQ(j["min"].get<double>(), 0.0);
    EXPECT_EQ(j["max"].get<double>(), 16.0);
    EXPECT_EQ(j["active_voxels"].get<int>(), 480);
    EXPECT_TRUE(j.contains("mean"));

    r = runMyomesh("info '" + mrc + "' --json --voxel-size 2,3,4");
    ASSERT_EQ(r.exitCode, 0);
    EXPECT_EQ(nlohmann::json::parse(r.out)["voxel_size_nm"], nlohmann::json::array({2.0, 3.0, 4.0}));
    r = runMyomesh("info '" + mrc + "' --json --inactive-below 8");
    EXPECT_LT(nlohmann::json::parse(r.out)["active_voxels"].get<int>(), 480);
}

TEST(Cli, ErrorsNameTheFileAndExitOne)
{
    ScratchDir dir;
    CommandResult r = runMyomesh("info '" + dir.file("missing.mrc") + "'");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_EQ(r.err.rfind("myomesh: error: " + dir.file("missing.mrc") + ": ", 0), 0u) << r.err;

    r = runMyomesh("info '" + dir.file("x.xyz") + "'");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.err.find("unknown volume format"), std::string::npos);

    r = runMyomesh("info '" + makeSmallMrc(dir) + "' --voxel-size 0,1,1");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.err.find("--voxel-size"), std::string::npos);
}

TEST(Cli, ConvertBetweenFormatsKeepsValues)
{
    ScratchDir dir;
    const std::string mrc = makeSmallMrc(dir);
    for (const std::string ext : {"vdb", "mrc"}) {
        const std::string out = dir.file("c." + ext);
        CommandResult r = runMyomesh("convert '" + mrc + "' '" + out + "' --json --quiet");
        ASSERT_EQ(r.exitCode, 0) << r.err;
        EXPECT_EQ(nlohmann::json::parse(r.out)["output"], out);
        CommandResult i = runMyomesh("info '" + out + "' --json");
        ASSERT_EQ(i.exitCode, 0) << i.err;
        auto j = nlohmann::json::parse(i.out);
        EXPECT_EQ(j["dims"], nlohmann::json::array({10, 8, 6})) << ext;
        EXPECT_NEAR(j["voxel_size_nm"][0].get<double>(), 0.35, 1e-6);
        EXPECT_EQ(j["max"].get<double>(), 16.0);
        EXPECT_NEAR(j["mean"].get<double>(), nlohmann::json::parse(runMyomesh("info '" + mrc + "' --json").out)["mean"].get<double>(), 1e-9);
    }
}

TEST(Cli, FailedRunLeavesNoOutputAndKeepsExistingFiles)
{
    ScratchDir dir;
    const std::string mrc = makeSmallMrc(dir);
    CommandResult r = runMyomesh("convert '" + mrc + "' '" + dir.file("nofolder/out.vdb") + "'");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.err.find("does not exist"), std::string::npos) << r.err;

    { std::ofstream(dir.file("keep.mrc")) << "precious"; }
    MrcSpec s;
    s.truncateDataBy = 40;
    writeMrcFile(dir.file("cut.mrc"), s, std::vector<float>(24, 1.0f));
    r = runMyomesh("convert '" + dir.file("cut.mrc") + "' '" + dir.file("keep.mrc") + "'");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.err.find("cut.mrc: truncated"), std::string::npos) << r.err;
    std::ifstream in(dir.file("keep.mrc"));
    std::string content;
    in >> content;
    EXPECT_EQ(content, "precious");

    r = runMyomesh("convert '" + mrc + "' '" + dir.file("out.unknown") + "'");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_FALSE(fileExists(dir.file("out.unknown")));
}

TEST(Cli, ImproveReportsItsDepartureFromTheInput)
{
    // The departure both ways, as surfaceDeparture gives it for the two files (written with
    // round-trip digits), and the line on stderr.
    ScratchDir dir;
    myomesh::TriangleMesh sphere = myomesh::sphereMesh(myomesh::Vec3(0, 0, 0), 100, 4);
    for (std::size_t i = 0; i < sphere.vertices.size(); ++i) sphere.vertices[i] *= 1.0 + 0.004 * double(i % 5);
    myomesh::writeMesh(dir.file("in.off"), sphere);
    CommandResult r = runMyomesh("improve '" + dir.file("in.off") + "' -o '" + dir.file("out.off") + "' --coarsen --json");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out)["departure_nm"];
    const myomesh::TriangleMesh in = myomesh::readMesh(dir.file("in.off")), out = myomesh::readMesh(dir.file("out.off"));
    const myomesh::SurfaceDeparture forward = myomesh::surfaceDeparture(in, out), back = myomesh::surfaceDeparture(out, in);
    for (const auto& [key, d] : {std::pair{"input_to_result", forward}, std::pair{"result_to_input", back}}) {
        EXPECT_GT(d.max, 0.1) << key;
        EXPECT_NEAR(j[key]["mean"].get<double>(), d.mean, 1e-9 * d.max) << key;
        EXPECT_NEAR(j[key]["p99"].get<double>(), d.p99, 1e-9 * d.max) << key;
        EXPECT_NEAR(j[key]["max"].get<double>(), d.max, 1e-9 * d.max) << key;
    }
    r = runMyomesh("improve '" + dir.file("in.off") + "' -o '" + dir.file("out2.off") + "' --coarsen");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_NE(r.err.find("departure: input to result mean "), std::string::npos) << r.err;
}

TEST(Cli, PhantomWritesTheFileContract)
{
    ScratchDir dir;
    CommandResult r = runMyomesh("phantom em --out '" + dir.file("em") + "' --seed 3 --json --quiet");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["image"], dir.file("em") + "/image.mrc");
    EXPECT_EQ(j["truth"], dir.file("em") + "/truth.json");
    for (const char* f : {"image.mrc", "labels.vdb", "truth.json"}) EXPECT_TRUE(fileExists(dir.file("em/") + f)) << f;
    std::ifstream in(dir.file("em/truth.json"));
    auto truth = nlohmann::json::parse(in);
    EXPECT_EQ(truth["voxel_size_nm"], nlohmann::json::array({3.5, 3.5, 3.5}));
    std::vector<std::string> names;
    for (const auto& c : truth["classes"]) names.push_back(c["name"]);
    EXPECT_NE(std::find(names.begin(), names.end(), "ttubule"), names.end());
    EXPECT_NE(std::find(names.begin(), names.end(), "jsr"), names.end());

    // Labels convert to TIFF and back with the class labels intact.
    r = runMyomesh("convert '" + dir.file("em/labels.vdb") + "' '" + dir.file("labels.tif") + "' --quiet");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    r = runMyomesh("info '" + dir.file("labels.tif") + "' --json");
    auto info = nlohmann::json::parse(r.out);
    EXPECT_EQ(info["max"].get<double>(), 3.0);
    EXPECT_NEAR(info["voxel_size_nm"][2].get<double>(), 3.5, 1e-6);

    r = runMyomesh("phantom lm --out '" + dir.file("lm") + "' --json --quiet");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_TRUE(fileExists(dir.file("lm/image.tif")));
    EXPECT_EQ(runMyomesh("phantom em --out '" + dir.file("em") + "' --scale 0").exitCode, 1);
}

TEST(Cli, PreprocessThenSegmentTheEmPhantom)
{
    ScratchDir dir;
    ASSERT_EQ(runMyomesh("phantom em --out '" + dir.file("em") + "' --quiet").exitCode, 0);
    CommandResult r = runMyomesh("bilateral '" + dir.file("em/image.mrc") + "' -o '" + dir.file("b.vdb") + "' --json --quiet");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    auto b = nlohmann::json::parse(r.out);
    EXPECT_GT(b["sigma_range"].get<double>(), 0.0);
    EXPECT_LT(b["noise_sigma_output"].get<double>(), 0.5 * b["noise_sigma_input"].get<double>());

    r = runMyomesh("segment '" + dir.file("b.vdb") + "' --preset em-dyad -o '" + dir.file("labels.vdb") + "' --json --quiet");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    auto seg = nlohmann::json::parse(r.out);
    std::ifstream in(dir.file("em/truth.json"));
    auto truth = nlohmann::json::parse(in);
    std::map<std::string, double> trueVolume;
    for (const auto& c : truth["classes"]) trueVolume[c["name"]] = c["volume_nm3"];
    ASSERT_EQ(seg["classes"].size(), 2u);
    for (const auto& c : seg["classes"]) {
        const std::string name = c["name"];
        ASSERT_TRUE(name == "ttubule" || name == "jsr") << name;
        EXPECT_NEAR(c["volume_nm3"].get<double>(), trueVolume[name], 0.15 * trueVolume[name]) << name;
    }
    EXPECT_TRUE(fileExists(dir.file("labels.vdb")));
    // The thresholds fitted to the tomogram: both volumes within 2 % (docs/segmentation.md).
    r = runMyomesh("segment '" + dir.file("b.vdb") + "' --preset em-dyad --fit-image '" + dir.file("em/image.mrc") + "' -o '" +
                   dir.file("fitted.vdb") + "' --json --quiet");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    auto fitted = nlohmann::json::parse(r.out);
    ASSERT_TRUE(fitted.contains("blur_fit")) << r.out;
    EXPECT_TRUE(fitted["blur_fit"]["fitted"].get<bool>());
    EXPECT_NEAR(fitted["blur_fit"]["psf_sigma_nm"].get<double>(), 3.5, 0.7);
    EXPECT_EQ(fitted["blur_fit"]["rule_thresholds"]["jsr_max"], seg["thresholds"]["jsr_max"]);
    for (const auto& c : fitted["classes"]) {
        const std::string name = c["name"];
        EXPECT_NEAR(c["volume_nm3"].get<double>(), trueVolume[name], 0.02 * trueVolume[name]) << name;
    }
    // A fit image on other voxels is an error, and nothing is written.
    ASSERT_EQ(runMyomesh("convert '" + dir.file("em/image.mrc") + "' '" + dir.file("coarse.mrc") + "' --voxel-size 7 --quiet").exitCode, 0);
    r = runMyomesh("segment '" + dir.file("b.vdb") + "' --preset em-dyad --fit-image '" + dir.file("coarse.mrc") + "' -o '" +
                   dir.file("y.vdb") + "'");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.err.find("--fit-image"), std::string::npos) << r.err;
    EXPECT_FALSE(fileExists(dir.file("y.vdb")));
    // The fit belongs to the em-dyad recipe: elsewhere the options are errors, not ignored.
    r = runMyomesh("segment '" + dir.file("b.vdb") + "' --auto-seeds --fit-image '" + dir.file("em/image.mrc") + "' -o '" +
                   dir.file("y.vdb") + "'");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.err.find("--fit-image"), std::string::npos) << r.err;
    r = runMyomesh("segment '" + dir.file("b.vdb") + "' --preset em-dyad --psf-sigma 3.5 -o '" + dir.file("y.vdb") + "'");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.err.find("--psf-sigma"), std::string::npos) << r.err;
    EXPECT_FALSE(fileExists(dir.file("y.vdb")));
    EXPECT_EQ(runMyomesh("segment '" + dir.file("b.vdb") + "' -o '" + dir.file("x.vdb") + "'").exitCode, 1);
    EXPECT_FALSE(fileExists(dir.file("x.vdb")));
    EXPECT_EQ(runMyomesh("diffuse '" + dir.file("b.vdb") + "' -o '" + dir.file("d.vdb") + "' --iterations 0").exitCode, 1);
    EXPECT_FALSE(fileExists(dir.file("d.vdb")));
}

TEST(Cli, SkeletonOfTheLmPhantomMatchesItsTruth)
{
    ScratchDir dir;
    ASSERT_EQ(runMyomesh("phantom lm --out '" + dir.file("lm") + "' --seed 1 --quiet").exitCode, 0);
    CommandResult r = runMyomesh("skeleton '" + dir.file("lm/labels.vdb") + "' --label 1 -o '" + dir.file("skel.vdb") +
                                 "' --prune 250 --merge-junctions 250 --branches '" + dir.file("b.csv") +
                                 "' --swc '" + dir.file("s.swc") + "' --histograms '" + dir.file("h_") + "' --json --quiet");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    auto j = nlohmann::json::parse(r.out);
    std::ifstream in(dir.file("lm/truth.json"));
    auto truth = nlohmann::json::parse(in);
    EXPECT_NEAR(j["total_length_nm"].get<double>(), truth["total_length_nm"].get<double>(),
                0.03 * truth["total_length_nm"].get<double>());
    EXPECT_EQ(j["junctions"], truth["junctions"]);
    EXPECT_EQ(j["input_betti"], j["skeleton_betti"]);
    for (const char* f : {"skel.vdb", "b.csv", "s.swc", "h_orientation.svg", "h_length.csv"}) EXPECT_TRUE(fileExists(dir.file(f))) << f;

    // A grey-level image where a mask is expected.
    r = runMyomesh("skeleton '" + dir.file("lm/image.tif") + "' -o '" + dir.file("bad.vdb") + "'");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.err.find("grey-level"), std::string::npos) << r.err;
    EXPECT_FALSE(fileExists(dir.file("bad.vdb")));
}

TEST(Cli, RealTiffRoundTripThroughVdbKeepsValuesDimsAndVoxelSize)
{
    const std::string data = sharedDataDir();
    if (data.empty()) GTEST_SKIP() << "../shared/data is absent";
    ScratchDir dir;
    const std::string tif = data + "/cryoet/13pf_MT.tif";
    ASSERT_EQ(runMyomesh("convert '" + tif + "' '" + dir.file("mt.vdb") + "' --quiet").exitCode, 0);
    ASSERT_EQ(runMyomesh("convert '" + dir.file("mt.vdb") + "' '" + dir.file("mt.tif") + "' --dtype uint8 --quiet").exitCode, 0);
    auto a = nlohmann::json::parse(runMyomesh("info '" + tif + "' --json").out);
    auto b = nlohmann::json::parse(runMyomesh("info '" + dir.file("mt.tif") + "' --json").out);
    EXPECT_EQ(a["dims"], nlohmann::json::array({94, 206, 36}));
    EXPECT_EQ(b["dims"], a["dims"]);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(b["voxel_size_nm"][i].get<double>(), 1.052, 1e-6);
    EXPECT_EQ(b["dtype"], "uint8");
    for (const char* k : {"min", "max", "mean", "std"}) EXPECT_DOUBLE_EQ(b[k].get<double>(), a[k].get<double>()) << k;
}
