// Report figures: slice overlays (PNG read back with libpng) and mesh renderings (SVG).
#include "core/error.h"
#include "core/volume.h"
#include "mesh/shape_meshes.h"
#include "pipeline/figures.h"
#include "test_support.h"

#include <gtest/gtest.h>
#include <png.h>

#include <algorithm>
#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>

using namespace myomesh;
using myomesh::test::ScratchDir;
using myomesh::test::fileExists;

namespace {

// ---------------------------------------------------------------- PNG reading

struct PngFile {
    int width = 0, height = 0, bitDepth = 0, colourType = -1;
    std::vector<unsigned char> rgb;
    std::map<std::string, std::string> text;

    Rgb pixel(int x, int y) const
    {
        const std::size_t i = (std::size_t(y) * std::size_t(width) + std::size_t(x)) * 3;
        return {{rgb[i], rgb[i + 1], rgb[i + 2]}};
    }
};

// No C++ object with a destructor is created between setjmp and the libpng calls.
bool readPngRaw(FILE* file, png_uint_32* width, png_uint_32* height, int* bitDepth, int* colourType,
                std::vector<unsigned char>* rgb, std::map<std::string, std::string>* text)
{
    png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    png_infop info = png_create_info_struct(png);
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_read_struct(&png, &info, nullptr);
        return false;
    }
    png_init_io(png, file);
    png_read_info(png, info);
    *width = png_get_image_width(png, info);
    *height = png_get_image_height(png, info);
    *bitDepth = png_get_bit_depth(png, info);
    *colourType = png_get_color_type(png, info);
    png_textp chunks = nullptr;
    const int count = png_get_text(png, info, &chunks, nullptr);
    for (int i = 0; i < count; ++i) (*text)[chunks[i].key] = std::string(chunks[i].text, chunks[i].text_length);
    if (*bitDepth == 8 && *colourType == PNG_COLOR_TYPE_RGB) {
        rgb->resize(std::size_t(*width) * std::size_t(*height) * 3);
        for (png_uint_32 y = 0; y < *height; ++y) png_read_row(png, rgb->data() + std::size_t(y) * *width * 3, nullptr);
        png_read_end(png, nullptr);
    }
    png_destroy_read_struct(&png, &info, nullptr);
    return true;
}

PngFile readPng(const std::string& path)
{
    PngFile out;
    FILE* file = std::fopen(path.c_str(), "rb");
    if (!file) {
        ADD_FAILURE() << "cannot open " << path;
        return out;
    }
    png_uint_32 w = 0, h = 0;
    const bool ok = readPngRaw(file, &w, &h, &out.bitDepth, &out.colourType, &out.rgb, &out.text);
    std::fclose(file);
    EXPECT_TRUE(ok) << "libpng cannot read " << path;
    out.width = int(w), out.height = int(h);
    return out;
}

std::string readText(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

std::size_t filesIn(const std::string& folder)
{
    std::size_t n = 0;
    for (const auto& entry : std::filesystem::directory_iterator(folder)) n += entry.is_regular_file() || entry.is_directory();
    return n;
}

// ---------------------------------------------------------------- test volumes

/// 40 x 30 x 10 voxels, value = x index (a ramp), file box recorded; one outlier voxel
/// (1e6) at (0, 0, 4) in the middle z slice.
openvdb::FloatGrid::Ptr rampImage(const openvdb::Vec3d& voxel = openvdb::Vec3d(10.0))
{
    initializeOpenVdb();
    auto grid = openvdb::FloatGrid::create(0.0f);
    grid->setTransform(makeTransformNm(voxel));
    grid->setName("ramp");
    auto acc = grid->getAccessor();
    for (int z = 0; z < 10; ++z)
        for (int y = 0; y < 30; ++y)
            for (int x = 0; x < 40; ++x) acc.setValue(openvdb::Coord(x, y, z), float(x));
    acc.setValue(openvdb::Coord(0, 0, 4), 1e6f);
    setVolumeIndexBox(*grid, openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(39, 29, 9)));
    return grid;
}

