// Surface-mesh files: round trips, hand-written fixtures of each reader, MDL output,
// malformed input and atomic output.
#include "core/error.h"
#include "mesh/mesh_file.h"
#include "mesh/shape_meshes.h"
#include "test_support.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

using namespace myomesh;
namespace fs = std::filesystem;

namespace {

std::string slurp(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

void spit(const std::string& path, const std::string& bytes)
{
    std::ofstream out(path, std::ios::binary);
    out << bytes;
}

Provenance testProvenance() { return Provenance{"9.8.7", "myomesh convert a.vdb b.off", {{"iso", 0.5}}}; }

/// A sphere with coordinates that need all 17 digits, and markers.
TriangleMesh markedSphere()
{
    TriangleMesh mesh = sphereMesh(Vec3(1.0 / 3.0, -1234.5678, 1e-3), 987.654321, 2);
    for (std::size_t i = 0; i < mesh.triangles.size(); ++i) mesh.markers.push_back(int(i % 3) - 1);
    return mesh;
}

void expectSameTopology(const TriangleMesh& a, const TriangleMesh& b)
{
    ASSERT_EQ(a.vertices.size(), b.vertices.size());
    ASSERT_EQ(a.triangles.size(), b.triangles.size());
    for (std::size_t i = 0; i < a.triangles.size(); ++i) EXPECT_EQ(a.triangles[i], b.triangles[i]) << i;
}

/// Binary PLY writer for fixtures: appends a value in the given byte order.
template <typename T>
void put(std::string& out, T v, bool bigEndian)
{
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    const std::uint16_t one = 1;
    const bool hostLittle = *reinterpret_cast<const unsigned char*>(&one) == 1;
    if (bigEndian == hostLittle) std::reverse(b, b + sizeof(T));
    out.append(reinterpret_cast<const char*>(b), sizeof(T));
}

/// A unit square (one quad) plus a triangle, with an extra vertex property and an extra
/// element before the faces, to check that the reader skips what it does not need.
std::string binaryPly(bool bigEndian, bool doubles)
{
    std::string s = "ply\nformat ";
    s += bigEndian ? "binary_big_endian" : "binary_little_endian";
    s += " 1.0\ncomment fixture\nelement vertex 5\n";
    s += doubles ? "property double x\nproperty double y\nproperty double z\n"
                 : "property float x\nproperty float y\nproperty float z\n";
    s += "property uchar red\nelement edge 1\nproperty list uchar int vertex_pair\nproperty short crease\n";
    s += doubles ? "element face 2\nproperty list int uint vertex_indices\nproperty int marker\nend_header\n"
                 : "element face 2\nproperty list uchar int vertex_indices\nend_header\n";
    const double v[5][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0.5, 0.5, 1.25}};
    for (const auto& p : v) {
        for (double c : p) {
            if (doubles) put(s, c, bigEndian);
            else put(s, float(c), bigEndian);
        }
        put(s, std::uint8_t(200), bigEndian);
    }
    put(s, std::uint8_t(2), bigEndian);
    put(s, std::int32_t(0), bigEndian);
    put(s, std::int32_t(1), bigEndian);
    put(s, std::int16_t(-7), bigEndian);
    const std::vector<std::vector<int>> faces = {{0, 1, 2, 3}, {0, 1, 4}};
    for (std::size_t f = 0; f < faces.size(); ++f) {
        if (doubles) put(s, std::int32_t(faces[f].size()), bigEndian);
        else put(s, std::uint8_t(faces[f].size()), bigEndian);
        for (int i : faces[f]) {
            if (doubles) put(s, std::uint32_t(i), bigEndian);
            else put(s, std::int32_t(i), bigEndian);
        }
        if (doubles) put(s, std::int32_t(10 + int(f)), bigEndian);
    }
    return s;
}

void expectSquarePlusTriangle(const TriangleMesh& m)
{
    ASSERT_EQ(m.vertices.size(), 5u);
    ASSERT_EQ(m.triangles.size(), 3u); // the quad is split into a fan of two
    EXPECT_EQ(m.triangles[0], (Triangle{0, 1, 2}));
    EXPECT_EQ(m.triangles[1], (Triangle{0, 2, 3}));
    EXPECT_EQ(m.triangles[2], (Triangle{0, 1, 4}));
    EXPECT_EQ(m.vertices[4], Vec3(0.5, 0.5, 1.25));
    EXPECT_EQ(m.vertices[2], Vec3(1, 1, 0));
}

/// Expects readMesh(path) to throw an Error about \p path whose problem contains \p text.
void expectReadError(const std::string& path, const std::string& text)
{
    try {
        readMesh(path);
        ADD_FAILURE() << path << ": no error, expected '" << text << "'";
    } catch (const Error& e) {
        EXPECT_EQ(e.subject(), path);
        EXPECT_NE(e.problem().find(text), std::string::npos) << path << ": '" << e.problem() << "'";
    }
}

} // namespace

