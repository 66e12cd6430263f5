// MRC2014 reader and writer: modes, byte orders, axis order, voxel size, origin,
// extended header, the real EMDB maps, round trips and bad input.
#include "mrc_test_files.h"
#include "test_support.h"

#include "core/error.h"
#include "core/volume_statistics.h"
#include "io/mrc.h"
#include "io/vdb.h"

#include <openvdb/tools/LevelSetSphere.h>

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

using namespace myomesh;
using namespace myomesh::test;

namespace {

float valueAt(const VolumePtr& v, int i, int j, int k)
{
    auto g = openvdb::GridBase::grid<openvdb::FloatGrid>(v);
    return g->tree().getValue(openvdb::Coord(i, j, k));
}

template <typename S>
std::vector<S> ramp(std::size_t n, double scale, double offset)
{
    std::vector<S> v(n);
    for (std::size_t i = 0; i < n; ++i) v[i] = S(offset + scale * double(i));
    return v;
}

std::string errorOf(const std::function<void()>& f)
{
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

} // namespace

TEST(Mrc, ReadsEveryModeInBothByteOrders)
{
    ScratchDir dir;
    for (bool big : {false, true}) {
        MrcSpec s;
        s.bigEndian = big;
        const std::size_t n = 4 * 3 * 2;
        s.mode = 0; s.imod = false; // MRC2014: signed bytes
        writeMrcFile(dir.file("m0s.mrc"), s, ramp<std::int8_t>(n, -5, 60));
        s.imod = true; s.imodSigned = false; // IMOD flags: unsigned bytes
        writeMrcFile(dir.file("m0u.mrc"), s, ramp<std::uint8_t>(n, 10, 10));
        s.imod = false;
        s.mode = 1; writeMrcFile(dir.file("m1.mrc"), s, ramp<std::int16_t>(n, -1000, 300));
        s.mode = 2; writeMrcFile(dir.file("m2.mrc"), s, ramp<float>(n, 0.25, -3));
        s.mode = 6; writeMrcFile(dir.file("m6.mrc"), s, ramp<std::uint16_t>(n, 2000, 5));
        std::vector<std::uint16_t> halves(n);
        for (std::size_t i = 0; i < n; ++i) halves[i] = floatToHalf(float(i) * 0.5f - 2.0f);
        s.mode = 12; writeMrcFile(dir.file("m12.mrc"), s, halves);

        for (std::size_t i = 0; i < n; ++i) {
            const int x = int(i % 4), y = int((i / 4) % 3), z = int(i / 12);
            EXPECT_EQ(valueAt(readMrc(dir.file("m0s.mrc")), x, y, z), float(std::int8_t(60 - 5 * double(i)))) << big;
            EXPECT_EQ(valueAt(readMrc(dir.file("m0u.mrc")), x, y, z), float(10 + 10 * i)) << big;
            EXPECT_EQ(valueAt(readMrc(dir.file("m1.mrc")), x, y, z), float(300 - 1000 * double(i)));
            EXPECT_EQ(valueAt(readMrc(dir.file("m2.mrc")), x, y, z), float(-3 + 0.25 * double(i)));
            EXPECT_EQ(valueAt(readMrc(dir.file("m6.mrc")), x, y, z), float(5 + 2000 * i));
            EXPECT_EQ(valueAt(readMrc(dir.file("m12.mrc")), x, y, z), float(i) * 0.5f - 2.0f);
        }
        EXPECT_EQ(readMrcHeader(dir.file("m2.mrc")).littleEndian, !big);
    }
}

TEST(Mrc, GuessesByteOrderWithoutStamp)
{
    ScratchDir dir;
    MrcSpec s;
    s.bigEndian = true;
    s.stamp = false;
    writeMrcFile(dir.file("old.mrc"), s, ramp<float>(24, 1, 0));
    EXPECT_FALSE(readMrcHeader(dir.file("old.mrc")).littleEndian);
    EXPECT_EQ(valueAt(readMrc(dir.file("old.mrc")), 3, 2, 1), 23.0f);
}

TEST(Mrc, VoxelSizeOriginStartAndAxisOrder)
{
    ScratchDir dir;
    MrcSpec s;
    s.nx = 5; s.ny = 4; s.nz = 3;      // columns, rows, sections
    s.axes[0] = 3; s.axes[1] = 1; s.axes[2] = 2; // columns along z, rows along x, sections along y
    s.start[0] = 7; s.start[1] = -2; s.start[2] = 1;
    s.cellA[0] = 4 * 2.0f; s.cellA[1] = 3 * 3.0f; s.cellA[2] = 5 * 4.0f; // Å: x has 4 (rows), y 3, z 5
    s.originA[0] = 100; s.originA[1] = -50; s.originA[2] = 0;
    s.nsymbt = 96;
    writeMrcFile(dir.file("axes.mrc"), s, ramp<float>(60, 1, 0));
    VolumePtr v = readMrc(dir.file("axes.mrc"));
    const openvdb::CoordBBox box = volumeIndexBox(*v);
    // x from rows (start -2, 4 rows), y from sections (start 1, 3), z from columns (start 7, 5).
    EXPECT_EQ(box.min(), openvdb::Coord(-2, 1, 7));
    EXPECT_EQ(box.dim(), openvdb::Coord(4, 3, 5));
    const openvdb::Vec3d vs = voxelSizeNm(*v);
    EXPECT_NEAR(vs[0], 0.2, 1e-9);
    EXPECT_NEAR(vs[1], 0.3, 1e-9);
    EXPECT_NEAR(vs[2], 0.4, 1e-9);
    EXPECT_NEAR(originNm(*v)[0], 10.0, 1e-9);
    EXPECT_NEAR(originNm(*v)[1], -5.0, 1e-9);
    // Sample index = c + 5 r + 20 s with c -> z, r -> x, s -> y.
    for (int c = 0; c < 5; ++c)
        for (int r = 0; r < 4; ++r)
            for (int sec = 0; sec < 3; ++sec)
                ASSERT_EQ(valueAt(v, -2 + r, 1 + sec, 7 + c), float(c + 5 * r + 20 * sec));
}

TEST(Mrc, RealMaps)
{
    const std::string data = sharedDataDir();
    if (data.empty()) GTEST_SKIP() << "../shared/data is absent: skipping the real-file reader tests";
    {
        VolumePtr v = readMrc(data + "/mrc/EMD-3197.map");
        EXPECT_EQ(volumeIndexBox(*v).dim(), openvdb::Coord(20, 20, 20));
        const openvdb::Vec3d vs = voxelSizeNm(*v);
        for (int a = 0; a < 3; ++a) EXPECT_NEAR(vs[a], 1.14, 1e-6); // 11.4 Å
        EXPECT_EQ(v->activeVoxelCount(), 8000u);
    }
    {
        VolumePtr v = readMrc(data + "/mrc/EMD-3001.map");
        const MrcHeader h = readMrcHeader(data + "/mrc/EMD-3001.map");
        EXPECT_EQ(h.mapc, 3); EXPECT_EQ(h.mapr, 1); EXPECT_EQ(h.maps, 2);
        const openvdb::CoordBBox box = volumeIndexBox(*v);
        EXPECT_EQ(box.dim(), openvdb::Coord(43, 25, 73));
        // nxstart, nystart, nzstart = 0, -21, -12 are column, row, section starts: z, x, y.
        EXPECT_EQ(box.min(), openvdb::Coord(-21, -12, 0));
        const openvdb::Vec3d vs = voxelSizeNm(*v);
        EXPECT_NEAR(vs[0], 0.044825, 1e-6);
        EXPECT_NEAR(vs[1], 0.03925, 1e-6);
        EXPECT_NEAR(vs[2], 0.045875, 1e-6);
        // The header's mean is of the whole map.
        const VolumeStatistics st = computeVolumeStatistics(*v);
        EXPECT_NEAR(st.min, h.dmin, 1e-4 * std::max(1.0, std::fabs(double(h.dmin))));
        EXPECT_NEAR(st.max, h.dmax, 1e-4 * std::max(1.0, std::fabs(double(h.dmax))));
    }
}

TEST(Mrc, RoundTripThroughVdbKeepsValuesDimsAndVoxelSize)
{
    const std::string data = sharedDataDir();
    if (data.empty()) GTEST_SKIP() << "../shared/data is absent";
    ScratchDir dir;
    VolumePtr original = readMrc(data + "/mrc/EMD-3001.map");
    writeVdb(*original, dir.file("a.vdb"));
    VolumePtr viaVdb = readVdb(dir.file("a.vdb"));
    writeMrc(*viaVdb, dir.file("b.mrc"));
    VolumePtr back = readMrc(dir.file("b.mrc"));
    EXPECT_EQ(volumeIndexBox(*back), volumeIndexBox(*original));
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(voxelSizeNm(*back)[a], voxelSizeNm(*original)[a], 1e-7);
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(originNm(*back)[a], originNm(*original)[a], 1e-6);
    auto a = openvdb::GridBase::grid<openvdb::FloatGrid>(original);
    auto b = openvdb::GridBase::grid<openvdb::FloatGrid>(back);
    std::size_t compared = 0;
    for (auto it = a->cbeginValueOn(); it; ++it, ++compared) ASSERT_EQ(b->tree().getValue(it.getCoord()), *it);
    EXPECT_EQ(compared, 43u * 25u * 73u);
    // Our writer records provenance in the labels.
    const MrcHeader h = readMrcHeader(dir.file("b.mrc"));
    ASSERT_FALSE(h.labels.empty());
    EXPECT_EQ(h.labels.front().rfind("myomesh ", 0), 0u);
}

TEST(Mrc, WritesIntegerAndBoolGridsExactly)
{
    ScratchDir dir;
    auto labels = openvdb::Int32Grid::create(0);
    labels->tree().setValue(openvdb::Coord(1, 2, 3), 7);
    labels->tree().setValue(openvdb::Coord(4, 0, 0), 65000);
    setVolumeIndexBox(*labels, openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(5, 5, 5)));
    writeMrc(*labels, dir.file("l.mrc")); // 65000 > int16: float32
    EXPECT_EQ(readMrcHeader(dir.file("l.mrc")).mode, 2);
    ReadOptions asInt;
    asInt.valueType = VolumeValueType::Int32;
    auto back = openvdb::GridBase::grid<openvdb::Int32Grid>(readMrc(dir.file("l.mrc"), asInt));
    EXPECT_EQ(back->tree().getValue(openvdb::Coord(1, 2, 3)), 7);
    EXPECT_EQ(back->tree().getValue(openvdb::Coord(4, 0, 0)), 65000);
    EXPECT_EQ(volumeIndexBox(*back).dim(), openvdb::Coord(6));

