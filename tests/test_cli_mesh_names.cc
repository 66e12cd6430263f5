// Names and units in the files the CLI writes, opened with the programs that read them:
// tetmesh's class names in MSH physical groups (meshio), VTU field data (meshio), MDL
// objects and the run report's marker table; convert's mesh names and the um export for
// Blender and Houdini (meshio), and a VDB in um (pyopenvdb, vdb_print, myomesh).
#include "mesh/mesh_file.h"
#include "mesh/shape_meshes.h"
#include "test_support.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <fstream>
#include <sstream>

namespace myomesh {
namespace {

using test::runMyomesh;
using test::runShell;
using test::ScratchDir;

/// python3 with \p module (Debian's modules may sit beside another python3), or "".
std::string pythonWith(const std::string& module)
{
    for (const char* py : {"/usr/bin/python3", "python3"})
        if (std::system((std::string(py) + " -c 'import " + module + "' >/dev/null 2>&1").c_str()) == 0) return py;
    return "";
}

/// Runs \p script (Python) with \p args and parses the JSON it prints.
nlohmann::json runPython(const std::string& py, const ScratchDir& dir, const std::string& script, const std::string& args)
{
    std::ofstream(dir.file("script.py")) << script;
    const test::CommandResult r = runShell(py + " " + dir.file("script.py") + " " + args);
    EXPECT_EQ(r.exitCode, 0) << r.err;
    return r.exitCode == 0 ? nlohmann::json::parse(r.out) : nlohmann::json();
}

/// A T-tubule (surface 1, a hole) and a two-sheet jSR (surface 2: two spheres in one file,
/// so TetGen numbers the second sheet itself), written with their names as improve writes them.
void writeDyadSurfaces(const ScratchDir& dir)
{
    MeshWriteOptions o;
    o.surfaceName = "ttubule";
    writeMesh(dir.file("tt.off"), sphereMesh(Vec3(0, 0, 0), 100, 2), o);
    TriangleMesh jsr = sphereMesh(Vec3(300, 0, 0), 60, 2);
    appendMesh(jsr, sphereMesh(Vec3(-300, 0, 0), 60, 2));
    o.surfaceName = "jsr";
    writeMesh(dir.file("jsr.ply"), jsr, o);
}

TEST(CliMeshNames, TetmeshCarriesTheClassNamesIntoEveryFormat)
{
    ScratchDir dir;
    writeDyadSurfaces(dir);
    const test::CommandResult r = runMyomesh("tetmesh " + dir.file("tt.off") + " " + dir.file("jsr.ply") + " -o " + dir.file("d.msh") +
                                             " --hole 1 --bound-subdivisions 2 --json");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    std::map<int, std::string> regions, markers;
    for (const auto& x : j["regions"]) regions[x["id"]] = x.value("name", "");
    for (const auto& x : j["markers"]) markers[x["id"]] = x.value("name", "");
    EXPECT_EQ(regions, (std::map<int, std::string>{{1, "cytosol"}, {3, "jsr_lumen"}, {4, "jsr_lumen_4"}}));
    EXPECT_EQ(markers, (std::map<int, std::string>{{1, "bound"}, {2, "ttubule"}, {3, "jsr"}}));

    for (const char* out : {"d.vtu", "d.mdl", "d.xml", "d.mcsf", "d.node"})
        ASSERT_EQ(runMyomesh("tetmesh " + dir.file("tt.off") + " " + dir.file("jsr.ply") + " -o " + dir.file(out) +
                             " --hole 1 --bound-subdivisions 2 -q")
                      .exitCode,
                  0)
            << out;
    // MCell: an object per marker, named, each with its membrane region.
    const std::string mdl = test::readFileBytes(dir.file("d.mdl"));
    for (const std::string object : {"bound", "ttubule", "jsr"})
        EXPECT_NE(mdl.find("\n" + object + " POLYGON_LIST\n"), std::string::npos) << object;
    EXPECT_EQ(mdl.find("marker_"), std::string::npos);
    EXPECT_NE(mdl.find("    membrane\n"), std::string::npos);
    // The formats without a place for names list them in comments.
    EXPECT_NE(test::readFileBytes(dir.file("d.mcsf")).find("% region 3: jsr_lumen\n"), std::string::npos);
    EXPECT_NE(test::readFileBytes(dir.file("d.xml")).find(" face marker 2: ttubule\n"), std::string::npos);
    EXPECT_NE(test::readFileBytes(dir.file("d.face")).find("# face marker 1: bound\n"), std::string::npos);

    const std::string py = pythonWith("meshio");
    if (py.empty()) GTEST_SKIP() << "python3 with meshio not found";
    const nlohmann::json m = runPython(py, dir, R"(import json, sys, warnings
import meshio
warnings.simplefilter("ignore")
out = {}
for name in sys.argv[1:]:
    mesh = meshio.read(name)
    out[name.rsplit("/", 1)[-1]] = {k: [int(x) for x in v] for k, v in mesh.field_data.items()}
print(json.dumps(out))
)", dir.file("d.msh") + " " + dir.file("d.vtu"));
    using Names = std::map<std::string, std::vector<int>>;
    EXPECT_EQ(m["d.msh"].get<Names>(), (Names{{"bound", {1, 2}}, {"ttubule", {2, 2}}, {"jsr", {3, 2}},
                                              {"cytosol", {1, 3}}, {"jsr_lumen", {3, 3}}, {"jsr_lumen_4", {4, 3}}}));
    EXPECT_EQ(m["d.vtu"].get<Names>(), (Names{{"cytosol", {1, 3}}, {"jsr_lumen", {3, 3}}, {"jsr_lumen_4", {4, 3}}}));
}

TEST(CliMeshNames, NamesOptionsAndFallbacks)
{
    ScratchDir dir;
    writeDyadSurfaces(dir);
    // --names wins over the files' names; the bound's are options.
    test::CommandResult r = runMyomesh("tetmesh " + dir.file("tt.off") + " " + dir.file("jsr.ply") + " -o " + dir.file("d.msh") +
                                       " --bound-subdivisions 2 --names tubule,sr --bound-name sphere --outside-name medium -q");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const std::string msh = test::readFileBytes(dir.file("d.msh"));
    for (const char* line : {"2 1 \"sphere\"", "2 2 \"tubule\"", "2 3 \"sr\"", "3 1 \"medium\"", "3 2 \"tubule_lumen\"", "3 3 \"sr_lumen\""})
        EXPECT_NE(msh.find(line), std::string::npos) << line;
    // Surfaces that record no name keep the fallbacks.
    writeMesh(dir.file("plain.off"), sphereMesh(Vec3(0, 0, 0), 100, 2));
    r = runMyomesh("tetmesh " + dir.file("plain.off") + " -o " + dir.file("p.msh") + " --bound-subdivisions 2 -q");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const std::string plain = test::readFileBytes(dir.file("p.msh"));
    for (const char* line : {"2 1 \"bound\"", "2 2 \"surface_2\"", "3 1 \"cytosol\"", "3 2 \"region_2\""})
        EXPECT_NE(plain.find(line), std::string::npos) << line;
    // Bad names are usage errors naming the option.
    r = runMyomesh("tetmesh " + dir.file("tt.off") + " -o " + dir.file("x.msh") + " --names a,b");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.err.find("--names: expected one name per surface (1)"), std::string::npos) << r.err;
    r = runMyomesh("tetmesh " + dir.file("tt.off") + " -o " + dir.file("x.msh") + " --names t-tubule");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.err.find("'t-tubule' must start with a letter"), std::string::npos) << r.err;
}

