// compare-network: length recall and precision, matched tips and junctions, distributions and
// Betti numbers of a network against a reference, on networks whose answers are known, and on
// the LM phantom's true labels against its truth.
#include "core/error.h"
#include "skeleton/compare_network.h"
#include "test_support.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fstream>

using namespace myomesh;
using namespace myomesh::test;
using openvdb::Vec3d;

namespace {

/// A plus: four straight arms of \p arm nm from a junction at the origin, in the xy plane,
/// the first \p arms of them (x+, y+, x-, y-), each a polyline of points every 10 nm.
Network plus(double arm, int arms = 4, const Vec3d& shift = Vec3d(0.0))
{
    Network net;
    net.nodes.push_back({shift, arms >= 3 ? Network::NodeKind::Junction : Network::NodeKind::Other});
    const Vec3d directions[] = {Vec3d(1, 0, 0), Vec3d(0, 1, 0), Vec3d(-1, 0, 0), Vec3d(0, -1, 0)};
    for (int k = 0; k < arms; ++k) {
        net.nodes.push_back({shift + directions[k] * arm, Network::NodeKind::Tip});
        Network::Branch b;
        b.node0 = 0;
        b.node1 = k + 1;
        for (double t = 0; t <= arm + 1e-9; t += 10) b.pointsNm.push_back(shift + directions[k] * t);
        b.lengthNm = arm;
        net.branches.push_back(b);
    }
    return net;
}

TEST(CompareNetwork, IdenticalNetworksMatchCompletely)
{
    const Network a = plus(1000);
    const NetworkComparison c = compareNetworks(a, a);
    EXPECT_DOUBLE_EQ(c.lengthRecall, 1.0);
    EXPECT_DOUBLE_EQ(c.lengthPrecision, 1.0);
    EXPECT_EQ(c.tipsMatched, 4u);
    EXPECT_EQ(c.junctionsMatched, 1u);
    EXPECT_DOUBLE_EQ(c.branchCountRatio, 1.0);
    EXPECT_DOUBLE_EQ(c.lengthWassersteinNm, 0.0);
    EXPECT_DOUBLE_EQ(c.lengthKolmogorovSmirnov, 0.0);
    EXPECT_EQ(c.skeleton.b0, 1);
    EXPECT_EQ(c.skeleton.b1, 0);
    // Half the length along x (0-30 degrees), half along y (60-90).
    EXPECT_NEAR(c.reference.orientationPercent[0], 50.0, 1e-9);
    EXPECT_NEAR(c.reference.orientationPercent[2], 50.0, 1e-9);
}

TEST(CompareNetwork, AMissingArmCostsItsShareOfTheRecall)
{
    // Three arms of four found: recall 3/4 (less the tolerance's reach into the fourth arm
    // from the junction), precision 1, three tips matched, the junction still a junction.
    const double arm = 2000, tolerance = 300;
    CompareNetworkOptions o;
    o.toleranceNm = tolerance;
    const NetworkComparison c = compareNetworks(plus(arm, 3), plus(arm, 4), o);
    EXPECT_NEAR(c.lengthRecall, (3 * arm + tolerance) / (4 * arm), 0.005);
    EXPECT_DOUBLE_EQ(c.lengthPrecision, 1.0);
    EXPECT_EQ(c.tipsMatched, 3u);
    EXPECT_EQ(c.junctionsMatched, 1u);
    EXPECT_DOUBLE_EQ(c.branchCountRatio, 0.75);
    EXPECT_NEAR(c.totalLengthRatio, 0.75, 1e-12);
}

TEST(CompareNetwork, ToleranceDecidesWhatMatches)
{
    // The same plus moved out of its plane by 0.5 and 1.5 tolerances.
    for (const auto& [offset, expected] : {std::pair{150.0, 1.0}, std::pair{450.0, 0.0}}) {
        const NetworkComparison c = compareNetworks(plus(1000, 4, Vec3d(0, 0, offset)), plus(1000));
        EXPECT_DOUBLE_EQ(c.lengthRecall, expected) << offset;
        EXPECT_DOUBLE_EQ(c.lengthPrecision, expected) << offset;
        EXPECT_EQ(c.tipsMatched, expected > 0 ? 4u : 0u) << offset;
    }
    // Branch lengths 10 % long everywhere: the Wasserstein distance is 10 % of the length.
    Network longer = plus(1000);
    for (auto& b : longer.branches) b.lengthNm *= 1.1;
    EXPECT_NEAR(compareNetworks(longer, plus(1000)).lengthWassersteinNm, 100.0, 1e-9);
    CompareNetworkOptions zero;
    zero.toleranceNm = 0;
    EXPECT_THROW(compareNetworks(longer, plus(1000), zero), Error);
}

TEST(CompareNetwork, ReadsSwcInItsUnit)
{
    ScratchDir dir;
    {
        std::ofstream f(dir.file("um.swc"));
        f << "# a Y in um\n1 1 0 0 0 0.1 -1\n2 0 1 0 0 0.1 1\n3 0 2 0 0 0.1 2\n4 0 3 1 0 0.1 3\n5 0 3 -1 0 0.1 3\n";
    }
    const Network y = readNetwork(dir.file("um.swc"));
    ASSERT_EQ(y.branches.size(), 3u); // tip -> fork, fork -> two tips
    EXPECT_EQ(y.nodes.size(), 4u);
    double total = 0;
    for (const auto& b : y.branches) total += b.lengthNm;
    EXPECT_NEAR(total, 2000 + 2 * std::sqrt(2.0) * 1000, 1e-6); // um -> nm
    EXPECT_NEAR(readNetwork(dir.file("um.swc"), 1.0).branches[0].lengthNm, 2.0, 1e-9);
    {
        std::ofstream f(dir.file("bad.swc"));
        f << "1 1 0 0 0 0.1 -1\n2 0 1 0 0 0.1 7\n";
    }
    try {
        readNetwork(dir.file("bad.swc"));
        ADD_FAILURE() << "no error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("bad.swc"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("parent 7"), std::string::npos) << e.what();
    }
}

TEST(CliCompareNetwork, TrueLabelsOfTheLmPhantomAgainstTheirTruth)
{
    // The skeleton of the phantom's true labels (no image model in between) lies on the
    // truth: recall and precision at 300 nm >= 0.99, the Betti numbers of the truth, two
    // seeds; the truth against itself is a perfect score.
    for (unsigned seed : {1u, 2u}) {
        ScratchDir dir;
        ASSERT_EQ(runMyomesh("phantom lm --out " + dir.file("lm") + " --dims 96,64,32 --seed " + std::to_string(seed) + " -q").exitCode, 0);
        ASSERT_EQ(runMyomesh("skeleton " + dir.file("lm/labels.vdb") + " -o " + dir.file("skeleton.vdb") + " --graph " +
                             dir.file("graph.json") + " -q")
                      .exitCode,
                  0);
        const CommandResult r = runMyomesh("compare-network " + dir.file("graph.json") + " " + dir.file("lm/truth.json") + " --json");
        ASSERT_EQ(r.exitCode, 0) << r.err;
        const auto j = nlohmann::json::parse(r.out);
        EXPECT_GE(j["length_recall"].get<double>(), 0.99) << r.out;
        EXPECT_GE(j["length_precision"].get<double>(), 0.99) << r.out;
        EXPECT_EQ(j["skeleton"]["betti"], j["reference"]["betti"]) << r.out;
        std::ifstream truthFile(dir.file("lm/truth.json"));
        const auto truth = nlohmann::json::parse(truthFile);
        EXPECT_EQ(j["reference"]["betti"], nlohmann::json::array({truth["components"], truth["independent_cycles"]}));
        EXPECT_NEAR(j["reference"]["total_length_nm"].get<double>(), truth["total_length_nm"].get<double>(), 1e-6);
        const CommandResult self = runMyomesh("compare-network " + dir.file("lm/truth.json") + " " + dir.file("lm/truth.json") + " --json");
        ASSERT_EQ(self.exitCode, 0) << self.err;
        EXPECT_EQ(nlohmann::json::parse(self.out)["length_recall"], 1.0);
        // Text on stdout without --json.
        const CommandResult text = runMyomesh("compare-network " + dir.file("graph.json") + " " + dir.file("lm/truth.json"));
        EXPECT_NE(text.out.find("length within 300 nm: recall"), std::string::npos) << text.out;
    }
    // run: the report scores the network whenever the input has a truth.
    {
        ScratchDir dir;
        ASSERT_EQ(runMyomesh("phantom lm --out " + dir.file("lm") + " --dims 96,64,32 --seed 3 -q").exitCode, 0);
        const CommandResult run = runMyomesh("run --preset lm-network " + dir.file("lm/image.tif") + " -o " + dir.file("run") + " -q");
        ASSERT_EQ(run.exitCode, 0) << run.err;
        std::ifstream manifestFile(dir.file("run/manifest.json"));
        const auto manifest = nlohmann::json::parse(manifestFile);
        const auto& network = manifest["key_numbers"]["against_truth"]["network"];
        ASSERT_TRUE(network.is_object()) << manifest["key_numbers"].dump();
        EXPECT_GT(network["length_recall"].get<double>(), 0.0);
        EXPECT_LE(network["length_recall"].get<double>(), 1.0);
        const std::string report = readFileBytes(dir.file("run/report.md"));
        EXPECT_NE(report.find("Network against the truth (`compare-network`, 300 nm): length recall"), std::string::npos) << report;
    }
    const CommandResult missing = runMyomesh("compare-network /nonexistent.json /nonexistent.json");
    EXPECT_EQ(missing.exitCode, 1);
    EXPECT_NE(missing.err.find("myomesh: error: /nonexistent.json: cannot open"), std::string::npos) << missing.err;
}

} // namespace