TEST(MeshFile, RecognizesExtensions)
{
    for (const char* p : {"a.off", "b.OBJ", "dir/c.Ply", "d.stl", "e.vtk", "f.mdl"}) EXPECT_TRUE(isMeshPath(p)) << p;
    for (const char* p : {"a.vdb", "b.tif", "off", "c.off.gz", "mesh"}) EXPECT_FALSE(isMeshPath(p)) << p;
}

TEST(MeshFile, TextFormatsRoundTripExactly)
{
    test::ScratchDir dir;
    const TriangleMesh mesh = markedSphere();
    MeshWriteOptions options;
    options.provenance = testProvenance();
    options.plyDouble = true; // exact; the float default is tested below
    for (const std::string ext : {"off", "obj", "ply", "vtk", "OFF", "Ply"}) {
        const std::string path = dir.file("sphere." + ext);
        writeMesh(path, mesh, options);
        const TriangleMesh back = readMesh(path);
        SCOPED_TRACE(ext);
        expectSameTopology(mesh, back);
        for (std::size_t i = 0; i < mesh.vertices.size(); ++i) EXPECT_EQ(mesh.vertices[i], back.vertices[i]) << i;
        const bool storesMarkers = ext == "ply" || ext == "Ply" || ext == "vtk";
        if (storesMarkers) EXPECT_EQ(back.markers, mesh.markers);
        else EXPECT_TRUE(back.markers.empty());
    }
    // Float PLY (the default): each coordinate is the float nearest to it.
    writeMesh(dir.file("float.ply"), mesh);
    const TriangleMesh floats = readMesh(dir.file("float.ply"));
    expectSameTopology(mesh, floats);
    EXPECT_EQ(floats.markers, mesh.markers);
    for (std::size_t i = 0; i < mesh.vertices.size(); ++i)
        for (int k = 0; k < 3; ++k) EXPECT_EQ(floats.vertices[i][k], double(float(mesh.vertices[i][k]))) << i;
    // Without markers, PLY and VTK write none and read none.
    TriangleMesh plain = mesh;
    plain.markers.clear();
    for (const std::string ext : {"ply", "vtk"}) {
        writeMesh(dir.file("plain." + ext), plain, options);
        EXPECT_TRUE(readMesh(dir.file("plain." + ext)).markers.empty()) << ext;
        EXPECT_EQ(slurp(dir.file("plain." + ext)).find("marker"), std::string::npos) << ext;
    }
}

