// TIFF and raw volume files: round trips, spacing tags, real stacks, bad input, atomic writes.
#include "core/error.h"
#include "core/volume.h"
#include "io/raw.h"
#include "io/tiff.h"
#include "io/volume_file.h"
#include "test_support.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <tiffio.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <vector>

using namespace myomesh;
using myomesh::test::ScratchDir;
using openvdb::Coord;
using openvdb::CoordBBox;
using openvdb::Vec3d;

namespace fs = std::filesystem;

namespace {

template <typename GridT>
typename GridT::Ptr makeGrid(const CoordBBox& box, const Vec3d& voxel,
                             const std::function<typename GridT::ValueType(int, int, int)>& value)
{
    initializeOpenVdb();
    auto grid = GridT::create(typename GridT::ValueType(0));
    auto acc = grid->getAccessor();
    for (int z = box.min().z(); z <= box.max().z(); ++z)
        for (int y = box.min().y(); y <= box.max().y(); ++y)
            for (int x = box.min().x(); x <= box.max().x(); ++x) acc.setValue(Coord(x, y, z), value(x, y, z));
    grid->setTransform(makeTransformNm(voxel));
    setVolumeIndexBox(*grid, box);
    return grid;
}

CoordBBox boxOf(int nx, int ny, int nz) { return CoordBBox(Coord(0, 0, 0), Coord(nx - 1, ny - 1, nz - 1)); }

/// Every value of \p a's box equals the value in \p b at the same offset from its box minimum.
template <typename GridA, typename GridB>
void expectSameValues(const GridA& a, const GridB& b)
{
    const CoordBBox ba = volumeIndexBox(a), bb = volumeIndexBox(b);
    ASSERT_EQ(ba.dim(), bb.dim());
    auto aa = a.getConstAccessor();
    auto ab = b.getConstAccessor();
    int mismatches = 0;
    for (auto it = ba.begin(); it; ++it) {
        const Coord p = *it, q = p - ba.min() + bb.min();
        if (double(aa.getValue(p)) != double(ab.getValue(q)) && ++mismatches <= 5)
            ADD_FAILURE() << "value at " << p << ": " << aa.getValue(p) << " vs " << ab.getValue(q);
    }
    EXPECT_EQ(mismatches, 0);
}

void expectVoxelSize(const openvdb::GridBase& grid, const Vec3d& expected, double relative = 1e-6)
{
    const Vec3d v = voxelSizeNm(grid);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(v[i], expected[i], expected[i] * relative) << "axis " << i;
}

std::string stringMeta(const openvdb::GridBase& grid, const std::string& name)
{
    auto m = grid.getMetadata<openvdb::StringMetadata>(name);
    return m ? m->value() : std::string("<absent>");
}

/// Runs \p f, expects myomesh::Error about \p subject whose problem contains \p text.
template <typename F>
void expectError(F&& f, const std::string& subject, const std::string& text)
{
    try {
        f();
        ADD_FAILURE() << "no error; expected one containing '" << text << "'";
    } catch (const Error& e) {
        if (std::getenv("MYOMESH_TEST_SHOW_ERRORS")) std::printf("error: %s\n", e.what());
        EXPECT_EQ(e.subject(), subject);
        EXPECT_NE(e.problem().find(text), std::string::npos) << "problem: " << e.problem();
    }
}

std::string slurp(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

void spit(const std::string& path, const std::string& data)
{
    std::ofstream out(path, std::ios::binary);
    out << data;
}

/// Folder entries (to check that no temporary file was left behind).
std::vector<std::string> listing(const std::string& folder)
{
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(folder)) names.push_back(e.path().filename().string());
    return names;
}

/// Writes a TIFF directly with libtiff, for layouts writeTiff never makes.
struct CustomTiff {
    std::vector<std::pair<int, int>> pages; // width, height per page
    int bits = 16;
    int format = SAMPLEFORMAT_UINT;
    int samples = 1;
    int compression = COMPRESSION_NONE;
    int tile = 0;        // tile edge (multiple of 16), 0 = strips
    int rowsPerStrip = 3;
    bool bigEndian = false;
    std::string description;
    /// Sample value (as double) at (x, y, page).
    std::function<double(int, int, int)> value = [](int x, int y, int z) { return x + 10 * y + 100 * z; };

    void write(const std::string& path) const
    {
        TIFF* tif = TIFFOpen(path.c_str(), bigEndian ? "wb" : "wl");
        ASSERT_NE(tif, nullptr);
        const int bytes = bits / 8;
        for (std::size_t k = 0; k < pages.size(); ++k) {
            const int w = pages[k].first, h = pages[k].second;
            TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, std::uint32_t(w));
            TIFFSetField(tif, TIFFTAG_IMAGELENGTH, std::uint32_t(h));
            TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, bits);
            TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, samples);
            TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT, format);
            TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, samples == 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK);
            TIFFSetField(tif, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
            TIFFSetField(tif, TIFFTAG_COMPRESSION, compression);
            if (compression == COMPRESSION_LZW || compression == COMPRESSION_ADOBE_DEFLATE)
                TIFFSetField(tif, TIFFTAG_PREDICTOR, PREDICTOR_HORIZONTAL);
            if (k == 0 && !description.empty()) TIFFSetField(tif, TIFFTAG_IMAGEDESCRIPTION, description.c_str());
            std::vector<unsigned char> image(std::size_t(w) * h * samples * bytes);
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x)
                    for (int s = 0; s < samples; ++s) {
                        const double v = value(x, y, int(k));
                        unsigned char* p = image.data() + ((std::size_t(y) * w + x) * samples + s) * bytes;
                        if (format == SAMPLEFORMAT_IEEEFP && bits == 32) { float f = float(v); std::memcpy(p, &f, 4); }
                        else if (format == SAMPLEFORMAT_IEEEFP && bits == 64) { std::memcpy(p, &v, 8); }
                        else if (bits == 8) { std::uint8_t u = std::uint8_t(std::int64_t(v)); std::memcpy(p, &u, 1); }
                        else if (bits == 16) { std::uint16_t u = std::uint16_t(std::int64_t(v)); std::memcpy(p, &u, 2); }
                        else if (bits == 32) { std::uint32_t u = std::uint32_t(std::int64_t(v)); std::memcpy(p, &u, 4); }
                    }
            const std::size_t rowBytes = std::size_t(w) * samples * bytes;
            if (tile) {
                TIFFSetField(tif, TIFFTAG_TILEWIDTH, std::uint32_t(tile));
                TIFFSetField(tif, TIFFTAG_TILELENGTH, std::uint32_t(tile));
                std::vector<unsigned char> t(std::size_t(tile) * tile * samples * bytes, 0);
                for (int ty = 0; ty < h; ty += tile)
                    for (int tx = 0; tx < w; tx += tile) {
                        std::fill(t.begin(), t.end(), 0);
                        for (int r = 0; r < tile && ty + r < h; ++r)
                            std::memcpy(t.data() + std::size_t(r) * tile * samples * bytes,
                                        image.data() + std::size_t(ty + r) * rowBytes + std::size_t(tx) * samples * bytes,
                                        std::size_t(std::min(tile, w - tx)) * samples * bytes);
                        ASSERT_GE(TIFFWriteTile(tif, t.data(), tx, ty, 0, 0), 0);
                    }
            } else {
                TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, std::uint32_t(rowsPerStrip));
                for (int y = 0; y < h; ++y) ASSERT_GE(TIFFWriteScanline(tif, image.data() + y * rowBytes, y, 0), 0);
            }
            ASSERT_TRUE(TIFFWriteDirectory(tif));
        }
        TIFFClose(tif);
    }
};

} // namespace

