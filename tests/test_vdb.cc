// VDB reader and writer: grid classes, names, transform in nm, provenance metadata,
// other value types, and what vdb_print -m shows.
#include "test_support.h"

#include "core/error.h"
#include "core/volume_statistics.h"
#include "io/vdb.h"

#include <openvdb/io/File.h>
#include <openvdb/tools/LevelSetSphere.h>

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

using namespace myomesh;
using namespace myomesh::test;

namespace {

openvdb::FloatGrid::Ptr smallImage()
{
    auto g = openvdb::FloatGrid::create(0.0f);
    for (int i = 0; i < 10; ++i)
        for (int j = 0; j < 6; ++j)
            for (int k = 0; k < 4; ++k) g->tree().setValue(openvdb::Coord(i, j, k), float(i + 10 * j + 100 * k));
    g->setTransform(makeTransformNm(openvdb::Vec3d(3.5, 3.5, 7.0), openvdb::Vec3d(10, 20, 30)));
    setVolumeIndexBox(*g, openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(9, 5, 3)));
    return g;
}

} // namespace

TEST(Vdb, FogVolumeIsNamedDensityWithTransformAndProvenance)
{
    ScratchDir dir;
    Provenance p{"9.9.9", "myomesh convert a b", {{"--x", "1"}}};
    WriteOptions o;
    o.provenance = p;
    writeVdb(*smallImage(), dir.file("d.vdb"), o);

    initializeOpenVdb();
    openvdb::io::File file(dir.file("d.vdb"));
    file.open();
    auto grids = file.getGrids();
    ASSERT_EQ(grids->size(), 1u);
    auto g = grids->front();
    EXPECT_EQ(g->getName(), "density");
    EXPECT_EQ(g->getGridClass(), openvdb::GRID_FOG_VOLUME);
    EXPECT_NEAR(g->transform().voxelSize()[2], 7.0, 1e-12);
    EXPECT_NEAR(g->transform().indexToWorld(openvdb::Vec3d(0))[1], 20.0, 1e-12);
    EXPECT_EQ(g->metaValue<std::string>(meta::kVersion), "9.9.9");
    EXPECT_EQ(g->metaValue<std::string>(meta::kCommand), "myomesh convert a b");
    EXPECT_EQ(g->metaValue<std::string>(meta::kUnits), "nm");
    EXPECT_NE(g->metaValue<std::string>(meta::kParameters).find("--x"), std::string::npos);

    VolumePtr back = readVdb(dir.file("d.vdb"));
    EXPECT_EQ(volumeIndexBox(*back).dim(), openvdb::Coord(10, 6, 4));
    EXPECT_EQ(computeVolumeStatistics(*back).max, 9 + 50 + 300);
}

TEST(Vdb, LevelSetClassLabelsAndMasks)
{
    ScratchDir dir;
    WriteOptions o;
    o.gridClass = "levelset";
    writeVdb(*smallImage(), dir.file("ls.vdb"), o);
    EXPECT_EQ(readVdb(dir.file("ls.vdb"))->getGridClass(), openvdb::GRID_LEVEL_SET);
    EXPECT_EQ(readVdb(dir.file("ls.vdb"))->getName(), "surface");

    auto labels = openvdb::Int32Grid::create(0);
    labels->tree().setValue(openvdb::Coord(1), 3);
    writeVdb(*labels, dir.file("l.vdb"));
    VolumePtr l = readVdb(dir.file("l.vdb"));
    EXPECT_TRUE(l->isType<openvdb::Int32Grid>());
    EXPECT_EQ(l->getName(), "labels");

    auto mask = openvdb::BoolGrid::create(false);
    mask->tree().setValue(openvdb::Coord(1), true);
    writeVdb(*mask, dir.file("m.vdb"));
    EXPECT_EQ(readVdb(dir.file("m.vdb"))->getName(), "mask");
    EXPECT_THROW(writeVdb(*labels, dir.file("bad.vdb"), o), Error); // ints cannot be level sets
    EXPECT_FALSE(fileExists(dir.file("bad.vdb")));
}

