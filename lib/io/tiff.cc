#include "io/tiff.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/volume.h"
#include "core/warnings.h"
#include "io/grid_stream_builder.h"
#include "io/length_unit.h"
#include "io/write_support.h"

#include <myomesh/version.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tiffio.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <mutex>
#include <type_traits>
#include <vector>

namespace myomesh {

namespace {

using io_detail::checkFits;
using io_detail::formatNumber;
using io_detail::scanValues;
using io_detail::valueOrBackground;
using io_detail::ValueRange;

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------
// libtiff messages: errors are captured per thread (the first one of an operation is the
// cause), warnings (unknown tags, ...) are dropped. Nothing is printed.

thread_local std::string tiffMessage;

void captureTiffError(const char* /*module*/, const char* fmt, va_list ap)
{
    if (!tiffMessage.empty()) return;
    char buffer[1024];
    std::vsnprintf(buffer, sizeof buffer, fmt, ap);
    tiffMessage = buffer;
}

void ignoreTiffWarning(const char*, const char*, va_list) {}

void installTiffHandlers()
{
    static std::once_flag once;
    std::call_once(once, [] {
        TIFFSetErrorHandler(captureTiffError);
        TIFFSetWarningHandler(ignoreTiffWarning);
    });
}

std::string takeTiffMessage()
{
    std::string m = tiffMessage.empty() ? std::string("unknown libtiff error") : tiffMessage;
    tiffMessage.clear();
    return m;
}

struct TiffCloser {
    void operator()(TIFF* t) const
    {
        if (t) TIFFClose(t);
    }
};
using TiffPtr = std::unique_ptr<TIFF, TiffCloser>;

/// Rounds to \p digits significant digits (undoes the float precision of resolution tags).
double roundSignificant(double v, int digits)
{
    if (v == 0.0 || !std::isfinite(v)) return v;
    return std::strtod(formatNumber(v, digits).c_str(), nullptr);
}

// ---------------------------------------------------------------------------------------
// Units and descriptions

std::string trim(const std::string& s)
{
    std::size_t a = 0, b = s.size();
    while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
    while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
    return s.substr(a, b - a);
}

bool isImageJDescription(const std::string& d) { return d.compare(0, 7, "ImageJ=") == 0; }
bool isOmeDescription(const std::string& d) { return d.find("<OME") != std::string::npos; }

/// key=value lines of an ImageJ description.
std::vector<std::pair<std::string, std::string>> imageJEntries(const std::string& description)
{
    std::vector<std::pair<std::string, std::string>> entries;
    std::size_t start = 0;
    while (start <= description.size()) {
        std::size_t end = description.find('\n', start);
        if (end == std::string::npos) end = description.size();
        const std::string line = description.substr(start, end - start);
        const std::size_t eq = line.find('=');
        if (eq != std::string::npos) entries.emplace_back(trim(line.substr(0, eq)), trim(line.substr(eq + 1)));
        start = end + 1;
    }
    return entries;
}

std::optional<std::string> imageJValue(const std::string& description, const std::string& key)
{
    for (const auto& [k, v] : imageJEntries(description))
        if (k == key) return v;
    return std::nullopt;
}

std::optional<double> parseNumber(const std::string& s)
{
    const std::string t = trim(s);
    if (t.empty()) return std::nullopt;
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    if (end == t.c_str() || !std::isfinite(v)) return std::nullopt;
    return v;
}

/// The value of XML attribute \p name inside \p text (first occurrence as a whole word).
std::optional<std::string> xmlAttribute(const std::string& text, const std::string& name)
{
    std::size_t p = 0;
    while ((p = text.find(name, p)) != std::string::npos) {
        const std::size_t after = p + name.size();
        const bool wordStart = p == 0 || std::isspace(static_cast<unsigned char>(text[p - 1])) || text[p - 1] == ':';
        std::size_t q = after;
        while (q < text.size() && std::isspace(static_cast<unsigned char>(text[q]))) ++q;
        if (wordStart && q < text.size() && text[q] == '=') {
            ++q;
            while (q < text.size() && std::isspace(static_cast<unsigned char>(text[q]))) ++q;
            if (q < text.size() && (text[q] == '"' || text[q] == '\'')) {
                const char quote = text[q];
                const std::size_t close = text.find(quote, q + 1);
                if (close != std::string::npos) return text.substr(q + 1, close - q - 1);
            }
        }
        p = after;
    }
    return std::nullopt;
}

TiffSpacing parseOmeSpacing(const std::string& description)
{
    // Attributes of the first Pixels element (or the whole text when there is none).
    std::string pixels = description;
    std::size_t p = description.find("Pixels");
    while (p != std::string::npos && p > 0 && description[p - 1] != '<' && description[p - 1] != ':')
        p = description.find("Pixels", p + 1);
    if (p != std::string::npos) {
        const std::size_t end = description.find('>', p);
        pixels = description.substr(p, end == std::string::npos ? std::string::npos : end - p);
    }
    std::optional<double> size[3];
    const char* axes[3] = {"X", "Y", "Z"};
    for (int a = 0; a < 3; ++a) {
        const auto value = xmlAttribute(pixels, std::string("PhysicalSize") + axes[a]);
        if (!value) continue;
        const auto number = parseNumber(*value);
        if (!number || *number <= 0.0) continue;
        const auto unit = xmlAttribute(pixels, std::string("PhysicalSize") + axes[a] + "Unit");
        const double factor = unit ? lengthUnitToNm(*unit) : 1e3; // OME default: micrometre
        if (factor <= 0.0) continue;
        size[a] = *number * factor;
    }
    TiffSpacing result;
    if (!size[0] && !size[1] && !size[2]) return result;
    const double x = size[0] ? *size[0] : (size[1] ? *size[1] : *size[2]);
    const double y = size[1] ? *size[1] : x;
    const double z = size[2] ? *size[2] : x;
    result.voxelSizeNm = openvdb::Vec3d(x, y, z);
    result.source = "ome";
    return result;
}

} // namespace

TiffSpacing parseTiffSpacing(const std::string& description, double xResolution, double yResolution,
                             int resolutionUnit)
{
    TiffSpacing result;
    if (isOmeDescription(description)) {
        result = parseOmeSpacing(description);
        if (result.voxelSizeNm) return result;
    }
    auto fromResolution = [&](double fx, double fy) {
        const double x = xResolution > 0.0 ? fx / xResolution : fx;
        const double y = yResolution > 0.0 ? fy / yResolution : (xResolution > 0.0 ? fy / xResolution : fy);
        return std::make_pair(roundSignificant(x, 7), roundSignificant(y, 7));
    };
    if (isImageJDescription(description)) {
        const double f = lengthUnitToNm(imageJValue(description, "unit").value_or(""));
        if (f > 0.0) {
            const auto yunit = imageJValue(description, "yunit");
            const auto zunit = imageJValue(description, "zunit");
            const double fy = (yunit && lengthUnitToNm(*yunit) > 0.0) ? lengthUnitToNm(*yunit) : f;
            const double fz = (zunit && lengthUnitToNm(*zunit) > 0.0) ? lengthUnitToNm(*zunit) : f;
            const auto [x, y] = fromResolution(f, fy);
            const auto spacing = parseNumber(imageJValue(description, "spacing").value_or(""));
            // ImageJ's default pixel depth is 1 unit.
            const double z = (spacing && *spacing > 0.0) ? *spacing * fz : fz;
            result.voxelSizeNm = openvdb::Vec3d(x, y, z);
            result.source = "imagej";
            return result;
        }
    }
    if ((resolutionUnit == RESUNIT_INCH || resolutionUnit == RESUNIT_CENTIMETER) && xResolution > 0.0) {
        const double f = resolutionUnit == RESUNIT_INCH ? 2.54e7 : 1e7;
        const auto [x, y] = fromResolution(f, f);
        result.voxelSizeNm = openvdb::Vec3d(x, y, x); // z spacing is not stored: assume cubic voxels
        result.source = "resolution";
        return result;
    }
    return TiffSpacing{};
}

namespace {

/// Where a stack's first pixel is, from ImageJ's calibration origin (`xorigin=`, `yorigin=`,
/// `zorigin=`, in pixels: ImageJ puts pixel p at (p - origin) * pixel size). A whole number
/// of pixels becomes the index of the first voxel (so a mask cropped from a grid keeps its
/// indices through TIFF); a fraction of a pixel stays in the transform.
struct ImageJOrigin {
    openvdb::Coord start{0, 0, 0};     ///< index of the first voxel
    openvdb::Vec3d fraction{0, 0, 0};  ///< the rest, in voxels, for the transform
};

ImageJOrigin parseImageJOrigin(const std::string& path, const std::string& description)
{
    ImageJOrigin result;
    if (description.empty()) return result;
    const char* keys[3] = {"xorigin", "yorigin", "zorigin"};
    for (int a = 0; a < 3; ++a) {
        const auto text = imageJValue(description, keys[a]);
        if (!text) continue;
        const auto value = parseNumber(*text);
        constexpr double kLimit = double(1 << 30); // OpenVDB's coordinates are 32-bit
        if (!value || std::abs(*value) > kLimit)
            throw Error(path, std::string("bad ImageJ description: ") + keys[a] + "=" + *text +
                                  " is not a pixel position within +-2^30");
        const double first = -*value, whole = std::round(first);
        result.start[a] = int(whole);
        result.fraction[a] = std::abs(first - whole) < 1e-6 ? 0.0 : first - whole;
    }
    return result;
}

} // namespace

// =======================================================================================
// Reading

namespace {

struct PageInfo {
    std::uint32_t width = 0, height = 0;
    std::uint16_t bits = 0, samples = 1, format = SAMPLEFORMAT_UINT, planar = PLANARCONFIG_CONTIG;
    std::uint16_t compression = COMPRESSION_NONE;
    bool tiled = false;
    SampleType type = SampleType::UInt8;
};

std::string pageName(tdir_t page) { return "page " + std::to_string(page + 1); }

PageInfo readPageInfo(TIFF* tif, const std::string& path, tdir_t page)
{
    PageInfo info;
    TIFFGetField(tif, TIFFTAG_IMAGEWIDTH, &info.width);
    TIFFGetField(tif, TIFFTAG_IMAGELENGTH, &info.height);
    TIFFGetFieldDefaulted(tif, TIFFTAG_BITSPERSAMPLE, &info.bits);
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLESPERPIXEL, &info.samples);
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLEFORMAT, &info.format);
    TIFFGetFieldDefaulted(tif, TIFFTAG_PLANARCONFIG, &info.planar);
    TIFFGetFieldDefaulted(tif, TIFFTAG_COMPRESSION, &info.compression);
    info.tiled = TIFFIsTiled(tif) != 0;
    const std::string where = pageName(page);
    if (info.width == 0 || info.height == 0)
        throw Error(path, where + " has zero size (" + std::to_string(info.width) + " x " +
                              std::to_string(info.height) + ")");
    if (info.samples != 1)
        throw Error(path, where + " has " + std::to_string(info.samples) +
                              " samples per pixel (RGB or multi-channel): only single-channel grayscale stacks "
                              "are supported; save one channel as its own stack");
    if (info.format == SAMPLEFORMAT_COMPLEXINT || info.format == SAMPLEFORMAT_COMPLEXIEEEFP)
        throw Error(path, where + " has complex samples, which are not supported");
    if (info.bits == 64)
        throw Error(path, where + " has 64-bit samples, which are not supported; convert the stack to 32-bit");
    if (info.bits != 8 && info.bits != 16 && info.bits != 32)
        throw Error(path, where + " has " + std::to_string(info.bits) +
                              "-bit samples: only 8, 16 and 32-bit samples are supported");
    switch (info.format) {
    case SAMPLEFORMAT_INT:
        info.type = info.bits == 8 ? SampleType::Int8 : info.bits == 16 ? SampleType::Int16 : SampleType::Int32;
        break;
    case SAMPLEFORMAT_IEEEFP:
        if (info.bits == 8) throw Error(path, where + " has 8-bit floating-point samples, which are not supported");
        info.type = info.bits == 16 ? SampleType::Float16 : SampleType::Float32;
        break;
    case SAMPLEFORMAT_UINT:
    case SAMPLEFORMAT_VOID:
    default:
        info.type = info.bits == 8 ? SampleType::UInt8 : info.bits == 16 ? SampleType::UInt16 : SampleType::UInt32;
        break;
    }
    return info;
}