// ---------------------------------------------------------------------------------------
// TIFF round trips

TEST(TiffRoundTrip, FloatKeepsValuesDimsAndAnisotropicVoxelSize)
{
    ScratchDir dir;
    const Vec3d voxel(56, 56, 200);
    auto grid = makeGrid<openvdb::FloatGrid>(boxOf(13, 7, 11), voxel,
                                             [](int x, int y, int z) { return float(x - 0.25 * y + 3.5 * z - 7.125); });
    const std::string a = dir.file("a.tif"), b = dir.file("b.tif");
    writeTiff(*grid, a);
    auto first = readTiff(a);
    auto firstF = openvdb::gridPtrCast<openvdb::FloatGrid>(first);
    ASSERT_TRUE(firstF);
    EXPECT_EQ(volumeIndexBox(*first), boxOf(13, 7, 11));
    expectSameValues(*grid, *firstF);
    expectVoxelSize(*first, voxel);
    EXPECT_EQ(stringMeta(*first, "voxel_size_source"), "imagej");
    EXPECT_EQ(stringMeta(*first, meta::kSourceDtype), "float32");
    EXPECT_NE(stringMeta(*first, "tiff_description").find("myomesh="), std::string::npos);
    // TIFF -> grid -> TIFF -> grid
    writeTiff(*first, b);
    auto second = openvdb::gridPtrCast<openvdb::FloatGrid>(readTiff(b));
    ASSERT_TRUE(second);
    expectSameValues(*grid, *second);
    expectVoxelSize(*second, voxel);
}

TEST(TiffRoundTrip, Int32SmallValuesBecomeUInt16)
{
    ScratchDir dir;
    auto grid = makeGrid<openvdb::Int32Grid>(boxOf(20, 9, 10), Vec3d(1.052),
                                             [](int x, int y, int z) { return (x * 3271 + y * 97 + z * 6007) % 65536; });
    const std::string a = dir.file("a.tif"), b = dir.file("b.tif");
    writeTiff(*grid, a);
    ReadOptions opt;
    opt.valueType = VolumeValueType::Int32;
    auto first = openvdb::gridPtrCast<openvdb::Int32Grid>(readTiff(a, opt));
    ASSERT_TRUE(first);
    EXPECT_EQ(stringMeta(*first, meta::kSourceDtype), "uint16");
    expectSameValues(*grid, *first);
    expectVoxelSize(*first, Vec3d(1.052));
    writeTiff(*first, b);
    auto second = openvdb::gridPtrCast<openvdb::Int32Grid>(readTiff(b, opt));
    ASSERT_TRUE(second);
    expectSameValues(*grid, *second);
}

TEST(TiffRoundTrip, Int32NegativeValuesStayInt32)
{
    ScratchDir dir;
    auto grid = makeGrid<openvdb::Int32Grid>(boxOf(9, 8, 3), Vec3d(2, 3, 4),
                                             [](int x, int y, int z) { return (x - 4) * 100000 + y * 7 - z; });
    const std::string a = dir.file("a.tif");
    writeTiff(*grid, a);
    ReadOptions opt;
    opt.valueType = VolumeValueType::Int32;
    auto back = openvdb::gridPtrCast<openvdb::Int32Grid>(readTiff(a, opt));
    ASSERT_TRUE(back);
    EXPECT_EQ(stringMeta(*back, meta::kSourceDtype), "int32");
    expectSameValues(*grid, *back);
    expectVoxelSize(*back, Vec3d(2, 3, 4));
}

TEST(TiffRoundTrip, RequestedUInt8RoundsValues)
{
    ScratchDir dir;
    auto grid = makeGrid<openvdb::FloatGrid>(boxOf(16, 5, 4), Vec3d(1),
                                             [](int x, int y, int z) { return float(x * 15 + y + z * 0.3 + 0.2); });
    const std::string a = dir.file("a.tif"), b = dir.file("b.tif");
    WriteOptions wo;
    wo.sampleType = SampleType::UInt8;
    writeTiff(*grid, a, wo);
    auto back = openvdb::gridPtrCast<openvdb::FloatGrid>(readTiff(a));
    ASSERT_TRUE(back);
    EXPECT_EQ(stringMeta(*back, meta::kSourceDtype), "uint8");
    auto rounded = makeGrid<openvdb::FloatGrid>(boxOf(16, 5, 4), Vec3d(1), [](int x, int y, int z) {
        return float(std::round(x * 15 + y + z * 0.3 + 0.2));
    });
    expectSameValues(*rounded, *back);
    // uint8 file -> grid -> uint8 file keeps the values exactly
    writeTiff(*back, b, wo);
    expectSameValues(*rounded, *openvdb::gridPtrCast<openvdb::FloatGrid>(readTiff(b)));
}

TEST(TiffRoundTrip, BoolIsWrittenAs0And255)
{
    ScratchDir dir;
    auto grid = makeGrid<openvdb::BoolGrid>(boxOf(10, 10, 10), Vec3d(5),
                                            [](int x, int y, int z) { return (x + y + z) % 3 == 0; });
    const std::string a = dir.file("mask.tif"), b = dir.file("mask2.tif");
    writeTiff(*grid, a);
    ReadOptions opt;
    opt.valueType = VolumeValueType::Bool;
    auto back = openvdb::gridPtrCast<openvdb::BoolGrid>(readTiff(a, opt));
    ASSERT_TRUE(back);
    EXPECT_EQ(stringMeta(*back, meta::kSourceDtype), "uint8");
    expectSameValues(*grid, *back);
    opt.valueType = VolumeValueType::Int32;
    auto asInt = openvdb::gridPtrCast<openvdb::Int32Grid>(readTiff(a, opt));
    ASSERT_TRUE(asInt);
    EXPECT_EQ(asInt->getConstAccessor().getValue(Coord(0, 0, 0)), 255);
    EXPECT_EQ(asInt->getConstAccessor().getValue(Coord(1, 0, 0)), 0);
    writeTiff(*back, b);
    opt.valueType = VolumeValueType::Bool;
    expectSameValues(*grid, *openvdb::gridPtrCast<openvdb::BoolGrid>(readTiff(b, opt)));
}