TEST(CliMeshNames, ConvertKeepsTheNameAndExportsInMicrometres)
{
    ScratchDir dir;
    MeshWriteOptions o;
    o.surfaceName = "jsr";
    const TriangleMesh sphere = sphereMesh(Vec3(2000, 0, 0), 150, 2);
    writeMesh(dir.file("jsr.off"), sphere, o);
    for (const char* out : {"jsr.obj", "jsr.ply", "jsr.stl", "jsr.vtk"}) {
        const test::CommandResult r = runMyomesh("convert " + dir.file("jsr.off") + " " + dir.file(out) + " --units um -q");
        ASSERT_EQ(r.exitCode, 0) << out << ": " << r.err;
        MeshFileInfo info;
        const TriangleMesh back = readMesh(dir.file(out), &info);
        EXPECT_EQ(info.name, "jsr") << out;
        EXPECT_EQ(info.unit, "um") << out;
        EXPECT_NEAR(back.vertices.empty() ? 0.0 : back.vertices[0][0], sphere.vertices[0][0], 1e-3) << out;
    }
    EXPECT_NE(test::readFileBytes(dir.file("jsr.obj")).find("# units: um\no jsr\n"), std::string::npos);
    // Back to nm: the unit read from the file, not taken for nm.
    ASSERT_EQ(runMyomesh("convert " + dir.file("jsr.obj") + " " + dir.file("back.off") + " -q").exitCode, 0);
    EXPECT_NEAR(readMesh(dir.file("back.off")).vertices[0][0], sphere.vertices[0][0], 1e-9);
    const test::CommandResult bad = runMyomesh("convert " + dir.file("jsr.off") + " " + dir.file("x.obj") + " --units furlong");
    EXPECT_EQ(bad.exitCode, 2) << bad.err;

    const std::string py = pythonWith("meshio");
    if (py.empty()) GTEST_SKIP() << "python3 with meshio not found";
    const nlohmann::json m = runPython(py, dir, R"(import json, sys, warnings
import meshio
warnings.simplefilter("ignore")
out = {}
for name in sys.argv[1:]:
    p = meshio.read(name).points
    out[name.rsplit("/", 1)[-1]] = [float(p[:, 0].min()), float(p[:, 0].max())]
print(json.dumps(out))
)", dir.file("jsr.obj") + " " + dir.file("jsr.ply") + " " + dir.file("jsr.stl"));
    for (const char* out : {"jsr.obj", "jsr.ply", "jsr.stl"}) {
        EXPECT_NEAR(m[out][0].get<double>(), 1.85, 1e-6) << out; // um: 2000 - 150 nm
        EXPECT_NEAR(m[out][1].get<double>(), 2.15, 1e-6) << out;
    }
}

