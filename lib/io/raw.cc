#include "io/raw.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/volume.h"
#include "core/warnings.h"
#include "io/grid_stream_builder.h"
#include "io/write_support.h"

#include <nlohmann/json.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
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
using nlohmann::json;

struct FileCloser {
    void operator()(std::FILE* f) const
    {
        if (f) std::fclose(f);
    }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

std::string sidecarPath(const std::string& path) { return path + ".json"; }

struct Sidecar {
    RawLayout layout;
    std::optional<openvdb::Vec3d> voxelSizeNm;
    std::optional<openvdb::Vec3d> originNm;
};

openvdb::Vec3d readVec3(const std::string& sidecar, const json& j, const char* key)
{
    if (!j.is_array() || j.size() != 3)
        throw Error(sidecar, std::string("'") + key + "' must be an array of 3 numbers");
    openvdb::Vec3d v;
    for (int i = 0; i < 3; ++i) {
        if (!j[i].is_number()) throw Error(sidecar, std::string("'") + key + "' must be an array of 3 numbers");
        v[i] = j[i].get<double>();
    }
    return v;
}

Sidecar readSidecar(const std::string& sidecar)
{
    std::ifstream in(sidecar);
    if (!in) throw Error(sidecar, "cannot open: " + systemErrorMessage(errno));
    json j;
    try {
        j = json::parse(in); // the whole file: text after the JSON value is an error
    } catch (const json::exception& e) {
        throw Error(sidecar, std::string("not valid JSON: ") + e.what());
    }
    if (!j.is_object()) throw Error(sidecar, "expected a JSON object");
    Sidecar s;
    try {
        if (!j.contains("dims")) throw Error(sidecar, "missing 'dims' ([nx, ny, nz])");
        const json& dims = j["dims"];
        if (!dims.is_array() || dims.size() != 3 || !dims[0].is_number_integer() || !dims[1].is_number_integer() ||
            !dims[2].is_number_integer())
            throw Error(sidecar, "'dims' must be an array of 3 integers [nx, ny, nz]");
        for (int i = 0; i < 3; ++i) {
            const long long d = dims[i].get<long long>();
            if (d <= 0 || d > std::numeric_limits<int>::max())
                throw Error(sidecar, "raw dims must be positive, got " + dims.dump());
        }
        s.layout.nx = dims[0].get<int>();
        s.layout.ny = dims[1].get<int>();
        s.layout.nz = dims[2].get<int>();
        if (!j.contains("dtype") || !j["dtype"].is_string()) throw Error(sidecar, "missing 'dtype' (e.g. \"float32\")");
        try {
            s.layout.type = parseSampleType(j["dtype"].get<std::string>());
        } catch (const Error& e) {
            throw Error(sidecar, "'dtype': " + e.problem());
        }
        if (j.contains("endian")) {
            const std::string e = j["endian"].is_string() ? j["endian"].get<std::string>() : std::string();
            if (e == "little") s.layout.littleEndian = true;
            else if (e == "big") s.layout.littleEndian = false;
            else throw Error(sidecar, "'endian' must be \"little\" or \"big\"");
        }
        if (j.contains("header_bytes")) {
            if (!j["header_bytes"].is_number_integer() || j["header_bytes"].get<long long>() < 0)
                throw Error(sidecar, "'header_bytes' must be a non-negative integer");
            s.layout.headerBytes = j["header_bytes"].get<std::uint64_t>();
        }
        if (j.contains("voxel_size_nm")) {
            s.voxelSizeNm = readVec3(sidecar, j["voxel_size_nm"], "voxel_size_nm");
            const openvdb::Vec3d& v = *s.voxelSizeNm;
            if (!(v.x() > 0 && v.y() > 0 && v.z() > 0) || !std::isfinite(v.x()) || !std::isfinite(v.y()) ||
                !std::isfinite(v.z()))
                throw Error(sidecar, "'voxel_size_nm' must be positive");
        }
        if (j.contains("origin_nm")) s.originNm = readVec3(sidecar, j["origin_nm"], "origin_nm");
    } catch (const json::exception& e) {
        throw Error(sidecar, std::string("bad sidecar: ") + e.what());
    }
    return s;
}

template <typename GridT>
typename GridT::Ptr readSections(std::FILE* file, const std::string& path, const RawLayout& layout,
                                 const ReadOptions& options)
{
    using ValueT = typename GridT::ValueType;
    StreamLayout stream;
    stream.columns = layout.nx;
    stream.rows = layout.ny;
    stream.sections = layout.nz;
    GridStreamBuilder<GridT> builder(stream, options.active, ValueT(0), options.mask);
    const std::size_t count = std::size_t(layout.nx) * std::size_t(layout.ny);
    const std::size_t sampleSize = sampleBytes(layout.type);
    std::vector<unsigned char> bytes(count * sampleSize);
    std::unique_ptr<ValueT[]> values(new ValueT[count]);
    const bool swap = layout.littleEndian != hostIsLittleEndian();
    const std::size_t width = std::size_t(layout.nx);
    const std::size_t grain = std::max<std::size_t>(1, (1 << 16) / width);
    for (int z = 0; z < layout.nz; ++z) {
        if (std::fread(bytes.data(), 1, bytes.size(), file) != bytes.size()) {
            if (std::ferror(file)) throw Error(path, "read error: " + systemErrorMessage(errno));
            throw Error(path, "truncated: section " + std::to_string(z) + " is incomplete");
        }
        std::size_t firstBad = count;
        std::mutex badMutex;
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, std::size_t(layout.ny), grain),
                          [&](const tbb::blocked_range<std::size_t>& r) {
                              const std::size_t begin = r.begin() * width, n = (r.end() - r.begin()) * width;
                              const std::size_t bad = decodeSamples<ValueT>(bytes.data() + begin * sampleSize,
                                                                            layout.type, swap, n, values.get() + begin);
                              if (bad < n) {
                                  std::lock_guard<std::mutex> lock(badMutex);
                                  firstBad = std::min(firstBad, begin + bad);
                              }
                          });
        if (firstBad < count)
            throw Error(path, "non-finite value (NaN or Inf) at voxel (" + std::to_string(firstBad % width) + ", " +
                                  std::to_string(firstBad / width) + ", " + std::to_string(z) + ")");
        builder.addSection(values.get());
    }
    return builder.finish();
}

} // namespace