TEST(TiffRoundTrip, SparseGridWritesItsBoxWithBackground)
{
    ScratchDir dir;
    initializeOpenVdb();
    auto grid = openvdb::FloatGrid::create(0.0f);
    grid->setTransform(makeTransformNm(Vec3d(3)));
    const CoordBBox box(Coord(-4, 10, 2), Coord(20, 30, 12));
    setVolumeIndexBox(*grid, box);
    grid->tree().setValue(Coord(-4, 10, 2), 1.5f);
    grid->tree().setValue(Coord(20, 30, 12), -2.5f);
    grid->tree().setValueOff(Coord(5, 15, 7), 9.0f); // inactive: written as background (0)
    const std::string a = dir.file("sparse.tif");
    writeTiff(*grid, a);
    ReadOptions opt;
    opt.active.lo = 0.5; // only 1.5 stays active
    auto back = openvdb::gridPtrCast<openvdb::FloatGrid>(readTiff(a, opt));
    ASSERT_TRUE(back);
    EXPECT_EQ(volumeIndexBox(*back), box); // the offset is kept (ImageJ origin)
    auto acc = back->getConstAccessor();
    EXPECT_EQ(acc.getValue(Coord(-4, 10, 2)), 1.5f);
    EXPECT_TRUE(acc.isValueOn(Coord(-4, 10, 2)));
    EXPECT_FALSE(acc.isValueOn(Coord(20, 30, 12))); // -2.5 is outside the active range
    EXPECT_EQ(acc.getValue(Coord(5, 15, 7)), 0.0f);
    EXPECT_EQ(back->activeVoxelCount(), 1u);
}

/// python3 with \p module (Debian's modules may sit beside another python3), or "".
std::string pythonWith(const std::string& module)
{
    for (const char* py : {"/usr/bin/python3", "python3"})
        if (std::system((std::string(py) + " -c 'import " + module + "' >/dev/null 2>&1").c_str()) == 0) return py;
    return "";
}

TEST(TiffRoundTrip, OffsetAndTranslationKeepEveryVoxelsPosition)
{
    // A cropped mask (voxelize writes the mask's box, not the mesh's from index 0) and a grid
    // whose transform also has a fraction of a voxel of translation: write -> read gives the
    // same index box and the same world position for every voxel.
    ScratchDir dir;
    initializeOpenVdb();
    for (const Vec3d translation : {Vec3d(0.0), Vec3d(1.25, -0.5, 40.0)}) {
        auto grid = openvdb::BoolGrid::create(false);
        grid->setTransform(makeTransformNm(Vec3d(2.0, 2.0, 3.0), translation));
        const CoordBBox box(Coord(-47, 12, -72), Coord(-40, 20, -66));
        setVolumeIndexBox(*grid, box);
        grid->tree().setValueOn(box.min(), true);
        grid->tree().setValueOn(Coord(-42, 15, -70), true);
        const std::string path = dir.file("mask.tif");
        writeTiff(*grid, path);
        const VolumePtr back = readTiff(path);
        // The whole voxels of the offset are the index box; a reader cannot tell which part of
        // a fractional one was index and which translation, so there only positions count.
        const CoordBBox backBox = volumeIndexBox(*back);
        if (translation == Vec3d(0.0)) {
            EXPECT_EQ(backBox, box);
        }
        EXPECT_EQ(backBox.dim(), box.dim());
        const Coord shift = backBox.min() - box.min();
        for (const Coord c : {box.min(), Coord(-42, 15, -70), box.max()}) {
            const Vec3d want = grid->transform().indexToWorld(c), got = back->transform().indexToWorld(c + shift);
            EXPECT_NEAR((want - got).length(), 0.0, 1e-6) << c << " " << translation;
        }
        auto acc = openvdb::gridPtrCast<openvdb::FloatGrid>(back)->getConstAccessor();
        EXPECT_EQ(acc.getValue(Coord(-42, 15, -70) + shift), 255.0f);
        EXPECT_EQ(acc.getValue(Coord(-41, 15, -70) + shift), 0.0f);
    }
    // tifffile reads the origin as ImageJ does: pixel p at (p - origin) * spacing.
    const std::string py = pythonWith("tifffile");
    if (py.empty()) GTEST_SKIP() << "python3 with tifffile not found (Debian: python3-tifffile)";
    const std::string script = dir.file("origin.py"), out = dir.file("origin.txt");
    std::ofstream(script) << "import sys, tifffile\n"
                             "with tifffile.TiffFile(sys.argv[1]) as t:\n"
                             "    m = t.imagej_metadata\n"
                             "    print(m['xorigin'], m['yorigin'], m['zorigin'], m['unit'], t.series[0].shape)\n";
    ASSERT_EQ(std::system((py + " '" + script + "' '" + dir.file("mask.tif") + "' >'" + out + "' 2>&1").c_str()), 0)
        << myomesh::test::readFileBytes(out);
    // The last grid: first voxel (-47, 12, -72) * (2, 2, 3) + (1.25, -0.5, 40) nm.
    EXPECT_EQ(myomesh::test::readFileBytes(out), "46.375 -11.75 58.66666667 nm (7, 9, 8)\n");
}

TEST(TiffErrors, BadImageJOriginNamesTheFile)
{
    ScratchDir dir;
    auto grid = makeGrid<openvdb::FloatGrid>(boxOf(4, 4, 4), Vec3d(1), [](int, int, int) { return 1.0f; });
    const std::string path = dir.file("a.tif");
    writeTiff(*grid, path);
    // Rewrite the description with an origin beyond OpenVDB's coordinates.
    {
        TIFF* tif = TIFFOpen(path.c_str(), "r+");
        ASSERT_TRUE(tif);
        const std::string description = "ImageJ=1.11a\nimages=4\nunit=nm\nxorigin=1e12\n";
        TIFFSetField(tif, TIFFTAG_IMAGEDESCRIPTION, description.c_str());
        TIFFRewriteDirectory(tif);
        TIFFClose(tif);
    }
    try {
        readTiff(path);
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("xorigin"), std::string::npos) << e.what();
    }
}

