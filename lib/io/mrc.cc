#include "io/mrc.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/volume_statistics.h"
#include "core/warnings.h"
#include "io/grid_stream_builder.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>

namespace myomesh {

namespace {

constexpr std::size_t kHeaderBytes = 1024;
constexpr std::int32_t kImodStamp = 1146047817; // "IMOD"

struct FileCloser {
    void operator()(std::FILE* f) const { if (f) std::fclose(f); }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

FilePtr openForReading(const std::string& path)
{
    FilePtr f(std::fopen(path.c_str(), "rb"));
    if (!f) throw Error(path, "cannot open: " + systemErrorMessage(errno));
    return f;
}

std::uint64_t fileSize(std::FILE* f)
{
    const long here = std::ftell(f);
    std::fseek(f, 0, SEEK_END);
    const std::uint64_t size = std::uint64_t(ftello(f));
    std::fseek(f, here, SEEK_SET);
    return size;
}

template <typename T>
T loadField(const unsigned char* header, std::size_t offset, bool swap)
{
    unsigned char b[sizeof(T)];
    std::memcpy(b, header + offset, sizeof(T));
    if (swap) std::reverse(b, b + sizeof(T));
    T v;
    std::memcpy(&v, b, sizeof(T));
    return v;
}

template <typename T>
void storeField(unsigned char* header, std::size_t offset, T v)
{
    std::memcpy(header + offset, &v, sizeof(T)); // writer is little-endian only on little-endian hosts
}

bool plausibleMode(std::int32_t mode)
{
    return (mode >= 0 && mode <= 16) || mode == 101;
}

} // namespace

SampleType MrcHeader::sampleType() const
{
    switch (mode) {
    case 0: return imodStamp && !imodSignedBytes ? SampleType::UInt8 : SampleType::Int8;
    case 1: return SampleType::Int16;
    case 2: return SampleType::Float32;
    case 6: return SampleType::UInt16;
    case 12: return SampleType::Float16;
    default: break;
    }
    throw std::invalid_argument("unsupported MRC mode " + std::to_string(mode));
}

/// Index coordinates OpenVDB can hold with room for leaf arithmetic: the first and last
/// index along each axis within +-2^30.
void checkIndexRange(const std::string& path, const MrcHeader& m)
{
    constexpr std::int64_t kLimit = std::int64_t(1) << 30;
    const int starts[3] = {m.nxstart, m.nystart, m.nzstart}, counts[3] = {m.nx, m.ny, m.nz};
    const char* names[3] = {"nxstart", "nystart", "nzstart"};
    for (int a = 0; a < 3; ++a) {
        const std::int64_t first = starts[a], last = first + std::int64_t(counts[a]) - 1;
        if (first < -kLimit || last > kLimit)
            throw Error(path, std::string("bad MRC header: ") + names[a] + " = " + std::to_string(first) + " with " +
                                  std::to_string(counts[a]) + " samples puts indices outside +-2^30");
    }
}

MrcHeader readMrcHeader(const std::string& path)
{
    FilePtr f = openForReading(path);
    unsigned char h[kHeaderBytes];
    const std::size_t got = std::fread(h, 1, kHeaderBytes, f.get());
    if (got < kHeaderBytes)
        throw Error(path, "truncated: an MRC header is 1024 bytes, the file has " + std::to_string(got));

    MrcHeader m;
    // Byte order: the machine stamp (0x44 0x44 or 0x44 0x41 little, 0x11 0x11 big); old
    // files without a stamp: whichever order gives a plausible mode and dims.
    const bool hostLittle = hostIsLittleEndian();
    bool fileLittle;
    if (h[212] == 0x44 && (h[213] == 0x44 || h[213] == 0x41)) fileLittle = true;
    else if (h[212] == 0x11 && h[213] == 0x11) fileLittle = false;
    else {
        const std::int32_t modeIfLittle = loadField<std::int32_t>(h, 12, !hostLittle);
        fileLittle = plausibleMode(modeIfLittle);
    }
    const bool swap = (fileLittle != hostLittle);
    m.littleEndian = fileLittle;
    auto i32 = [&](std::size_t off) { return loadField<std::int32_t>(h, off, swap); };
    auto f32 = [&](std::size_t off) { return loadField<float>(h, off, swap); };

    m.nx = i32(0); m.ny = i32(4); m.nz = i32(8);
    m.mode = i32(12);
    m.nxstart = i32(16); m.nystart = i32(20); m.nzstart = i32(24);
    m.mx = i32(28); m.my = i32(32); m.mz = i32(36);
    for (int a = 0; a < 3; ++a) m.cella[a] = f32(40 + 4 * a);
    m.mapc = i32(64); m.mapr = i32(68); m.maps = i32(72);
    m.dmin = f32(76); m.dmax = f32(80); m.dmean = f32(84);
    m.ispg = i32(88);
    m.nsymbt = i32(92);
    const std::int32_t imodStamp = i32(152), imodFlags = i32(156);
    m.imodStamp = (imodStamp == kImodStamp);
    m.imodSignedBytes = m.imodStamp && (imodFlags & 1);
    for (int a = 0; a < 3; ++a) m.origin[a] = f32(196 + 4 * a);
    m.rms = f32(216);
    const std::int32_t nlabl = std::clamp(i32(220), 0, 10);
    for (int l = 0; l < nlabl; ++l) {
        std::string label(reinterpret_cast<const char*>(h + 224 + 80 * l), 80);
        label.erase(std::find(label.begin(), label.end(), '\0'), label.end());
        while (!label.empty() && label.back() == ' ') label.pop_back();
        m.labels.push_back(label);
    }

    if (m.nx <= 0 || m.ny <= 0 || m.nz <= 0)
        throw Error(path, "bad MRC header: dims " + std::to_string(m.nx) + " x " + std::to_string(m.ny) + " x " +
                              std::to_string(m.nz) + " (must be positive)");
    try {
        (void)m.sampleType();
    } catch (const std::invalid_argument&) {
        throw Error(path, "unsupported MRC mode " + std::to_string(m.mode) +
                              " (supported: 0 int8/uint8, 1 int16, 2 float32, 6 uint16, 12 float16)");
    }
    if (m.mapc == 0 && m.mapr == 0 && m.maps == 0) { m.mapc = 1; m.mapr = 2; m.maps = 3; }
    {
        int order[3] = {m.mapc, m.mapr, m.maps};
        std::sort(order, order + 3);
        if (order[0] != 1 || order[1] != 2 || order[2] != 3)
            throw Error(path, "bad MRC header: axis order mapc, mapr, maps = " + std::to_string(m.mapc) + ", " +
                                  std::to_string(m.mapr) + ", " + std::to_string(m.maps) + " is not a permutation of 1, 2, 3");
    }
    if (m.nsymbt < 0) throw Error(path, "bad MRC header: negative extended header size " + std::to_string(m.nsymbt));
    checkIndexRange(path, m);
    for (int a = 0; a < 3; ++a)
        if (!std::isfinite(m.origin[a]))
            throw Error(path, std::string("bad MRC header: origin ") + "xyz"[a] + " is not a finite number");

    // Checked products: three positive int32 counts and a sample size overflow 64 bits.
    std::uint64_t dataBytes = 0, need = 0;
    if (__builtin_mul_overflow(std::uint64_t(m.nx), std::uint64_t(m.ny), &dataBytes) ||
        __builtin_mul_overflow(dataBytes, std::uint64_t(m.nz), &dataBytes) ||
        __builtin_mul_overflow(dataBytes, std::uint64_t(sampleBytes(m.sampleType())), &dataBytes) ||
        __builtin_add_overflow(dataBytes, kHeaderBytes + std::uint64_t(m.nsymbt), &need))
        throw Error(path, "bad MRC header: dims " + std::to_string(m.nx) + " x " + std::to_string(m.ny) + " x " +
                              std::to_string(m.nz) + " overflow any file size");
    const std::uint64_t have = fileSize(f.get());
    if (have < need)
        throw Error(path, "truncated: header says " + std::to_string(m.nx) + " x " + std::to_string(m.ny) + " x " +
                              std::to_string(m.nz) + " samples of " + sampleTypeName(m.sampleType()) + " (" +
                              std::to_string(need) + " bytes with header), the file has " + std::to_string(have) + " bytes");
    return m;
}

namespace {

template <typename GridT>
VolumePtr readMrcAs(const std::string& path, const MrcHeader& m, const ReadOptions& options)
{
    using ValueT = typename GridT::ValueType;
    FilePtr f = openForReading(path);
    StreamLayout layout;
    layout.columns = m.nx;
    layout.rows = m.ny;
    layout.sections = m.nz;
    layout.columnAxis = m.mapc - 1;
    layout.rowAxis = m.mapr - 1;
    layout.sectionAxis = m.maps - 1;
    layout.start = openvdb::Coord(m.nxstart, m.nystart, m.nzstart);
    GridStreamBuilder<GridT> builder(layout, options.active, ValueT(0), options.mask);

    const SampleType type = m.sampleType();
    const bool swap = (m.littleEndian != hostIsLittleEndian());
    const std::size_t rowSamples = std::size_t(m.nx), rowBytes = rowSamples * sampleBytes(type);
    const std::uint64_t dataStart = kHeaderBytes + std::uint64_t(m.nsymbt);
    // Slabs of sections one leaf deep, read in bands of rows one or more leaves high: the
    // memory held is bounded (kBandBytes, or one 8 x 8-row band of a huge section), whatever
    // the sections' shape. A map whose slab fits is read in file order, band = slab.
    constexpr std::size_t kBandBytes = std::size_t(64) << 20;
    std::vector<unsigned char> bytes;
    std::unique_ptr<ValueT[]> values; // not std::vector: vector<bool> has no data()
    std::size_t valuesCapacity = 0;
    std::vector<std::size_t> firstBad;
    Progress progress("reading " + path, std::size_t(m.nz));
    for (int s0 = 0; s0 < m.nz;) {
        const int s1 = builder.leafBoundaryAfter(2, s0), slabSections = s1 - s0;
        for (int r0 = 0; r0 < m.ny;) {
            int r1 = builder.leafBoundaryAfter(1, r0);
            while (r1 < m.ny) {
                const int next = builder.leafBoundaryAfter(1, r1);
                if (std::size_t(next - r0) * std::size_t(slabSections) * rowBytes > kBandBytes) break;
                r1 = next;
            }
            const std::size_t bandRows = std::size_t(r1 - r0), bandSamples = bandRows * rowSamples;
            bytes.resize(bandSamples * sampleBytes(type) * std::size_t(slabSections));
            if (valuesCapacity < bandSamples * std::size_t(slabSections)) {
                valuesCapacity = bandSamples * std::size_t(slabSections);
                values.reset(new ValueT[valuesCapacity]);
            }
            for (int s = s0; s < s1; ++s) {
                const std::uint64_t offset = dataStart + (std::uint64_t(s) * std::uint64_t(m.ny) + std::uint64_t(r0)) * rowBytes;
                unsigned char* band = bytes.data() + std::size_t(s - s0) * bandRows * rowBytes;
                if (fseeko(f.get(), off_t(offset), SEEK_SET) != 0 ||
                    std::fread(band, 1, bandRows * rowBytes, f.get()) != bandRows * rowBytes)
                    throw Error(path, "truncated: section " + std::to_string(s) + " could not be read");
            }
            // Decode in parallel by rows; the first non-finite sample is named in the message.
            const std::size_t rows = bandRows * std::size_t(slabSections);
            firstBad.assign(rows, rowSamples);
            tbb::parallel_for(tbb::blocked_range<std::size_t>(0, rows, 16), [&](const tbb::blocked_range<std::size_t>& r) {
                for (std::size_t row = r.begin(); row != r.end(); ++row)
                    firstBad[row] = decodeSamples(bytes.data() + row * rowBytes, type, swap, rowSamples,
                                                  values.get() + row * rowSamples);
            });
            for (std::size_t row = 0; row < rows; ++row) {
                if (firstBad[row] == rowSamples) continue;
                throw Error(path, "non-finite value (NaN or Inf) at column " + std::to_string(firstBad[row]) +
                                      ", row " + std::to_string(std::size_t(r0) + row % bandRows) + ", section " +
                                      std::to_string(std::size_t(s0) + row / bandRows) +
                                      " (myomesh rejects NaN and Inf; replace them before reading)");
            }
            builder.addBand(s0, slabSections, r0, r1 - r0, values.get());
            r0 = r1;
        }
        progress.advance(std::size_t(slabSections));
        s0 = s1;
    }
    typename GridT::Ptr grid = builder.finish();

    openvdb::Vec3d voxel(1.0);
    const int m3[3] = {m.mx, m.my, m.mz};
    bool known = true;
    for (int a = 0; a < 3; ++a) {
        if (m3[a] > 0 && m.cella[a] > 0.0f) voxel[a] = double(m.cella[a]) / double(m3[a]) / 10.0; // Å -> nm
        else known = false;
    }
    if (options.voxelSizeNm) voxel = *options.voxelSizeNm;
    else if (!known) raiseWarning({path, "the header gives no voxel size (cella/mx); using 1 nm, set it with --voxel-size"});
    const openvdb::Vec3d origin(m.origin[0] / 10.0, m.origin[1] / 10.0, m.origin[2] / 10.0);
    checkTransformNm(path, voxel, origin);
    grid->setTransform(makeTransformNm(voxel, origin));
    recordSource(*grid, path, options.modality, type);
    if (!m.labels.empty()) {
        std::string all;
        for (const auto& l : m.labels) all += l + "\n";
        grid->insertMeta("mrc_labels", openvdb::StringMetadata(all));
    }
    grid->insertMeta("voxel_size_source", openvdb::StringMetadata(options.voxelSizeNm ? "option" : (known ? "mrc" : "default")));
    return grid;
}

} // namespace

VolumePtr readMrc(const std::string& path, const ReadOptions& options)
{
    const MrcHeader m = readMrcHeader(path);
    switch (options.valueType) {
    case VolumeValueType::Float: return readMrcAs<openvdb::FloatGrid>(path, m, options);
    case VolumeValueType::Int32: return readMrcAs<openvdb::Int32Grid>(path, m, options);
    case VolumeValueType::Bool: return readMrcAs<openvdb::BoolGrid>(path, m, options);
    }
    return nullptr;
}

namespace {

int mrcModeFor(SampleType t, const std::string& path)
{
    switch (t) {
    case SampleType::Int8: case SampleType::UInt8: return 0;
    case SampleType::Int16: return 1;
    case SampleType::Float32: return 2;
    case SampleType::UInt16: return 6;
    case SampleType::Float16: return 12;
    default: break;
    }
    throw Error(path, "MRC cannot store " + sampleTypeName(t) + " samples (use int8, uint8, int16, uint16, float16 or float32)");
}

/// Range of values a sample type holds exactly (integers) or at all (floats).
void sampleRange(SampleType t, double& lo, double& hi)
{
    switch (t) {
    case SampleType::Int8: lo = -128; hi = 127; return;
    case SampleType::UInt8: lo = 0; hi = 255; return;
    case SampleType::Int16: lo = -32768; hi = 32767; return;
    case SampleType::UInt16: lo = 0; hi = 65535; return;
    case SampleType::Int32: lo = -2147483648.0; hi = 2147483647.0; return;
    case SampleType::UInt32: lo = 0; hi = 4294967295.0; return;
    case SampleType::Float16: lo = -65504; hi = 65504; return;
    default: lo = -3.4e38; hi = 3.4e38; return;
    }
}

template <typename S>
void encodeAs(const float* values, std::size_t n, unsigned char* out)
{
    for (std::size_t i = 0; i < n; ++i) {
        S s;
        if constexpr (std::is_integral_v<S>) s = S(std::lround(values[i]));
        else s = S(values[i]);
        std::memcpy(out + i * sizeof(S), &s, sizeof(S));
    }
}

void encodeSamples(const float* values, std::size_t n, SampleType t, unsigned char* out)
{
    switch (t) {
    case SampleType::Int8: encodeAs<std::int8_t>(values, n, out); break;
    case SampleType::UInt8: encodeAs<std::uint8_t>(values, n, out); break;
    case SampleType::Int16: encodeAs<std::int16_t>(values, n, out); break;
    case SampleType::UInt16: encodeAs<std::uint16_t>(values, n, out); break;
    case SampleType::Float32: encodeAs<float>(values, n, out); break;
    case SampleType::Float16:
        for (std::size_t i = 0; i < n; ++i) {
            const std::uint16_t h = floatToHalf(values[i]);
            std::memcpy(out + 2 * i, &h, 2);
        }
        break;
    default: break;
    }
}

template <typename GridT>
void writeMrcTyped(const GridT& grid, const std::string& path, const WriteOptions& options)
{
    using ValueT = typename GridT::ValueType;
    if (!hostIsLittleEndian()) throw Error(path, "the MRC writer needs a little-endian machine");
    const openvdb::CoordBBox box = volumeIndexBox(grid);
    if (box.empty()) throw Error(path, "cannot write an empty volume (no active voxels and no recorded extent)");
    const VolumeStatistics stats = computeVolumeStatistics(grid);

    SampleType type;
    if (options.sampleType) type = *options.sampleType;
    else if constexpr (std::is_same_v<ValueT, bool>) type = SampleType::UInt8;
    else if constexpr (std::is_same_v<ValueT, std::int32_t>)
        type = (stats.min >= -32768 && stats.max <= 32767) ? SampleType::Int16 : SampleType::Float32;
    else type = SampleType::Float32;
    const int mode = mrcModeFor(type, path);
    double lo, hi;
    sampleRange(type, lo, hi);
    const double bg = double(grid.background());
    if (stats.activeVoxels && (stats.min < lo || stats.max > hi || bg < lo || bg > hi))
        throw Error(path, "values in [" + std::to_string(stats.min) + ", " + std::to_string(stats.max) +
                              "] do not fit MRC " + sampleTypeName(type) + " samples");

    const openvdb::Coord dim = box.dim();
    const int nx = dim.x(), ny = dim.y(), nz = dim.z();
    const openvdb::Vec3d voxel = voxelSizeNm(grid), origin = originNm(grid);

    AtomicOutput output(path);
    FilePtr f(std::fopen(output.temporaryPath().c_str(), "wb"));
    if (!f) throw Error(path, "cannot write: " + systemErrorMessage(errno));

    unsigned char h[kHeaderBytes];
    std::memset(h, 0, sizeof h);
    storeField<std::int32_t>(h, 0, nx); storeField<std::int32_t>(h, 4, ny); storeField<std::int32_t>(h, 8, nz);
    storeField<std::int32_t>(h, 12, mode);
    storeField<std::int32_t>(h, 16, box.min().x()); storeField<std::int32_t>(h, 20, box.min().y());
    storeField<std::int32_t>(h, 24, box.min().z());
    storeField<std::int32_t>(h, 28, nx); storeField<std::int32_t>(h, 32, ny); storeField<std::int32_t>(h, 36, nz);
    for (int a = 0; a < 3; ++a) storeField<float>(h, 40 + 4 * a, float(voxel[a] * 10.0 * double(dim[a])));
    for (int a = 0; a < 3; ++a) storeField<float>(h, 52 + 4 * a, 90.0f);
    storeField<std::int32_t>(h, 64, 1); storeField<std::int32_t>(h, 68, 2); storeField<std::int32_t>(h, 72, 3);
    // dmin, dmax, dmean and rms (76, 80, 84, 216) are filled in after the data: they are the
    // statistics of the values written, which for a level set's inactive voxels are -bg
    // inside and +bg outside, not the background alone.
    storeField<std::int32_t>(h, 88, 1); // space group 1: a volume stack
    storeField<std::int32_t>(h, 92, 0);
    std::memcpy(h + 104, "MRCO", 4);
    storeField<std::int32_t>(h, 108, 20140);
    storeField<std::int32_t>(h, 152, kImodStamp);
    storeField<std::int32_t>(h, 156, type == SampleType::Int8 ? 1 : 0); // bit 0: bytes are signed
    for (int a = 0; a < 3; ++a) storeField<float>(h, 196 + 4 * a, float(origin[a] * 10.0));
    std::memcpy(h + 208, "MAP ", 4);
    h[212] = 0x44; h[213] = 0x44; h[214] = 0; h[215] = 0;
    // Labels: provenance, 80 characters each, up to 10.
    std::vector<std::string> labels;
    const std::string summary = options.provenance.summary();
    for (std::size_t p = 0; p < summary.size() && labels.size() < 10; p += 80) labels.push_back(summary.substr(p, 80));
    storeField<std::int32_t>(h, 220, std::int32_t(labels.size()));
    for (std::size_t l = 0; l < labels.size(); ++l) {
        std::memset(h + 224 + 80 * l, ' ', 80);
        std::memcpy(h + 224 + 80 * l, labels[l].data(), labels[l].size());
    }
    if (std::fwrite(h, 1, kHeaderBytes, f.get()) != kHeaderBytes) throw Error(path, "cannot write: " + systemErrorMessage(errno));

    const std::size_t sectionSamples = std::size_t(nx) * std::size_t(ny);
    std::vector<float> values(sectionSamples);
    std::vector<unsigned char> bytes(sectionSamples * sampleBytes(type));
    double dmin = std::numeric_limits<double>::infinity(), dmax = -dmin, sum = 0.0, sumSquares = 0.0;
    Progress progress("writing " + path, std::size_t(nz));
    for (int k = 0; k < nz; ++k) {
        tbb::parallel_for(tbb::blocked_range<int>(0, ny, 8), [&](const tbb::blocked_range<int>& r) {
            auto acc = grid.getConstAccessor();
            for (int j = r.begin(); j != r.end(); ++j) {
                float* line = values.data() + std::size_t(j) * std::size_t(nx);
                for (int i = 0; i < nx; ++i)
                    line[i] = float(acc.getValue(openvdb::Coord(box.min().x() + i, box.min().y() + j, box.min().z() + k)));
                encodeSamples(line, std::size_t(nx), type, bytes.data() + std::size_t(j) * std::size_t(nx) * sampleBytes(type));
            }
        });
        if (std::fwrite(bytes.data(), 1, bytes.size(), f.get()) != bytes.size())
            throw Error(path, "cannot write: " + systemErrorMessage(errno));
        // In order, in one thread: the same sums for any thread count.
        const bool integral = type != SampleType::Float32 && type != SampleType::Float16;
        for (const float written : values) {
            const double v = integral ? std::round(double(written)) : double(written);
            dmin = std::min(dmin, v);
            dmax = std::max(dmax, v);
            sum += v;
            sumSquares += v * v;
        }
        progress.advance();
    }
    const double total = double(nx) * double(ny) * double(nz), mean = sum / total;
    storeField<float>(h, 76, float(dmin)); storeField<float>(h, 80, float(dmax)); storeField<float>(h, 84, float(mean));
    storeField<float>(h, 216, float(std::sqrt(std::max(0.0, sumSquares / total - mean * mean))));
    if (std::fseek(f.get(), 0, SEEK_SET) != 0 || std::fwrite(h, 1, kHeaderBytes, f.get()) != kHeaderBytes)
        throw Error(path, "cannot write: " + systemErrorMessage(errno));
    if (std::fclose(f.release()) != 0) throw Error(path, "cannot write: " + systemErrorMessage(errno));
    output.commit();
}

} // namespace

void writeMrc(const openvdb::GridBase& grid, const std::string& path, const WriteOptions& options)
{
    visitVolume(grid, [&](const auto& g) { writeMrcTyped(g, path, options); });
}

} // namespace myomesh