    auto mask = openvdb::BoolGrid::create(false);
    mask->tree().setValue(openvdb::Coord(2, 2, 2), true);
    setVolumeIndexBox(*mask, openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(3)));
    writeMrc(*mask, dir.file("m.mrc"));
    const MrcHeader mh = readMrcHeader(dir.file("m.mrc"));
    EXPECT_EQ(mh.mode, 0);
    EXPECT_EQ(mh.sampleType(), SampleType::UInt8);
    ReadOptions asBool;
    asBool.valueType = VolumeValueType::Bool;
    auto mb = openvdb::GridBase::grid<openvdb::BoolGrid>(readMrc(dir.file("m.mrc"), asBool));
    EXPECT_TRUE(mb->tree().getValue(openvdb::Coord(2, 2, 2)));
    EXPECT_FALSE(mb->tree().getValue(openvdb::Coord(1, 2, 2)));
}

TEST(Mrc, SparsePolicyLeavesBackgroundInactive)
{
    ScratchDir dir;
    MrcSpec s;
    s.nx = 20; s.ny = 20; s.nz = 20;
    std::vector<float> v(8000, 0.0f);
    for (int k = 2; k < 6; ++k) for (int j = 2; j < 6; ++j) for (int i = 2; i < 6; ++i) v[std::size_t(i + 20 * (j + 20 * k))] = 2.0f;
    writeMrcFile(dir.file("cube.mrc"), s, v);
    ReadOptions o;
    o.active.lo = 1.0;
    VolumePtr g = readMrc(dir.file("cube.mrc"), o);
    EXPECT_EQ(g->activeVoxelCount(), 64u);
    EXPECT_EQ(volumeIndexBox(*g).dim(), openvdb::Coord(20)); // the file's extent is kept
    // Only the leaf holding the cube exists: cost follows the object.
    EXPECT_EQ(openvdb::GridBase::grid<openvdb::FloatGrid>(g)->tree().leafCount(), 1u);
}