/// Labels over the ramp: 3 in x 5..9, y 5..9; -3 (boundary) in x 20..24, y 5..9;
/// 7 in x 30..34, y 20..24; all z.
openvdb::Int32Grid::Ptr rampLabels(const openvdb::FloatGrid& image)
{
    auto labels = openvdb::Int32Grid::create(0);
    labels->setTransform(image.transform().copy());
    auto fill = [&](int x0, int y0, int label) {
        for (int z = 0; z < 10; ++z)
            for (int y = y0; y < y0 + 5; ++y)
                for (int x = x0; x < x0 + 5; ++x) labels->tree().setValue(openvdb::Coord(x, y, z), label);
    };
    fill(5, 5, 3);
    fill(20, 5, -3);
    fill(30, 20, 7);
    return labels;
}

/// The grey level of ramp value \p x between black at \p lo and white at \p hi.
unsigned char greyOf(double x, double lo, double hi)
{
    return (unsigned char)std::lround(255.0 * std::clamp((x - lo) / (hi - lo), 0.0, 1.0));
}

Rgb grey(unsigned char g) { return {{g, g, g}}; }

// ---------------------------------------------------------------- SVG checks

/// Balanced tags, entities escaped; \p roots counts top-level elements, \p root names the first.
bool wellFormedXml(const std::string& s, int& roots, std::string& root)
{
    std::vector<std::string> stack;
    roots = 0;
    std::size_t i = 0;
    while (i < s.size()) {
        if (s[i] == '&') {
            static const std::regex entity("^&(amp|lt|gt|quot|apos);");
            if (!std::regex_search(s.substr(i, 8), entity)) return false;
            ++i;
            continue;
        }
        if (s[i] != '<') {
            ++i;
            continue;
        }
        if (s.compare(i, 4, "<!--") == 0) {
            const std::size_t j = s.find("-->", i + 4);
            if (j == std::string::npos || s.substr(i + 4, j - i - 4).find("--") != std::string::npos) return false;
            i = j + 3;
            continue;
        }
        if (s.compare(i, 2, "<?") == 0) {
            const std::size_t j = s.find("?>", i);
            if (j == std::string::npos) return false;
            i = j + 2;
            continue;
        }
        const std::size_t j = s.find('>', i);
        if (j == std::string::npos) return false;
        const std::string tag = s.substr(i + 1, j - i - 1);
        if (tag.empty()) return false;
        if (tag[0] == '/') {
            if (stack.empty() || stack.back() != tag.substr(1)) return false;
            stack.pop_back();
        } else {
            const std::string name = tag.substr(0, tag.find_first_of(" \t\n/"));
            if (stack.empty()) {
                if (++roots == 1) root = name;
            }
            if (tag.back() != '/') stack.push_back(name);
        }
        i = j + 1;
    }
    return stack.empty();
}

struct Polygon {
    std::vector<std::pair<double, double>> points;
    std::string fill, pointsText;
};

std::vector<Polygon> polygons(const std::string& svg)
{
    static const std::regex re("<polygon points=\"([^\"]*)\" fill=\"(#[0-9a-f]{6})\"");
    std::vector<Polygon> out;
    for (auto it = std::sregex_iterator(svg.begin(), svg.end(), re); it != std::sregex_iterator(); ++it) {
        Polygon p;
        p.pointsText = (*it)[1];
        p.fill = (*it)[2];
        std::istringstream in(p.pointsText);
        std::string pair;
        while (in >> pair) {
            const std::size_t comma = pair.find(',');
            p.points.emplace_back(std::stod(pair.substr(0, comma)), std::stod(pair.substr(comma + 1)));
        }
        out.push_back(std::move(p));
    }
    return out;
}

std::size_t frontFacing(const TriangleMesh& mesh, Vec3 towardViewer)
{
    towardViewer.normalize();
    std::size_t n = 0;
    for (const Triangle& t : mesh.triangles) {
        const Vec3 &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]], &c = mesh.vertices[t[2]];
        n += OpenMesh::dot(OpenMesh::cross(b - a, c - a), towardViewer) > 0.0;
    }
    return n;
}

