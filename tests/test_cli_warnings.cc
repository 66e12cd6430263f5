// Doubtful results say so: the plausibility warnings of segmentation, skeletons and sheet
// packings on inputs the recipes do not fit (a microtubule tomogram read as a dyad, a yeast
// stack whose default contrast enhancement lifts the cytoplasm), none on the phantoms the
// recipes do fit, and --strict turning a warning into exit 1 before any mesh is made.
#include "test_support.h"

#include "io/volume_file.h"
#include "segment/segmentation_warnings.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <functional>
#include <random>

using namespace myomesh::test;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

json parse(const CommandResult& r)
{
    json j = json::parse(r.out, nullptr, false);
    return j.is_discarded() ? json() : j;
}

/// Whether one of \p warnings (a --json "warnings" list) has \p subject and \p text in its message.
bool hasWarning(const json& warnings, const std::string& subject, const std::string& text)
{
    for (const json& w : warnings)
        if (w.value("subject", "").find(subject) != std::string::npos &&
            w.value("message", "").find(text) != std::string::npos)
            return true;
    return false;
}

} // namespace

TEST(Warnings, LabelPiecesAreFaceConnected)
{
    openvdb::initialize();
    openvdb::Int32Grid labels(0);
    auto a = labels.getAccessor();
    for (int i = 0; i < 10; ++i) a.setValueOn(openvdb::Coord(i, 0, 0), 2); // a rod of 10
    a.setValueOn(openvdb::Coord(20, 20, 20), 2);                            // a speck
    a.setValueOn(openvdb::Coord(21, 21, 20), 2);                            // diagonal: another speck
    a.setValueOn(openvdb::Coord(0, 1, 0), 1);                               // another label
    const std::vector<std::uint64_t> pieces = myomesh::labelPieceSizes(labels, 2);
    EXPECT_EQ(pieces, (std::vector<std::uint64_t>{10, 1, 1}));
}

TEST(Warnings, EmDyadPhantomSegmentsWithoutWarnings)
{
    for (int seed : {1, 3}) {
        SCOPED_TRACE(seed);
        ScratchDir dir;
        ASSERT_EQ(runMyomesh("phantom em --out " + dir.path() + " --seed " + std::to_string(seed) + " --quiet").exitCode, 0);
        ASSERT_EQ(runMyomesh("preprocess " + dir.file("image.mrc") + " -o " + dir.file("pre.vdb") + " --quiet").exitCode, 0);
        const CommandResult fitted = runMyomesh("segment " + dir.file("pre.vdb") + " --preset em-dyad --fit-image " +
                                                dir.file("image.mrc") + " -o " + dir.file("labels.vdb") + " --json --quiet --strict");
        EXPECT_EQ(fitted.exitCode, 0) << fitted.err;
        EXPECT_EQ(parse(fitted)["warnings"], json::array()) << fitted.out;
        // Without the fit the recipe's rules are not fitted to the tomogram: said, not silent.
        const CommandResult unfitted = runMyomesh("segment " + dir.file("image.mrc") + " --preset em-dyad -o " +
                                                  dir.file("raw_labels.vdb") + " --json --quiet");
        EXPECT_EQ(unfitted.exitCode, 0) << unfitted.err;
        EXPECT_TRUE(hasWarning(parse(unfitted)["warnings"], "--fit-image", "not fitted")) << unfitted.out;
        EXPECT_NE(unfitted.err.find("myomesh: warning: --fit-image:"), std::string::npos) << unfitted.err;
    }
}

TEST(Warnings, LmPhantomNetworkWithoutWarnings)
{
    for (int seed : {1, 4}) {
        SCOPED_TRACE(seed);
        ScratchDir dir;
        ASSERT_EQ(runMyomesh("phantom lm --out " + dir.path() + " --seed " + std::to_string(seed) + " --quiet").exitCode, 0);
        ASSERT_EQ(runMyomesh("preprocess " + dir.file("image.tif") + " -o " + dir.file("pre.vdb") + " --quiet").exitCode, 0);
        const CommandResult seg = runMyomesh("segment " + dir.file("pre.vdb") + " --auto-seeds --classes background,ttubule -o " +
                                             dir.file("labels.vdb") + " --json --quiet --strict");
        EXPECT_EQ(seg.exitCode, 0) << seg.err;
        const CommandResult skel = runMyomesh("skeleton " + dir.file("labels.vdb") + " --label 2 -o " + dir.file("skel.vdb") +
                                              " --json --quiet --strict");
        EXPECT_EQ(skel.exitCode, 0) << skel.err;
        EXPECT_EQ(parse(skel)["warnings"], json::array()) << skel.out;
    }
}