TEST(TiffRoundTrip, MaskLimitsActiveVoxels)
{
    ScratchDir dir;
    auto grid = makeGrid<openvdb::FloatGrid>(boxOf(12, 12, 12), Vec3d(1), [](int, int, int) { return 4.0f; });
    const std::string a = dir.file("a.tif");
    writeTiff(*grid, a);
    auto mask = openvdb::BoolGrid::create(false);
    mask->tree().setValueOn(Coord(3, 4, 5), true);
    mask->tree().setValueOn(Coord(11, 11, 11), true);
    ReadOptions opt;
    opt.mask = mask;
    auto back = readTiff(a, opt);
    EXPECT_EQ(back->activeVoxelCount(), 2u);
}

TEST(TiffWrite, VoxelSizeOverrideAndDescription)
{
    ScratchDir dir;
    auto grid = makeGrid<openvdb::FloatGrid>(boxOf(4, 4, 4), Vec3d(7, 8, 9), [](int x, int, int) { return float(x); });
    const std::string a = dir.file("a.tif");
    WriteOptions wo;
    wo.provenance.version = "9.9.9";
    wo.provenance.commandLine = "myomesh convert\nin.mrc a.tif";
    writeTiff(*grid, a, wo);
    ReadOptions opt;
    opt.voxelSizeNm = Vec3d(1, 2, 3);
    auto back = readTiff(a, opt);
    expectVoxelSize(*back, Vec3d(1, 2, 3));
    EXPECT_EQ(stringMeta(*back, "voxel_size_source"), "option");
    const std::string d = stringMeta(*back, "tiff_description");
    EXPECT_EQ(d.rfind("ImageJ=", 0), 0u) << d;
    for (const char* line : {"\nimages=4\n", "\nslices=4\n", "\nunit=nm\n", "\nspacing=9\n", "\nmin=0\n", "\nmax=3\n",
                             "\nmyomesh=myomesh 9.9.9: myomesh convert in.mrc a.tif\n"})
        EXPECT_NE(d.find(line), std::string::npos) << line << " in " << d;
    TIFF* tif = TIFFOpen(a.c_str(), "r");
    ASSERT_NE(tif, nullptr);
    char* software = nullptr;
    ASSERT_TRUE(TIFFGetField(tif, TIFFTAG_SOFTWARE, &software));
    EXPECT_STREQ(software, "myomesh 9.9.9");
    std::uint16_t unit = 0;
    ASSERT_TRUE(TIFFGetField(tif, TIFFTAG_RESOLUTIONUNIT, &unit));
    EXPECT_EQ(unit, RESUNIT_NONE);
    EXPECT_EQ(TIFFNumberOfDirectories(tif), 4);
    TIFFClose(tif);
}

// ---------------------------------------------------------------------------------------
// Spacing tags

TEST(TiffSpacingParse, ImageJNanometres)
{
    const std::string d = "ImageJ=1.11a\nimages=36\nslices=36\nhyperstack=true\nmode=grayscale\nunit=nm\n"
                          "spacing=1.052\nmin=52.0\nmax=168.0\n";
    const TiffSpacing s = parseTiffSpacing(d, float(1 / 1.052), float(1 / 1.052), RESUNIT_NONE);
    ASSERT_TRUE(s.voxelSizeNm);
    EXPECT_EQ(s.source, "imagej");
    EXPECT_DOUBLE_EQ(s.voxelSizeNm->x(), 1.052); // float resolution rounded back to 7 digits
    EXPECT_DOUBLE_EQ(s.voxelSizeNm->y(), 1.052);
    EXPECT_DOUBLE_EQ(s.voxelSizeNm->z(), 1.052);
}

TEST(TiffSpacingParse, ImageJMicronsAndOtherUnits)
{
    auto parse = [](const std::string& unit, double res, const std::string& spacing = "0.2") {
        return parseTiffSpacing("ImageJ=1.53t\nimages=44\nslices=44\nunit=" + unit + "\nspacing=" + spacing + "\n",
                                res, res, RESUNIT_NONE);
    };
    const TiffSpacing micron = parse("micron", 1 / 0.056);
    ASSERT_TRUE(micron.voxelSizeNm);
    EXPECT_NEAR(micron.voxelSizeNm->x(), 56.0, 1e-9);
    EXPECT_NEAR(micron.voxelSizeNm->y(), 56.0, 1e-9);
    EXPECT_NEAR(micron.voxelSizeNm->z(), 200.0, 1e-9);
    for (const char* u : {"um", "\xC2\xB5m", "\\u00B5m", "\xCE\xBCm"}) {
        const TiffSpacing s = parse(u, 1 / 0.056);
        ASSERT_TRUE(s.voxelSizeNm) << u;
        EXPECT_NEAR(s.voxelSizeNm->z(), 200.0, 1e-9) << u;
    }
    EXPECT_NEAR(parse("mm", 1000, "0.001").voxelSizeNm->x(), 1000.0, 1e-6);
    EXPECT_NEAR(parse("cm", 1, "1").voxelSizeNm->z(), 1e7, 1e-3);
    EXPECT_NEAR(parse("m", 1e9, "1e-9").voxelSizeNm->z(), 1.0, 1e-12);
    EXPECT_NEAR(parse("\xC3\x85", 0.1, "10").voxelSizeNm->x(), 1.0, 1e-9);
    EXPECT_NEAR(parse("angstrom", 0.1, "10").voxelSizeNm->z(), 1.0, 1e-9);
    EXPECT_NEAR(parse("A", 1, "4").voxelSizeNm->z(), 0.4, 1e-9);
    // unit=pixel means uncalibrated
    EXPECT_FALSE(parse("pixel", 1).voxelSizeNm);
}