TEST(Vdb, ReadsOtherValueTypesAndPicksGridsByName)
{
    ScratchDir dir;
    initializeOpenVdb();
    auto d = openvdb::DoubleGrid::create(0.0);
    d->setName("double_one");
    d->tree().setValue(openvdb::Coord(2, 3, 4), 1.25);
    auto m = openvdb::MaskGrid::create();
    m->setName("mask_one");
    m->tree().setValueOn(openvdb::Coord(5, 5, 5));
    auto v = openvdb::Vec3SGrid::create();
    v->setName("vectors");
    openvdb::io::File f(dir.file("many.vdb"));
    f.write({d, m, v});
    f.close();

    VolumePtr first = readVdb(dir.file("many.vdb"));
    ASSERT_TRUE(first->isType<openvdb::FloatGrid>());
    EXPECT_EQ(openvdb::GridBase::grid<openvdb::FloatGrid>(first)->tree().getValue(openvdb::Coord(2, 3, 4)), 1.25f);
    ReadOptions byName;
    byName.gridName = "mask_one";
    VolumePtr mask = readVdb(dir.file("many.vdb"), byName);
    ASSERT_TRUE(mask->isType<openvdb::BoolGrid>());
    EXPECT_TRUE(openvdb::GridBase::grid<openvdb::BoolGrid>(mask)->tree().isValueOn(openvdb::Coord(5, 5, 5)));
    byName.gridName = "vectors";
    EXPECT_THROW(readVdb(dir.file("many.vdb"), byName), Error);
    byName.gridName = "nope";
    try {
        readVdb(dir.file("many.vdb"), byName);
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("double_one, mask_one, vectors"), std::string::npos);
    }
}

TEST(Vdb, NotAVdbFile)
{
    ScratchDir dir;
    { std::ofstream(dir.file("x.vdb")) << "hello"; }
    try {
        readVdb(dir.file("x.vdb"));
        FAIL();
    } catch (const Error& e) {
        EXPECT_EQ(e.subject(), dir.file("x.vdb"));
        EXPECT_NE(e.problem().find("not a readable VDB"), std::string::npos);
    }
    EXPECT_THROW(readVdb(dir.file("none.vdb")), Error);
}

TEST(Vdb, VdbPrintShowsNameClassTransformAndProvenance)
{
    if (std::system("command -v vdb_print >/dev/null 2>&1") != 0)
        GTEST_SKIP() << "vdb_print (Debian libopenvdb-tools) is not installed";
    ScratchDir dir;
    writeVdb(*smallImage(), dir.file("d.vdb"));
    const std::string cmd = "vdb_print -m '" + dir.file("d.vdb") + "' > '" + dir.file("out.txt") + "' 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0);
    std::ifstream in(dir.file("out.txt"));
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("density"), std::string::npos) << text;
    EXPECT_NE(text.find("fog volume"), std::string::npos) << text;
    EXPECT_NE(text.find("myomesh_version"), std::string::npos) << text;
    EXPECT_NE(text.find("units: nm"), std::string::npos) << text;
    EXPECT_NE(text.find("3.5"), std::string::npos) << text; // voxel size
}

TEST(Vdb, ForeignUnitsAreConvertedToNanometres)
{
    // A VDB another tool wrote in micrometres: 0.5 um voxels, origin at 2 um.
    ScratchDir dir;
    initializeOpenVdb();
    auto grid = openvdb::FloatGrid::create(0.0f);
    grid->setName("density");
    grid->tree().setValue(openvdb::Coord(1, 2, 3), 1.0f);
    openvdb::math::Transform::Ptr t = openvdb::math::Transform::createLinearTransform(0.5);
    t->postTranslate(openvdb::Vec3d(2.0, 0.0, 0.0));
    grid->setTransform(t);
    grid->insertMeta("units", openvdb::StringMetadata("um"));
    const std::string path = dir.file("um.vdb");
    openvdb::io::File(path).write({grid});

    const VolumePtr read = readVdb(path);
    EXPECT_NEAR(voxelSizeNm(*read).x(), 500.0, 1e-9);
    EXPECT_NEAR(originNm(*read).x(), 2000.0, 1e-9);
    EXPECT_EQ(read->getMetadata<openvdb::StringMetadata>("units")->value(), "nm");
    // Written back, it says nm and keeps the size: 500 nm voxels.
    writeVdb(*read, dir.file("nm.vdb"));
    EXPECT_NEAR(voxelSizeNm(*readVdb(dir.file("nm.vdb"))).x(), 500.0, 1e-9);

    grid->insertMeta("units", openvdb::StringMetadata("furlong"));
    openvdb::io::File(dir.file("bad.vdb")).write({grid});
    try {
        readVdb(dir.file("bad.vdb"));
        FAIL() << "an unknown unit was accepted";
    } catch (const Error& e) {
        EXPECT_EQ(e.subject(), dir.file("bad.vdb"));
        EXPECT_NE(e.problem().find("'furlong'"), std::string::npos) << e.problem();
    }
}

