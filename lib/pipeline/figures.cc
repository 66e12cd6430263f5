#include "pipeline/figures.h"

#include "core/xml_escape.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "core/volume.h"

#include <png.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csetjmp>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace myomesh {
namespace {

// ---------------------------------------------------------------- shared helpers


/// \p v with \p decimals decimals, trailing zeros dropped and no "-0" (short, stable text).
std::string shortFixed(double v, int decimals)
{
    char buffer[64];
    std::snprintf(buffer, sizeof buffer, "%.*f", decimals, v);
    std::string s = buffer;
    if (s.find('.') != std::string::npos) {
        while (s.back() == '0') s.pop_back();
        if (s.back() == '.') s.pop_back();
    }
    if (s == "-0") s = "0";
    return s;
}

/// Linear-interpolated quantile (q in [0, 1]) of sorted values.
double sortedQuantile(const std::vector<double>& sorted, double q)
{
    if (sorted.empty()) return 0.0;
    const double pos = q * double(sorted.size() - 1);
    const std::size_t i = std::size_t(std::floor(pos));
    const double t = pos - double(i);
    return i + 1 < sorted.size() ? sorted[i] * (1.0 - t) + sorted[i + 1] * t : sorted[i];
}

unsigned char toByte(double v) { return (unsigned char)std::lround(std::clamp(v, 0.0, 255.0)); }

// ---------------------------------------------------------------- slices

/// Column, row and slice axes (0 = x, 1 = y, 2 = z) of a slice.
struct SliceAxes {
    int column, row, normal;
};

SliceAxes sliceAxes(SliceAxis axis)
{
    switch (axis) {
    case SliceAxis::X: return {1, 2, 0};
    case SliceAxis::Y: return {0, 2, 1};
    default: return {0, 1, 2};
    }
}

std::string axisName(int a) { return a == 0 ? "x" : a == 1 ? "y" : "z"; }

std::string gridSubject(const openvdb::GridBase& grid)
{
    return grid.getName().empty() ? std::string("(image)") : grid.getName();
}

/// Index of the voxel shown at slice position (column c, row r).
openvdb::Coord sliceVoxel(const openvdb::CoordBBox& box, const SliceAxes& axes, int index, int c, int r)
{
    openvdb::Coord ijk;
    ijk[axes.normal] = index;
    ijk[axes.column] = box.min()[axes.column] + c;
    ijk[axes.row] = box.min()[axes.row] + r;
    return ijk;
}

// libpng reports errors through a callback that must not return; it longjmps back to
// encodePng, which keeps no object with a destructor alive across the jump.
void pngError(png_structp png, png_const_charp message)
{
    *static_cast<std::string*>(png_get_error_ptr(png)) = message ? message : "libpng error";
    png_longjmp(png, 1);
}

void pngWarning(png_structp, png_const_charp) {}

struct PngText {
    std::string key, text;
};

/// Runs libpng on prepared rows and text chunks. Kept apart from the C++ set-up so that no
/// object with a destructor lives across libpng's longjmp.
bool encodePngRows(FILE* file, png_uint_32 width, png_uint_32 height, png_bytepp rows, png_textp text,
                   int textCount, std::string* message)
{
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, message, pngError, pngWarning);
    if (!png) {
        *message = "cannot start the PNG encoder";
        return false;
    }
    png_infop info = png_create_info_struct(png);
    if (!info) {
        png_destroy_write_struct(&png, nullptr);
        *message = "cannot start the PNG encoder";
        return false;
    }
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        return false;
    }
    png_init_io(png, file);
    png_set_IHDR(png, info, width, height, 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
                 PNG_FILTER_TYPE_DEFAULT);
    if (textCount > 0) png_set_text(png, info, text, textCount);
    png_write_info(png, info);
    png_write_image(png, rows);
    png_write_end(png, info);
    png_destroy_write_struct(&png, &info);
    return true;
}