/// No libtiff codec expands data by more than this factor (LZW's 12-bit codes at most 4096
/// bytes each; deflate about 1032); a page that would is corrupt.
constexpr std::uint64_t kMaxExpansion = 4096;

/// Throws unless page \p page's samples can come from a file of \p fileBytes bytes: checked
/// before the page's buffer is allocated, so a 335-byte file cannot ask for 700 MB.
void checkPageFitsFile(const std::string& path, tdir_t page, const PageInfo& info, std::uint64_t fileBytes)
{
    // long double: width * height * 4 can pass 2^64.
    const long double pageBytes = (long double)info.width * info.height * sampleBytes(info.type);
    const long double limit = (long double)fileBytes * (info.compression == COMPRESSION_NONE ? 1 : kMaxExpansion);
    if (pageBytes > limit)
        throw Error(path, "truncated or corrupt TIFF: " + pageName(page) + " is " + std::to_string(info.width) +
                              " x " + std::to_string(info.height) + " samples of " +
                              std::to_string(sampleBytes(info.type)) + " bytes, more than the file's " + std::to_string(fileBytes) + " bytes can hold");
}

/// Reads one page's samples (host byte order) into \p bytes (width * height * sample bytes).
void readPageSamples(TIFF* tif, const std::string& path, tdir_t page, const PageInfo& info, std::uint64_t fileBytes,
                     unsigned char* bytes)
{
    const std::size_t sampleSize = sampleBytes(info.type);
    const std::size_t rowBytes = std::size_t(info.width) * sampleSize;
    const std::string where = pageName(page);
    tiffMessage.clear();
    if (!info.tiled) {
        std::uint32_t rowsPerStrip = 0;
        TIFFGetFieldDefaulted(tif, TIFFTAG_ROWSPERSTRIP, &rowsPerStrip);
        if (rowsPerStrip == 0 || rowsPerStrip > info.height) rowsPerStrip = info.height;
        const std::uint32_t strips = (info.height + rowsPerStrip - 1) / rowsPerStrip;
        if (TIFFNumberOfStrips(tif) < strips)
            throw Error(path, where + " is corrupt: it has " + std::to_string(TIFFNumberOfStrips(tif)) +
                                  " strips, expected " + std::to_string(strips));
        for (std::uint32_t s = 0; s < strips; ++s) {
            const std::uint32_t row0 = s * rowsPerStrip;
            const std::uint32_t rows = std::min(rowsPerStrip, info.height - row0);
            const tmsize_t expected = tmsize_t(rows) * tmsize_t(rowBytes);
            const tmsize_t got = TIFFReadEncodedStrip(tif, s, bytes + std::size_t(row0) * rowBytes, expected);
            if (got < 0)
                throw Error(path, "truncated or corrupt TIFF: cannot read " + where + ": " + takeTiffMessage());
            if (got < expected)
                throw Error(path, "truncated or corrupt TIFF: " + where + " strip " + std::to_string(s) + " has " +
                                      std::to_string(got) + " bytes, expected " + std::to_string(expected));
        }
    } else {
        std::uint32_t tileWidth = 0, tileHeight = 0;
        TIFFGetField(tif, TIFFTAG_TILEWIDTH, &tileWidth);
        TIFFGetField(tif, TIFFTAG_TILELENGTH, &tileHeight);
        if (tileWidth == 0 || tileHeight == 0) throw Error(path, where + " is corrupt: tiles of zero size");
        const tmsize_t tileSize = TIFFTileSize(tif);
        const tmsize_t expected = tmsize_t(tileWidth) * tmsize_t(tileHeight) * tmsize_t(sampleSize);
        if (tileSize < expected) throw Error(path, where + " is corrupt: tile size " + std::to_string(tileSize));
        if ((long double)tileSize > (long double)fileBytes * kMaxExpansion)
            throw Error(path, where + " is corrupt: tiles of " + std::to_string(tileWidth) + " x " +
                                  std::to_string(tileHeight) + " samples in a file of " + std::to_string(fileBytes) +
                                  " bytes");
        std::vector<unsigned char> tile(static_cast<std::size_t>(tileSize));
        for (std::uint32_t y = 0; y < info.height; y += tileHeight) {
            for (std::uint32_t x = 0; x < info.width; x += tileWidth) {
                const tmsize_t got = TIFFReadTile(tif, tile.data(), x, y, 0, 0);
                if (got < 0)
                    throw Error(path, "truncated or corrupt TIFF: cannot read " + where + ": " + takeTiffMessage());
                if (got < expected)
                    throw Error(path, "truncated or corrupt TIFF: a tile of " + where + " has " +
                                          std::to_string(got) + " bytes, expected " + std::to_string(expected));
                const std::uint32_t rows = std::min(tileHeight, info.height - y);
                const std::size_t copyBytes = std::size_t(std::min(tileWidth, info.width - x)) * sampleSize;
                for (std::uint32_t r = 0; r < rows; ++r)
                    std::memcpy(bytes + std::size_t(y + r) * rowBytes + std::size_t(x) * sampleSize,
                                tile.data() + std::size_t(r) * tileWidth * sampleSize, copyBytes);
            }
        }
    }
}

