// Orientation through the CLI: `quality` gives no volume for a mesh whose triangles are not
// consistently oriented (null in --json, "n/a" in the text, with the reason), and `improve
// --reorient` orients it first, consistently and outward, and improves it.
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

/// A sphere, inside out as a whole, with every third triangle turned back again.
TriangleMesh scrambledSphere()
{
    TriangleMesh mesh = sphereMesh(Vec3(0, 0, 0), 100, 3);
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
        if (t % 3 != 0) std::swap(mesh.triangles[t][1], mesh.triangles[t][2]);
    return mesh;
}

TEST(CliOrient, QualityGivesNoVolumeForAnInconsistentMesh)
{
    test::ScratchDir dir;
    const std::string path = dir.file("scrambled.off");
    writeMesh(path, scrambledSphere());
    const test::CommandResult json = runMyomesh("quality '" + path + "' --json");
    ASSERT_EQ(json.exitCode, 0) << json.err;
    const nlohmann::json j = nlohmann::json::parse(json.out);
    EXPECT_GT(j["quality"]["inconsistent_edges"].get<int>(), 100);
    EXPECT_TRUE(j["quality"]["volume"].is_null()) << j.dump();
    EXPECT_TRUE(contains(j["quality"]["volume_unavailable"].get<std::string>(), "improve --reorient"));
    const test::CommandResult text = runMyomesh("quality '" + path + "'");
    ASSERT_EQ(text.exitCode, 0) << text.err;
    EXPECT_TRUE(contains(text.err, "volume n/a (triangles not consistently oriented")) << text.err;
}

TEST(CliOrient, ImproveReorientFixesTheOrientationFirst)
{
    test::ScratchDir dir;
    const std::string path = dir.file("scrambled.off"), out = dir.file("fixed.off");
    writeMesh(path, scrambledSphere());
    // Without --reorient improve refuses the mesh.
    EXPECT_NE(runMyomesh("improve '" + path + "' -o '" + out + "' --quiet").exitCode, 0);
    const test::CommandResult r = runMyomesh("improve '" + path + "' -o '" + out + "' --reorient --json");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_TRUE(contains(r.err, "reoriented " + path + ": ")) << r.err;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["before"]["inconsistent_edges"], 0);
    EXPECT_GT(j["before"]["volume"].get<double>(), 0.0); // outward
    const test::CommandResult q = runMyomesh("quality '" + out + "' --json");
    ASSERT_EQ(q.exitCode, 0) << q.err;
    const nlohmann::json after = nlohmann::json::parse(q.out)["quality"];
    EXPECT_EQ(after["inconsistent_edges"], 0);
    EXPECT_NEAR(after["volume"].get<double>(), 4.0 / 3.0 * M_PI * 1e6, 0.02 * 4.0 / 3.0 * M_PI * 1e6);
}

} // namespace