TEST(TiffSpacingParse, OmeXml)
{
    const std::string ome =
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?><OME xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\">"
        "<Image ID=\"Image:0\"><Pixels DimensionOrder=\"XYZCT\" ID=\"Pixels:0\" PhysicalSizeX=\"0.056\" "
        "PhysicalSizeXUnit=\"\xC2\xB5m\" PhysicalSizeY=\"0.056\" PhysicalSizeYUnit=\"\xC2\xB5m\" PhysicalSizeZ=\"200\" "
        "PhysicalSizeZUnit=\"nm\" SizeC=\"1\" SizeT=\"1\" SizeX=\"200\" SizeY=\"200\" SizeZ=\"44\" Type=\"uint16\">"
        "</Pixels></Image></OME>";
    const TiffSpacing s = parseTiffSpacing(ome, 0, 0, RESUNIT_NONE);
    ASSERT_TRUE(s.voxelSizeNm);
    EXPECT_EQ(s.source, "ome");
    EXPECT_NEAR(s.voxelSizeNm->x(), 56.0, 1e-9);
    EXPECT_NEAR(s.voxelSizeNm->y(), 56.0, 1e-9);
    EXPECT_NEAR(s.voxelSizeNm->z(), 200.0, 1e-9);
    // Without units the OME default is micrometres; Angstrom as an XML entity.
    const TiffSpacing d = parseTiffSpacing("<OME><Image><Pixels PhysicalSizeX='0.5' PhysicalSizeY='0.25' "
                                           "PhysicalSizeZ='12' PhysicalSizeZUnit='&#197;'/></Image></OME>",
                                           0, 0, RESUNIT_NONE);
    ASSERT_TRUE(d.voxelSizeNm);
    EXPECT_NEAR(d.voxelSizeNm->x(), 500.0, 1e-9);
    EXPECT_NEAR(d.voxelSizeNm->y(), 250.0, 1e-9);
    EXPECT_NEAR(d.voxelSizeNm->z(), 1.2, 1e-9);
}

TEST(TiffSpacingParse, ResolutionUnitAndNone)
{
    const TiffSpacing cm = parseTiffSpacing("", 1e5, 5e4, RESUNIT_CENTIMETER); // 100 nm x 200 nm
    ASSERT_TRUE(cm.voxelSizeNm);
    EXPECT_EQ(cm.source, "resolution");
    EXPECT_NEAR(cm.voxelSizeNm->x(), 100.0, 1e-6);
    EXPECT_NEAR(cm.voxelSizeNm->y(), 200.0, 1e-6);
    const TiffSpacing inch = parseTiffSpacing("ImageJ=1.51n\nimages=3\n", 254000, 254000, RESUNIT_INCH);
    ASSERT_TRUE(inch.voxelSizeNm);
    EXPECT_NEAR(inch.voxelSizeNm->x(), 100.0, 1e-6);
    EXPECT_FALSE(parseTiffSpacing("", 0, 0, RESUNIT_NONE).voxelSizeNm);
    EXPECT_FALSE(parseTiffSpacing("ImageJ=1.51n\nimages=44\nslices=44\nloop=false\n", 1, 1, RESUNIT_NONE).voxelSizeNm);
    EXPECT_FALSE(parseTiffSpacing("some camera", 72, 72, RESUNIT_NONE).voxelSizeNm);
    EXPECT_EQ(parseTiffSpacing("", 0, 0, RESUNIT_NONE).source, "");
}

// ---------------------------------------------------------------------------------------
// Other TIFF layouts (written with libtiff directly)

TEST(TiffLayouts, StripsTilesCompressionAndByteOrder)
{
    ScratchDir dir;
    struct Case {
        const char* name;
        int bits, format, compression, tile;
        bool bigEndian;
        const char* dtype;
    };
    const Case cases[] = {
        {"int16-lzw-strips-be", 16, SAMPLEFORMAT_INT, COMPRESSION_LZW, 0, true, "int16"},
        {"uint16-deflate-tiles", 16, SAMPLEFORMAT_UINT, COMPRESSION_ADOBE_DEFLATE, 16, false, "uint16"},
        {"float-tiles-be", 32, SAMPLEFORMAT_IEEEFP, COMPRESSION_NONE, 16, true, "float32"},
        {"int32-packbits", 32, SAMPLEFORMAT_INT, COMPRESSION_PACKBITS, 0, false, "int32"},
        {"uint8-lzw-tiles", 8, SAMPLEFORMAT_UINT, COMPRESSION_LZW, 32, true, "uint8"},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.name);
        CustomTiff t;
        t.pages.assign(5, {37, 21});
        t.bits = c.bits;
        t.format = c.format;
        t.compression = c.compression;
        t.tile = c.tile;
        t.bigEndian = c.bigEndian;
        const bool isSigned = c.format != SAMPLEFORMAT_UINT;
        t.value = [&](int x, int y, int z) {
            const double v = (x * 7 + y * 3 + z) % (c.bits == 8 ? 200 : 3000);
            return isSigned ? v - 100 : v;
        };
        const std::string path = dir.file(std::string(c.name) + ".tif");
        t.write(path);
        auto grid = openvdb::gridPtrCast<openvdb::FloatGrid>(readTiff(path));
        ASSERT_TRUE(grid);
        EXPECT_EQ(volumeIndexBox(*grid), boxOf(37, 21, 5));
        EXPECT_EQ(stringMeta(*grid, meta::kSourceDtype), c.dtype);
        auto expected = makeGrid<openvdb::FloatGrid>(boxOf(37, 21, 5), Vec3d(1),
                                                     [&](int x, int y, int z) { return float(t.value(x, y, z)); });
        expectSameValues(*expected, *grid);
    }
}

TEST(TiffLayouts, OmeTiffSpacingIsRead)
{
    ScratchDir dir;
    CustomTiff t;
    t.pages.assign(3, {8, 6});
    t.description = "<?xml version=\"1.0\"?><OME><Image><Pixels PhysicalSizeX=\"0.1\" PhysicalSizeY=\"0.1\" "
                    "PhysicalSizeZ=\"0.3\" SizeZ=\"3\"/></Image></OME>";
    const std::string path = dir.file("ome.tif");
    t.write(path);
    auto grid = readTiff(path);
    expectVoxelSize(*grid, Vec3d(100, 100, 300));
    EXPECT_EQ(stringMeta(*grid, "voxel_size_source"), "ome");
    EXPECT_EQ(stringMeta(*grid, "tiff_description"), t.description);
}

TEST(TiffLayouts, UnsupportedLayoutsAreRefused)
{
    ScratchDir dir;
    {
        CustomTiff t;
        t.pages = {{10, 10}, {10, 10}, {12, 10}};
        const std::string p = dir.file("sizes.tif");
        t.write(p);
        expectError([&] { readTiff(p); }, p, "page 3 is 12 x 10 pixels but page 1 is 10 x 10");
    }
    {
        CustomTiff t;
        t.pages = {{10, 10}};
        t.bits = 8;
        t.samples = 3;
        const std::string p = dir.file("rgb.tif");
        t.write(p);
        expectError([&] { readTiff(p); }, p, "3 samples per pixel");
    }
    {
        CustomTiff t;
        t.pages = {{10, 10}};
        t.bits = 64;
        t.format = SAMPLEFORMAT_IEEEFP;
        const std::string p = dir.file("double.tif");
        t.write(p);
        expectError([&] { readTiff(p); }, p, "64-bit");
    }
    {
        CustomTiff t;
        t.pages.assign(4, {10, 10});
        t.description = "ImageJ=1.53t\nimages=4\nchannels=2\nslices=2\nhyperstack=true\n";
        const std::string p = dir.file("channels.tif");
        t.write(p);
        expectError([&] { readTiff(p); }, p, "hyperstack with 2 channels");
    }
    {
        CustomTiff t;
        t.pages.assign(3, {10, 10});
        t.description = "ImageJ=1.53t\nimages=3\nframes=3\n";
        const std::string p = dir.file("frames.tif");
        t.write(p);
        expectError([&] { readTiff(p); }, p, "hyperstack with 3 frames");
    }
}