/// Decodes a page in parallel blocks of rows; throws at the first non-finite sample.
template <typename ValueT>
void decodePage(const std::string& path, const unsigned char* bytes, SampleType type, bool swap, std::size_t width,
                std::size_t height, int z, ValueT* out)
{
    const std::size_t sampleSize = sampleBytes(type);
    const std::size_t count = width * height;
    std::size_t firstBad = count;
    std::mutex badMutex;
    const std::size_t grain = std::max<std::size_t>(1, (1 << 16) / std::max<std::size_t>(width, 1));
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, height, grain), [&](const tbb::blocked_range<std::size_t>& r) {
        const std::size_t begin = r.begin() * width, n = (r.end() - r.begin()) * width;
        const std::size_t bad = decodeSamples<ValueT>(bytes + begin * sampleSize, type, swap, n, out + begin);
        if (bad < n) {
            std::lock_guard<std::mutex> lock(badMutex);
            firstBad = std::min(firstBad, begin + bad);
        }
    });
    if (firstBad < count)
        throw Error(path, "non-finite value (NaN or Inf) at voxel (" + std::to_string(firstBad % width) + ", " +
                              std::to_string(firstBad / width) + ", " + std::to_string(z) + ")");
}

template <typename GridT>
typename GridT::Ptr readPages(TIFF* tif, const std::string& path, const ReadOptions& options, const PageInfo& first,
                              tdir_t pages, std::FILE* contiguous, std::uint64_t contiguousOffset,
                              const openvdb::Coord& start)
{
    using ValueT = typename GridT::ValueType;
    StreamLayout layout;
    layout.columns = int(first.width);
    layout.rows = int(first.height);
    layout.sections = int(pages);
    layout.start = start;
    GridStreamBuilder<GridT> builder(layout, options.active, ValueT(0), options.mask);
    const std::size_t sampleSize = sampleBytes(first.type);
    const std::size_t count = std::size_t(first.width) * first.height;
    std::error_code ec;
    const std::uint64_t fileBytes = fs::file_size(path, ec);
    if (ec) throw Error(path, "cannot read: " + ec.message());
    if (!contiguous) checkPageFitsFile(path, 0, first, fileBytes);
    std::vector<unsigned char> bytes(count * sampleSize);
    std::unique_ptr<ValueT[]> values(new ValueT[count]);
    const bool swapContiguous = contiguous && TIFFIsByteSwapped(tif);
    for (tdir_t page = 0; page < pages; ++page) {
        if (contiguous) {
            // ImageJ stack with one IFD: the images follow each other after the first one.
            const std::uint64_t offset = contiguousOffset + std::uint64_t(page) * bytes.size();
            if (fseeko(contiguous, off_t(offset), SEEK_SET) != 0 ||
                std::fread(bytes.data(), 1, bytes.size(), contiguous) != bytes.size())
                throw Error(path, "truncated: cannot read image " + std::to_string(page + 1) + " of the ImageJ stack");
        } else {
            if (page > 0) {
                tiffMessage.clear();
                if (TIFFReadDirectory(tif) != 1)
                    throw Error(path, "truncated or corrupt TIFF: cannot read " + pageName(page) + ": " +
                                          takeTiffMessage());
                const PageInfo info = readPageInfo(tif, path, page);
                if (info.width != first.width || info.height != first.height)
                    throw Error(path, pageName(page) + " is " + std::to_string(info.width) + " x " +
                                          std::to_string(info.height) + " pixels but page 1 is " +
                                          std::to_string(first.width) + " x " + std::to_string(first.height) +
                                          ": all pages of a stack must have the same size");
                if (info.type != first.type)
                    throw Error(path, pageName(page) + " has " + sampleTypeName(info.type) + " samples but page 1 has " +
                                          sampleTypeName(first.type) + ": all pages must have the same sample type");
                checkPageFitsFile(path, page, info, fileBytes);
                readPageSamples(tif, path, page, info, fileBytes, bytes.data());
            } else {
                readPageSamples(tif, path, page, first, fileBytes, bytes.data());
            }
        }
        decodePage<ValueT>(path, bytes.data(), first.type, swapContiguous, first.width, first.height, int(page),
                           values.get());
        builder.addSection(values.get());
    }
    return builder.finish();
}

} // namespace