TEST(Mrc, BadInputGivesClearErrors)
{
    ScratchDir dir;
    EXPECT_NE(errorOf([&] { readMrc(dir.file("missing.mrc")); }).find("No such file"), std::string::npos);

    { std::ofstream(dir.file("short.mrc")) << "too short"; }
    EXPECT_NE(errorOf([&] { readMrc(dir.file("short.mrc")); }).find("truncated"), std::string::npos);

    MrcSpec s;
    s.truncateDataBy = 8;
    writeMrcFile(dir.file("cut.mrc"), s, ramp<float>(24, 1, 0));
    const std::string cut = errorOf([&] { readMrc(dir.file("cut.mrc")); });
    EXPECT_NE(cut.find("cut.mrc"), std::string::npos);
    EXPECT_NE(cut.find("truncated"), std::string::npos);

    s = MrcSpec();
    s.nz = 50; // header dims larger than the data
    writeMrcFile(dir.file("big.mrc"), s, ramp<float>(24, 1, 0));
    EXPECT_NE(errorOf([&] { readMrc(dir.file("big.mrc")); }).find("truncated"), std::string::npos);

    s = MrcSpec();
    s.mode = 4; // complex floats
    writeMrcFile(dir.file("mode4.mrc"), s, ramp<float>(48, 1, 0));
    EXPECT_NE(errorOf([&] { readMrc(dir.file("mode4.mrc")); }).find("unsupported MRC mode 4"), std::string::npos);

    s = MrcSpec();
    s.ny = 0;
    writeMrcFile(dir.file("zero.mrc"), s, ramp<float>(8, 1, 0));
    EXPECT_NE(errorOf([&] { readMrc(dir.file("zero.mrc")); }).find("must be positive"), std::string::npos);
    s.ny = -3;
    writeMrcFile(dir.file("neg.mrc"), s, ramp<float>(8, 1, 0));
    EXPECT_NE(errorOf([&] { readMrc(dir.file("neg.mrc")); }).find("must be positive"), std::string::npos);

    s = MrcSpec();
    std::vector<float> withNan = ramp<float>(24, 1, 0);
    withNan[13] = std::nanf("");
    writeMrcFile(dir.file("nan.mrc"), s, withNan);
    const std::string nan = errorOf([&] { readMrc(dir.file("nan.mrc")); });
    EXPECT_NE(nan.find("NaN"), std::string::npos);
    EXPECT_NE(nan.find("column 1, row 0, section 1"), std::string::npos);
    withNan[13] = INFINITY;
    writeMrcFile(dir.file("inf.mrc"), s, withNan);
    EXPECT_NE(errorOf([&] { readMrc(dir.file("inf.mrc")); }).find("Inf"), std::string::npos);

    s = MrcSpec();
    s.axes[0] = 1; s.axes[1] = 1; s.axes[2] = 3;
    writeMrcFile(dir.file("axes.mrc"), s, ramp<float>(24, 1, 0));
    EXPECT_NE(errorOf([&] { readMrc(dir.file("axes.mrc")); }).find("permutation"), std::string::npos);
}