TEST(TiffLayouts, ImageJContiguousStackWithOneIfd)
{
    // ImageJ saves stacks over 4 GB as one IFD followed by all images back to back; this is
    // such a file in small: little-endian uint16, 5 x 4 pixels, 3 images.
    const int w = 5, h = 4, n = 3;
    const std::string description = "ImageJ=1.53t\nimages=3\nslices=3\nunit=micron\nspacing=0.5\n";
    std::string f = std::string("II*\0", 4);
    auto u16 = [&](unsigned v) { f += char(v & 0xff); f += char(v >> 8); };
    auto u32 = [&](unsigned v) { u16(v & 0xffff); u16(v >> 16); };
    u32(8);
    const int tags = 10;
    const unsigned descOffset = 8 + 2 + tags * 12 + 4;
    const unsigned dataOffset = descOffset + unsigned(description.size() + 1);
    u16(tags);
    auto tag = [&](unsigned id, unsigned type, unsigned count, unsigned value) { u16(id); u16(type); u32(count); u32(value); };
    tag(256, 3, 1, w);
    tag(257, 3, 1, h);
    tag(258, 3, 1, 16);
    tag(259, 3, 1, 1);
    tag(262, 3, 1, 1);
    tag(270, 2, unsigned(description.size() + 1), descOffset);
    tag(273, 4, 1, dataOffset);
    tag(277, 3, 1, 1);
    tag(278, 3, 1, h);
    tag(279, 4, 1, w * h * 2);
    u32(0);
    f += description;
    f += '\0';
    ASSERT_EQ(f.size(), dataOffset);
    for (int i = 0; i < w * h * n; ++i) u16(unsigned(i * 7));
    ScratchDir dir;
    const std::string path = dir.file("contiguous.tif");
    spit(path, f);
    ReadOptions opt;
    opt.valueType = VolumeValueType::Int32;
    auto grid = openvdb::gridPtrCast<openvdb::Int32Grid>(readTiff(path, opt));
    ASSERT_TRUE(grid);
    EXPECT_EQ(volumeIndexBox(*grid), boxOf(w, h, n));
    EXPECT_EQ(grid->getConstAccessor().getValue(Coord(4, 3, 2)), (w * h * n - 1) * 7);
    EXPECT_EQ(grid->getConstAccessor().getValue(Coord(1, 2, 1)), (w * h + 2 * w + 1) * 7);
    expectVoxelSize(*grid, Vec3d(1000, 1000, 500));
    // The same file without its last image is truncated.
    const std::string cut = dir.file("cut.tif");
    spit(cut, f.substr(0, f.size() - 2));
    expectError([&] { readTiff(cut); }, cut, "truncated");
}

// ---------------------------------------------------------------------------------------
// Real stacks

TEST(TiffRealData, CryoEtMicrotubules)
{
    const std::string data = myomesh::test::sharedDataDir();
    if (data.empty()) GTEST_SKIP() << "../shared/data is absent";
    struct Case {
        const char* file;
        int nx, ny, nz;
    };
    for (const Case c : {Case{"cryoet/13pf_MT.tif", 94, 206, 36}, Case{"cryoet/14pf_MT.tif", 84, 136, 44}}) {
        SCOPED_TRACE(c.file);
        const std::string path = data + "/" + c.file;
        ReadOptions opt;
        opt.modality = "em";
        auto grid = openvdb::gridPtrCast<openvdb::FloatGrid>(readTiff(path, opt));
        ASSERT_TRUE(grid);
        EXPECT_EQ(volumeIndexBox(*grid), boxOf(c.nx, c.ny, c.nz));
        expectVoxelSize(*grid, Vec3d(1.052), 1e-9);
        EXPECT_EQ(stringMeta(*grid, "voxel_size_source"), "imagej");
        EXPECT_EQ(stringMeta(*grid, meta::kSourceDtype), "uint8");
        EXPECT_EQ(stringMeta(*grid, meta::kModality), "em");
        float lo = 1e9f, hi = -1e9f;
        for (auto it = grid->cbeginValueOn(); it; ++it) {
            lo = std::min(lo, *it);
            hi = std::max(hi, *it);
        }
        // Every voxel is active; values are 8-bit.
        EXPECT_GE(lo, 0.0f);
        EXPECT_LE(hi, 255.0f);
        EXPECT_GT(hi, lo);
        EXPECT_EQ(grid->activeVoxelCount(), std::uint64_t(c.nx) * c.ny * c.nz);
        std::printf("%s: %d x %d x %d, values %g..%g, %llu active\n", c.file, c.nx, c.ny, c.nz, lo, hi,
                    (unsigned long long)grid->activeVoxelCount());
    }
}

TEST(TiffRealData, YeastStackWithoutSpacing)
{
    const std::string data = myomesh::test::sharedDataDir();
    if (data.empty()) GTEST_SKIP() << "../shared/data is absent";
    const std::string path = data + "/lm/yeast-mito-01.tif";
    ReadOptions opt;
    opt.valueType = VolumeValueType::Int32;
    auto grid = openvdb::gridPtrCast<openvdb::Int32Grid>(readTiff(path, opt));
    ASSERT_TRUE(grid);
    EXPECT_EQ(volumeIndexBox(*grid), boxOf(200, 200, 44));
    EXPECT_EQ(stringMeta(*grid, meta::kSourceDtype), "uint16");
    expectVoxelSize(*grid, Vec3d(1.0));
    EXPECT_EQ(stringMeta(*grid, "voxel_size_source"), "unknown");
    opt.voxelSizeNm = Vec3d(56, 56, 200);
    auto withSize = readTiff(path, opt);
    expectVoxelSize(*withSize, Vec3d(56, 56, 200));
    EXPECT_EQ(stringMeta(*withSize, "voxel_size_source"), "option");
    int lo = 1 << 30, hi = -1;
    for (auto it = grid->cbeginValueOn(); it; ++it) {
        lo = std::min(lo, *it);
        hi = std::max(hi, *it);
    }
    EXPECT_EQ(grid->activeVoxelCount(), 200u * 200u * 44u); // a camera image has no zeros
    std::printf("yeast-mito-01.tif: values %d..%d\n", lo, hi);
    // Re-written with the voxel size, it reads back the same.
    ScratchDir dir;
    writeTiff(*withSize, dir.file("yeast.tif"));
    opt.voxelSizeNm.reset();
    auto again = openvdb::gridPtrCast<openvdb::Int32Grid>(readTiff(dir.file("yeast.tif"), opt));
    ASSERT_TRUE(again);
    expectVoxelSize(*again, Vec3d(56, 56, 200));
    EXPECT_EQ(stringMeta(*again, meta::kSourceDtype), "uint16");
    expectSameValues(*grid, *again);
}

