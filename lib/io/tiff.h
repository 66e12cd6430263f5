#pragma once
/// \file tiff.h
/// Multi-page TIFF stacks (one page per z section), 8/16/32-bit signed or unsigned
/// integer and 32-bit float samples, one channel. Voxel size from ImageJ tags
/// (ImageDescription `unit=`, `spacing=`; X/YResolution in pixels per unit) or OME-XML
/// (`PhysicalSizeX/Y/Z` with their units); ReadOptions::voxelSizeNm overrides. Without
/// any of them the voxel size is 1 nm and the reader says so.
/// Writes stacks Fiji opens with the right spacing: ImageJ description (images, slices,
/// unit=nm, spacing), X/YResolution = 1/voxel size, and provenance in the Software tag
/// and an extra description line.
#include "io/volume_file.h"

namespace myomesh {

struct TiffSpacing {
    std::optional<openvdb::Vec3d> voxelSizeNm; ///< what the tags say, when they say it
    std::string source;                        ///< "imagej", "ome", "resolution" or ""
};

/// Parses the spacing an ImageJ or OME-XML ImageDescription and the resolution tags give.
/// \param xResolution, yResolution  pixels per unit (0 when absent)
/// \param resolutionUnit  TIFF ResolutionUnit (1 none, 2 inch, 3 cm)
TiffSpacing parseTiffSpacing(const std::string& description, double xResolution, double yResolution,
                             int resolutionUnit);

VolumePtr readTiff(const std::string& path, const ReadOptions& options = {});
void writeTiff(const openvdb::GridBase& grid, const std::string& path, const WriteOptions& options = {});

} // namespace myomesh
