#include "io/volume_file.h"

#include "core/error.h"
#include "io/mrc.h"
#include "io/raw.h"
#include "io/tiff.h"
#include "io/vdb.h"

#include <openvdb/tools/ValueTransformer.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>

namespace myomesh {

namespace {

std::string lowerExtension(const std::string& path)
{
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return ext;
}

} // namespace

VolumeFormat volumeFormatOf(const std::string& path)
{
    const std::string ext = lowerExtension(path);
    if (ext == ".mrc" || ext == ".map" || ext == ".rec" || ext == ".ccp4" || ext == ".st" || ext == ".ali")
        return VolumeFormat::Mrc;
    if (ext == ".tif" || ext == ".tiff") return VolumeFormat::Tiff;
    if (ext == ".raw") return VolumeFormat::Raw;
    if (ext == ".vdb") return VolumeFormat::Vdb;
    throw Error(path, "unknown volume format '" + ext + "' (expected .vdb, .mrc, .map, .rec, .tif, .tiff or .raw)");
}

bool isVolumePath(const std::string& path)
{
    try {
        volumeFormatOf(path);
        return true;
    } catch (const Error&) {
        return false;
    }
}

VolumePtr readVolume(const std::string& path, const ReadOptions& options)
{
    VolumePtr grid;
    switch (volumeFormatOf(path)) {
    case VolumeFormat::Mrc: grid = readMrc(path, options); break;
    case VolumeFormat::Tiff: grid = readTiff(path, options); break;
    case VolumeFormat::Raw: grid = readRaw(path, options); break;
    case VolumeFormat::Vdb: grid = readVdb(path, options); break;
    }
    return grid;
}

void writeVolume(const openvdb::GridBase& grid, const std::string& path, const WriteOptions& options)
{
    switch (volumeFormatOf(path)) {
    case VolumeFormat::Mrc: writeMrc(grid, path, options); break;
    case VolumeFormat::Tiff: writeTiff(grid, path, options); break;
    case VolumeFormat::Raw: writeRaw(grid, path, options); break;
    case VolumeFormat::Vdb: writeVdb(grid, path, options); break;
    }
}

namespace {

template <typename OutGridT, typename InGridT>
typename OutGridT::Ptr convertGrid(const InGridT& in)
{
    using OutT = typename OutGridT::ValueType;
    auto convertValue = [](const auto& v) -> OutT {
        using InT = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<OutT, bool>) return v != InT(0);
        else if constexpr (std::is_same_v<OutT, std::int32_t> && std::is_floating_point_v<InT>)
            return std::int32_t(std::lround(v));
        else return OutT(v);
    };
    auto out = OutGridT::create(convertValue(in.background()));
    openvdb::tools::transformValues(in.cbeginValueOn(), *out,
        [&](const typename InGridT::ValueOnCIter& it, typename OutGridT::Accessor& acc) {
            if (it.isVoxelValue()) acc.setValue(it.getCoord(), convertValue(*it));
            else {
                openvdb::CoordBBox box;
                it.getBoundingBox(box);
                acc.tree().fill(box, convertValue(*it), true);
            }
        });
    out->setTransform(in.transform().copy());
    for (auto m = in.beginMeta(); m != in.endMeta(); ++m) out->insertMeta(m->first, *m->second);
    out->setName(in.getName());
    return out;
}

} // namespace

VolumePtr convertVolume(const openvdb::GridBase& grid, VolumeValueType type)
{
    return visitVolume(grid, [&](const auto& g) -> VolumePtr {
        switch (type) {
        case VolumeValueType::Float: return convertGrid<openvdb::FloatGrid>(g);
        case VolumeValueType::Int32: return convertGrid<openvdb::Int32Grid>(g);
        case VolumeValueType::Bool: return convertGrid<openvdb::BoolGrid>(g);
        }
        return nullptr;
    });
}

void recordSource(openvdb::GridBase& grid, const std::string& path, const std::string& modality, SampleType sourceType)
{
    grid.insertMeta(meta::kSourceFile, openvdb::StringMetadata(path));
    grid.insertMeta(meta::kUnits, openvdb::StringMetadata("nm"));
    grid.insertMeta(meta::kSourceDtype, openvdb::StringMetadata(sampleTypeName(sourceType)));
    if (!modality.empty()) grid.insertMeta(meta::kModality, openvdb::StringMetadata(modality));
}

} // namespace myomesh