TEST(CliMeshNames, ConvertWritesVdbInMicrometres)
{
    ScratchDir dir;
    ASSERT_EQ(runMyomesh("phantom em --out " + dir.file("em") + " -q").exitCode, 0);
    test::CommandResult r = runMyomesh("convert " + dir.file("em/image.mrc") + " " + dir.file("um.vdb") + " --units um -q");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    // myomesh reads it back in nm.
    r = runMyomesh("info " + dir.file("um.vdb") + " --json");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const nlohmann::json info = nlohmann::json::parse(r.out);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(info["voxel_size_nm"][k].get<double>(), 3.5, 1e-9) << info.dump();
    r = runMyomesh("convert " + dir.file("em/image.mrc") + " " + dir.file("x.tif") + " --units um");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.err.find("--units: applies to meshes and VDB output"), std::string::npos) << r.err;

    if (std::system("command -v vdb_print >/dev/null 2>&1") == 0) {
        const test::CommandResult p = runShell("vdb_print -m " + dir.file("um.vdb"));
        EXPECT_NE(p.out.find("units: um"), std::string::npos) << p.out;
        EXPECT_NE(p.out.find("voxel size: 0.0035"), std::string::npos) << p.out;
    }
    const std::string py = pythonWith("pyopenvdb");
    if (py.empty()) GTEST_SKIP() << "python3-openvdb (pyopenvdb) not found";
    const nlohmann::json g = runPython(py, dir, R"(import json, sys
import pyopenvdb as vdb
grid = vdb.read(sys.argv[1], "density")
print(json.dumps({"units": grid["units"], "voxel": list(grid.transform.voxelSize()),
                  "class": str(grid.gridClass), "name": grid.name}))
)", dir.file("um.vdb"));
    EXPECT_EQ(g["units"], "um");
    EXPECT_EQ(g["name"], "density");
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(g["voxel"][k].get<double>(), 0.0035, 1e-12);
}

TEST(CliMeshNames, RunReportTablesTheMarkers)
{
    ScratchDir dir;
    ASSERT_EQ(runMyomesh("phantom em --out " + dir.file("em") + " -q").exitCode, 0);
    const test::CommandResult r = runMyomesh("run --preset em-dyad " + dir.file("em/image.mrc") + " -o " + dir.file("run") + " -q");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const std::string report = test::readFileBytes(dir.file("run/report.md"));
    EXPECT_NE(report.find("| region | name | tetrahedra | volume (nm³) |"), std::string::npos) << report;
    EXPECT_NE(report.find("| 1 | cytosol | "), std::string::npos) << report;
    EXPECT_NE(report.find("| face marker | name | faces |"), std::string::npos) << report;
    for (const char* row : {"| 1 | bound | ", "| 2 | ttubule | "}) EXPECT_NE(report.find(row), std::string::npos) << row;
    // The jSR, when the segmentation found it (its stages are skipped otherwise).
    if (test::fileExists(dir.file("run/jsr.off"))) {
        EXPECT_NE(report.find("| 3 | jsr | "), std::string::npos);
        EXPECT_NE(report.find("| 3 | jsr_lumen | "), std::string::npos);
    }
}

} // namespace
} // namespace myomesh