VolumePtr readTiff(const std::string& path, const ReadOptions& options)
{
    installTiffHandlers();
    initializeOpenVdb();
    std::error_code ec;
    if (fs::is_directory(path, ec)) throw Error(path, "cannot open: is a directory");
    {
        std::FILE* f = std::fopen(path.c_str(), "rb");
        if (!f) throw Error(path, "cannot open: " + systemErrorMessage(errno));
        unsigned char magic[4] = {0, 0, 0, 0};
        const std::size_t n = std::fread(magic, 1, 4, f);
        std::fclose(f);
        const bool little = magic[0] == 'I' && magic[1] == 'I' && (magic[2] == 42 || magic[2] == 43) && magic[3] == 0;
        const bool big = magic[0] == 'M' && magic[1] == 'M' && magic[2] == 0 && (magic[3] == 42 || magic[3] == 43);
        if (n < 4 || !(little || big)) throw Error(path, "not a TIFF file (no TIFF header)");
    }
    tiffMessage.clear();
    TiffPtr tif(TIFFOpen(path.c_str(), "r"));
    if (!tif) throw Error(path, "truncated or corrupt TIFF: " + takeTiffMessage());

    const PageInfo first = readPageInfo(tif.get(), path, 0);
    std::string description;
    {
        char* text = nullptr;
        if (TIFFGetField(tif.get(), TIFFTAG_IMAGEDESCRIPTION, &text) && text) description = text;
    }
    float xResolution = 0.0f, yResolution = 0.0f;
    std::uint16_t resolutionUnit = RESUNIT_NONE;
    if (!TIFFGetField(tif.get(), TIFFTAG_XRESOLUTION, &xResolution)) xResolution = 0.0f;
    if (!TIFFGetField(tif.get(), TIFFTAG_YRESOLUTION, &yResolution)) yResolution = 0.0f;
    // An absent ResolutionUnit means inch in the TIFF spec, but writers leave a default 72 dpi
    // without it so often that it is taken as "no unit" here.
    if (!TIFFGetField(tif.get(), TIFFTAG_RESOLUTIONUNIT, &resolutionUnit)) resolutionUnit = RESUNIT_NONE;

    const bool imagej = isImageJDescription(description);
    std::uint64_t imagejImages = 0;
    if (imagej) {
        for (const char* key : {"channels", "frames"}) {
            const auto v = parseNumber(imageJValue(description, key).value_or(""));
            if (v && *v > 1)
                throw Error(path, std::string("ImageJ hyperstack with ") + formatNumber(*v) + " " + key +
                                      ": only single-channel z stacks are supported (split channels or frames "
                                      "in Fiji first; if the frames are really z sections, fix it with "
                                      "Image > Properties)");
        }
        if (const auto v = parseNumber(imageJValue(description, "images").value_or("")); v && *v >= 1) {
            if (*v > double(std::numeric_limits<int>::max()))
                throw Error(path, "corrupt ImageJ description: images=" + formatNumber(*v) + " is beyond any stack");
            imagejImages = std::uint64_t(*v);
        }
    }

    tiffMessage.clear();
    const tdir_t pages = TIFFNumberOfDirectories(tif.get());
    if (!tiffMessage.empty()) throw Error(path, "truncated or corrupt TIFF: " + takeTiffMessage());
    if (pages == 0) throw Error(path, "TIFF has no pages");
    if (pages > tdir_t(std::numeric_limits<int>::max())) throw Error(path, "too many pages");
    if (imagejImages > 1 && pages > 1 && pages < imagejImages)
        throw Error(path, "truncated or corrupt TIFF: the ImageJ description says " + std::to_string(imagejImages) +
                              " images but the file has " + std::to_string(pages) + " pages");
    tiffMessage.clear();
    if (!TIFFSetDirectory(tif.get(), 0)) throw Error(path, "cannot read TIFF: " + takeTiffMessage());

    // ImageJ writes stacks over 4 GB as one IFD followed by all images back to back.
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> contiguous(nullptr, &std::fclose);
    std::uint64_t contiguousOffset = 0;
    tdir_t sections = pages;
    if (pages == 1 && imagejImages > 1) {
        if (first.tiled || first.compression != COMPRESSION_NONE)
            throw Error(path, "ImageJ stack of " + std::to_string(imagejImages) +
                                  " images has a single compressed or tiled page, which is not supported");
        const long double pageBytes = (long double)first.width * first.height * sampleBytes(first.type);
        const std::uint32_t strips = TIFFNumberOfStrips(tif.get());
        std::uint64_t* offsets = nullptr;
        std::uint64_t* counts = nullptr;
        if (!TIFFGetField(tif.get(), TIFFTAG_STRIPOFFSETS, &offsets) ||
            !TIFFGetField(tif.get(), TIFFTAG_STRIPBYTECOUNTS, &counts) || strips == 0)
            throw Error(path, "corrupt TIFF: page 1 has no strip offsets");
        std::uint64_t total = 0;
        for (std::uint32_t s = 0; s < strips; ++s) {
            if (offsets[s] != offsets[0] + total)
                throw Error(path, "ImageJ stack of " + std::to_string(imagejImages) +
                                      " images in one page with non-contiguous strips is not supported");
            total += counts[s];
        }
        contiguousOffset = offsets[0];
        const long double need = (long double)contiguousOffset + (long double)imagejImages * (long double)pageBytes;
        const std::uint64_t have = fs::file_size(path, ec);
        if (ec || (long double)have < need)
            throw Error(path, "truncated: ImageJ stack of " + std::to_string(imagejImages) + " images of " +
                                  std::to_string(first.width) + " x " + std::to_string(first.height) +
                                  " samples after offset " + std::to_string(contiguousOffset) + ", file has " +
                                  std::to_string(have) + " bytes");
        if (imagejImages > std::uint64_t(std::numeric_limits<int>::max())) throw Error(path, "too many images");
        contiguous.reset(std::fopen(path.c_str(), "rb"));
        if (!contiguous) throw Error(path, "cannot open: " + systemErrorMessage(errno));
        sections = tdir_t(imagejImages);
    }

    const ImageJOrigin origin = parseImageJOrigin(path, imagej ? description : std::string());
    VolumePtr grid;
    switch (options.valueType) {
    case VolumeValueType::Float:
        grid = readPages<openvdb::FloatGrid>(tif.get(), path, options, first, sections, contiguous.get(),
                                             contiguousOffset, origin.start);
        break;
    case VolumeValueType::Int32:
        grid = readPages<openvdb::Int32Grid>(tif.get(), path, options, first, sections, contiguous.get(),
                                             contiguousOffset, origin.start);
        break;
    case VolumeValueType::Bool:
        grid = readPages<openvdb::BoolGrid>(tif.get(), path, options, first, sections, contiguous.get(),
                                            contiguousOffset, origin.start);
        break;
    }

    openvdb::Vec3d voxel(1.0);
    std::string source;
    if (options.voxelSizeNm) {
        voxel = *options.voxelSizeNm;
        source = "option";
    } else {
        const TiffSpacing spacing = parseTiffSpacing(description, xResolution, yResolution, resolutionUnit);
        if (spacing.voxelSizeNm) {
            voxel = *spacing.voxelSizeNm;
            source = spacing.source;
        } else {
            source = "unknown";
            raiseWarning({path, "voxel size unknown (no ImageJ, OME or resolution tags); using 1 nm; "
                                "set it with --voxel-size"});
        }
    }
    const openvdb::Vec3d translation = origin.fraction * voxel;
    checkTransformNm(path, voxel, translation);
    grid->setTransform(makeTransformNm(voxel, translation));
    recordSource(*grid, path, options.modality, first.type);
    grid->insertMeta("voxel_size_source", openvdb::StringMetadata(source));
    if (imagej || isOmeDescription(description))
        grid->insertMeta("tiff_description", openvdb::StringMetadata(description.substr(0, 4096)));
    return grid;
}