/// Encodes an 8-bit RGB image (rows top to bottom) with tEXt chunks into \p file;
/// false with \p message set on failure.
bool encodePng(FILE* file, int width, int height, const std::vector<unsigned char>& rgb,
               const std::vector<PngText>& texts, std::string& message)
{
    std::vector<png_bytep> rows(static_cast<std::size_t>(height));
    for (int y = 0; y < height; ++y)
        rows[std::size_t(y)] = const_cast<png_bytep>(rgb.data() + std::size_t(y) * std::size_t(width) * 3);
    std::vector<png_text> chunks(texts.size());
    for (std::size_t i = 0; i < texts.size(); ++i) {
        chunks[i] = png_text{};
        chunks[i].compression = PNG_TEXT_COMPRESSION_NONE;
        chunks[i].key = const_cast<png_charp>(texts[i].key.c_str());
        chunks[i].text = const_cast<png_charp>(texts[i].text.c_str());
        chunks[i].text_length = texts[i].text.size();
    }
    return encodePngRows(file, png_uint_32(width), png_uint_32(height), rows.data(), chunks.data(), int(chunks.size()),
                         &message);
}

/// tEXt must be Latin-1; keep the text ASCII (JSON escapes, '?' elsewhere).
std::string asciiOnly(std::string s)
{
    for (char& c : s)
        if ((unsigned char)c >= 0x80 || c == '\0') c = '?';
    return s;
}

std::string provenanceJsonAscii(const Provenance& p)
{
    nlohmann::json j = nlohmann::json::parse(p.toJson());
    return j.dump(-1, ' ', true, nlohmann::json::error_handler_t::replace);
}

// ---------------------------------------------------------------- renderings

/// A nice scale-bar length: the largest 1, 2 or 5 x 10^k not above \p limit.
double niceLengthBelow(double limit)
{
    if (!(limit > 0.0)) return 0.0;
    const double p = std::pow(10.0, std::floor(std::log10(limit)));
    for (double m : {5.0, 2.0, 1.0})
        if (m * p <= limit * (1.0 + 1e-12)) return m * p;
    return p;
}

std::string lengthLabel(double nm)
{
    if (nm >= 1000.0) return shortFixed(nm / 1000.0, 3) + " \xC2\xB5m";
    return shortFixed(nm, 3) + " nm";
}

struct DrawnTriangle {
    double depth;       // centroid along towardViewer: smaller is farther
    std::uint32_t mesh; // tie-break: mesh order, then triangle order
    std::uint32_t triangle;
    Rgb colour;
};

} // namespace

// ---------------------------------------------------------------- colours

Rgb labelColour(int label)
{
    if (label == 0) return {{0, 0, 0}};
    const unsigned magnitude = label < 0 ? 0u - unsigned(label) : unsigned(label);
    // Golden-angle hue steps keep neighbouring labels far apart on the colour wheel.
    const double hue = std::fmod(double(magnitude) * 0.6180339887498949, 1.0) * 6.0;
    const double s = 0.75, v = label < 0 ? 0.55 : 0.95;
    const int sector = int(hue) % 6;
    const double f = hue - std::floor(hue);
    const double p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
    double r = v, g = t, b = p;
    switch (sector) {
    case 0: r = v, g = t, b = p; break;
    case 1: r = q, g = v, b = p; break;
    case 2: r = p, g = v, b = t; break;
    case 3: r = p, g = q, b = v; break;
    case 4: r = t, g = p, b = v; break;
    default: r = v, g = p, b = q; break;
    }
    return {{toByte(255.0 * r), toByte(255.0 * g), toByte(255.0 * b)}};
}

std::string colourHex(const Rgb& c)
{
    char buffer[8];
    std::snprintf(buffer, sizeof buffer, "#%02x%02x%02x", c[0], c[1], c[2]);
    return buffer;
}

// ---------------------------------------------------------------- slice overlay

SliceGeometry sliceGeometry(const openvdb::FloatGrid& image, const SliceOptions& options)
{
    const openvdb::CoordBBox box = volumeIndexBox(image);
    if (box.empty()) throw Error(gridSubject(image), "empty image, no slice to draw");
    const SliceAxes axes = sliceAxes(options.axis);
    SliceGeometry g;
    const int lo = box.min()[axes.normal], hi = box.max()[axes.normal];
    g.index = options.index ? *options.index : lo + (hi - lo) / 2;
    if (g.index < lo || g.index > hi)
        throw Error(gridSubject(image), "slice index " + std::to_string(g.index) + " along " + axisName(axes.normal) +
                                            " outside the image (" + std::to_string(lo) + ".." + std::to_string(hi) + ")");
    g.columns = box.dim()[axes.column];
    g.rows = box.dim()[axes.row];
    const openvdb::Vec3d voxel = voxelSizeNm(image);
    const double vc = voxel[axes.column], vr = voxel[axes.row];
    // One pixel per voxel along the finer axis; the coarser one stretches to keep the aspect.
    const double baseW = double(g.columns) * vc / std::min(vc, vr);
    const double baseH = double(g.rows) * vr / std::min(vc, vr);
    const double maxSize = std::max(1, options.maxSizePx);
    double factor;
    if (options.scale > 0) {
        factor = options.scale;
    } else {
        int s = std::max(1, int(std::ceil(double(std::max(1, options.minWidthPx)) / baseW)));
        while (s > 1 && std::max(baseW, baseH) * s > maxSize) --s;
        factor = s;
        // A slice too big even at one pixel per voxel is sampled down to the limit.
        if (std::max(baseW, baseH) > maxSize) factor = maxSize / std::max(baseW, baseH);
    }
    g.width = std::max(1, int(std::lround(baseW * factor)));
    g.height = std::max(1, int(std::lround(baseH * factor)));
    return g;
}