TEST(Warnings, MicrotubuleTomogramIsNotADyad)
{
    const std::string data = sharedDataDir();
    if (data.empty()) GTEST_SKIP() << "../shared/data is absent";
    const std::string mt = data + "/cryoet/13pf_MT.tif";
    ScratchDir dir;
    // With --strict the run stops at the segmentation: no mesh is made from it.
    const CommandResult r = runMyomesh("run --preset em-dyad " + mt + " -o " + dir.file("run") + " --quiet --strict");
    EXPECT_EQ(r.exitCode, 1) << r.err;
    EXPECT_NE(r.err.find("stage segment: --strict:"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("myomesh: warning: stage segment: ttubule:"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir.file("run/ttubule.off")));
    EXPECT_FALSE(fs::exists(dir.file("run/ttubule.pqr")));
    std::ifstream in(dir.file("run/manifest.json"));
    const json manifest = json::parse(in, nullptr, false);
    ASSERT_FALSE(manifest.is_discarded());
    EXPECT_TRUE(hasWarning(manifest["warnings"], "ttubule", "of the image")) << manifest["warnings"];
    EXPECT_TRUE(hasWarning(manifest["warnings"], "jsr", "pieces")) << manifest["warnings"];
    std::ifstream report(dir.file("run/report.md"));
    const std::string text((std::istreambuf_iterator<char>(report)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("## Warnings"), std::string::npos);
    EXPECT_NE(text.find("**segment** (ttubule)"), std::string::npos) << text.substr(0, 2000);
}

TEST(Warnings, YeastStackWithDefaultContrastEnhancementIsMostlyForeground)
{
    const std::string data = sharedDataDir();
    if (data.empty()) GTEST_SKIP() << "../shared/data is absent";
    ScratchDir dir;
    ASSERT_EQ(runMyomesh("preprocess " + data + "/lm/yeast-mito-01.tif --voxel-size 56,56,200 -o " + dir.file("pre.vdb") +
                         " --quiet")
                  .exitCode,
              0);
    const CommandResult seg = runMyomesh("segment " + dir.file("pre.vdb") + " --auto-seeds --classes background,ttubule -o " +
                                         dir.file("labels.vdb") + " --json --quiet");
    ASSERT_EQ(seg.exitCode, 0) << seg.err;
    EXPECT_TRUE(hasWarning(parse(seg)["warnings"], "ttubule", "of the image")) << seg.out;
    const CommandResult skel = runMyomesh("skeleton " + dir.file("labels.vdb") + " --label 2 -o " + dir.file("skel.vdb") +
                                          " --json --quiet");
    ASSERT_EQ(skel.exitCode, 0) << skel.err;
    EXPECT_TRUE(hasWarning(parse(skel)["warnings"], "labels.vdb", "um per um^3")) << skel.out;
    // --strict: the same command exits 1, after its outputs are written.
    const CommandResult strict = runMyomesh("skeleton " + dir.file("labels.vdb") + " --label 2 -o " + dir.file("skel2.vdb") +
                                            " --quiet --strict");
    EXPECT_EQ(strict.exitCode, 1);
    EXPECT_NE(strict.err.find("myomesh: error: --strict: 1 warning"), std::string::npos) << strict.err;
}

TEST(Warnings, ReadersSayWhenTheyGuess)
{
    // A VDB of two grids (the first is read), and one whose 0.5 voxel states no units (0.5 um,
    // most likely, read as 0.5 nm): warnings in --json and on stderr, exit 1 with --strict.
    openvdb::initialize();
    ScratchDir dir;
    auto first = openvdb::FloatGrid::create(0.0f), second = openvdb::FloatGrid::create(0.0f);
    first->setName("density");
    second->setName("labels");
    first->tree().setValue(openvdb::Coord(0, 0, 0), 1.0f);
    second->tree().setValue(openvdb::Coord(1, 0, 0), 2.0f);
    openvdb::io::File(dir.file("two.vdb")).write({first, second});
    auto tiny = openvdb::FloatGrid::create(0.0f);
    tiny->setName("density");
    tiny->setTransform(openvdb::math::Transform::createLinearTransform(0.05));
    tiny->tree().setValue(openvdb::Coord(0, 0, 0), 1.0f);
    openvdb::io::File(dir.file("um.vdb")).write({tiny});
    const std::pair<std::string, std::string> cases[] = {{"two.vdb", "holds 2 grids ('density', 'labels'); reading the first"},
                                                         {"um.vdb", "states no units and its voxel is 0.05"}};
    for (const auto& [name, text] : cases) {
        const CommandResult r = runMyomesh("info '" + dir.file(name) + "' --json");
        ASSERT_EQ(r.exitCode, 0) << r.err;
        EXPECT_TRUE(hasWarning(parse(r)["warnings"], dir.file(name), text)) << r.out;
        EXPECT_NE(r.err.find("warning: " + dir.file(name)), std::string::npos) << r.err;
        EXPECT_EQ(runMyomesh("info '" + dir.file(name) + "' --strict --quiet").exitCode, 1) << name;
    }
    // A file that states what it holds: nothing to say.
    tiny->insertMeta("units", openvdb::StringMetadata("um"));
    openvdb::io::File(dir.file("stated.vdb")).write({tiny});
    const CommandResult stated = runMyomesh("info '" + dir.file("stated.vdb") + "' --json --quiet");
    ASSERT_EQ(stated.exitCode, 0) << stated.err;
    EXPECT_EQ(parse(stated)["warnings"], json::array()) << stated.out;
}

TEST(Warnings, LmNetworkOnStacksWithoutANetwork)
{
    // Issue 24's bad inputs: Poisson noise around a constant (no network at all), a flat field
    // with a little noise, and a saturated stack. Noise gives warnings (and with --strict the
    // run stops before any mesh), never a silent network; a constant stack is an error
    // naming the file.
    openvdb::initialize();
    ScratchDir dir;
    std::mt19937 random(5);
    auto stack = [&](const std::string& name, const std::function<float()>& sample) {
        openvdb::FloatGrid grid(0.0f);
        grid.setTransform(openvdb::math::Transform::createLinearTransform(59.0));
        auto a = grid.getAccessor();
        for (int z = 0; z < 24; ++z)
            for (int y = 0; y < 64; ++y)
                for (int x = 0; x < 96; ++x) a.setValueOn(openvdb::Coord(x, y, z), sample());
        myomesh::writeVolume(grid, dir.file(name));
        return dir.file(name);
    };
    std::poisson_distribution<int> poisson100(100), poisson5(5);
    const std::string noise = stack("noise.tif", [&] { return float(poisson100(random)); });
    const std::string flat = stack("flat.tif", [&] { return float(500 + poisson5(random)); });
    const std::string saturated = stack("saturated.tif", [] { return 65535.0f; });
    for (const std::string& input : {noise, flat}) {
        SCOPED_TRACE(input);
        const std::string out = dir.file(fs::path(input).stem().string());
        const CommandResult r = runMyomesh("run --preset lm-network " + input + " -o " + out + " --quiet --strict");
        EXPECT_EQ(r.exitCode, 1) << r.err;
        EXPECT_NE(r.err.find(": --strict:"), std::string::npos) << r.err;
        EXPECT_FALSE(fs::exists(out + "/network.off"));
        std::ifstream in(out + "/manifest.json");
        const json manifest = json::parse(in, nullptr, false);
        ASSERT_FALSE(manifest.is_discarded());
        // The segmentation's foreground share, or the network length per volume, or both.
        EXPECT_TRUE(hasWarning(manifest["warnings"], "ttubule", "of the image") ||
                    hasWarning(manifest["warnings"], "labels.vdb", "um per um^3"))
            << manifest["warnings"];
    }
    const CommandResult r = runMyomesh("run --preset lm-network " + saturated + " -o " + dir.file("saturated") + " --quiet");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.err.find("preprocessed.vdb: the volume is constant"), std::string::npos) << r.err;
}