TEST(MeshFile, PlyIsWrittenBinaryLittleEndian)
{
    // The header, then 3 floats (or doubles) a vertex and (count, 3 indices, marker) a face,
    // little-endian.
    test::ScratchDir dir;
    const TriangleMesh mesh = markedSphere();
    for (const bool doubles : {false, true}) {
        SCOPED_TRACE(doubles ? "double" : "float");
        MeshWriteOptions options;
        options.plyDouble = doubles;
        writeMesh(dir.file("sphere.ply"), mesh, options);
        const std::string bytes = slurp(dir.file("sphere.ply"));
        ASSERT_EQ(bytes.rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
        const std::string type = doubles ? "double" : "float";
        EXPECT_NE(bytes.find("property " + type + " x\nproperty " + type + " y\nproperty " + type + " z\n"), std::string::npos);
        const std::string end = "end_header\n";
        const std::size_t body = bytes.find(end) + end.size();
        const std::size_t vertexBytes = doubles ? 24 : 12;
        ASSERT_EQ(bytes.size(), body + vertexBytes * mesh.vertices.size() + 17 * mesh.triangles.size());
        auto little = [&](std::size_t at, std::size_t size) {
            std::uint64_t v = 0;
            for (std::size_t k = 0; k < size; ++k) v |= std::uint64_t(static_cast<unsigned char>(bytes[at + k])) << (8 * k);
            return v;
        };
        const std::uint64_t xBits = little(body + vertexBytes * 5, vertexBytes / 3); // vertex 5's x
        if (doubles) {
            double x;
            std::memcpy(&x, &xBits, sizeof x);
            EXPECT_EQ(x, mesh.vertices[5][0]);
        } else {
            const std::uint32_t bits = std::uint32_t(xBits);
            float x;
            std::memcpy(&x, &bits, sizeof x);
            EXPECT_EQ(x, float(mesh.vertices[5][0]));
        }
        const std::size_t face = body + vertexBytes * mesh.vertices.size() + 17 * 7; // face 7
        EXPECT_EQ(little(face, 1), 3u);
        for (int k = 0; k < 3; ++k) EXPECT_EQ(little(face + 1 + 4 * k, 4), std::uint64_t(mesh.triangles[7][k]));
        EXPECT_EQ(std::int32_t(little(face + 13, 4)), mesh.markers[7]);
    }
}

TEST(MeshFile, EmptyMeshRoundTrips)
{
    test::ScratchDir dir;
    for (const char* ext : {"off", "obj", "ply", "stl", "vtk"}) {
        const std::string path = dir.file(std::string("empty.") + ext);
        writeMesh(path, TriangleMesh());
        const TriangleMesh back = readMesh(path);
        EXPECT_TRUE(back.empty()) << ext;
        EXPECT_TRUE(back.vertices.empty()) << ext;
    }
}

TEST(MeshFile, StlRoundTripWeldsVertices)
{
    test::ScratchDir dir;
    const TriangleMesh mesh = markedSphere();
    MeshWriteOptions options;
    options.provenance = testProvenance();
    const std::string path = dir.file("sphere.stl");
    writeMesh(path, mesh, options);
    const std::string bytes = slurp(path);
    ASSERT_EQ(bytes.size(), 84 + 50 * mesh.triangles.size());
    EXPECT_EQ(bytes.rfind("units: nm; myomesh 9.8.7: myomesh convert a.vdb b.off", 0), 0u);
    const TriangleMesh back = readMesh(path);
    // Corners with equal coordinates become one vertex again.
    ASSERT_EQ(back.vertices.size(), mesh.vertices.size());
    ASSERT_EQ(back.triangles.size(), mesh.triangles.size());
    EXPECT_TRUE(back.markers.empty());
    for (std::size_t i = 0; i < mesh.triangles.size(); ++i)
        for (int c = 0; c < 3; ++c) {
            const Vec3& a = mesh.vertices[std::size_t(mesh.triangles[i][std::size_t(c)])];
            const Vec3& b = back.vertices[std::size_t(back.triangles[i][std::size_t(c)])];
            for (int k = 0; k < 3; ++k) EXPECT_EQ(b[k], double(float(a[k])));
        }
}

TEST(MeshFile, ProvenanceIsInTheComments)
{
    test::ScratchDir dir;
    MeshWriteOptions options;
    options.provenance = testProvenance();
    options.surfaceName = "ttubule";
    const TriangleMesh mesh = boxMesh(Vec3(0, 0, 0), Vec3(1, 1, 1));
    const std::string summary = "myomesh 9.8.7: myomesh convert a.vdb b.off";
    const std::string json = options.provenance.toJson();
    for (const auto& [ext, prefix] : std::vector<std::pair<std::string, std::string>>{
             {"off", "# "}, {"obj", "# "}, {"ply", "comment "}, {"mdl", "/* "}}) {
        writeMesh(dir.file("box." + ext), mesh, options);
        const std::string text = slurp(dir.file("box." + ext));
        EXPECT_NE(text.find(prefix + summary), std::string::npos) << ext;
        EXPECT_NE(text.find(prefix + json), std::string::npos) << ext;
    }
    writeMesh(dir.file("box.vtk"), mesh, options);
    std::istringstream vtk(slurp(dir.file("box.vtk")));
    std::string line;
    std::getline(vtk, line);
    EXPECT_EQ(line, "# vtk DataFile Version 3.0");
    std::getline(vtk, line);
    EXPECT_EQ(line, "name: ttubule; units: nm; " + summary);
}

TEST(MeshFile, NamesAndUnitsAreRecordedAndReadBack)
{
    // Written in um (for Blender: 1 um = 1 unit), read back in nm with the name.
    test::ScratchDir dir;
    const TriangleMesh mesh = markedSphere();
    MeshWriteOptions options;
    options.provenance = testProvenance();
    options.surfaceName = "ttubule";
    options.unit = "um";
    const std::vector<std::pair<std::string, std::string>> labels = {
        {"off", "# name: ttubule\n# units: um\n"}, {"obj", "# units: um\no ttubule\n"},
        {"ply", "comment name: ttubule\ncomment units: um\n"}, {"vtk", "\nname: ttubule; units: um; myomesh 9.8.7"},
        {"stl", "name: ttubule; units: um; myomesh 9.8.7"}};
    for (const auto& [ext, label] : labels) {
        SCOPED_TRACE(ext);
        const std::string path = dir.file("tt." + ext);
        writeMesh(path, mesh, options);
        EXPECT_NE(slurp(path).find(label), std::string::npos);
        MeshFileInfo info;
        const TriangleMesh back = readMesh(path, &info);
        EXPECT_EQ(info.name, "ttubule");
        EXPECT_EQ(info.unit, "um");
        ASSERT_EQ(back.vertices.size(), mesh.vertices.size());
        // Text keeps every digit of x / 1000; PLY and STL hold floats.
        const double tolerance = ext == "ply" || ext == "stl" ? 2e-4 : 1e-9;
        double worst = 0;
        for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
            const Vec3& a = mesh.vertices[i];
            const Vec3& b = back.vertices[std::size_t(i)];
            if (ext != "stl") worst = std::max(worst, (a - b).norm());
        }
        EXPECT_LT(worst, tolerance);
        if (ext == "stl") { // welded anew: compare the corners
            for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
                for (int c = 0; c < 3; ++c)
                    worst = std::max(worst, (mesh.vertices[std::size_t(mesh.triangles[t][c])] - back.vertices[std::size_t(back.triangles[t][c])]).norm());
            EXPECT_LT(worst, tolerance);
        }
    }
    // MDL is in um whatever the unit.
    writeMesh(dir.file("tt.mdl"), mesh, options);
    EXPECT_NE(slurp(dir.file("tt.mdl")).find("ttubule POLYGON_LIST"), std::string::npos);
    // No name given: none recorded (OBJ's object is "surface"), nm stated.
    MeshWriteOptions plain;
    for (const char* ext : {"off", "obj", "ply", "vtk", "stl"}) {
        writeMesh(dir.file(std::string("plain.") + ext), mesh, plain);
        MeshFileInfo info;
        readMesh(dir.file(std::string("plain.") + ext), &info);
        EXPECT_EQ(info.name, std::string(ext) == "obj" ? "surface" : "") << ext;
        EXPECT_EQ(info.unit, "nm") << ext;
    }
    // Other programs' files: OBJ's first o, an ASCII STL's solid name, no unit (nm).
    spit(dir.file("other.obj"), "# from Blender\no Cube\nv 0 0 0\nv 1 0 0\nv 0 1 0\no Other\nf 1 2 3\n");
    spit(dir.file("other.stl"), "solid jsr_sheet\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
                                "endloop\nendfacet\nendsolid jsr_sheet\n");
    for (const auto& [file, name] : {std::pair<std::string, std::string>{"other.obj", "Cube"}, {"other.stl", "jsr_sheet"}}) {
        MeshFileInfo info;
        const TriangleMesh m = readMesh(dir.file(file), &info);
        EXPECT_EQ(info.name, name) << file;
        EXPECT_EQ(info.unit, "nm") << file;
        EXPECT_EQ(m.vertices[1], Vec3(1, 0, 0)) << file;
    }
}