std::vector<int> labelsInSlice(const openvdb::FloatGrid& image, const openvdb::Int32Grid& labels,
                               const SliceOptions& options)
{
    const SliceGeometry g = sliceGeometry(image, options);
    const SliceAxes axes = sliceAxes(options.axis);
    const openvdb::CoordBBox box = volumeIndexBox(image);
    const bool sameTransform = labels.transform() == image.transform();
    auto acc = labels.getConstAccessor();
    std::vector<int> found;
    for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.columns; ++c) {
            openvdb::Coord ijk = sliceVoxel(box, axes, g.index, c, r);
            if (!sameTransform)
                ijk = labels.transform().worldToIndexCellCentered(image.transform().indexToWorld(ijk));
            const int label = acc.getValue(ijk);
            if (label != 0) found.push_back(label);
        }
    std::sort(found.begin(), found.end());
    found.erase(std::unique(found.begin(), found.end()), found.end());
    return found;
}

void writeSliceOverlayPng(const std::string& path, const openvdb::FloatGrid& image, const openvdb::Int32Grid* labels,
                          const SliceOptions& options)
{
    checkWritableOutput(path);
    if (!(options.lowPercentile >= 0.0 && options.lowPercentile < options.highPercentile &&
          options.highPercentile <= 100.0))
        throw Error(path, "grey-level percentiles must satisfy 0 <= low < high <= 100");
    const SliceGeometry g = sliceGeometry(image, options);
    const SliceAxes axes = sliceAxes(options.axis);
    const openvdb::CoordBBox box = volumeIndexBox(image);

    // Voxel values and labels of the slice, row-major.
    const std::size_t n = std::size_t(g.columns) * std::size_t(g.rows);
    std::vector<double> values(n);
    std::vector<int> labelValues(labels ? n : 0, 0);
    {
        auto acc = image.getConstAccessor();
        const bool sameTransform = labels && labels->transform() == image.transform();
        const openvdb::Int32Grid noLabels;
        const openvdb::Int32Grid& labelGrid = labels ? *labels : noLabels;
        auto labelAcc = labelGrid.getConstAccessor();
        for (int r = 0; r < g.rows; ++r)
            for (int c = 0; c < g.columns; ++c) {
                const openvdb::Coord ijk = sliceVoxel(box, axes, g.index, c, r);
                const std::size_t i = std::size_t(r) * std::size_t(g.columns) + std::size_t(c);
                values[i] = double(acc.getValue(ijk));
                if (labels)
                    labelValues[i] = labelAcc.getValue(
                        sameTransform ? ijk : labelGrid.transform().worldToIndexCellCentered(image.transform().indexToWorld(ijk)));
            }
    }
    std::vector<double> sorted = values;
    std::sort(sorted.begin(), sorted.end());
    const double lo = sortedQuantile(sorted, options.lowPercentile / 100.0);
    const double hi = sortedQuantile(sorted, options.highPercentile / 100.0);

    // Colour per voxel, then nearest-voxel sampling onto the pixel grid.
    const double alpha = std::clamp(options.labelOpacity, 0.0, 1.0);
    std::vector<Rgb> voxelColour(n);
    for (std::size_t i = 0; i < n; ++i) {
        const double grey = hi > lo ? 255.0 * std::clamp((values[i] - lo) / (hi - lo), 0.0, 1.0) : 128.0;
        Rgb rgb{{toByte(grey), toByte(grey), toByte(grey)}};
        if (labels && labelValues[i] != 0) {
            const Rgb overlay = labelColour(labelValues[i]);
            for (int k = 0; k < 3; ++k) rgb[k] = toByte((1.0 - alpha) * grey + alpha * overlay[k]);
        }
        voxelColour[i] = rgb;
    }
    std::vector<int> columnOf(static_cast<std::size_t>(g.width)), rowOf(static_cast<std::size_t>(g.height));
    for (int x = 0; x < g.width; ++x)
        columnOf[std::size_t(x)] = std::min(g.columns - 1, int((x + 0.5) * g.columns / g.width));
    for (int y = 0; y < g.height; ++y) rowOf[std::size_t(y)] = std::min(g.rows - 1, int((y + 0.5) * g.rows / g.height));
    std::vector<unsigned char> rgb(std::size_t(g.width) * std::size_t(g.height) * 3);
    for (int y = 0; y < g.height; ++y)
        for (int x = 0; x < g.width; ++x) {
            const Rgb& c = voxelColour[std::size_t(rowOf[std::size_t(y)]) * std::size_t(g.columns) + std::size_t(columnOf[std::size_t(x)])];
            unsigned char* p = &rgb[(std::size_t(y) * std::size_t(g.width) + std::size_t(x)) * 3];
            p[0] = c[0], p[1] = c[1], p[2] = c[2];
        }

    const openvdb::Vec3d voxel = voxelSizeNm(image);
    std::ostringstream description;
    description << axisName(axes.normal) << " slice " << g.index << " of " << gridSubject(image) << "; columns along "
                << axisName(axes.column) << ", rows along " << axisName(axes.row) << "; voxel "
                << shortFixed(voxel[0], 3) << " x " << shortFixed(voxel[1], 3) << " x " << shortFixed(voxel[2], 3)
                << " nm; black " << lo << ", white " << hi << " (percentiles " << options.lowPercentile << ", "
                << options.highPercentile << ")";
    const std::vector<PngText> texts = {
        {"Software", asciiOnly("myomesh " + options.provenance.version)},
        {"Description", asciiOnly(description.str())},
        {"myomesh_provenance", provenanceJsonAscii(options.provenance)},
    };

    AtomicOutput out(path);
    FILE* file = std::fopen(out.temporaryPath().c_str(), "wb");
    if (!file) throw Error(path, "cannot write: " + systemErrorMessage(errno));
    std::string message;
    const bool encoded = encodePng(file, g.width, g.height, rgb, texts, message);
    if (!encoded) {
        std::fclose(file);
        throw Error(path, "cannot write PNG: " + message);
    }
    closeFileChecked(file, path);
    out.commit();
}

