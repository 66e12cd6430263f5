#pragma once
/// \file volume_statistics.h
/// Minimum, maximum, mean and standard deviation of the active values of a volume.
/// Partial sums are taken per leaf in parallel and added in leaf order, so the result
/// is the same whatever the thread count.
#include <openvdb/openvdb.h>

#include <cstdint>

namespace myomesh {

struct VolumeStatistics {
    std::uint64_t activeVoxels = 0;
    double min = 0.0, max = 0.0, mean = 0.0, stddev = 0.0;
};

/// Statistics of the active voxels (active tiles count once per voxel they cover).
VolumeStatistics computeVolumeStatistics(const openvdb::GridBase& grid);

} // namespace myomesh