Provenance testProvenance()
{
    Provenance p;
    p.version = "9.9.9";
    p.commandLine = "myomesh pipeline --figures run";
    p.parameters = {{"axis", "z"}};
    return p;
}

} // namespace

// ================================================================ slice overlays

TEST(LabelColour, DistinctPerLabelDarkerForBoundariesTransparentZero)
{
    std::set<Rgb> seen;
    for (int label = 1; label <= 24; ++label) {
        const Rgb c = labelColour(label);
        EXPECT_TRUE(seen.insert(c).second) << "label " << label << " repeats a colour";
        EXPECT_FALSE(c[0] == c[1] && c[1] == c[2]) << "label " << label << " is grey, indistinguishable from the image";
        const Rgb d = labelColour(-label);
        for (int k = 0; k < 3; ++k) EXPECT_LE(d[k], c[k]);
        EXPECT_LT(d[0] + d[1] + d[2], c[0] + c[1] + c[2]);
        EXPECT_EQ(labelColour(label), c);
    }
    EXPECT_EQ(labelColour(0), (Rgb{{0, 0, 0}}));
    EXPECT_EQ(colourHex(Rgb{{255, 16, 1}}), "#ff1001");
}

TEST(SliceOverlay, LabelVoxelsGetTheirColourAndBackgroundTheScaledGreyLevel)
{
    ScratchDir dir;
    auto image = rampImage();
    auto labels = rampLabels(*image);
    SliceOptions options;
    options.labelOpacity = 1.0;
    options.provenance = testProvenance();
    const std::string path = dir.file("slice.png");
    writeSliceOverlayPng(path, *image, labels.get(), options);

    const PngFile png = readPng(path);
    ASSERT_EQ(png.colourType, PNG_COLOR_TYPE_RGB);
    ASSERT_EQ(png.bitDepth, 8);
    // 40 columns upscaled by 10 to reach 400 px; 30 rows.
    ASSERT_EQ(png.width, 400);
    ASSERT_EQ(png.height, 300);
    auto at = [&](int x, int y) { return png.pixel(10 * x + 5, 10 * y + 5); };
    EXPECT_EQ(at(7, 7), labelColour(3));
    EXPECT_EQ(at(22, 7), labelColour(-3));
    EXPECT_EQ(at(32, 22), labelColour(7));
    // The slice holds 29 zeros, 30 each of 1..39 and the outlier: its 1% and 99% percentiles
    // are 0 and 39, so the outlier does not wash out the ramp.
    EXPECT_EQ(at(13, 15), grey(greyOf(13, 0, 39)));
    EXPECT_EQ(at(13, 15), grey(85));
    EXPECT_EQ(at(1, 15), grey(greyOf(1, 0, 39)));
    EXPECT_EQ(at(39, 0), grey(255));
    EXPECT_EQ(at(0, 0), grey(255)); // the outlier saturates
    EXPECT_EQ(at(0, 1), grey(0));
    // Voxel edges: pixel 49 is still voxel 4, pixel 50 voxel 5 (label 3 starts there).
    EXPECT_EQ(png.pixel(49, 75), grey(greyOf(4, 0, 39)));
    EXPECT_EQ(png.pixel(50, 75), labelColour(3));

    ASSERT_TRUE(png.text.count("myomesh_provenance"));
    const auto record = nlohmann::json::parse(png.text.at("myomesh_provenance"));
    EXPECT_EQ(record.at("command"), "myomesh pipeline --figures run");
    EXPECT_EQ(record.at("myomesh_version"), "9.9.9");
    EXPECT_EQ(record.at("parameters").at("axis"), "z");
    EXPECT_EQ(png.text.at("Software"), "myomesh 9.9.9");
    EXPECT_NE(png.text.at("Description").find("z slice 4 of ramp"), std::string::npos);
}

