#pragma once
// Small helpers shared by the benchmarks: wall time, resident memory, a synthetic volume.
#include <openvdb/openvdb.h>

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

namespace myomesh::bench {

inline double secondsSince(std::chrono::steady_clock::time_point t0)
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// Current resident set size and its peak since the last resetPeakRss(), in bytes (Linux).
std::uint64_t residentBytes();
std::uint64_t peakResidentBytes();
void resetPeakRss();

/// A noisy EM-like test volume of n^3 voxels: dark tubes and spheres (0.15) in a bright
/// background (0.75), Gaussian noise sigma 0.12, dense x-fastest.
std::vector<float> syntheticEmVolume(int n, std::uint64_t seed = 1);

/// The dense array as a FloatGrid with every voxel active (1 nm voxels).
openvdb::FloatGrid::Ptr denseToGrid(const std::vector<float>& values, int n);

/// STREAM-like copy bandwidth in bytes per second (reads + writes), over arrays of \p bytes.
double copyBandwidth(std::size_t bytes, int repeats = 5);

} // namespace myomesh::bench
