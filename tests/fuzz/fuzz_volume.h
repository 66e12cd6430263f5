#pragma once
/// \file fuzz_volume.h
/// The volume targets (fuzz_mrc, fuzz_tiff, fuzz_vdb, fuzz_raw): readVolume on a file of
/// the target's extension. A volume that comes back must have a finite, positive voxel
/// size and a finite origin (a reader that accepts NaN/Inf header values breaks the
/// contract as much as one that crashes).
#include "fuzz_support.h"
#include "io/volume_file.h"

#include <cmath>

namespace myomesh_fuzz {

inline void checkVolume(const myomesh::VolumePtr& grid, const std::string& path)
{
    if (!grid) contractBroken(path + ": readVolume returned a null grid");
    const openvdb::Vec3d h = grid->voxelSize();
    const openvdb::Vec3d o = grid->indexToWorld(openvdb::Vec3d(0.0));
    for (int i = 0; i < 3; ++i) {
        if (!std::isfinite(h[i]) || !(h[i] > 0.0)) contractBroken(path + ": voxel size " + h.str() + " accepted");
        if (!std::isfinite(o[i])) contractBroken(path + ": origin " + o.str() + " accepted");
    }
    (void)grid->activeVoxelCount();
}

inline void fuzzVolume(const std::uint8_t* data, std::size_t size, const std::string& suffix)
{
    fuzzOneFile(data, size, suffix, [](const std::string& path) { checkVolume(myomesh::readVolume(path), path); });
}

} // namespace myomesh_fuzz