TEST(SliceOverlay, LabelsBlendOverTheGreyLevel)
{
    ScratchDir dir;
    auto image = rampImage();
    auto labels = rampLabels(*image);
    SliceOptions options; // labelOpacity 0.5
    writeSliceOverlayPng(dir.file("blend.png"), *image, labels.get(), options);
    const PngFile png = readPng(dir.file("blend.png"));
    ASSERT_EQ(png.width, 400);
    const Rgb c = labelColour(7);
    const Rgb p = png.pixel(10 * 32 + 5, 10 * 22 + 5);
    const double g = 255.0 * 32.0 / 39.0;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(p[k], 0.5 * g + 0.5 * c[k], 0.51) << "channel " << k;
    // Without labels the same voxel is plain grey.
    writeSliceOverlayPng(dir.file("plain.png"), *image, nullptr, options);
    EXPECT_EQ(readPng(dir.file("plain.png")).pixel(10 * 32 + 5, 10 * 22 + 5), grey(greyOf(32, 0, 39)));
}

TEST(SliceOverlay, FullPercentileRangeIsDominatedByTheOutlier)
{
    ScratchDir dir;
    auto image = rampImage();
    SliceOptions options;
    options.lowPercentile = 0.0;
    options.highPercentile = 100.0;
    writeSliceOverlayPng(dir.file("full.png"), *image, nullptr, options);
    const PngFile png = readPng(dir.file("full.png"));
    EXPECT_EQ(png.pixel(10 * 39 + 5, 5 + 10), grey(greyOf(39, 0, 1e6)));
    EXPECT_EQ(png.pixel(10 * 39 + 5, 5 + 10), grey(0));
    EXPECT_EQ(png.pixel(5, 5), grey(255));
}

TEST(SliceOverlay, AnisotropicVoxelsKeepTheirAspectRatio)
{
    ScratchDir dir;
    // z slice: columns along x (10 nm), rows along y (30 nm): each voxel 10 x 30 px.
    auto image = rampImage(openvdb::Vec3d(10.0, 30.0, 10.0));
    auto labels = rampLabels(*image);
    SliceOptions options;
    options.labelOpacity = 1.0;
    writeSliceOverlayPng(dir.file("z.png"), *image, labels.get(), options);
    const PngFile z = readPng(dir.file("z.png"));
    ASSERT_EQ(z.width, 400);
    ASSERT_EQ(z.height, 900);
    EXPECT_DOUBLE_EQ(double(z.height) / z.width, (30.0 * 30.0) / (40.0 * 10.0));
    // Label 3 covers rows y 5..9 = pixels 150..299.
    EXPECT_EQ(z.pixel(75, 150), labelColour(3));
    EXPECT_EQ(z.pixel(75, 299), labelColour(3));
    EXPECT_NE(z.pixel(75, 149), labelColour(3));
    EXPECT_NE(z.pixel(75, 300), labelColour(3));

    // x slice: columns along y (30 voxels of 10 nm), rows along z (10 voxels of 40 nm).
    auto tall = rampImage(openvdb::Vec3d(10.0, 10.0, 40.0));
    options.axis = SliceAxis::X;
    writeSliceOverlayPng(dir.file("x.png"), *tall, nullptr, options);
    const PngFile x = readPng(dir.file("x.png"));
    EXPECT_EQ(x.width, 30 * 14); // smallest factor reaching 400 px
    EXPECT_EQ(x.height, 10 * 4 * 14);
}

TEST(SliceOverlay, SliceAxisIndexAndDefaultMiddleOfTheFileBox)
{
    initializeOpenVdb();
    // Image active in z 0..5 only, but the file box says z 0..9: the default slice is z 4.
    auto image = openvdb::FloatGrid::create(0.0f);
    image->setTransform(makeTransformNm(openvdb::Vec3d(10.0)));
    image->denseFill(openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(19, 19, 5)), 1.0f);
    auto labels = openvdb::Int32Grid::create(0);
    labels->setTransform(image->transform().copy());
    labels->tree().setValue(openvdb::Coord(3, 4, 2), 5);
    labels->tree().setValue(openvdb::Coord(3, 4, 4), 6);
    labels->tree().setValue(openvdb::Coord(2, 9, 9), -8);

    SliceOptions options;
    EXPECT_EQ(sliceGeometry(*image, options).index, 2); // middle of the active box z 0..5
    EXPECT_EQ(labelsInSlice(*image, *labels, options), std::vector<int>{5});
    setVolumeIndexBox(*image, openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(19, 19, 9)));
    EXPECT_EQ(sliceGeometry(*image, options).index, 4);
    EXPECT_EQ(labelsInSlice(*image, *labels, options), std::vector<int>{6});
    options.index = 9;
    EXPECT_EQ(labelsInSlice(*image, *labels, options), std::vector<int>{-8});
    options.axis = SliceAxis::X;
    options.index = 3;
    EXPECT_EQ(labelsInSlice(*image, *labels, options), (std::vector<int>{5, 6}));
    options.axis = SliceAxis::Y;
    options.index = 9;
    const SliceGeometry g = sliceGeometry(*image, options);
    EXPECT_EQ(g.columns, 20);
    EXPECT_EQ(g.rows, 10);
    EXPECT_EQ(labelsInSlice(*image, *labels, options), std::vector<int>{-8});
}