TEST(Mrc, FailedWriteLeavesNothingAndKeepsExistingFiles)
{
    ScratchDir dir;
    auto g = openvdb::FloatGrid::create(0.0f);
    g->tree().setValue(openvdb::Coord(0), 1e6f);
    EXPECT_THROW(writeMrc(*g, dir.file("no/such/folder/out.mrc")), Error);

    { std::ofstream(dir.file("keep.mrc")) << "precious"; }
    WriteOptions o;
    o.sampleType = SampleType::UInt8; // 1e6 does not fit
    EXPECT_THROW(writeMrc(*g, dir.file("keep.mrc"), o), Error);
    std::ifstream in(dir.file("keep.mrc"));
    std::string content;
    in >> content;
    EXPECT_EQ(content, "precious");
    std::size_t files = 0;
    for (auto& e : std::filesystem::directory_iterator(dir.path())) { (void)e; ++files; }
    EXPECT_EQ(files, 1u); // no temporary file left behind
}

TEST(Mrc, HalfFloatConversionIsExactOnRepresentableValues)
{
    for (float f : {0.0f, 1.0f, -2.5f, 65504.0f, 6.1035156e-05f, 5.9604645e-08f, 0.333251953125f})
        EXPECT_EQ(halfToFloat(floatToHalf(f)), f) << f;
    EXPECT_TRUE(std::isinf(halfToFloat(floatToHalf(1e6f))));
}