/// python3 with meshio (Debian's python3-meshio may sit beside another python3), or "".
std::string pythonWithMeshio()
{
    for (const char* py : {"/usr/bin/python3", "python3"})
        if (std::system((std::string(py) + " -c 'import meshio' >/dev/null 2>&1").c_str()) == 0) return py;
    return "";
}

TEST(MeshFile, MeshioReadsTheExportedUnits)
{
    const std::string py = pythonWithMeshio();
    if (py.empty()) GTEST_SKIP() << "python3 with meshio not found";
    test::ScratchDir dir;
    // meshio 5 reads a PLY element's properties one after the other, not interleaved as the
    // format has them, so it misreads a face marker after the index list: no markers here.
    TriangleMesh mesh = markedSphere(); // radius 987.65 nm about (0.33, -1234.57, 0.001)
    mesh.markers.clear();
    MeshWriteOptions options;
    options.surfaceName = "ttubule";
    options.unit = "um";
    // (meshio reads no legacy VTK POLYDATA.)
    const std::vector<std::string> exts = {"ply", "obj", "off", "stl"};
    for (const std::string& ext : exts) writeMesh(dir.file("tt." + ext), mesh, options);
    const std::string script = dir.file("read.py");
    spit(script, R"(import json, sys, warnings
import meshio
warnings.simplefilter("ignore")
out = {}
for ext in sys.argv[2:]:
    m = meshio.read(sys.argv[1] + "/tt." + ext)
    out[ext] = {"dtype": str(m.points.dtype), "min": [float(x) for x in m.points.min(axis=0)],
                "max": [float(x) for x in m.points.max(axis=0)], "triangles": sum(len(b.data) for b in m.cells if b.type == "triangle")}
print(json.dumps(out))
)");
    std::string cmd = py + " " + script + " " + dir.path();
    for (const std::string& ext : exts) cmd += " " + ext;
    const test::CommandResult r = test::runShell(cmd);
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    Vec3 lo(1e300, 1e300, 1e300), hi(-1e300, -1e300, -1e300);
    for (const Vec3& v : mesh.vertices)
        for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], v[k]), hi[k] = std::max(hi[k], v[k]);
    for (const std::string& ext : exts) {
        SCOPED_TRACE(ext);
        for (int k = 0; k < 3; ++k) {
            EXPECT_NEAR(j[ext]["min"][k].get<double>(), lo[k] / 1000, 1e-6);
            EXPECT_NEAR(j[ext]["max"][k].get<double>(), hi[k] / 1000, 1e-6);
        }
        EXPECT_EQ(j[ext]["triangles"], mesh.triangles.size());
    }
    EXPECT_EQ(j["ply"]["dtype"], "float32"); // float PLY, as vdb_tool needs
}