// =======================================================================================
// Writing

namespace {

template <typename S, typename V>
inline S toSample(V v, bool boolAs255)
{
    if constexpr (std::is_same_v<V, bool>) {
        return v ? (boolAs255 ? S(255) : S(1)) : S(0);
    } else if constexpr (std::is_floating_point_v<S>) {
        return S(v);
    } else {
        const double r = std::round(double(v));
        const double lo = double(std::numeric_limits<S>::lowest()), hi = double(std::numeric_limits<S>::max());
        return S(std::min(hi, std::max(lo, r)));
    }
}

/// Fills one z section of \p box, x fastest, rows in parallel.
template <typename S, typename GridT>
void fillSection(const GridT& grid, const openvdb::CoordBBox& box, int z, bool boolAs255, S* out)
{
    const openvdb::Coord lo = box.min();
    const std::size_t nx = std::size_t(box.dim().x());
    tbb::parallel_for(tbb::blocked_range<int>(0, box.dim().y(), std::max<int>(1, int(8192 / std::max<std::size_t>(nx, 1)))),
                      [&](const tbb::blocked_range<int>& r) {
                          auto access = grid.getConstAccessor();
                          const auto background = grid.background();
                          for (int y = r.begin(); y != r.end(); ++y) {
                              S* row = out + std::size_t(y) * nx;
                              for (std::size_t x = 0; x < nx; ++x)
                                  row[x] = toSample<S>(valueOrBackground(access, openvdb::Coord(lo.x() + int(x), lo.y() + y, z), background),
                                                       boolAs255);
                          }
                      });
}

std::string oneLine(std::string s)
{
    for (char& c : s)
        if (c == '\n' || c == '\r') c = ' ';
    return s;
}

struct TiffTarget {
    std::string path;
    TIFF* tif;
    int nx, ny, nz;
    SampleType type;
    openvdb::Vec3d voxel;
    std::string description;
    std::string software;
};

template <typename S, typename GridT>
void writePages(const GridT& grid, const openvdb::CoordBBox& box, const TiffTarget& t, bool boolAs255)
{
    const std::size_t count = std::size_t(t.nx) * std::size_t(t.ny);
    std::vector<S> page(count);
    std::uint16_t format = SAMPLEFORMAT_UINT;
    if (isFloatSample(t.type)) format = SAMPLEFORMAT_IEEEFP;
    else if (std::is_signed_v<S>) format = SAMPLEFORMAT_INT;
    for (int k = 0; k < t.nz; ++k) {
        fillSection<S>(grid, box, box.min().z() + k, boolAs255, page.data());
        tiffMessage.clear();
        TIFF* tif = t.tif;
        TIFFSetField(tif, TIFFTAG_SUBFILETYPE, 0);
        TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, std::uint32_t(t.nx));
        TIFFSetField(tif, TIFFTAG_IMAGELENGTH, std::uint32_t(t.ny));
        TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, int(8 * sizeof(S)));
        TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, 1);
        TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT, int(format));
        TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
        TIFFSetField(tif, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
        TIFFSetField(tif, TIFFTAG_COMPRESSION, COMPRESSION_NONE);
        TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, std::uint32_t(t.ny));
        TIFFSetField(tif, TIFFTAG_XRESOLUTION, 1.0 / t.voxel.x());
        TIFFSetField(tif, TIFFTAG_YRESOLUTION, 1.0 / t.voxel.y());
        TIFFSetField(tif, TIFFTAG_RESOLUTIONUNIT, RESUNIT_NONE);
        if (k == 0) {
            TIFFSetField(tif, TIFFTAG_IMAGEDESCRIPTION, t.description.c_str());
            TIFFSetField(tif, TIFFTAG_SOFTWARE, t.software.c_str());
        }
        if (TIFFWriteEncodedStrip(tif, 0, page.data(), tmsize_t(count * sizeof(S))) < 0)
            throw Error(t.path, "cannot write page " + std::to_string(k + 1) + ": " + takeTiffMessage());
        if (TIFFWriteDirectory(tif) != 1)
            throw Error(t.path, "cannot write page " + std::to_string(k + 1) + ": " + takeTiffMessage());
    }
}

