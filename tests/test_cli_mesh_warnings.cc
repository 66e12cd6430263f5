// The mesh stages' warnings through the CLI: on stderr, in --json's "warnings", and exit 1
// under --strict (quality of a mesh with a flipped triangle, improve of the GAMer
// T-tubule, tetmesh with a dihedral bound it misses).
#include "mesh/mesh_file.h"
#include "mesh/shape_meshes.h"
#include "test_support.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <utility>

using namespace myomesh;
using test::runMyomesh;

namespace {

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

TEST(CliMeshWarnings, QualityOfAFlippedTriangleWarnsAndStrictFails)
{
    test::ScratchDir dir;
    TriangleMesh mesh = sphereMesh(Vec3(0, 0, 0), 100, 3);
    std::swap(mesh.triangles[17][1], mesh.triangles[17][2]);
    const std::string path = dir.file("flipped.off");
    writeMesh(path, mesh);

    const test::CommandResult plain = runMyomesh("quality '" + path + "' --json");
    ASSERT_EQ(plain.exitCode, 0) << plain.err;
    const std::string expected = "myomesh: warning: " + path + ": 3 inconsistently oriented edges";
    EXPECT_TRUE(contains(plain.err, expected)) << plain.err;
    const nlohmann::json j = nlohmann::json::parse(plain.out);
    EXPECT_EQ(j["quality"]["inconsistent_edges"], 3u);
    ASSERT_EQ(j["warnings"].size(), 1u);
    EXPECT_EQ(j["warnings"][0]["subject"], path);
    EXPECT_TRUE(contains(j["warnings"][0]["message"].get<std::string>(), "not meaningful"));

    const test::CommandResult strict = runMyomesh("quality '" + path + "' --json --strict");
    EXPECT_EQ(strict.exitCode, 1) << strict.err;
    EXPECT_TRUE(contains(strict.err, expected)) << strict.err;
    EXPECT_TRUE(contains(strict.err, "--strict")) << strict.err;
    const nlohmann::json js = nlohmann::json::parse(strict.out);
    ASSERT_EQ(js["warnings"].size(), 1u);
    EXPECT_TRUE(contains(js["warnings"][0]["message"].get<std::string>(), "3 inconsistently oriented edges"));

    // The mesh as it was: no warning, and --strict passes.
    writeMesh(path, sphereMesh(Vec3(0, 0, 0), 100, 3));
    const test::CommandResult clean = runMyomesh("quality '" + path + "' --json --strict");
    EXPECT_EQ(clean.exitCode, 0) << clean.err;
    EXPECT_TRUE(nlohmann::json::parse(clean.out)["warnings"].empty());
}

TEST(CliMeshWarnings, ImproveOfTheTTubuleSaysTheAreaIsLost)
{
    const std::string data = test::sharedDataDir();
    if (data.empty() || !test::fileExists(data + "/mesh/single-TT.off")) GTEST_SKIP() << "no shared data";
    test::ScratchDir dir;
    const std::string in = data + "/mesh/single-TT.off", out = dir.file("improved.off");
    const test::CommandResult r = runMyomesh("improve '" + in + "' -o '" + out + "' --json --strict");
    EXPECT_EQ(r.exitCode, 1) << r.err;
    EXPECT_TRUE(test::fileExists(out)); // the result is written: the warning is about it
    EXPECT_TRUE(contains(r.err, "myomesh: warning: " + in + ": membrane area changed by -9.")) << r.err;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    ASSERT_EQ(j["warnings"].size(), 1u);
    const std::string message = j["warnings"][0]["message"];
    EXPECT_TRUE(contains(message, "9956 -> " + std::to_string(j["after"]["triangles"].get<std::size_t>()) + " triangles"))
        << message;
    const double change = j["after"]["area"].get<double>() / j["before"]["area"].get<double>() - 1.0;
    EXPECT_NEAR(change, -0.094, 0.005);
}

TEST(CliMeshWarnings, TetmeshBelowItsDihedralBound)
{
    test::ScratchDir dir;
    const std::string in = dir.file("sphere.off"), out = dir.file("sphere.vtu");
    writeMesh(in, sphereMesh(Vec3(0, 0, 0), 400, 3));
    const test::CommandResult r = runMyomesh("tetmesh '" + in + "' -o '" + out + "' --min-dihedral 18 --json --strict");
    EXPECT_EQ(r.exitCode, 1) << r.err;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    const std::size_t below = j["below_min_dihedral"]["tetrahedra"];
    ASSERT_GT(below, 0u);
    EXPECT_EQ(j["below_min_dihedral"]["bound_deg"], 18.0);
    EXPECT_EQ(j["smoothing"]["remaining_below"], below);
    ASSERT_EQ(j["warnings"].size(), 1u);
    EXPECT_EQ(j["warnings"][0]["subject"], out);
    EXPECT_TRUE(contains(j["warnings"][0]["message"].get<std::string>(),
                         std::to_string(below) + " of " + std::to_string(j["tetrahedra"].get<std::size_t>()) +
                             " tetrahedra have dihedral angles below the bound of 18 deg"));
    // The default bound of 5 degrees is met: no warning.
    const test::CommandResult met = runMyomesh("tetmesh '" + in + "' -o '" + out + "' --json --strict");
    EXPECT_EQ(met.exitCode, 0) << met.err;
    EXPECT_EQ(nlohmann::json::parse(met.out)["below_min_dihedral"]["tetrahedra"], 0u);
}

} // namespace