TEST(Mrc, LevelSetHeaderStatisticsPassMrcfileValidate)
{
    // A narrow-band level set: inactive voxels inside are -background, outside +background.
    // The header's min, max, mean and RMS must be those of the values written.
    if (std::system("/usr/bin/python3 -c 'import mrcfile' >/dev/null 2>&1") != 0)
        GTEST_SKIP() << "Debian's python3-mrcfile is not installed";
    ScratchDir dir;
    initializeOpenVdb();
    openvdb::FloatGrid::Ptr sphere = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(10.0f, openvdb::Vec3f(0), 1.0f);
    setVolumeIndexBox(*sphere, openvdb::CoordBBox(openvdb::Coord(-14), openvdb::Coord(14)));
    const std::string path = dir.file("sphere.mrc");
    writeMrc(*sphere, path);
    const MrcHeader h = readMrcHeader(path);
    EXPECT_FLOAT_EQ(h.dmin, -sphere->background());
    EXPECT_FLOAT_EQ(h.dmax, sphere->background());
    EXPECT_LT(h.dmean, 0.9f * sphere->background()); // the inside pulls the mean down
    const std::string check = "/usr/bin/python3 -c \"import mrcfile, sys; sys.exit(0 if mrcfile.validate(sys.argv[1]) else 1)\" '" +
                              path + "' >'" + dir.file("validate.txt") + "' 2>&1";
    EXPECT_EQ(std::system(check.c_str()), 0) << std::ifstream(dir.file("validate.txt")).rdbuf();
}

TEST(Mrc, OffsetBoxKeepsEveryVoxelsPositionAndMrcfileReadsIt)
{
    // A cropped mask (voxelize writes the mask's box): nxstart.. hold the first voxel's index
    // and the header origin the transform's translation, so write -> read gives the same
    // index box and world positions, with or without a translation.
    ScratchDir dir;
    initializeOpenVdb();
    const openvdb::CoordBBox box(openvdb::Coord(-47, 12, -72), openvdb::Coord(-40, 20, -66));
    for (const openvdb::Vec3d translation : {openvdb::Vec3d(0.0), openvdb::Vec3d(1.25, -0.5, 40.0)}) {
        auto grid = openvdb::BoolGrid::create(false);
        grid->setTransform(makeTransformNm(openvdb::Vec3d(2.0, 2.0, 3.0), translation));
        setVolumeIndexBox(*grid, box);
        grid->tree().setValueOn(openvdb::Coord(-42, 15, -70), true);
        const std::string path = dir.file("mask.mrc");
        writeMrc(*grid, path);
        const VolumePtr back = readMrc(path);
        EXPECT_EQ(volumeIndexBox(*back), box);
        for (const openvdb::Coord c : {box.min(), box.max()})
            EXPECT_NEAR((back->transform().indexToWorld(c) - grid->transform().indexToWorld(c)).length(), 0.0, 1e-5);
        EXPECT_EQ(openvdb::gridPtrCast<openvdb::FloatGrid>(back)->tree().getValue(openvdb::Coord(-42, 15, -70)), 1.0f);
    }
    if (std::system("/usr/bin/python3 -c 'import mrcfile' >/dev/null 2>&1") != 0)
        GTEST_SKIP() << "Debian's python3-mrcfile is not installed";
    const std::string out = dir.file("header.txt");
    const std::string check = "/usr/bin/python3 -c \"import mrcfile, sys; m = mrcfile.open(sys.argv[1]); h = m.header; "
                              "print(int(h.nxstart), int(h.nystart), int(h.nzstart), [float(v) for v in h.origin.tolist()], "
                              "m.data.shape, int(m.data[-70 + 72, 15 - 12, -42 + 47]))\" '" +
                              dir.file("mask.mrc") + "' >'" + out + "' 2>&1";
    ASSERT_EQ(std::system(check.c_str()), 0) << readFileBytes(out);
    // The last file: translation (1.25, -0.5, 40) nm in Angstrom.
    EXPECT_EQ(readFileBytes(out), "-47 12 -72 [12.5, -5.0, 400.0] (7, 9, 8) 1\n");
}