template <typename GridT>
void writeTiffTyped(const GridT& grid, const std::string& path, const WriteOptions& options)
{
    using ValueT = typename GridT::ValueType;
    const openvdb::CoordBBox box = volumeIndexBox(grid);
    if (box.empty()) throw Error(path, "empty volume (no voxels and no recorded extent): nothing to write");
    const openvdb::Coord dim = box.dim();

    const ValueRange range = scanValues(grid, box);
    SampleType type;
    if (options.sampleType) {
        type = *options.sampleType;
        if (type == SampleType::Float16 || type == SampleType::Float64)
            throw Error(path, "TIFF output supports int8, uint8, int16, uint16, int32, uint32 and float32 samples, not " +
                                  sampleTypeName(type));
    } else if constexpr (std::is_same_v<ValueT, float>) {
        type = SampleType::Float32;
    } else if constexpr (std::is_same_v<ValueT, bool>) {
        type = SampleType::UInt8;
    } else {
        type = (range.min >= 0.0 && range.max <= 65535.0) || range.min > range.max ? SampleType::UInt16
                                                                                      : SampleType::Int32;
    }
    const bool boolAs255 = std::is_same_v<ValueT, bool> && type == SampleType::UInt8;
    ValueRange written = range;
    if constexpr (std::is_same_v<ValueT, bool>) {
        written.min = range.min > 0 ? (boolAs255 ? 255 : 1) : 0;
        written.max = range.max > 0 ? (boolAs255 ? 255 : 1) : 0;
    }
    checkFits(path, type, written);

    const openvdb::Vec3d voxel = voxelSizeNm(grid);
    // The grid's offset as ImageJ's calibration origin (pixels; pixel p is at (p - origin) *
    // voxel): the first voxel's position, so a cropped mask keeps its place (readTiff and
    // tifffile's imagej_metadata read it back).
    const openvdb::Vec3d firstVoxel = grid.transform().indexToWorld(box.min());
    std::string origin;
    if (firstVoxel != openvdb::Vec3d(0.0))
        origin = "xorigin=" + formatNumber(-firstVoxel.x() / voxel.x()) + "\nyorigin=" +
                 formatNumber(-firstVoxel.y() / voxel.y()) + "\nzorigin=" + formatNumber(-firstVoxel.z() / voxel.z()) + "\n";
    std::string description = "ImageJ=1.11a\nimages=" + std::to_string(dim.z()) + "\nslices=" +
        std::to_string(dim.z()) + "\nunit=nm\nspacing=" + formatNumber(voxel.z()) + "\n" + origin + "loop=false\nmin=" +
        formatNumber(written.min > written.max ? 0.0 : written.min) + "\nmax=" +
        formatNumber(written.min > written.max ? 0.0 : written.max) + "\nmyomesh=" +
        oneLine(options.provenance.summary()) + "\n";
    const std::string version = options.provenance.version.empty() ? std::string(kVersion) : options.provenance.version;

    const double dataBytes = double(dim.x()) * double(dim.y()) * double(dim.z()) * double(sampleBytes(type));
    const bool bigTiff = dataBytes > 3.9e9;

    installTiffHandlers();
    AtomicOutput output(path);
    tiffMessage.clear();
    TiffPtr tif(TIFFOpen(output.temporaryPath().c_str(), bigTiff ? "w8" : "w"));
    if (!tif) throw Error(path, "cannot write: " + takeTiffMessage());
    TiffTarget target{path, tif.get(), dim.x(), dim.y(), dim.z(), type, voxel, description, "myomesh " + version};
    switch (type) {
    case SampleType::Int8: writePages<std::int8_t>(grid, box, target, boolAs255); break;
    case SampleType::UInt8: writePages<std::uint8_t>(grid, box, target, boolAs255); break;
    case SampleType::Int16: writePages<std::int16_t>(grid, box, target, boolAs255); break;
    case SampleType::UInt16: writePages<std::uint16_t>(grid, box, target, boolAs255); break;
    case SampleType::Int32: writePages<std::int32_t>(grid, box, target, boolAs255); break;
    case SampleType::UInt32: writePages<std::uint32_t>(grid, box, target, boolAs255); break;
    case SampleType::Float32: writePages<float>(grid, box, target, boolAs255); break;
    default: throw Error(path, "unsupported TIFF sample type " + sampleTypeName(type));
    }
    tiffMessage.clear();
    // TIFFClose flushes but cannot report a failure: flush first, checked.
    if (TIFFFlush(tif.get()) != 1) throw Error(path, "cannot write: " + takeTiffMessage());
    tif.reset();
    if (!tiffMessage.empty()) throw Error(path, "cannot write: " + takeTiffMessage());
    output.commit();
}

} // namespace

void writeTiff(const openvdb::GridBase& grid, const std::string& path, const WriteOptions& options)
{
    visitVolume(grid, [&](const auto& typed) { writeTiffTyped(typed, path, options); });
}

} // namespace myomesh