TEST(SliceOverlay, LargeSlicesAreSampledDownToTheSizeLimit)
{
    initializeOpenVdb();
    ScratchDir dir;
    auto image = openvdb::FloatGrid::create(0.0f);
    image->setTransform(makeTransformNm(openvdb::Vec3d(5.0)));
    image->denseFill(openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(4999, 19, 0)), 1.0f);
    writeSliceOverlayPng(dir.file("wide.png"), *image, nullptr, SliceOptions());
    const PngFile png = readPng(dir.file("wide.png"));
    EXPECT_EQ(png.width, 4096);
    EXPECT_EQ(png.height, 16);
}

TEST(SliceOverlay, IsDeterministic)
{
    ScratchDir dir;
    auto image = rampImage();
    auto labels = rampLabels(*image);
    SliceOptions options;
    options.provenance = testProvenance();
    writeSliceOverlayPng(dir.file("a.png"), *image, labels.get(), options);
    writeSliceOverlayPng(dir.file("b.png"), *image, labels.get(), options);
    EXPECT_EQ(readText(dir.file("a.png")), readText(dir.file("b.png")));
}

TEST(SliceOverlay, BadPathsAndSlicesThrowAndLeaveNoFile)
{
    ScratchDir dir;
    auto image = rampImage();
    const std::string missing = dir.file("no-such-folder/slice.png");
    EXPECT_THROW(writeSliceOverlayPng(missing, *image, nullptr, SliceOptions()), Error);
    EXPECT_FALSE(fileExists(missing));
    EXPECT_THROW(writeSliceOverlayPng(dir.path(), *image, nullptr, SliceOptions()), Error);

    SliceOptions outside;
    outside.index = 10;
    EXPECT_THROW(writeSliceOverlayPng(dir.file("outside.png"), *image, nullptr, outside), Error);
    SliceOptions percentiles;
    percentiles.lowPercentile = 60.0;
    percentiles.highPercentile = 40.0;
    EXPECT_THROW(writeSliceOverlayPng(dir.file("percentiles.png"), *image, nullptr, percentiles), Error);
    auto empty = openvdb::FloatGrid::create(0.0f);
    EXPECT_THROW(writeSliceOverlayPng(dir.file("empty.png"), *empty, nullptr, SliceOptions()), Error);
    EXPECT_EQ(filesIn(dir.path()), 0u); // neither targets nor temporary files
}

// ================================================================ mesh renderings

TEST(MeshRendering, IsWellFormedSvgWithTitleLegendAndProvenance)
{
    const TriangleMesh sphere = sphereMesh(Vec3(0, 0, 0), 400.0, 3);
    const TriangleMesh torus = torusMesh(Vec3(0, 0, 0), 900.0, 150.0, 32, 12);
    RenderOptions options;
    options.title = "Dyad <surfaces>";
    options.provenance = testProvenance();
    const std::string svg = meshRenderingSvg({{&sphere, "jSR & T-tubule", {{200, 60, 60}}, 1.0},
                                              {&torus, "membrane", {{60, 90, 200}}, 0.4}},
                                             options);
    int roots = 0;
    std::string root;
    EXPECT_TRUE(wellFormedXml(svg, roots, root));
    EXPECT_EQ(roots, 1);
    EXPECT_EQ(root, "svg");
    EXPECT_EQ(svg.find("<?xml"), 0u);
    EXPECT_NE(svg.find(">jSR &amp; T-tubule</text>"), std::string::npos);
    EXPECT_NE(svg.find(">membrane</text>"), std::string::npos);
    EXPECT_NE(svg.find(">Dyad &lt;surfaces&gt;</text>"), std::string::npos);
    EXPECT_NE(svg.find("myomesh pipeline --figures run"), std::string::npos);
    EXPECT_NE(svg.find("fill-opacity=\"0.4\""), std::string::npos);
}