VolumePtr readRaw(const std::string& path, const ReadOptions& options)
{
    initializeOpenVdb();
    std::error_code ec;
    if (fs::is_directory(path, ec)) throw Error(path, "cannot open: is a directory");
    FilePtr file(std::fopen(path.c_str(), "rb"));
    if (!file) throw Error(path, "cannot open: " + systemErrorMessage(errno));

    const std::string sidecar = sidecarPath(path);
    std::optional<Sidecar> side;
    if (fs::exists(sidecar, ec)) side = readSidecar(sidecar);
    if (!options.raw && !side)
        throw Error(path, "raw volume needs --raw-dims and --raw-type (or a FILE.json sidecar)");
    const RawLayout layout = options.raw ? *options.raw : side->layout;
    if (layout.nx <= 0 || layout.ny <= 0 || layout.nz <= 0)
        throw Error(path, "raw dims must be positive, got " + std::to_string(layout.nx) + " x " +
                              std::to_string(layout.ny) + " x " + std::to_string(layout.nz));

    const std::uint64_t sampleSize = sampleBytes(layout.type);
    const std::uint64_t voxels = std::uint64_t(layout.nx) * std::uint64_t(layout.ny) * std::uint64_t(layout.nz);
    if (voxels > std::numeric_limits<std::uint64_t>::max() / sampleSize - layout.headerBytes)
        throw Error(path, "raw dims are too large");
    const std::uint64_t expected = layout.headerBytes + voxels * sampleSize;
    const std::uint64_t have = fs::file_size(path, ec);
    if (ec) throw Error(path, "cannot open: " + ec.message());
    if (have < expected)
        throw Error(path, "truncated: expected " + std::to_string(expected) + " bytes, file has " + std::to_string(have));
    if (have > expected)
        note(path + ": file has " + std::to_string(have - expected) +
             " bytes more than the raw layout needs; they are ignored");
    if (layout.headerBytes && fseeko(file.get(), off_t(layout.headerBytes), SEEK_SET) != 0)
        throw Error(path, "read error: " + systemErrorMessage(errno));

    VolumePtr grid;
    switch (options.valueType) {
    case VolumeValueType::Float: grid = readSections<openvdb::FloatGrid>(file.get(), path, layout, options); break;
    case VolumeValueType::Int32: grid = readSections<openvdb::Int32Grid>(file.get(), path, layout, options); break;
    case VolumeValueType::Bool: grid = readSections<openvdb::BoolGrid>(file.get(), path, layout, options); break;
    }

    openvdb::Vec3d voxel(1.0);
    std::string source;
    if (options.voxelSizeNm) {
        voxel = *options.voxelSizeNm;
        source = "option";
    } else if (side && side->voxelSizeNm) {
        voxel = *side->voxelSizeNm;
        source = "sidecar";
    } else {
        source = "unknown";
        raiseWarning({path, "voxel size unknown; using 1 nm; set it with --voxel-size"});
    }
    const openvdb::Vec3d origin = (side && side->originNm) ? *side->originNm : openvdb::Vec3d(0.0);
    checkTransformNm(path, voxel, origin);
    grid->setTransform(makeTransformNm(voxel, origin));
    recordSource(*grid, path, options.modality, layout.type);
    grid->insertMeta("voxel_size_source", openvdb::StringMetadata(source));
    return grid;
}

// =======================================================================================
// Writing

