#pragma once
/// \file volume_file.h
/// Reading and writing volumes in every supported format, chosen by file extension:
/// `.mrc .map .rec .ccp4` (MRC2014), `.tif .tiff` (multi-page TIFF, ImageJ/OME tags),
/// `.raw` (raw samples; dims and type from RawLayout or a `.json` sidecar), `.vdb`.
#include "core/provenance.h"
#include "core/volume.h"
#include "io/sample_type.h"

#include <openvdb/openvdb.h>

#include <optional>
#include <string>

namespace myomesh {

/// Grid value type a reader produces.
enum class VolumeValueType { Float, Int32, Bool };

/// Layout of a raw volume file (no header of its own).
struct RawLayout {
    int nx = 0, ny = 0, nz = 0;
    SampleType type = SampleType::Float32;
    bool littleEndian = true;
    std::uint64_t headerBytes = 0; ///< bytes to skip before the samples
};

struct ReadOptions {
    std::optional<openvdb::Vec3d> voxelSizeNm; ///< overrides the file's voxel size
    VolumeValueType valueType = VolumeValueType::Float;
    ActiveRange active;                         ///< which voxels stay active
    openvdb::BoolGrid::ConstPtr mask;           ///< optional: voxels outside it are inactive
    std::optional<RawLayout> raw;               ///< required for .raw without a sidecar
    std::string gridName;                       ///< VDB: the grid to read (default: the first)
    std::string modality;                       ///< recorded in metadata ("em", "lm", ...)
};

struct WriteOptions {
    Provenance provenance = processProvenance();
    std::optional<SampleType> sampleType; ///< MRC/TIFF/raw sample type (default: from the grid)
    /// VDB grid class: "fog" or "levelset" (default: "levelset" if the grid says so, else "fog").
    std::string gridClass;
    /// VDB grid name (default: `density` for float fog volumes, `labels` for int32,
    /// `mask` for bool, unless the grid already has a name).
    std::string gridName;
    /// VDB: the length unit of the written transform, recorded as its `units` metadata:
    /// "nm" (default), "um" (Blender and Houdini: 1 um = 1 unit), "mm" or "m".
    std::string lengthUnit = "nm";
};

enum class VolumeFormat { Mrc, Tiff, Raw, Vdb };

/// The format for a path's extension; throws Error naming the path for others.
VolumeFormat volumeFormatOf(const std::string& path);
/// True if the extension is one of the volume extensions.
bool isVolumePath(const std::string& path);

/// Reads a volume, whatever its format (by extension), its transform in nm.
/// \param path the file
/// \param options value type, voxel size override, raw layout, grid name, inactive range
/// \throws Error(path, ...) on unreadable or malformed files, unsupported layouts and
///         implausible voxel sizes or origins; what the reader has to guess is a warning
///         (raiseWarning)
VolumePtr readVolume(const std::string& path, const ReadOptions& options = {});

/// Writes a volume atomically (temporary file, then rename); an existing file at \p path is
/// left as it was when the write fails.
/// \param grid the volume (its transform in nm)
/// \param path the file; its extension chooses the format
/// \param options provenance, sample type, grid class and name, the VDB's length unit
/// \throws Error(path, ...) for an unknown extension, a grid the format cannot hold, a failed write
void writeVolume(const openvdb::GridBase& grid, const std::string& path, const WriteOptions& options = {});

/// Converts a grid to the requested value type (float <-> int32 <-> bool; bool is value != 0,
/// int32 rounds to nearest). Metadata and transform are kept.
VolumePtr convertVolume(const openvdb::GridBase& grid, VolumeValueType type);

/// Fills in the common metadata a reader records.
void recordSource(openvdb::GridBase& grid, const std::string& path, const std::string& modality,
                  SampleType sourceType);

} // namespace myomesh