// ---------------------------------------------------------------- mesh rendering

bool isClosedSurface(const TriangleMesh& mesh)
{
    if (mesh.triangles.empty()) return false;
    std::vector<std::uint64_t> directed;
    directed.reserve(mesh.triangles.size() * 3);
    auto key = [](int a, int b) { return (std::uint64_t(std::uint32_t(a)) << 32) | std::uint32_t(b); };
    for (const Triangle& t : mesh.triangles)
        for (int k = 0; k < 3; ++k) directed.push_back(key(t[k], t[(k + 1) % 3]));
    std::sort(directed.begin(), directed.end());
    for (std::size_t i = 0; i < directed.size(); ++i) {
        if (i + 1 < directed.size() && directed[i] == directed[i + 1]) return false; // edge used twice one way
        const std::uint64_t reverse = (directed[i] << 32) | (directed[i] >> 32);
        if (!std::binary_search(directed.begin(), directed.end(), reverse)) return false; // boundary edge
    }
    return true;
}

std::string meshRenderingSvg(const std::vector<RenderedMesh>& meshes, const RenderOptions& options, RenderStats* stats)
{
    for (const RenderedMesh& m : meshes)
        if (!m.mesh) throw Error("mesh " + (m.name.empty() ? std::string("(unnamed)") : m.name), "no mesh given (null)");

    // Camera frame: w towards the viewer, u right, v up on the page.
    Vec3 w = options.towardViewer;
    if (!(w.norm() > 0.0)) w = RenderOptions().towardViewer;
    w.normalize();
    Vec3 u = OpenMesh::cross(options.up, w);
    if (u.norm() < 1e-9 * std::max(1.0, options.up.norm())) {
        const Vec3 fallback = std::abs(w[2]) < 0.9 ? Vec3(0, 0, 1) : Vec3(0, 1, 0);
        u = OpenMesh::cross(fallback, w);
    }
    u.normalize();
    const Vec3 v = OpenMesh::cross(w, u);

    std::size_t totalTriangles = 0;
    double uMin = HUGE_VAL, uMax = -HUGE_VAL, vMin = HUGE_VAL, vMax = -HUGE_VAL;
    for (const RenderedMesh& m : meshes) {
        totalTriangles += m.mesh->triangleCount();
        for (const Triangle& t : m.mesh->triangles)
            for (int k = 0; k < 3; ++k) {
                const Vec3& p = m.mesh->vertices[std::size_t(t[k])];
                const double pu = OpenMesh::dot(p, u), pv = OpenMesh::dot(p, v);
                uMin = std::min(uMin, pu), uMax = std::max(uMax, pu);
                vMin = std::min(vMin, pv), vMax = std::max(vMax, pv);
            }
    }
    const bool large = totalTriangles > options.largeTriangleCount;
    const int decimals = large ? 1 : 2;
    const bool hasScene = uMin <= uMax;

    // Layout: title on top, legend on the right, scale bar below.
    const double width = std::max(200, options.widthPx), height = std::max(150, options.heightPx);
    const double left = 20, right = 190, top = 56, bottom = 56;
    const double plotW = width - left - right, plotH = height - top - bottom;
    const double extentU = hasScene ? uMax - uMin : 0.0, extentV = hasScene ? vMax - vMin : 0.0;
    double scale = 1.0; // pixels per nm
    if (extentU > 0.0 || extentV > 0.0)
        scale = std::min(extentU > 0.0 ? plotW / extentU : HUGE_VAL, extentV > 0.0 ? plotH / extentV : HUGE_VAL);
    const double offsetX = left + 0.5 * (plotW - extentU * scale), offsetY = top + 0.5 * (plotH - extentV * scale);
    auto screen = [&](const Vec3& p, double& x, double& y) {
        x = offsetX + (OpenMesh::dot(p, u) - uMin) * scale;
        y = offsetY + (vMax - OpenMesh::dot(p, v)) * scale;
    };

    RenderStats counts;
    std::vector<DrawnTriangle> drawn;
    const double ambient = std::clamp(options.ambient, 0.0, 1.0);
    for (std::size_t mi = 0; mi < meshes.size(); ++mi) {
        const TriangleMesh& mesh = *meshes[mi].mesh;
        // Back faces of a closed surface are hidden by its front faces; large scenes drop them anyway.
        const bool cull = large || isClosedSurface(mesh);
        for (std::size_t ti = 0; ti < mesh.triangles.size(); ++ti) {
            const Triangle& t = mesh.triangles[ti];
            const Vec3 &a = mesh.vertices[std::size_t(t[0])], &b = mesh.vertices[std::size_t(t[1])],
                       &c = mesh.vertices[std::size_t(t[2])];
            const Vec3 normal = OpenMesh::cross(b - a, c - a);
            const double area2 = normal.norm();
            const double facing = OpenMesh::dot(normal, w);
            if (cull && !(facing > 0.0)) {
                ++counts.culledTriangles;
                continue;
            }
            if (options.minTriangleAreaPx > 0.0 && 0.5 * std::abs(facing) * scale * scale < options.minTriangleAreaPx) {
                ++counts.skippedTriangles;
                continue;
            }
            const double cosine = area2 > 0.0 ? std::abs(facing) / area2 : 0.0;
            const double intensity = ambient + (1.0 - ambient) * cosine;
            const Rgb& base = meshes[mi].colour;
            DrawnTriangle d;
            d.depth = OpenMesh::dot(a + b + c, w) / 3.0;
            d.mesh = std::uint32_t(mi);
            d.triangle = std::uint32_t(ti);
            d.colour = {{toByte(base[0] * intensity), toByte(base[1] * intensity), toByte(base[2] * intensity)}};
            drawn.push_back(d);
        }
    }
    // Painter's algorithm: far to near, a total order so the output is deterministic.
    std::sort(drawn.begin(), drawn.end(), [](const DrawnTriangle& x, const DrawnTriangle& y) {
        if (x.depth != y.depth) return x.depth < y.depth;
        if (x.mesh != y.mesh) return x.mesh < y.mesh;
        return x.triangle < y.triangle;
    });
    counts.drawnTriangles = drawn.size();

    std::ostringstream s;
    s << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
    s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height << "\" viewBox=\"0 0 "
      << width << ' ' << height << "\" font-family=\"sans-serif\" font-size=\"13\">\n";
    s << "<metadata>" << xmlEscape(options.provenance.toJson()) << "</metadata>\n";
    s << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
    const std::string title = options.title.empty() ? std::string("Surfaces") : options.title;
    s << "<text x=\"" << width / 2 << "\" y=\"28\" text-anchor=\"middle\" font-size=\"16\">" << xmlEscape(title) << "</text>\n";
    s << "<text x=\"" << width / 2 << "\" y=\"46\" text-anchor=\"middle\" font-size=\"11\" fill=\"#555555\">orthographic view from ("
      << shortFixed(w[0], 3) << ", " << shortFixed(w[1], 3) << ", " << shortFixed(w[2], 3) << "), "
      << counts.drawnTriangles << " of " << totalTriangles << " triangles drawn</text>\n";

    // Opaque triangles get a thin stroke of their own colour to close anti-aliasing seams.
    s << "<g id=\"surfaces\" stroke-width=\"0.5\" stroke-linejoin=\"round\">\n";
    for (const DrawnTriangle& d : drawn) {
        const RenderedMesh& m = meshes[d.mesh];
        const Triangle& t = m.mesh->triangles[d.triangle];
        const std::string colour = colourHex(d.colour);
        s << "<polygon points=\"";
        for (int k = 0; k < 3; ++k) {
            double x, y;
            screen(m.mesh->vertices[std::size_t(t[k])], x, y);
            s << (k ? " " : "") << shortFixed(x, decimals) << ',' << shortFixed(y, decimals);
        }
        s << "\" fill=\"" << colour << '"';
        if (m.opacity < 1.0) s << " fill-opacity=\"" << shortFixed(std::max(0.0, m.opacity), 3) << "\" stroke=\"none\"";
        else s << " stroke=\"" << colour << '"';
        s << "/>\n";
    }
    s << "</g>\n";
    if (!hasScene)
        s << "<text x=\"" << left + plotW / 2 << "\" y=\"" << top + plotH / 2 << "\" text-anchor=\"middle\">no surfaces</text>\n";

    // Legend.
    s << "<g id=\"legend\">\n";
    for (std::size_t i = 0; i < meshes.size(); ++i) {
        const double x = width - right + 16, y = top + 10 + 24.0 * double(i);
        s << "<rect x=\"" << x << "\" y=\"" << y << "\" width=\"16\" height=\"16\" fill=\"" << colourHex(meshes[i].colour)
          << "\" fill-opacity=\"" << shortFixed(std::clamp(meshes[i].opacity, 0.0, 1.0), 3) << "\" stroke=\"black\"/>\n";
        s << "<text x=\"" << x + 24 << "\" y=\"" << y + 13 << "\">" << xmlEscape(meshes[i].name) << "</text>\n";
    }
    s << "</g>\n";

    // Scale bar: a round length of at most a fifth of the drawing width.
    if (hasScene && (extentU > 0.0 || extentV > 0.0)) {
        const double lengthNm = niceLengthBelow(plotW / 5.0 / scale);
        const double x0 = left, x1 = left + lengthNm * scale, y = height - 22;
        s << "<g id=\"scale-bar\" stroke=\"black\" stroke-width=\"2\">\n";
        s << "<line x1=\"" << shortFixed(x0, 2) << "\" y1=\"" << y << "\" x2=\"" << shortFixed(x1, 2) << "\" y2=\"" << y
          << "\"/>\n";
        s << "<line x1=\"" << shortFixed(x0, 2) << "\" y1=\"" << y - 5 << "\" x2=\"" << shortFixed(x0, 2) << "\" y2=\""
          << y + 5 << "\"/>\n";
        s << "<line x1=\"" << shortFixed(x1, 2) << "\" y1=\"" << y - 5 << "\" x2=\"" << shortFixed(x1, 2) << "\" y2=\""
          << y + 5 << "\"/>\n";
        s << "</g>\n";
        s << "<text id=\"scale-bar-label\" x=\"" << shortFixed(x1 + 8, 2) << "\" y=\"" << y + 4 << "\">"
          << lengthLabel(lengthNm) << "</text>\n";
    }
    s << "</svg>\n";
    if (stats) *stats = counts;
    return s.str();
}

void writeMeshRenderingSvg(const std::string& path, const std::vector<RenderedMesh>& meshes, const RenderOptions& options)
{
    checkWritableOutput(path);
    const std::string text = meshRenderingSvg(meshes, options);
    writeFileAtomically(path, text);
}

} // namespace myomesh