// ---------------------------------------------------------------------------------------
// Bad TIFF input and failed writes

TEST(TiffErrors, BadInputNamesTheFileAndTheProblem)
{
    ScratchDir dir;
    const std::string missing = dir.file("missing.tif");
    expectError([&] { readTiff(missing); }, missing, "cannot open: No such file or directory");

    const std::string text = dir.file("text.tif");
    spit(text, "this is not an image at all\n");
    expectError([&] { readTiff(text); }, text, "not a TIFF");

    const std::string empty = dir.file("empty.tif");
    spit(empty, "");
    expectError([&] { readTiff(empty); }, empty, "not a TIFF");

    auto grid = makeGrid<openvdb::FloatGrid>(boxOf(32, 32, 8), Vec3d(1), [](int x, int y, int z) { return float(x + y + z); });
    const std::string whole = dir.file("whole.tif");
    writeTiff(*grid, whole);
    const std::string bytes = slurp(whole);
    const std::string half = dir.file("half.tif");
    spit(half, bytes.substr(0, bytes.size() / 2));
    expectError([&] { readTiff(half); }, half, "truncated");
    // Cut inside the strip of the first page
    const std::string cut = dir.file("cut.tif");
    spit(cut, bytes.substr(0, 2000));
    expectError([&] { readTiff(cut); }, cut, "truncated");
    // The header only
    const std::string header = dir.file("header.tif");
    spit(header, bytes.substr(0, 8));
    EXPECT_THROW(readTiff(header), Error);

    auto withNan = makeGrid<openvdb::FloatGrid>(boxOf(6, 5, 4), Vec3d(1), [](int x, int y, int z) {
        return (x == 3 && y == 2 && z == 1) ? std::numeric_limits<float>::quiet_NaN() : 1.0f;
    });
    const std::string nan = dir.file("nan.tif");
    writeTiff(*withNan, nan);
    expectError([&] { readTiff(nan); }, nan, "non-finite value (NaN or Inf) at voxel (3, 2, 1)");
}

TEST(TiffErrors, FailedWritesLeaveNoFileAndKeepTheOldOne)
{
    ScratchDir dir;
    auto grid = makeGrid<openvdb::FloatGrid>(boxOf(8, 8, 8), Vec3d(1), [](int x, int, int) { return float(x * 100); });
    const std::string nowhere = dir.file("no/such/folder/out.tif");
    EXPECT_THROW(writeTiff(*grid, nowhere), Error);
    EXPECT_FALSE(fs::exists(nowhere));

    const std::string out = dir.file("out.tif");
    writeTiff(*grid, out);
    const std::string before = slurp(out);
    WriteOptions wo;
    wo.sampleType = SampleType::UInt8; // 700 does not fit
    expectError([&] { writeTiff(*grid, out, wo); }, out, "do not fit uint8");
    EXPECT_EQ(slurp(out), before);
    wo.sampleType = SampleType::Float64;
    EXPECT_THROW(writeTiff(*grid, out, wo), Error);
    EXPECT_EQ(slurp(out), before);
    EXPECT_EQ(listing(dir.path()), std::vector<std::string>{"out.tif"}); // no temporary files left
}

// ---------------------------------------------------------------------------------------
// Raw

TEST(Raw, RoundTripWithSidecar)
{
    ScratchDir dir;
    auto grid = makeGrid<openvdb::FloatGrid>(boxOf(11, 6, 5), Vec3d(56, 56, 200),
                                             [](int x, int y, int z) { return float(x * 0.5 - y + z * 1000.25); });
    grid->setTransform(makeTransformNm(Vec3d(56, 56, 200), Vec3d(10, 20, 30)));
    const std::string a = dir.file("a.raw"), b = dir.file("b.raw");
    WriteOptions wo;
    wo.provenance.version = "1.2.3";
    wo.provenance.commandLine = "myomesh test";
    writeRaw(*grid, a, wo);
    EXPECT_EQ(fs::file_size(a), 11u * 6 * 5 * 4);
    const nlohmann::json side = nlohmann::json::parse(slurp(a + ".json"));
    EXPECT_EQ(side["dims"], nlohmann::json({11, 6, 5}));
    EXPECT_EQ(side["dtype"], "float32");
    EXPECT_EQ(side["endian"], "little");
    EXPECT_EQ(side["header_bytes"], 0);
    EXPECT_EQ(side["voxel_size_nm"], nlohmann::json({56.0, 56.0, 200.0}));
    EXPECT_EQ(side["origin_nm"], nlohmann::json({10.0, 20.0, 30.0}));
    EXPECT_EQ(side["provenance"]["myomesh_version"], "1.2.3");
    // x fastest: the second float is voxel (1, 0, 0)
    const std::string bytes = slurp(a);
    float second;
    std::memcpy(&second, bytes.data() + 4, 4);
    EXPECT_EQ(second, 0.5f);

    auto back = openvdb::gridPtrCast<openvdb::FloatGrid>(readRaw(a));
    ASSERT_TRUE(back);
    expectSameValues(*grid, *back);
    expectVoxelSize(*back, Vec3d(56, 56, 200));
    EXPECT_EQ(originNm(*back), Vec3d(10, 20, 30));
    EXPECT_EQ(stringMeta(*back, "voxel_size_source"), "sidecar");
    EXPECT_EQ(stringMeta(*back, meta::kSourceDtype), "float32");
    writeRaw(*back, b);
    expectSameValues(*grid, *openvdb::gridPtrCast<openvdb::FloatGrid>(readRaw(b)));
}