namespace {

/// Encodes a value as a little-endian sample of \p type at \p out.
template <typename S>
inline void storeLittle(S s, unsigned char* out)
{
    unsigned char b[sizeof(S)];
    std::memcpy(b, &s, sizeof(S));
    if (!hostIsLittleEndian()) std::reverse(b, b + sizeof(S));
    std::memcpy(out, b, sizeof(S));
}

template <typename S, typename V>
inline S toInteger(V v)
{
    if constexpr (std::is_same_v<V, bool>) {
        return v ? S(1) : S(0);
    } else {
        const double r = std::round(double(v));
        const double lo = double(std::numeric_limits<S>::lowest()), hi = double(std::numeric_limits<S>::max());
        return S(std::min(hi, std::max(lo, r)));
    }
}

template <typename V>
inline void encode(V v, SampleType type, unsigned char* out)
{
    switch (type) {
    case SampleType::Int8: storeLittle(toInteger<std::int8_t>(v), out); break;
    case SampleType::UInt8: storeLittle(toInteger<std::uint8_t>(v), out); break;
    case SampleType::Int16: storeLittle(toInteger<std::int16_t>(v), out); break;
    case SampleType::UInt16: storeLittle(toInteger<std::uint16_t>(v), out); break;
    case SampleType::Int32: storeLittle(toInteger<std::int32_t>(v), out); break;
    case SampleType::UInt32: storeLittle(toInteger<std::uint32_t>(v), out); break;
    case SampleType::Float16: storeLittle(floatToHalf(float(v)), out); break;
    case SampleType::Float32: storeLittle(float(v), out); break;
    case SampleType::Float64: storeLittle(double(v), out); break;
    }
}

template <typename GridT>
void writeRawTyped(const GridT& grid, const std::string& path, const WriteOptions& options)
{
    using ValueT = typename GridT::ValueType;
    const openvdb::CoordBBox box = volumeIndexBox(grid);
    if (box.empty()) throw Error(path, "empty volume (no voxels and no recorded extent): nothing to write");
    const openvdb::Coord dim = box.dim();
    SampleType type = std::is_same_v<ValueT, float> ? SampleType::Float32
        : std::is_same_v<ValueT, bool>              ? SampleType::UInt8
                                                    : SampleType::Int32;
    if (options.sampleType) type = *options.sampleType;
    if (!std::is_same_v<ValueT, bool>) checkFits(path, type, scanValues(grid, box));

    const std::string sidecarFile = sidecarPath(path);
    AtomicOutput data(path);
    AtomicOutput side(sidecarFile);
    {
        FilePtr file(std::fopen(data.temporaryPath().c_str(), "wb"));
        if (!file) throw Error(path, "cannot write: " + systemErrorMessage(errno));
        const std::size_t nx = std::size_t(dim.x()), ny = std::size_t(dim.y());
        const std::size_t sampleSize = sampleBytes(type);
        std::vector<unsigned char> section(nx * ny * sampleSize);
        const openvdb::Coord lo = box.min();
        for (int z = lo.z(); z <= box.max().z(); ++z) {
            tbb::parallel_for(tbb::blocked_range<std::size_t>(0, ny, std::max<std::size_t>(1, 8192 / nx)),
                              [&](const tbb::blocked_range<std::size_t>& r) {
                                  auto access = grid.getConstAccessor();
                                  const auto background = grid.background();
                                  for (std::size_t y = r.begin(); y != r.end(); ++y) {
                                      unsigned char* row = section.data() + y * nx * sampleSize;
                                      for (std::size_t x = 0; x < nx; ++x)
                                          encode(valueOrBackground(access, openvdb::Coord(lo.x() + int(x), lo.y() + int(y), z), background),
                                                 type, row + x * sampleSize);
                                  }
                              });
            if (std::fwrite(section.data(), 1, section.size(), file.get()) != section.size())
                throw Error(path, "cannot write: " + systemErrorMessage(errno));
        }
        if (std::fflush(file.get()) != 0) throw Error(path, "cannot write: " + systemErrorMessage(errno));
        std::FILE* f = file.release();
        if (std::fclose(f) != 0) throw Error(path, "cannot write: " + systemErrorMessage(errno));
    }

    const openvdb::Vec3d voxel = voxelSizeNm(grid);
    const openvdb::Vec3d origin = grid.transform().indexToWorld(box.min());
    json j;
    j["dims"] = {dim.x(), dim.y(), dim.z()};
    j["dtype"] = sampleTypeName(type);
    j["endian"] = "little";
    j["header_bytes"] = 0;
    j["voxel_size_nm"] = {voxel.x(), voxel.y(), voxel.z()};
    j["origin_nm"] = {origin.x(), origin.y(), origin.z()};
    j["value_type"] = valueTypeName(grid);
    j["provenance"] = json::parse(options.provenance.toJson());
    {
        std::ofstream out(side.temporaryPath());
        out << j.dump(2) << "\n";
        out.close();
        if (!out) throw Error(sidecarFile, "cannot write: " + systemErrorMessage(errno));
    }
    data.commit();
    side.commit();
}

} // namespace

void writeRaw(const openvdb::GridBase& grid, const std::string& path, const WriteOptions& options)
{
    visitVolume(grid, [&](const auto& typed) { writeRawTyped(typed, path, options); });
}

} // namespace myomesh
