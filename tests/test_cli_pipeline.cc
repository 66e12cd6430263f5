// End-to-end tests of the program: the meshing subcommands chained by hand on the EM
// phantom, `run` with both presets on both phantoms against their truth (em-dyad on the LM
// phantom skips its jSR stages), stages skipped when a label is absent, configuration
// errors caught before any work, and rerunning one stage from the run folder.
#include "test_support.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

namespace {

using myomesh::test::CommandResult;
using myomesh::test::runMyomesh;
using myomesh::test::ScratchDir;
using nlohmann::json;
namespace fs = std::filesystem;

json parse(const CommandResult& r)
{
    EXPECT_EQ(r.exitCode, 0) << r.err;
    try {
        return json::parse(r.out);
    } catch (const json::exception& e) {
        ADD_FAILURE() << "not JSON: " << r.out << "\n" << r.err;
        return json::object();
    }
}

std::string q(const std::string& s) { return "'" + s + "'"; }

/// One phantom per test program: made once, shared.
const std::string& emPhantom()
{
    static ScratchDir dir;
    static const std::string path = [] {
        const CommandResult r = runMyomesh("phantom em --seed 1 --quiet --out " + q(dir.path()));
        EXPECT_EQ(r.exitCode, 0) << r.err;
        return dir.path();
    }();
    return path;
}

TEST(CliMesh, PackRadiusInNanometresIsTheSameAsInVoxels)
{
    ScratchDir dir;
    const std::string labels = emPhantom() + "/labels.vdb"; // 3.5 nm voxels
    const json voxels = parse(runMyomesh("pack " + q(labels) + " --label 1 --radius 2 -o " + q(dir.file("a.pqr")) + " --json"));
    const json nm = parse(runMyomesh("pack " + q(labels) + " --label 1 --radius-nm 7 -o " + q(dir.file("b.pqr")) + " --json"));
    EXPECT_EQ(voxels["spheres"], nm["spheres"]);
    EXPECT_NEAR(nm["radius_nm"].get<double>(), 7.0, 1e-9);
    EXPECT_NEAR(voxels["radius_nm"].get<double>(), 7.0, 1e-9);
    const CommandResult both = runMyomesh("pack " + q(labels) + " --radius 2 --radius-nm 7 -o " + q(dir.file("c.pqr")));
    EXPECT_NE(both.exitCode, 0);
    EXPECT_FALSE(fs::exists(dir.file("c.pqr")));
}

TEST(CliMesh, ChainFromTrueLabelsToImprovedSurface)
{
    ScratchDir dir;
    const std::string labels = emPhantom() + "/labels.vdb";
    json j = parse(runMyomesh("pack " + q(labels) + " --label 1 -o " + q(dir.file("tt.pqr")) + " --json"));
    EXPECT_GT(j["spheres"].get<int>(), 1000);
    EXPECT_EQ(j["shape"], "sheet");
    j = parse(runMyomesh("density " + q(dir.file("tt.pqr")) + " -o " + q(dir.file("tt.vdb")) + " --fit-to " + q(labels) +
                         " --label 1 --json"));
    EXPECT_GT(j["active_voxels"].get<int>(), 0);
    const double voxelVolume = j["target_volume_nm3"];
    j = parse(runMyomesh("surface " + q(dir.file("tt.vdb")) + " -o " + q(dir.file("tt.off")) + " --json"));
    EXPECT_EQ(j["boundary_edges"], 0);
    EXPECT_EQ(j["nonmanifold_edges"], 0);
    EXPECT_EQ(j["self_intersections"], 0);
    const long genus = j["genus"];
    EXPECT_NEAR(j["volume"].get<double>() / voxelVolume, 1.0, 2e-3);
    // Without the count (improve makes it): the key is left out, the mesh is the same.
    const json uncounted = parse(runMyomesh("surface " + q(dir.file("tt.vdb")) + " -o " + q(dir.file("tt_uncounted.off")) +
                                            " --json --no-self-intersections"));
    EXPECT_FALSE(uncounted.contains("self_intersections"));
    EXPECT_EQ(uncounted["triangles"], j["triangles"]);
    EXPECT_EQ(uncounted["volume"], j["volume"]);
    j = parse(runMyomesh("improve " + q(dir.file("tt.off")) + " -o " + q(dir.file("tt_improved.ply")) + " --json"));
    const json after = j["after"];
    EXPECT_EQ(after["genus"].get<long>(), genus);
    EXPECT_GE(after["min_angle_deg"].get<double>(), 20.0);
    EXPECT_LE(after["max_angle_deg"].get<double>(), 140.0);
    EXPECT_EQ(after["angles_below_15"], 0);
    EXPECT_EQ(after["self_intersections"], 0);
    EXPECT_EQ(after["boundary_edges"], 0);
    EXPECT_NEAR(after["volume"].get<double>() / j["before"]["volume"].get<double>(), 1.0, 5e-3);
    // quality and info agree, and read the written PLY back.
    const json quality = parse(runMyomesh("quality " + q(dir.file("tt_improved.ply")) + " --json --histogram " + q(dir.file("tt_"))));
    EXPECT_EQ(quality["quality"]["triangles"], after["triangles"]);
    EXPECT_TRUE(fs::exists(dir.file("tt_angles.csv")));
    EXPECT_TRUE(fs::exists(dir.file("tt_angles.svg")));
    const json info = parse(runMyomesh("info " + q(dir.file("tt_improved.ply")) + " --json"));
    EXPECT_EQ(info["kind"], "mesh");
    EXPECT_EQ(info["vertices"], quality["quality"]["vertices"]);
    // Every surface format converts; MDL holds µm.
    for (const char* ext : {"obj", "stl", "vtk", "off", "mdl"}) {
        const CommandResult r = runMyomesh("convert " + q(dir.file("tt_improved.ply")) + " " + q(dir.file(std::string("c.") + ext)) + " --quiet");
        EXPECT_EQ(r.exitCode, 0) << ext << ": " << r.err;
    }
    std::ifstream mdl(dir.file("c.mdl"));
    std::string text((std::istreambuf_iterator<char>(mdl)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("POLYGON_LIST"), std::string::npos);
    // A tetrahedral mesh of the improved surface in a bounding sphere.
    j = parse(runMyomesh("tetmesh " + q(dir.file("tt_improved.ply")) + " -o " + q(dir.file("tt.msh")) + " --json"));
    EXPECT_GT(j["tetrahedra"].get<int>(), 1000);
    ASSERT_EQ(j["regions"].size(), 2u);
    double inside = 0.0;
    for (const json& r : j["regions"])
        if (r["id"] == 2) inside = r["volume"];
    EXPECT_NEAR(inside / after["volume"].get<double>(), 1.0, 1e-6);
    // The same surface as a hole, in three slabs: one region, the slabs reported; without
    // -Y an error naming --slabs, and no file.
    j = parse(runMyomesh("tetmesh " + q(dir.file("tt_improved.ply")) + " -o " + q(dir.file("slabs.vtu")) +
                         " --hole 1 --preserve-surface --min-dihedral 10 --slabs 3 --json"));
    ASSERT_TRUE(j.contains("slabs")) << j.dump();
    EXPECT_EQ(j["slabs"]["count"], 3);
    EXPECT_EQ(j["slabs"]["tetrahedra"].size(), 3u);
    EXPECT_EQ(j["regions"].size(), 1u);
    EXPECT_GT(j["tetrahedra"].get<int>(), 1000);
    EXPECT_TRUE(fs::exists(dir.file("slabs.vtu")));
    const CommandResult loose = runMyomesh("tetmesh " + q(dir.file("tt_improved.ply")) + " -o " + q(dir.file("loose.vtu")) + " --hole 1 --slabs 3");
    EXPECT_EQ(loose.exitCode, 1);
    EXPECT_NE(loose.err.find("--slabs"), std::string::npos) << loose.err;
    EXPECT_FALSE(fs::exists(dir.file("loose.vtu")));
}

TEST(CliMesh, BadInputIsAClearError)
{
    ScratchDir dir;
    // An isovalue that yields no surface.
    const std::string labels = emPhantom() + "/labels.vdb";
    ASSERT_EQ(runMyomesh("pack " + q(labels) + " --label 1 -o " + q(dir.file("tt.pqr")) + " --quiet").exitCode, 0);
    ASSERT_EQ(runMyomesh("density " + q(dir.file("tt.pqr")) + " -o " + q(dir.file("tt.vdb")) + " --quiet").exitCode, 0);
    CommandResult r = runMyomesh("surface " + q(dir.file("tt.vdb")) + " -o " + q(dir.file("s.off")) + " --iso 1e9");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.err.find("myomesh: error: " + dir.file("tt.vdb")), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir.file("s.off")));
    // A mesh with a hole given to improve.
    {
        std::ofstream f(dir.file("open.off"));
        f << "OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n";
    }
    r = runMyomesh("improve " + q(dir.file("open.off")) + " -o " + q(dir.file("o.off")));
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.err.find("boundary"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir.file("o.off")));
    // A failed run leaves an existing output alone.
    {
        std::ofstream f(dir.file("keep.off"));
        f << "keep";
    }
    EXPECT_EQ(runMyomesh("improve " + q(dir.file("open.off")) + " -o " + q(dir.file("keep.off"))).exitCode, 1);
    std::ifstream keep(dir.file("keep.off"));
    std::string kept;
    keep >> kept;
    EXPECT_EQ(kept, "keep");
    // An empty PQR file.
    {
        std::ofstream f(dir.file("empty.pqr"));
        f << "REMARK nothing\n";
    }
    r = runMyomesh("density " + q(dir.file("empty.pqr")) + " -o " + q(dir.file("d.vdb")));
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.err.find("empty.pqr"), std::string::npos);
}