TEST(MeshFile, VdbToolReadsFloatPly)
{
    if (std::system("command -v vdb_tool >/dev/null 2>&1") != 0) GTEST_SKIP() << "vdb_tool (Debian libopenvdb-tools) is not installed";
    test::ScratchDir dir;
    const TriangleMesh mesh = sphereMesh(Vec3(0, 0, 0), 100, 2);
    writeMesh(dir.file("s.ply"), mesh);
    MeshWriteOptions doubles;
    doubles.plyDouble = true;
    writeMesh(dir.file("d.ply"), mesh, doubles);
    // The default converts to a level set; vdb_tool refuses `property double x`.
    const test::CommandResult ok = test::runShell("vdb_tool -read " + dir.file("s.ply") + " -mesh2ls d=32 -write " + dir.file("s.vdb"));
    EXPECT_EQ(ok.exitCode, 0) << ok.out << ok.err;
    EXPECT_TRUE(test::fileExists(dir.file("s.vdb")));
    const test::CommandResult refused = test::runShell("vdb_tool -read " + dir.file("d.ply") + " -print");
    EXPECT_NE((refused.out + refused.err).find("invalid vertex property"), std::string::npos) << refused.out << refused.err;
}

TEST(MeshFile, UnknownUnitsAreErrorsNamingTheFile)
{
    test::ScratchDir dir;
    const TriangleMesh mesh = boxMesh(Vec3(0, 0, 0), Vec3(1, 1, 1));
    MeshWriteOptions options;
    options.unit = "furlong";
    try {
        writeMesh(dir.file("box.off"), mesh, options);
        ADD_FAILURE() << "no error for unit 'furlong'";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("box.off"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("unknown unit 'furlong'"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(test::fileExists(dir.file("box.off")));
    spit(dir.file("odd.off"), "OFF\n# units: parsec\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
    expectReadError(dir.file("odd.off"), "records units 'parsec'");
    // A unit that scales past the coordinate bound.
    spit(dir.file("far.off"), "OFF\n# units: m\n3 1 0\n0 0 0\n1e25 0 0\n0 1 0\n3 0 1 2\n");
    expectReadError(dir.file("far.off"), "beyond +-1e30");
    EXPECT_EQ(meshUnitNm("um"), 1000.0);
    EXPECT_EQ(meshUnitNm("\xC2\xB5m"), 1000.0);
    EXPECT_EQ(meshUnitNm("pixel"), 0.0);
}

TEST(MeshFile, ReadsBinaryPly)
{
    test::ScratchDir dir;
    for (bool big : {false, true})
        for (bool doubles : {false, true}) {
            SCOPED_TRACE(std::string(big ? "big" : "little") + (doubles ? " double" : " float"));
            const std::string path = dir.file("fixture.ply");
            spit(path, binaryPly(big, doubles));
            const TriangleMesh m = readMesh(path);
            expectSquarePlusTriangle(m);
            if (doubles) EXPECT_EQ(m.markers, (std::vector<int>{10, 10, 11}));
            else EXPECT_TRUE(m.markers.empty());
        }
    // Cut inside the face list.
    std::string cut = binaryPly(false, false);
    cut.resize(cut.size() - 3);
    spit(dir.file("cut.ply"), cut);
    expectReadError(dir.file("cut.ply"), "face 1: truncated");
}

TEST(MeshFile, ReadsAsciiStl)
{
    test::ScratchDir dir;
    const std::string path = dir.file("square.stl");
    spit(path, "solid square\n"
               "  facet normal 0 0 1\n    outer loop\n"
               "      vertex 0 0 0\n      vertex 1 0 0\n      vertex 1 1 0\n"
               "    endloop\n  endfacet\n"
               "  FACET NORMAL 0 0 1\n    OUTER LOOP\n"
               "      VERTEX 0 0 0\n      VERTEX 1 1 0\n      VERTEX 0e0 1.0 -0.0\n"
               "    ENDLOOP\n  ENDFACET\n"
               "endsolid square\n"
               "solid second\n  facet normal 0 0 1 outer loop vertex 5 5 5 vertex 6 5 5 vertex 5 6 5\n"
               "  endloop endfacet\nendsolid\n");
    const TriangleMesh m = readMesh(path);
    ASSERT_EQ(m.triangles.size(), 3u);
    ASSERT_EQ(m.vertices.size(), 7u); // the shared edge is welded, -0 equals 0
    EXPECT_EQ(m.triangles[0], (Triangle{0, 1, 2}));
    EXPECT_EQ(m.triangles[1], (Triangle{0, 2, 3}));
    EXPECT_EQ(m.vertices[3], Vec3(0, 1, 0));
    EXPECT_EQ(m.vertices[6], Vec3(5, 6, 5));

    spit(dir.file("noloop.stl"), "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                                 "vertex 0 1 0\nendfacet\nendsolid\n");
    expectReadError(dir.file("noloop.stl"), "line 7: expected 'endloop'");
    spit(dir.file("open.stl"), "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n");
    expectReadError(dir.file("open.stl"), "truncated");
}

TEST(MeshFile, ReadsObjAndOffVariants)
{
    test::ScratchDir dir;
    spit(dir.file("a.obj"), "# comment\nmtllib x.mtl\no thing\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                            "vn 0 0 1\nvt 0 0\nv 0.5 0.5 1.25 # apex\ng part\nusemtl m\ns off\n"
                            "f 1/1/1 2/1/1 3//1 4\nf -5 -4 -1\n");
    expectSquarePlusTriangle(readMesh(dir.file("a.obj")));
    spit(dir.file("a.off"), "OFF # header comment\n# counts next\n5 2 0\n\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n"
                            "0.5 0.5 1.25\n4 0 1 2 3\n3 0 1 4 # triangle\n");
    expectSquarePlusTriangle(readMesh(dir.file("a.off")));
    spit(dir.file("c.off"), "COFF\n5 2 0\n0 0 0 255 0 0 255\n1 0 0 1 2 3 4\n1 1 0 1 2 3 4\n0 1 0 1 2 3 4\n"
                            "0.5 0.5 1.25 1 2 3 4\n4 0 1 2 3 9 9 9\n3 0 1 4\n");
    expectSquarePlusTriangle(readMesh(dir.file("c.off")));
}

TEST(MeshFile, ReadsVtkLegacyFormats)
{
    test::ScratchDir dir;
    // Format 5.1 (offsets and connectivity), a vertex cell before the polygons, and a second
    // scalar array before the markers.
    spit(dir.file("new.vtk"), "# vtk DataFile Version 5.1\nfixture\nASCII\nDATASET POLYDATA\n"
                              "POINTS 5 float\n0 0 0 1 0 0 1 1 0\n0 1 0 0.5 0.5 1.25\n"
                              "VERTICES 2 1\nOFFSETS vtktypeint64\n0 1\nCONNECTIVITY vtktypeint64\n4\n"
                              "POLYGONS 3 7\nOFFSETS vtktypeint64\n0 4 7\nCONNECTIVITY vtktypeint64\n0 1 2 3\n0 1 4\n"
                              "CELL_DATA 3\nSCALARS quality float 1\nLOOKUP_TABLE default\n0.5 0.1 0.2\n"
                              "SCALARS marker int 1\nLOOKUP_TABLE default\n-1 7 8\n");
    TriangleMesh m = readMesh(dir.file("new.vtk"));
    expectSquarePlusTriangle(m);
    EXPECT_EQ(m.markers, (std::vector<int>{7, 7, 8}));
    spit(dir.file("old.vtk"), "# vtk DataFile Version 3.0\nfixture\nASCII\nDATASET POLYDATA\n"
                              "POINTS 5 double\n0 0 0 1 0 0 1 1 0\n0 1 0 0.5 0.5 1.25\n"
                              "POLYGONS 2 9\n4 0 1 2 3\n3 0 1 4\nPOINT_DATA 5\nSCALARS t float\n"
                              "LOOKUP_TABLE default\n1 2 3 4 5\n");
    m = readMesh(dir.file("old.vtk"));
    expectSquarePlusTriangle(m);
    EXPECT_TRUE(m.markers.empty());
}

TEST(MeshFile, MdlIsAnMCellPolygonListInMicrometres)
{
    test::ScratchDir dir;
    TriangleMesh mesh = boxMesh(Vec3(-500, 0, 1500), Vec3(2500, 1000, 3000));
    MeshWriteOptions options;
    options.provenance = testProvenance();
    options.surfaceName = "ttubule";
    options.regionPrefix = "face";
    writeMesh(dir.file("plain.mdl"), mesh, options);
    std::string text = slurp(dir.file("plain.mdl"));
    EXPECT_NE(text.find("ttubule POLYGON_LIST\n{"), std::string::npos);
    EXPECT_NE(text.find("VERTEX_LIST"), std::string::npos);
    EXPECT_NE(text.find("ELEMENT_CONNECTIONS"), std::string::npos);
    EXPECT_NE(text.find("[-0.5, 0, 1.5]"), std::string::npos); // nm / 1000
    EXPECT_NE(text.find("[2.5, 1, 3]"), std::string::npos);
    EXPECT_EQ(text.find("-500"), std::string::npos);
    EXPECT_NE(text.find("[0, 2, 3]"), std::string::npos); // first triangle
    EXPECT_NE(text.find("face\n    {\n      ELEMENT_LIST = [ALL_ELEMENTS]"), std::string::npos);
    std::size_t vertexLines = 0, open = 0, close = 0;
    for (char c : text.substr(text.find("POLYGON_LIST"))) {
        open += c == '{';
        close += c == '}';
    }
    for (std::size_t at = text.find("\n    ["); at != std::string::npos; at = text.find("\n    [", at + 1))
        ++vertexLines;
    EXPECT_EQ(vertexLines, mesh.vertices.size() + mesh.triangles.size());
    EXPECT_EQ(open, close);
    EXPECT_EQ(open, 5u); // object, vertices, elements, regions, one region

    // One region per marker value, listing its triangles (runs as "a TO b").
    mesh.markers = {3, 3, 3, 3, 7, 7, 3, 3, 7, 7, 7, 3};
    writeMesh(dir.file("marked.mdl"), mesh, options);
    text = slurp(dir.file("marked.mdl"));
    EXPECT_NE(text.find("face3\n    {\n      ELEMENT_LIST = [0 TO 3, 6, 7, 11]"), std::string::npos) << text;
    EXPECT_NE(text.find("face7\n    {\n      ELEMENT_LIST = [4, 5, 8 TO 10]"), std::string::npos) << text;
    // Names MCell cannot parse are refused.
    options.regionPrefix = "bad-name";
    EXPECT_THROW(writeMesh(dir.file("bad.mdl"), mesh, options), Error);
    EXPECT_FALSE(test::fileExists(dir.file("bad.mdl")));
    EXPECT_EQ(text.find("ALL_ELEMENTS"), std::string::npos);

    try {
        readMesh(dir.file("marked.mdl"));
        ADD_FAILURE() << "MDL read should fail";
    } catch (const Error& e) {
        EXPECT_NE(e.problem().find("write-only"), std::string::npos);
    }
}

TEST(MeshFile, MalformedFilesNameTheFileAndTheProblem)
{
    test::ScratchDir dir;
    struct Case {
        std::string name, content, problem;
    };
    const std::vector<Case> cases = {
        {"empty.off", "", "empty file"},
        {"magic.off", "PLY\n3 1 0\n", "not an OFF file"},
        {"short.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n", "line 5: truncated: expected 3 vertices, found 2"},
        {"faces.off", "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "truncated: expected 2 faces, found 1"},
        {"range.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", "line 6: face 0: vertex index 3 out of range"},
        {"two.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n", "face 0 has 2 vertices"},
        {"nan.off", "OFF\n3 1 0\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n", "line 4: non-finite coordinate"},
        {"inf.obj", "v 0 0 0\nv inf 0 0\nv 0 1 0\nf 1 2 3\n", "line 2: non-finite coordinate"},
        {"word.off", "OFF\n3 1 0\n0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n", "line 4: bad coordinate 'x'"},
        {"counts.off", "OFF\n-3 1 0\n", "bad counts"},
        {"range.obj", "v 0 0 0\nv 1 0 0\nf 1 2 3\n", "line 3: face 0: vertex index 3 out of range"},
        {"two.obj", "v 0 0 0\nv 1 0 0\nf 1 2\n", "face 0 has 2 vertices"},
        {"header.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n", "no end_header"},
        {"noxyz.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n", "x, y and z"},
        {"short.ply",
         "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
         "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n",
         "truncated"},
        {"range.ply",
         "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
         "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
         "line 13: face 0: vertex index 7 out of range"},
        {"binary.stl", std::string(84, '\0') + std::string(49, '\0'), "binary STL size mismatch"},
        {"tiny.stl", "xyz", "not an STL file"},
        {"counts.vtk",
         "# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n0 0 0 1 0 0 0 1 0\n"
         "POLYGONS 1 5\n3 0 1 2\n",
         "does not match"},
        {"grid.vtk", "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\n", "expected POLYDATA"},
        {"short.vtk", "# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n0 0 0 1 0 0 0 1\n",
         "missing coordinate"},
        {"mesh.xyz", "", "unknown mesh format"},
    };
    for (const Case& c : cases) {
        spit(dir.file(c.name), c.content);
        expectReadError(dir.file(c.name), c.problem);
    }
    expectReadError(dir.file("absent.off"), "cannot open");
    // A binary STL whose facet holds a NaN.
    std::string stl(80, ' ');
    put(stl, std::uint32_t(1), false);
    for (int k = 0; k < 12; ++k) put(stl, k == 5 ? std::nanf("") : float(k), false);
    stl.append(2, '\0');
    spit(dir.file("nan.stl"), stl);
    expectReadError(dir.file("nan.stl"), "facet 0: non-finite coordinate");
}

TEST(MeshFile, FailedWritesLeaveNothingBehind)
{
    test::ScratchDir dir;
    const TriangleMesh mesh = boxMesh(Vec3(0, 0, 0), Vec3(1, 1, 1));
    for (const char* ext : {"off", "obj", "ply", "stl", "vtk", "mdl"}) {
        const std::string path = dir.file(std::string("missing/box.") + ext);
        try {
            writeMesh(path, mesh);
            ADD_FAILURE() << path << " written";
        } catch (const Error& e) {
            EXPECT_EQ(e.subject(), path);
        }
        EXPECT_FALSE(fs::exists(dir.file("missing")));
    }
    // A bad mesh leaves an existing file untouched and no temporary file.
    const std::string path = dir.file("box.off");
    writeMesh(path, mesh);
    const std::string before = slurp(path);
    TriangleMesh bad = mesh;
    bad.triangles[5][2] = 99;
    EXPECT_THROW(writeMesh(path, bad), Error);
    bad = mesh;
    bad.markers = {1, 2};
    EXPECT_THROW(writeMesh(path, bad), Error);
    EXPECT_THROW(writeMesh(dir.file("box.unknown"), mesh), Error);
    EXPECT_EQ(slurp(path), before);
    std::size_t files = 0;
    for (const auto& entry : fs::directory_iterator(dir.path())) {
        (void)entry;
        ++files;
    }
    EXPECT_EQ(files, 1u);
}

TEST(MeshFile, LargeMeshReadsAndWritesQuickly)
{
    test::ScratchDir dir;
    const TriangleMesh mesh = sphereMesh(Vec3(0, 0, 0), 5000, 7); // 327680 triangles
    for (const char* ext : {"off", "ply", "stl"}) {
        const std::string path = dir.file(std::string("big.") + ext);
        const auto t0 = std::chrono::steady_clock::now();
        writeMesh(path, mesh);
        const auto t1 = std::chrono::steady_clock::now();
        const TriangleMesh back = readMesh(path);
        const auto t2 = std::chrono::steady_clock::now();
        std::cout << ext << ": " << mesh.triangles.size() << " triangles written in "
                  << std::chrono::duration<double>(t1 - t0).count() << " s, read in "
                  << std::chrono::duration<double>(t2 - t1).count() << " s\n";
        EXPECT_EQ(back.triangles.size(), mesh.triangles.size());
        EXPECT_EQ(back.vertices.size(), mesh.vertices.size());
        EXPECT_LT(std::chrono::duration<double>(t2 - t1).count(), 10.0);
    }
}

TEST(MeshFile, ReadsTheRealTTubuleMesh)
{
    const std::string data = test::sharedDataDir();
    if (data.empty() || !test::fileExists(data + "/mesh/single-TT.off")) GTEST_SKIP() << "no ../shared/data";
    const TriangleMesh m = readMesh(data + "/mesh/single-TT.off");
    EXPECT_EQ(m.vertices.size(), 4980u);
    EXPECT_EQ(m.triangles.size(), 9956u);
    EXPECT_EQ(m.vertices[0], Vec3(27.68, -54.93, -145.0));
    test::ScratchDir dir;
    MeshWriteOptions doubles;
    doubles.plyDouble = true;
    writeMesh(dir.file("tt.ply"), m, doubles);
    const TriangleMesh back = readMesh(dir.file("tt.ply"));
    expectSameTopology(m, back);
    EXPECT_EQ(back.vertices, m.vertices);
    // Float PLY (the default): within half a float step, 4e-6 nm at 145 nm.
    writeMesh(dir.file("tt-float.ply"), m);
    const TriangleMesh floats = readMesh(dir.file("tt-float.ply"));
    double worst = 0;
    for (std::size_t i = 0; i < m.vertices.size(); ++i) worst = std::max(worst, (floats.vertices[i] - m.vertices[i]).norm());
    EXPECT_LT(worst, 1e-5);
}