TEST(Vdb, LayoutCheckAcceptsEveryTreeTypeAndCompression)
{
    // The walk before OpenVDB reads must accept whatever OpenVDB writes: every value type
    // myomesh reads (and vec3), half floats, level sets with inactive inside tiles, empty
    // grids, and each compression setting.
    ScratchDir dir;
    initializeOpenVdb();
    auto floats = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(20.0f, openvdb::Vec3f(3, -40, 7), 1.0f);
    floats->setName("sphere");
    auto halves = floats->deepCopy();
    halves->setName("half");
    halves->setSaveFloatAsHalf(true);
    auto doubles = openvdb::DoubleGrid::create(0.5);
    auto ints = openvdb::Int32Grid::create(0);
    auto longs = openvdb::Int64Grid::create(0);
    auto bools = openvdb::BoolGrid::create(false);
    auto masks = openvdb::MaskGrid::create();
    auto vectors = openvdb::Vec3SGrid::create();
    for (int i = 0; i < 300; ++i) {
        const openvdb::Coord c(i * 7 % 97 - 40, i * 13 % 89, i * 3 - 400);
        doubles->tree().setValue(c, 0.25 * i);
        ints->tree().setValue(c, i);
        longs->tree().setValue(c, std::int64_t(i) << 33);
        bools->tree().setValue(c, i % 2 == 0);
        masks->tree().setValueOn(c);
        vectors->tree().setValue(c, openvdb::Vec3s(float(i), 1.0f, -2.0f));
    }
    ints->tree().fill(openvdb::CoordBBox(openvdb::Coord(100), openvdb::Coord(300)), 7); // tiles
    doubles->setName("d");
    ints->setName("i");
    longs->setName("l");
    bools->setName("b");
    masks->setName("m");
    vectors->setName("v");
    const openvdb::GridPtrVec grids = {floats, halves, doubles, ints, longs, bools, masks, vectors,
                                       openvdb::FloatGrid::create(1.0f)};
    const std::uint32_t settings[] = {openvdb::io::COMPRESS_NONE, openvdb::io::COMPRESS_ZIP,
                                      openvdb::io::COMPRESS_ZIP | openvdb::io::COMPRESS_ACTIVE_MASK,
                                      openvdb::io::COMPRESS_BLOSC | openvdb::io::COMPRESS_ACTIVE_MASK,
                                      openvdb::io::COMPRESS_ACTIVE_MASK};
    for (const std::uint32_t compression : settings) {
        SCOPED_TRACE(compression);
        const std::string path = dir.file("all_" + std::to_string(compression) + ".vdb");
        openvdb::io::File file(path);
        file.setCompression(compression);
        file.write(grids);
        file.close();
        for (const std::string name : {"sphere", "half", "d", "i", "l", "b", "m"}) {
            ReadOptions o;
            o.gridName = name;
            try {
                readVdb(path, o);
            } catch (const std::exception& e) {
                ADD_FAILURE() << name << ": " << e.what();
            }
        }
        ReadOptions v;
        v.gridName = "v";
        try {
            readVdb(path, v);
            FAIL() << "a vec3s grid was read as a volume";
        } catch (const Error& e) {
            EXPECT_NE(e.problem().find("vec3s"), std::string::npos) << e.problem(); // read, then refused
        }
    }
}