TEST(CliRun, EmDyadPresetOnThePhantom)
{
    ScratchDir dir;
    const std::string out = dir.file("run");
    const CommandResult r = runMyomesh("run --preset em-dyad " + q(emPhantom() + "/image.mrc") + " -o " + q(out) + " --json");
    const json j = parse(r);
    ASSERT_TRUE(j.contains("against_truth")) << r.out;
    const json& tt = j["against_truth"]["ttubule"];
    // Section 4.1: voxel, surface and tetrahedral volumes within 2 % of the truth: the T-tubule
    // is +0.2 % and the jSR +0.8 % with the thresholds fitted to the tomogram (+4.5 % and -6.5 %
    // with the rule's thresholds alone; docs/segmentation.md).
    EXPECT_NEAR(tt["voxel_vs_truth_percent"].get<double>(), 0.0, 2.0);
    EXPECT_NEAR(tt["mesh_vs_truth_percent"].get<double>(), 0.0, 2.0);
    EXPECT_NEAR(j["against_truth"]["jsr"]["voxel_vs_truth_percent"].get<double>(), 0.0, 2.0);
    EXPECT_NEAR(j["against_truth"]["jsr"]["mesh_vs_truth_percent"].get<double>(), 0.0, 2.0);
    // Section 4.2: the volume-based thickness within 2 nm of the phantom's 16 nm.
    EXPECT_NEAR(j["jsr_thickness_nm"]["mesh_2V_over_A_nm"].get<double>(), 16.0, 2.0);
    EXPECT_NEAR(j["jsr_thickness_nm"]["skeleton_2x_local_radius_nm"].get<double>(), 16.0, 2.0);
    EXPECT_NEAR(tt["mesh_vs_voxel_percent"].get<double>(), 0.0, 0.5);
    EXPECT_EQ(j["surfaces"]["ttubule"]["genus"], 0);
    EXPECT_NEAR(j["against_truth"]["jsr"]["mesh_vs_voxel_percent"].get<double>(), 0.0, 0.5);
    // Fig. 4H: the T-tubule lumen (surface 1, region 2) is a hole; the jSR lumen is meshed, and
    // its tetrahedra fill exactly the volume its surface encloses.
    double jsrTets = 0.0;
    for (const json& region : j["tetrahedral"]["regions"]) {
        EXPECT_NE(region["id"], 2);
        if (region["id"].get<int>() > 2) jsrTets += region["volume"].get<double>();
    }
    EXPECT_NEAR(jsrTets / j["surfaces"]["jsr"]["volume_nm3"].get<double>(), 1.0, 1e-6);
    // Section 4.2: two jSR thickness estimates.
    EXPECT_TRUE(j["jsr_thickness_nm"].contains("mesh_2V_over_A_nm"));
    EXPECT_TRUE(j["jsr_thickness_nm"].contains("skeleton_2x_local_radius_nm"));
    // The run folder: intermediates, meshes, manifest, report and its figures.
    for (const char* f : {"manifest.json", "report.md", "labels.vdb", "ttubule_density.vdb", "ttubule.off", "jsr.off",
                          "ttubule.mdl", "dyad.vtu", "slice_z.png", "surfaces.svg", "segment.json"})
        EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
    { // the figures, drawn beside the last stage (tetmesh), are in the report
        std::ifstream r(out + "/report.md");
        std::stringstream text;
        text << r.rdbuf();
        for (const char* f : {"](slice_z.png)", "](surfaces.svg)"}) EXPECT_NE(text.str().find(f), std::string::npos) << f;
    }
    std::ifstream m(out + "/manifest.json");
    const json manifest = json::parse(m);
    EXPECT_EQ(manifest["stages"].size(), 14u);
    EXPECT_EQ(manifest["input_checksum_fnv1a64"].get<std::string>().size(), 16u);
    double cpuSeconds = 0.0;
    for (const json& s : manifest["stages"]) {
        EXPECT_GT(s["seconds"].get<double>(), 0.0) << s["name"];
        EXPECT_GT(s["peak_memory_mib"].get<double>(), 0.0) << s["name"];
        ASSERT_TRUE(s.contains("cpu_seconds")) << s["name"];
        EXPECT_GE(s["cpu_seconds"].get<double>(), 0.0) << s["name"];
        cpuSeconds += s["cpu_seconds"].get<double>();
    }
    EXPECT_GT(cpuSeconds, 0.1); // the meshing stages alone take more

    // Rerun one stage: it alone runs; the earlier stages' files stay as they were.
    const auto labelsTime = fs::last_write_time(out + "/labels.vdb");
    const auto surfaceTime = fs::last_write_time(out + "/ttubule_surface.ply");
    const CommandResult again = runMyomesh("run --preset em-dyad " + q(emPhantom() + "/image.mrc") + " -o " + q(out) +
                                           " --stage ttubule_surface --quiet");
    EXPECT_EQ(again.exitCode, 0) << again.err;
    EXPECT_EQ(fs::last_write_time(out + "/labels.vdb"), labelsTime);
    EXPECT_NE(fs::last_write_time(out + "/ttubule_surface.ply"), surfaceTime);
}