TEST(MeshRendering, DrawsTheFrontFacingTrianglesOfAClosedSphere)
{
    const TriangleMesh sphere = sphereMesh(Vec3(100, -50, 20), 500.0, 3);
    ASSERT_TRUE(isClosedSurface(sphere));
    for (const Vec3& view : {RenderOptions().towardViewer, Vec3(0, 0, 1), Vec3(-0.3, 2.0, -1.0)}) {
        RenderOptions options;
        options.towardViewer = view;
        RenderStats stats;
        const std::string svg = meshRenderingSvg({{&sphere, "sphere", {{180, 180, 180}}, 1.0}}, options, &stats);
        const std::size_t expected = frontFacing(sphere, view);
        EXPECT_GT(expected, sphere.triangleCount() / 3);
        EXPECT_LT(expected, sphere.triangleCount() * 2 / 3);
        EXPECT_EQ(polygons(svg).size(), expected);
        EXPECT_EQ(stats.drawnTriangles, expected);
        EXPECT_EQ(stats.culledTriangles, sphere.triangleCount() - expected);
    }
}

TEST(MeshRendering, OpenMeshesShowBothSides)
{
    TriangleMesh cup = sphereMesh(Vec3(0, 0, 0), 500.0, 2);
    cup.triangles.pop_back();
    EXPECT_FALSE(isClosedSurface(cup));
    const std::string svg = meshRenderingSvg({{&cup, "cup", {{100, 200, 100}}, 1.0}});
    EXPECT_EQ(polygons(svg).size(), cup.triangleCount());
    // A mesh with a doubled triangle is not a closed surface either.
    TriangleMesh doubled = sphereMesh(Vec3(0, 0, 0), 1.0, 1);
    doubled.triangles.push_back(doubled.triangles.front());
    EXPECT_FALSE(isClosedSurface(doubled));
    EXPECT_TRUE(isClosedSurface(boxMesh(Vec3(0, 0, 0), Vec3(1, 2, 3))));
}

TEST(MeshRendering, LargeMeshesDrawOnlyFrontFacesWithOneDecimal)
{
    TriangleMesh open = sphereMesh(Vec3(0, 0, 0), 2000.0, 6); // 81920 triangles
    open.triangles.pop_back();
    ASSERT_GT(open.triangleCount(), RenderOptions().largeTriangleCount);
    const std::string svg = meshRenderingSvg({{&open, "large", {{150, 150, 220}}, 1.0}});
    const auto drawn = polygons(svg);
    EXPECT_EQ(drawn.size(), frontFacing(open, RenderOptions().towardViewer));
    static const std::regex twoDecimals("\\.[0-9]{2}");
    for (std::size_t i = 0; i < drawn.size(); i += 997)
        EXPECT_FALSE(std::regex_search(drawn[i].pointsText, twoDecimals)) << drawn[i].pointsText;

    // Small meshes keep two decimals (some coordinate shows them).
    const TriangleMesh small = sphereMesh(Vec3(0, 0, 0), 2000.0, 3);
    bool anyTwo = false;
    for (const auto& p : polygons(meshRenderingSvg({{&small, "small", {{150, 150, 220}}, 1.0}})))
        anyTwo = anyTwo || std::regex_search(p.pointsText, twoDecimals);
    EXPECT_TRUE(anyTwo);
}