TEST(Raw, SampleTypesAndExplicitLayout)
{
    ScratchDir dir;
    auto labels = makeGrid<openvdb::Int32Grid>(boxOf(7, 5, 3), Vec3d(2),
                                               [](int x, int y, int z) { return x - 3 + 10 * y - 100 * z; });
    for (SampleType t : {SampleType::Int16, SampleType::Int32, SampleType::Float32, SampleType::Float64,
                         SampleType::Float16}) {
        SCOPED_TRACE(sampleTypeName(t));
        const std::string p = dir.file(sampleTypeName(t) + ".raw");
        WriteOptions wo;
        wo.sampleType = t;
        writeRaw(*labels, p, wo);
        EXPECT_EQ(fs::file_size(p), 7u * 5 * 3 * sampleBytes(t));
        ReadOptions ro;
        ro.valueType = VolumeValueType::Int32;
        auto back = openvdb::gridPtrCast<openvdb::Int32Grid>(readRaw(p, ro));
        ASSERT_TRUE(back);
        expectSameValues(*labels, *back);
        EXPECT_EQ(stringMeta(*back, meta::kSourceDtype), sampleTypeName(t));
    }
    // Big-endian uint16 with a 16-byte header, layout given explicitly, no sidecar: 1 nm.
    std::string data(16, 'h');
    for (int i = 0; i < 4 * 3 * 2; ++i) {
        data += char((i * 300) >> 8);
        data += char((i * 300) & 0xff);
    }
    const std::string be = dir.file("be.raw");
    spit(be, data);
    ReadOptions ro;
    ro.raw = RawLayout{4, 3, 2, SampleType::UInt16, false, 16};
    auto back = openvdb::gridPtrCast<openvdb::FloatGrid>(readRaw(be, ro));
    ASSERT_TRUE(back);
    EXPECT_EQ(volumeIndexBox(*back), boxOf(4, 3, 2));
    EXPECT_EQ(back->getConstAccessor().getValue(Coord(1, 0, 0)), 300.0f);
    EXPECT_EQ(back->getConstAccessor().getValue(Coord(3, 2, 1)), 23 * 300.0f);
    expectVoxelSize(*back, Vec3d(1));
    EXPECT_EQ(stringMeta(*back, "voxel_size_source"), "unknown");
    ro.voxelSizeNm = Vec3d(3, 4, 5);
    expectVoxelSize(*readRaw(be, ro), Vec3d(3, 4, 5));
    // Bool grids as uint8 0/1
    auto mask = makeGrid<openvdb::BoolGrid>(boxOf(5, 5, 5), Vec3d(1), [](int x, int, int) { return x > 2; });
    const std::string m = dir.file("mask.raw");
    writeRaw(*mask, m);
    EXPECT_EQ(nlohmann::json::parse(slurp(m + ".json"))["dtype"], "uint8");
    ReadOptions bo;
    bo.valueType = VolumeValueType::Bool;
    expectSameValues(*mask, *openvdb::gridPtrCast<openvdb::BoolGrid>(readRaw(m, bo)));
}

TEST(Raw, BadInput)
{
    ScratchDir dir;
    const std::string missing = dir.file("missing.raw");
    expectError([&] { readRaw(missing); }, missing, "cannot open: No such file or directory");

    const std::string p = dir.file("v.raw");
    spit(p, std::string(100, '\0'));
    expectError([&] { readRaw(p); }, p, "raw volume needs --raw-dims and --raw-type (or a FILE.json sidecar)");

    ReadOptions ro;
    ro.raw = RawLayout{5, 5, 2, SampleType::Float32, true, 0};
    expectError([&] { readRaw(p, ro); }, p, "truncated: expected 200 bytes, file has 100");
    ro.raw = RawLayout{5, 0, 2, SampleType::UInt8, true, 0};
    expectError([&] { readRaw(p, ro); }, p, "dims must be positive");
    ro.raw = RawLayout{-5, 5, 2, SampleType::UInt8, true, 0};
    expectError([&] { readRaw(p, ro); }, p, "dims must be positive");

    spit(p + ".json", R"({"dims": [10, 0, 1], "dtype": "uint8"})");
    expectError([&] { readRaw(p); }, p + ".json", "dims must be positive");
    spit(p + ".json", R"({"dims": [10, 10, 1], "dtype": "float32"})");
    expectError([&] { readRaw(p); }, p, "truncated: expected 400 bytes, file has 100");
    spit(p + ".json", R"({"dims": [10, 10, 1], "dtype": "complex64"})");
    expectError([&] { readRaw(p); }, p + ".json", "dtype");
    spit(p + ".json", "{ not json");
    expectError([&] { readRaw(p); }, p + ".json", "not valid JSON");

    // NaN in a float raw file
    const float values[4] = {1.0f, 2.0f, std::numeric_limits<float>::infinity(), 4.0f};
    const std::string f = dir.file("nan.raw");
    spit(f, std::string(reinterpret_cast<const char*>(values), sizeof values));
    ro.raw = RawLayout{2, 2, 1, SampleType::Float32, true, 0};
    expectError([&] { readRaw(f, ro); }, f, "non-finite value (NaN or Inf) at voxel (0, 1, 0)");
}

TEST(Raw, FailedWritesLeaveNoFileAndKeepTheOldOne)
{
    ScratchDir dir;
    auto grid = makeGrid<openvdb::FloatGrid>(boxOf(4, 4, 4), Vec3d(1), [](int x, int, int) { return float(x * 100); });
    const std::string nowhere = dir.file("missing/out.raw");
    EXPECT_THROW(writeRaw(*grid, nowhere), Error);
    EXPECT_FALSE(fs::exists(nowhere));
    EXPECT_FALSE(fs::exists(nowhere + ".json"));
    const std::string out = dir.file("out.raw");
    writeRaw(*grid, out);
    const std::string before = slurp(out), sideBefore = slurp(out + ".json");
    WriteOptions wo;
    wo.sampleType = SampleType::Int8;
    expectError([&] { writeRaw(*grid, out, wo); }, out, "do not fit int8");
    EXPECT_EQ(slurp(out), before);
    EXPECT_EQ(slurp(out + ".json"), sideBefore);
    const auto names = listing(dir.path());
    EXPECT_EQ(names.size(), 2u);
}

TEST(VolumeFile, DispatchByExtension)
{
    ScratchDir dir;
    auto grid = makeGrid<openvdb::FloatGrid>(boxOf(5, 4, 3), Vec3d(2, 2, 6), [](int x, int y, int z) { return float(x * y + z); });
    for (const char* name : {"v.tif", "v.tiff", "v.raw"}) {
        SCOPED_TRACE(name);
        writeVolume(*grid, dir.file(name));
        auto back = openvdb::gridPtrCast<openvdb::FloatGrid>(readVolume(dir.file(name)));
        ASSERT_TRUE(back);
        expectSameValues(*grid, *back);
        expectVoxelSize(*back, Vec3d(2, 2, 6));
    }
}