TEST(CliRun, LmNetworkPresetOnThePhantom)
{
    ScratchDir dir;
    ASSERT_EQ(runMyomesh("phantom lm --seed 1 --quiet --out " + q(dir.file("lm"))).exitCode, 0);
    const json j = parse(runMyomesh("run --preset lm-network " + q(dir.file("lm/image.tif")) + " -o " + q(dir.file("run")) + " --json"));
    ASSERT_TRUE(j.contains("against_truth"));
    // Section 4.3: total network length within 5 %; the thickened network's volume within 2 %.
    EXPECT_NEAR(j["against_truth"]["total_length_nm"]["difference_percent"].get<double>(), 0.0, 5.0);
    EXPECT_NEAR(j["against_truth"]["ttubule"]["mesh_vs_truth_percent"].get<double>(), 0.0, 2.0);
    EXPECT_GT(j["network"]["branches"].get<int>(), 10);
    EXPECT_GT(j["tetrahedral"]["tetrahedra"].get<int>(), 1000);
    // Coarsening to 150 nm edges: each collapse departs at most 15 nm from the faces it
    // replaces; together well under half of a 59 nm voxel.
    const json& departure = j["surfaces"]["ttubule"]["departure_from_isosurface_nm"];
    EXPECT_LT(departure["mean"].get<double>(), 5.0);
    EXPECT_LT(departure["max"].get<double>(), 25.0);
    // Fig. 4H: the tubes (surface 1, region 2) are empty; only the bounding region is meshed.
    ASSERT_EQ(j["tetrahedral"]["regions"].size(), 1u);
    EXPECT_EQ(j["tetrahedral"]["regions"][0]["id"], 1);
    EXPECT_TRUE(fs::exists(dir.file("run/network_orientation.svg")));
    // The tetrahedra below the preset's 10 degree bound: none exactly when the smallest angle
    // is above it, and never more than the histogram's angles below it.
    const json& tets = j["tetrahedral"];
    ASSERT_EQ(tets["min_dihedral_bound_deg"].get<double>(), 10.0);
    const auto below = tets["tetrahedra_below_bound"].get<std::size_t>();
    EXPECT_EQ(below > 0, tets["min_dihedral_deg"].get<double>() < 10.0);
    std::ifstream stageResult(dir.file("run/tetmesh.json"));
    const json histogram = json::parse(stageResult)["result"]["dihedral_histogram"];
    std::size_t anglesBelow = 0;
    for (int bin = 0; bin < 10; ++bin) anglesBelow += histogram[bin].get<std::size_t>();
    EXPECT_LE(below, anglesBelow);
    EXPECT_LT(below, tets["tetrahedra"].get<std::size_t>() / 1000);

    // Improve in slabs, as a cell's network needs: the volume still within 2 % of the truth,
    // and the report says how the surface was made.
    const json sliced = parse(runMyomesh("run --preset lm-network " + q(dir.file("lm/image.tif")) + " -o " + q(dir.file("run")) +
                                         " --from improve --set improve.slabs=2 --json"));
    EXPECT_EQ(sliced["surfaces"]["ttubule"]["improved_in_slabs"], 2);
    EXPECT_NEAR(sliced["against_truth"]["ttubule"]["mesh_vs_truth_percent"].get<double>(), 0.0, 2.0);
    EXPECT_LT(sliced["surfaces"]["ttubule"]["departure_from_isosurface_nm"]["max"].get<double>(), 25.0);
    std::ifstream report(dir.file("run/report.md"));
    const std::string text((std::istreambuf_iterator<char>(report)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("ttubule was improved in 2 slabs"), std::string::npos);
    // Where improve's time went.
    std::ifstream improveResult(dir.file("run/improve.json"));
    const json phases = json::parse(improveResult)["result"]["phase_seconds"];
    for (const char* phase : {"read", "input_quality", "improve", "improve_pieces", "improve_departure", "write_and_quality"})
        EXPECT_GE(phases.value(phase, -1.0), 0.0) << phase;
    EXPECT_LE(phases["improve_pieces"].get<double>(), phases["improve"].get<double>());
}

TEST(CliRun, LmNetworkPresetOnTheEmPhantom)
{
    // The other case's data: 3.5 nm voxels instead of 59 nm. The 250 nm tube model packs
    // spheres of a fixed 59 nm radius, so it does not depend on the voxel size.
    ScratchDir dir;
    const CommandResult r = runMyomesh("run --preset lm-network " + q(emPhantom() + "/image.mrc") + " -o " + q(dir.file("run")) + " --json");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const json j = json::parse(r.out);
    EXPECT_GT(j["network"]["branches"].get<int>(), 0);
    EXPECT_GT(j["surfaces"]["ttubule"]["triangles"].get<int>(), 100);
    EXPECT_EQ(j["surfaces"]["ttubule"]["genus"].get<int>(), 0);
    EXPECT_GT(j["tetrahedral"]["tetrahedra"].get<int>(), 1000);
}

TEST(CliRun, EmDyadPresetOnTheLmPhantomSkipsTheJsr)
{
    // 59 nm voxels cannot resolve a 16 nm jSR: the em-dyad segmentation of the LM phantom has
    // no label 2. The jSR stages are skipped, and the T-tubule is measured and meshed alone.
    ScratchDir dir;
    ASSERT_EQ(runMyomesh("phantom lm --seed 1 --dims 64,48,24 --quiet --out " + q(dir.file("lm"))).exitCode, 0);
    const std::string out = dir.file("run"), image = q(dir.file("lm/image.tif"));
    const CommandResult r = runMyomesh("run --preset em-dyad " + image + " -o " + q(out) + " --json");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const json j = json::parse(r.out);
    const std::string reason = "labels.vdb has no voxel of label 2 (jsr)";
    const std::vector<std::string> jsrStages = {"jsr_skeleton", "jsr_pack", "jsr_density", "jsr_surface", "jsr_improve", "jsr_mdl"};
    // One line of stderr says which stages were skipped and why.
    EXPECT_NE(r.err.find("skipped jsr_skeleton, jsr_pack, jsr_density, jsr_surface, jsr_improve, jsr_mdl: " + reason), std::string::npos)
        << r.err;
    EXPECT_EQ(r.err.find("] skipped "), r.err.rfind("] skipped ")) << r.err;
    EXPECT_EQ(j["skipped_stages"].size(), jsrStages.size());

    std::ifstream m(out + "/manifest.json");
    const json manifest = json::parse(m);
    ASSERT_EQ(manifest["stages"].size(), 14u);
    for (const json& s : manifest["stages"]) {
        const std::string name = s["name"];
        if (std::find(jsrStages.begin(), jsrStages.end(), name) != jsrStages.end()) {
            EXPECT_EQ(s.value("skipped", ""), reason) << name;
            EXPECT_FALSE(s.contains("result")) << name;
        } else {
            EXPECT_FALSE(s.contains("skipped")) << name;
            EXPECT_TRUE(s.contains("result")) << name;
        }
    }
    // tetmesh meshes the T-tubule without the jSR surface that was never made.
    const json& tetmesh = manifest["stages"][13];
    EXPECT_EQ(tetmesh["dropped_inputs"], json::array({"jsr.off"}));
    EXPECT_EQ(tetmesh["command_line"].get<std::string>().find("jsr.off"), std::string::npos);
    EXPECT_GT(j["tetrahedral"]["tetrahedra"].get<int>(), 1000);
    EXPECT_TRUE(j["surfaces"].contains("ttubule"));
    EXPECT_FALSE(j["surfaces"].contains("jsr"));
    EXPECT_FALSE(j.contains("jsr_thickness_nm"));
    for (const char* f : {"ttubule.off", "ttubule.mdl", "dyad.vtu", "report.md"}) EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
    for (const char* f : {"jsr_skeleton.vdb", "jsr.off", "jsr.mdl"}) EXPECT_FALSE(fs::exists(out + "/" + f)) << f;

    // The report says what the segmentation did not find and which numbers that leaves out.
    std::ifstream reportFile(out + "/report.md");
    const std::string report((std::istreambuf_iterator<char>(reportFile)), std::istreambuf_iterator<char>());
    EXPECT_NE(report.find("**The segmentation found no jsr:** `labels.vdb` has no voxel of label 2"), std::string::npos) << report;
    EXPECT_NE(report.find("Not available: the jSR thickness (section 4.2)"), std::string::npos) << report;
    EXPECT_NE(report.find("Stage `tetmesh` ran without `jsr.off`"), std::string::npos) << report;
    EXPECT_NE(report.find("| jsr_skeleton | skeleton | – | – | – | skipped |"), std::string::npos) << report;
    EXPECT_EQ(report.find("## jSR thickness"), std::string::npos) << report;
    EXPECT_NE(report.find("## Tetrahedral mesh"), std::string::npos) << report;

    // A partial run from a skipped stage: the skip is decided again from labels.vdb (which this
    // run does not rewrite), so tetmesh's missing jsr.off is no missing input.
    const CommandResult again = runMyomesh("run --preset em-dyad " + image + " -o " + q(out) + " --from jsr_mdl");
    ASSERT_EQ(again.exitCode, 0) << again.err;
    EXPECT_NE(again.err.find("[13/14] skipped jsr_mdl: " + reason), std::string::npos) << again.err;
    std::ifstream m2(out + "/manifest.json");
    const json rerun = json::parse(m2);
    EXPECT_EQ(rerun["stages"][3]["skipped"], reason); // jsr_skeleton, not rerun
    EXPECT_EQ(rerun["stages"][3]["rerun"], false);
    EXPECT_EQ(rerun["stages"][8]["rerun"], false); // ttubule_improve
    EXPECT_FALSE(rerun["stages"][13].contains("rerun"));
    EXPECT_EQ(rerun["stages"][13]["dropped_inputs"], json::array({"jsr.off"}));
}

TEST(CliRun, SkipUnlessLabelSkipsTheStagesThatReadASkippedOutput)
{
    ScratchDir dir;
    // The EM phantom's labels are 1 to 3 (T-tubule, jSR, SR island): none is 4.
    auto config = [&](const std::string& name, const std::string& skip) {
        std::ofstream f(dir.file(name));
        f << "{\"input\": \"" << emPhantom() << "/labels.vdb\", \"stages\": ["
          << "{\"name\": \"labels\", \"command\": \"convert\", \"inputs\": [\"$input\"], \"output\": \"labels.vdb\"},"
          << "{\"name\": \"sheet\", \"command\": \"skeleton\", \"inputs\": [\"labels.vdb\"], \"output\": \"sheet.vdb\", "
          << "\"options\": {\"label\": 4, \"mode\": \"surface\"}" << skip << "},"
          << "{\"name\": \"sheet_tif\", \"command\": \"convert\", \"inputs\": [\"sheet.vdb\"], \"output\": \"sheet.tif\"},"
          << "{\"name\": \"labels_tif\", \"command\": \"convert\", \"inputs\": [\"labels.vdb\"], \"output\": \"labels.tif\"}]}";
        return dir.file(name);
    };
    const CommandResult r = runMyomesh("run " + q(config("skip.json", ", \"skip_unless_label\": {\"file\": \"labels.vdb\", \"label\": 4}")) +
                                       " -o " + q(dir.file("skip")));
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_NE(r.err.find("[2/4] skipped sheet, sheet_tif: labels.vdb has no voxel of label 4\n"), std::string::npos) << r.err;
    std::ifstream m(dir.file("skip/manifest.json"));
    const json manifest = json::parse(m);
    EXPECT_EQ(manifest["stages"][1]["skipped"], "labels.vdb has no voxel of label 4");
    EXPECT_EQ(manifest["stages"][2]["skipped"], "labels.vdb has no voxel of label 4");
    EXPECT_TRUE(manifest["stages"][3].contains("result"));
    EXPECT_EQ(manifest["configuration"]["stages"][1]["skip_unless_label"]["label"], 4);
    EXPECT_TRUE(fs::exists(dir.file("skip/labels.tif")));
    EXPECT_FALSE(fs::exists(dir.file("skip/sheet.tif")));
    std::ifstream stageResult(dir.file("skip/sheet.json"));
    EXPECT_EQ(json::parse(stageResult)["skipped"], "labels.vdb has no voxel of label 4");

    // Without skip_unless_label the stage fails as before, with the skeleton's own error.
    const CommandResult failed = runMyomesh("run " + q(config("fail.json", "")) + " -o " + q(dir.file("fail")) + " --quiet");
    EXPECT_EQ(failed.exitCode, 1);
    EXPECT_NE(failed.err.find("stage sheet: "), std::string::npos) << failed.err;
    EXPECT_NE(failed.err.find("no voxel has label 4"), std::string::npos) << failed.err;
}

TEST(CliRun, BadConfigurationsNameTheKeyBeforeAnyWork)
{
    ScratchDir dir;
    const std::string image = emPhantom() + "/image.mrc";
    auto write = [&](const std::string& name, const std::string& text) {
        std::ofstream f(dir.file(name));
        f << text;
        return dir.file(name);
    };
    struct Case {
        const char* name;
        std::string text;
        const char* expected;
    };
    const std::string in = "\"input\": \"" + image + "\", ";
    const std::vector<Case> cases = {
        {"unknown_stage.json", "{" + in + "\"stages\": [{\"command\": \"frobnicate\", \"inputs\": [\"$input\"], \"output\": \"a.vdb\"}]}",
         "stages[0].command"},
        {"missing_output.json", "{" + in + "\"stages\": [{\"command\": \"preprocess\", \"inputs\": [\"$input\"]}]}", "stages[0].output"},
        {"wrong_type.json",
         "{" + in + "\"stages\": [{\"command\": \"preprocess\", \"inputs\": [\"$input\"], \"output\": \"p.vdb\", \"options\": {\"iterations\": \"many\"}}]}",
         "iterations"},
        {"unknown_option.json",
         "{" + in + "\"stages\": [{\"command\": \"preprocess\", \"inputs\": [\"$input\"], \"output\": \"p.vdb\", \"options\": {\"speed\": 3}}]}",
         "speed"},
        {"unmade_input.json", "{" + in + "\"stages\": [{\"command\": \"segment\", \"inputs\": [\"p.vdb\"], \"output\": \"l.vdb\"}]}",
         "stages[0].inputs"},
        {"missing_input.json", "{\"input\": \"/nonexistent/image.mrc\", \"stages\": [{\"command\": \"preprocess\", \"inputs\": [\"$input\"], \"output\": \"p.vdb\"}]}",
         "/nonexistent/image.mrc"},
        {"not_json.json", "{ stages: ", "not valid JSON"},
        {"skip_not_object.json",
         "{" + in + "\"stages\": [{\"command\": \"preprocess\", \"inputs\": [\"$input\"], \"output\": \"p.vdb\", \"skip_unless_label\": 2}]}",
         "stages[0].skip_unless_label: expected an object"},
        {"skip_label_type.json",
         "{" + in + "\"stages\": [{\"command\": \"preprocess\", \"inputs\": [\"$input\"], \"output\": \"p.vdb\"}, "
         "{\"command\": \"segment\", \"inputs\": [\"p.vdb\"], \"output\": \"l.vdb\", \"options\": {\"preset\": \"em-dyad\"}, "
         "\"skip_unless_label\": {\"file\": \"p.vdb\", \"label\": \"jsr\"}}]}",
         "stages[1].skip_unless_label.label: expected an integer"},
        {"skip_label_range.json",
         "{" + in + "\"stages\": [{\"command\": \"preprocess\", \"inputs\": [\"$input\"], \"output\": \"p.vdb\"}, "
         "{\"command\": \"segment\", \"inputs\": [\"p.vdb\"], \"output\": \"l.vdb\", \"options\": {\"preset\": \"em-dyad\"}, "
         "\"skip_unless_label\": {\"file\": \"p.vdb\", \"label\": 99999999999}}]}",
         "stages[1].skip_unless_label.label: 99999999999 is beyond the int32 labels"},
        {"skip_unmade_file.json",
         "{" + in + "\"stages\": [{\"command\": \"preprocess\", \"inputs\": [\"$input\"], \"output\": \"p.vdb\", "
         "\"skip_unless_label\": {\"file\": \"labels.vdb\", \"label\": 2}}]}",
         "stages[0].skip_unless_label.file: 'labels.vdb' is made by no earlier stage"},
        {"optional_input.json", "{" + in + "\"stages\": [{\"command\": \"preprocess\", \"inputs\": [\"?$input\"], \"output\": \"p.vdb\"}]}",
         "stages[0].inputs[0]: '?$input': only a file an earlier stage makes can be optional"},
    };
    for (const Case& c : cases) {
        const std::string config = write(c.name, c.text);
        const std::string out = dir.file(std::string("out_") + c.name);
        const CommandResult r = runMyomesh("run " + q(config) + " -o " + q(out));
        EXPECT_EQ(r.exitCode, 1) << c.name << ": " << r.err;
        EXPECT_NE(r.err.find(c.expected), std::string::npos) << c.name << ": " << r.err;
        EXPECT_FALSE(fs::exists(out + "/manifest.json")) << c.name;
        EXPECT_FALSE(fs::exists(out + "/p.vdb")) << c.name;
    }
    // A good configuration with a relative input runs.
    fs::copy_file(image, dir.file("image.mrc"));
    const std::string good = write("good.json",
                                   "{\"input\": \"image.mrc\", \"stages\": [{\"name\": \"smooth\", \"command\": \"bilateral\", "
                                   "\"inputs\": [\"$input\"], \"output\": \"b.vdb\", \"options\": {\"radius\": 2}}]}");
    const CommandResult r = runMyomesh("run " + q(good) + " -o " + q(dir.file("good")) + " --quiet");
    EXPECT_EQ(r.exitCode, 0) << r.err;
    EXPECT_TRUE(fs::exists(dir.file("good/b.vdb")));
    EXPECT_TRUE(fs::exists(dir.file("good/report.md")));

    // --set changes a stage's option (recorded in the manifest); bad assignments name themselves.
    const CommandResult set = runMyomesh("run " + q(good) + " -o " + q(dir.file("set")) + " --quiet --set smooth.radius=1");
    EXPECT_EQ(set.exitCode, 0) << set.err;
    std::ifstream setManifest(dir.file("set/manifest.json"));
    EXPECT_EQ(json::parse(setManifest)["configuration"]["stages"][0]["options"]["radius"], 1);
    for (const auto& [assignment, expected] : std::vector<std::pair<std::string, std::string>>{
             {"nostage.radius=1", "no stage 'nostage' (stages: smooth)"},
             {"smooth.radius", "expected STAGE.OPTION=VALUE"},
             {"smooth.radius=many", "radius"}}) {
        const CommandResult bad = runMyomesh("run " + q(good) + " -o " + q(dir.file("bad_set")) + " --set " + q(assignment));
        EXPECT_EQ(bad.exitCode, 1) << assignment;
        EXPECT_NE(bad.err.find(expected), std::string::npos) << assignment << ": " << bad.err;
        EXPECT_FALSE(fs::exists(dir.file("bad_set/b.vdb"))) << assignment;
    }

    // A stage that fails at run time ends the run with a clear error; the earlier stages'
    // files, the manifest (naming the failed stage) and the report stay.
    const std::string failing = write("failing.json",
                                      "{\"input\": \"image.mrc\", \"stages\": ["
                                      "{\"name\": \"smooth\", \"command\": \"bilateral\", \"inputs\": [\"$input\"], \"output\": \"b.vdb\"},"
                                      "{\"name\": \"mesh\", \"command\": \"surface\", \"inputs\": [\"b.vdb\"], \"output\": \"s.off\", "
                                      "\"options\": {\"iso\": 1e9}}]}");
    const CommandResult f = runMyomesh("run " + q(failing) + " -o " + q(dir.file("failing")) + " --quiet");
    EXPECT_EQ(f.exitCode, 1);
    EXPECT_NE(f.err.find("stage mesh"), std::string::npos) << f.err;
    EXPECT_TRUE(fs::exists(dir.file("failing/b.vdb")));
    EXPECT_FALSE(fs::exists(dir.file("failing/s.off")));
    std::ifstream m(dir.file("failing/manifest.json"));
    const json manifest = json::parse(m);
    EXPECT_EQ(manifest["failed_stage"]["name"], "mesh");
    EXPECT_TRUE(fs::exists(dir.file("failing/report.md")));
}

} // namespace