TEST(MeshRendering, SkipsSubPixelTrianglesWhenAsked)
{
    const TriangleMesh sphere = sphereMesh(Vec3(0, 0, 0), 500.0, 5);
    RenderOptions options;
    RenderStats all, some;
    meshRenderingSvg({{&sphere, "s", {{150, 150, 150}}, 1.0}}, options, &all);
    options.minTriangleAreaPx = 1.0;
    const std::string svg = meshRenderingSvg({{&sphere, "s", {{150, 150, 150}}, 1.0}}, options, &some);
    EXPECT_GT(some.skippedTriangles, 0u);
    EXPECT_EQ(some.drawnTriangles + some.skippedTriangles, all.drawnTriangles);
    EXPECT_EQ(polygons(svg).size(), some.drawnTriangles);
    for (const auto& p : polygons(svg)) {
        const auto &a = p.points[0], &b = p.points[1], &c = p.points[2];
        const double area = 0.5 * std::abs((b.first - a.first) * (c.second - a.second) -
                                           (c.first - a.first) * (b.second - a.second));
        EXPECT_GT(area, 0.9) << p.pointsText; // rounding of the written coordinates
    }
}

TEST(MeshRendering, PaintsFarSurfacesBeforeNearOnes)
{
    RenderOptions options;
    Vec3 w = options.towardViewer;
    w.normalize();
    const TriangleMesh nearSphere = sphereMesh(w * 3000.0, 400.0, 2);
    const TriangleMesh farSphere = sphereMesh(-w * 3000.0 + Vec3(300, 0, 0), 400.0, 2);
    // The near sphere is listed first: the order must come from depth, not from the list.
    const std::string svg = meshRenderingSvg({{&nearSphere, "near", {{250, 0, 0}}, 1.0},
                                              {&farSphere, "far", {{0, 0, 250}}, 1.0}},
                                             options);
    const auto drawn = polygons(svg);
    ASSERT_EQ(drawn.size(), frontFacing(nearSphere, w) + frontFacing(farSphere, w));
    std::size_t lastFar = 0, firstNear = drawn.size();
    for (std::size_t i = 0; i < drawn.size(); ++i) {
        const bool isNear = drawn[i].fill.substr(3) == "0000";
        if (isNear) firstNear = std::min(firstNear, i);
        else lastFar = i;
    }
    EXPECT_LT(lastFar, firstNear);
    EXPECT_EQ(firstNear, frontFacing(farSphere, w));
}

TEST(MeshRendering, FlatLambertShadingWithAHeadlight)
{
    // Viewed from +z: a triangle facing the viewer is fully lit, one tilted by 60 degrees
    // gets ambient + (1 - ambient) * cos 60.
    TriangleMesh facing, tilted;
    facing.vertices = {Vec3(0, 0, 0), Vec3(100, 0, 0), Vec3(0, 100, 0)};
    facing.triangles = {{0, 1, 2}};
    const double c = std::cos(M_PI / 3), s = std::sin(M_PI / 3);
    tilted.vertices = {Vec3(300, 0, 0), Vec3(300 + 100 * c, 0, -100 * s), Vec3(300, 100, 0)};
    tilted.triangles = {{0, 1, 2}};
    RenderOptions options;
    options.towardViewer = Vec3(0, 0, 5);
    options.ambient = 0.2;
    const std::string svg =
        meshRenderingSvg({{&facing, "a", {{200, 100, 50}}, 1.0}, {&tilted, "b", {{200, 100, 50}}, 1.0}}, options);
    const auto drawn = polygons(svg);
    ASSERT_EQ(drawn.size(), 2u);
    std::set<std::string> fills{drawn[0].fill, drawn[1].fill};
    const double k = 0.2 + 0.8 * 0.5;
    EXPECT_TRUE(fills.count("#c86432"));
    EXPECT_TRUE(fills.count(colourHex({{(unsigned char)std::lround(200 * k), (unsigned char)std::lround(100 * k),
                                        (unsigned char)std::lround(50 * k)}})));
}

