#pragma once
/// \file volume.h
/// The volume model. A volume is an OpenVDB grid whose linear transform maps index
/// space to nanometres (voxel size per axis, anisotropic allowed, plus an origin), with
/// a name and metadata: where it came from (`source_file`, `modality`, `source_dtype`),
/// its `units` ("nm"), the index box of the file it was read from (`file_min`, `file_max`,
/// so a sparse grid still knows its full extent) and its provenance (`myomesh_*`).
///
/// Value types: images are FloatGrid, label volumes Int32Grid, masks BoolGrid.
///
/// Sparsity: inactive voxels are background and cost nothing. Readers activate every
/// voxel unless told otherwise (ActiveRange, mask); see docs/volume-model.md.
#include "core/provenance.h"

#include <openvdb/openvdb.h>

#include <functional>
#include <limits>
#include <string>

namespace myomesh {

using VolumePtr = openvdb::GridBase::Ptr;
using VolumeConstPtr = openvdb::GridBase::ConstPtr;

namespace meta {
inline constexpr const char* kSourceFile = "source_file";
inline constexpr const char* kModality = "modality";
inline constexpr const char* kUnits = "units";
inline constexpr const char* kSourceDtype = "source_dtype";
inline constexpr const char* kFileMin = "file_min";
inline constexpr const char* kFileMax = "file_max";
inline constexpr const char* kVersion = "myomesh_version";
inline constexpr const char* kCommand = "myomesh_command";
inline constexpr const char* kParameters = "myomesh_parameters";
} // namespace meta

/// Calls openvdb::initialize() once per process.
void initializeOpenVdb();

/// A linear transform: index (i,j,k) -> originNm + (i,j,k) * voxelSizeNm (voxel centres).
openvdb::math::Transform::Ptr makeTransformNm(const openvdb::Vec3d& voxelSizeNm,
                                              const openvdb::Vec3d& originNm = openvdb::Vec3d(0.0));

/// The voxel sizes a volume may have: finite, in [kMinVoxelSizeNm, kMaxVoxelSizeNm] per axis.
inline constexpr double kMinVoxelSizeNm = 1e-4, kMaxVoxelSizeNm = 1e9;
/// Origins beyond this magnitude (1000 km) are taken as a corrupt header.
inline constexpr double kMaxOriginNm = 1e15;

/// Checks a voxel size and an origin read from a file or given as options before they
/// become a transform (OpenVDB rejects singular ones with a message that names no file).
/// \param subject  the file or option the values come from, named in the error
/// \throws Error(subject, ...) for a non-finite or out-of-range voxel size or origin
void checkTransformNm(const std::string& subject, const openvdb::Vec3d& voxelSizeNm,
                      const openvdb::Vec3d& originNm = openvdb::Vec3d(0.0));

/// Voxel size in nm along x, y, z of a volume's (linear, axis-aligned) transform.
openvdb::Vec3d voxelSizeNm(const openvdb::GridBase& grid);
/// World position in nm of index (0,0,0).
openvdb::Vec3d originNm(const openvdb::GridBase& grid);
/// Replaces the voxel size, keeping the world position of index (0,0,0).
void setVoxelSizeNm(openvdb::GridBase& grid, const openvdb::Vec3d& voxelSizeNm);

/// The index box of the volume: the file's box when the grid records one, else the
/// bounding box of its active voxels (empty box for an empty grid).
openvdb::CoordBBox volumeIndexBox(const openvdb::GridBase& grid);
/// Records the file's index box in the grid metadata.
void setVolumeIndexBox(openvdb::GridBase& grid, const openvdb::CoordBBox& box);

/// Stamps provenance (version, command, parameters) into the grid metadata.
void stampProvenance(openvdb::GridBase& grid, const Provenance& provenance);

/// "float", "int32" or "bool" for the grid types myomesh uses; throws otherwise.
std::string valueTypeName(const openvdb::GridBase& grid);

/// Calls f(typedGrid) with the grid cast to FloatGrid, Int32Grid or BoolGrid.
template <typename F>
auto visitVolume(const openvdb::GridBase& grid, F&& f)
{
    if (auto g = dynamic_cast<const openvdb::FloatGrid*>(&grid)) return f(*g);
    if (auto g = dynamic_cast<const openvdb::Int32Grid*>(&grid)) return f(*g);
    if (auto g = dynamic_cast<const openvdb::BoolGrid*>(&grid)) return f(*g);
    throw std::runtime_error("unsupported grid type " + grid.valueType());
}

template <typename F>
auto visitVolume(openvdb::GridBase& grid, F&& f)
{
    if (auto g = dynamic_cast<openvdb::FloatGrid*>(&grid)) return f(*g);
    if (auto g = dynamic_cast<openvdb::Int32Grid*>(&grid)) return f(*g);
    if (auto g = dynamic_cast<openvdb::BoolGrid*>(&grid)) return f(*g);
    throw std::runtime_error("unsupported grid type " + grid.valueType());
}

/// Which voxels a reader makes active. Voxels with lo <= value <= hi (and, when a mask is
/// given, active in the mask at the same index) are active; the others become background.
struct ActiveRange {
    double lo = -std::numeric_limits<double>::infinity();
    double hi = std::numeric_limits<double>::infinity();
    bool all() const { return lo == -std::numeric_limits<double>::infinity() &&
                              hi == std::numeric_limits<double>::infinity(); }
};

} // namespace myomesh