TEST(MeshRendering, ScaleBarMatchesTheDrawing)
{
    const double radius = 750.0;
    const TriangleMesh sphere = sphereMesh(Vec3(0, 0, 0), radius, 4);
    const std::string svg = meshRenderingSvg({{&sphere, "sphere", {{150, 150, 150}}, 1.0}});
    double xMin = 1e9, xMax = -1e9;
    for (const auto& p : polygons(svg))
        for (const auto& q : p.points) xMin = std::min(xMin, q.first), xMax = std::max(xMax, q.first);
    const double pxPerNmDrawing = (xMax - xMin) / (2.0 * radius);

    std::smatch bar, label;
    ASSERT_TRUE(std::regex_search(svg, bar, std::regex("<g id=\"scale-bar\"[^>]*>\\s*<line x1=\"([0-9.]+)\" y1=\"[0-9.]+\" "
                                                       "x2=\"([0-9.]+)\"")));
    ASSERT_TRUE(std::regex_search(svg, label, std::regex("id=\"scale-bar-label\"[^>]*>([0-9.]+) (nm|\xC2\xB5m)<")));
    const double lengthNm = std::stod(label[1]) * (label[2] == "nm" ? 1.0 : 1000.0);
    const double mantissa = lengthNm / std::pow(10.0, std::floor(std::log10(lengthNm)));
    EXPECT_TRUE(std::abs(mantissa - 1) < 1e-9 || std::abs(mantissa - 2) < 1e-9 || std::abs(mantissa - 5) < 1e-9)
        << lengthNm;
    const double pxPerNmBar = (std::stod(bar[2]) - std::stod(bar[1])) / lengthNm;
    EXPECT_NEAR(pxPerNmBar, pxPerNmDrawing, 0.01 * pxPerNmDrawing);

    // Micrometres for larger scenes.
    const TriangleMesh big = sphereMesh(Vec3(0, 0, 0), 20000.0, 2);
    EXPECT_NE(meshRenderingSvg({{&big, "big", {{150, 150, 150}}, 1.0}}).find("\xC2\xB5m</text>"), std::string::npos);
}

TEST(MeshRendering, IsDeterministic)
{
    ScratchDir dir;
    const TriangleMesh sphere = sphereMesh(Vec3(0, 0, 0), 400.0, 3);
    const TriangleMesh torus = torusMesh(Vec3(0, 0, 100), 700.0, 200.0, 40, 16);
    const std::vector<RenderedMesh> meshes = {{&sphere, "sphere", {{200, 60, 60}}, 1.0},
                                              {&torus, "torus", {{60, 90, 200}}, 0.5}};
    writeMeshRenderingSvg(dir.file("a.svg"), meshes, RenderOptions());
    writeMeshRenderingSvg(dir.file("b.svg"), meshes, RenderOptions());
    const std::string a = readText(dir.file("a.svg"));
    EXPECT_FALSE(a.empty());
    EXPECT_EQ(a, readText(dir.file("b.svg")));
    EXPECT_EQ(a, meshRenderingSvg(meshes));
}

TEST(MeshRendering, BadPathsAndNullMeshesThrowAndLeaveNoFile)
{
    ScratchDir dir;
    const TriangleMesh sphere = sphereMesh(Vec3(0, 0, 0), 400.0, 1);
    const std::string missing = dir.file("no-such-folder/render.svg");
    EXPECT_THROW(writeMeshRenderingSvg(missing, {{&sphere, "s", {{1, 2, 3}}, 1.0}}, RenderOptions()), Error);
    EXPECT_FALSE(fileExists(missing));
    EXPECT_THROW(writeMeshRenderingSvg(dir.path(), {{&sphere, "s", {{1, 2, 3}}, 1.0}}, RenderOptions()), Error);
    EXPECT_THROW(writeMeshRenderingSvg(dir.file("null.svg"), {{nullptr, "s", {{1, 2, 3}}, 1.0}}, RenderOptions()), Error);
    EXPECT_EQ(filesIn(dir.path()), 0u);

    // An empty scene still gives a valid picture.
    const std::string svg = meshRenderingSvg({});
    int roots = 0;
    std::string root;
    EXPECT_TRUE(wellFormedXml(svg, roots, root));
    EXPECT_EQ(root, "svg");
    EXPECT_TRUE(polygons(svg).empty());
}
