// Benchmark of multi-seeded fast marching on one n^3 volume (default 256^3): one seed at
// the centre, one class, the speed image F = exp(-alpha |grad I|) given, the whole volume
// reached; and the three-class em-dyad recipe on the EM phantom at --scale S. Writes the
// speed image as raw + MetaImage for ITK's FastMarchingImageFilter
// (tools/bench/run_segment.sh). Prints JSON.
//
// Usage: bench_segment [--size N] [--scale S] [--write-speed PATH.raw] [--repeat R]
//                      [--no-em-dyad]
// --repeat R runs the one-seed march R times and reports the best time; the "checksum"
// fields (FNV-1a over the active labels, times and their coordinates) let two builds be
// compared for identical results.
#include "bench_common.h"

#include "core/progress.h"
#include "phantom/phantom.h"
#include "preprocess/bilateral_filter.h"
#include "segment/multi_seeded_fast_marching.h"
#include "segment/segment_em_dyad.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <iostream>

using namespace myomesh;
using namespace myomesh::bench;

namespace {

/// CPU time of the calling thread.
double threadCpuSeconds()
{
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

/// FNV-1a over (coord, label, time bits) of every reached voxel, in tree order.
std::string resultChecksum(const SegmentationResult& r)
{
    std::uint64_t h = 1469598103934665603ull;
    auto mix = [&h](std::uint32_t v) {
        for (int b = 0; b < 4; ++b) h = (h ^ ((v >> (8 * b)) & 255u)) * 1099511628211ull;
    };
    auto tacc = r.arrivalTime->getConstAccessor();
    for (auto it = r.labels->cbeginValueOn(); it; ++it) {
        const openvdb::Coord c = it.getCoord();
        float t = 0.0f;
        const bool on = tacc.probeValue(c, t);
        std::uint32_t bits;
        std::memcpy(&bits, &t, 4);
        mix(std::uint32_t(c.x())), mix(std::uint32_t(c.y())), mix(std::uint32_t(c.z()));
        mix(std::uint32_t(*it)), mix(on ? bits : 0xffffffffu);
    }
    mix(std::uint32_t(r.arrivalTime->activeVoxelCount()));
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%016llx", (unsigned long long)h);
    return buffer;
}

} // namespace

int main(int argc, char** argv)
{
    int n = 256;
    double scale = 4.0;
    std::string speedPath;
    int repeat = 1;
    bool emDyad = true;
    for (int a = 1; a < argc; ++a) {
        if (!std::strcmp(argv[a], "--size") && a + 1 < argc) n = std::atoi(argv[++a]);
        else if (!std::strcmp(argv[a], "--scale") && a + 1 < argc) scale = std::atof(argv[++a]);
        else if (!std::strcmp(argv[a], "--write-speed") && a + 1 < argc) speedPath = argv[++a];
        else if (!std::strcmp(argv[a], "--repeat") && a + 1 < argc) repeat = std::max(1, std::atoi(argv[++a]));
        else if (!std::strcmp(argv[a], "--no-em-dyad")) emDyad = false;
    }
    openvdb::initialize();
    setQuiet(true);
    nlohmann::json out;
    {
        std::vector<float> dense = syntheticEmVolume(n);
        openvdb::FloatGrid::Ptr image = denseToGrid(dense, n);
        dense.clear();
        openvdb::FloatGrid::Ptr speed = fastMarchingSpeed(*image, 0.1);
        if (!speedPath.empty()) {
            std::vector<float> s(std::size_t(n) * n * n);
            auto acc = speed->getConstAccessor();
            for (int k = 0; k < n; ++k)
                for (int j = 0; j < n; ++j)
                    for (int i = 0; i < n; ++i) s[(std::size_t(k) * n + j) * n + i] = acc.getValue(openvdb::Coord(i, j, k));
            std::ofstream(speedPath, std::ios::binary).write(reinterpret_cast<const char*>(s.data()), std::streamsize(s.size() * 4));
            std::ofstream mhd(speedPath.substr(0, speedPath.size() - 4) + ".mhd");
            mhd << "ObjectType = Image\nNDims = 3\nDimSize = " << n << " " << n << " " << n
                << "\nElementType = MET_FLOAT\nElementSpacing = 1 1 1\nElementByteOrderMSB = False\nElementDataFile = "
                << speedPath.substr(speedPath.find_last_of('/') + 1) << "\n";
        }
        Seed seed{openvdb::Vec3d(n / 2, n / 2, n / 2), "object"};
        std::vector<SegmentClass> classes = {{"object", 1}};
        double s = 0.0, cpu = 0.0;
        SegmentationResult r;
        for (int i = 0; i < repeat; ++i) {
            const double c0 = threadCpuSeconds();
            const auto t0 = std::chrono::steady_clock::now();
            r = multiSeededFastMarching(*image, {seed}, classes, {}, speed.get());
            const double si = secondsSince(t0), ci = threadCpuSeconds() - c0;
            s = i == 0 ? si : std::min(s, si);
            cpu = i == 0 ? ci : std::min(cpu, ci);
        }
        out["one_seed_size"] = n;
        out["one_seed_seconds"] = s;
        out["one_seed_repeats"] = repeat;
        out["one_seed_main_thread_cpu_seconds"] = cpu; // less sensitive to a shared machine
        out["one_seed_reached_voxels"] = r.reachedVoxels;
        out["one_seed_voxels_per_s"] = double(r.reachedVoxels) / s;
        out["one_seed_checksum"] = resultChecksum(r);
    }
    if (emDyad) {
        PhantomOptions po;
        po.scale = scale;
        Phantom phantom = makeEmPhantom(po);
        auto denoised = bilateralFilter(*phantom.image).grid;
        phantom = Phantom();
        const std::uint64_t baseline = residentBytes();
        resetPeakRss();
        const auto t0 = std::chrono::steady_clock::now();
        EmDyadResult r = segmentEmDyad(*denoised);
        const double s = secondsSince(t0);
        out["em_dyad_scale"] = scale;
        out["em_dyad_voxels"] = denoised->activeVoxelCount();
        out["em_dyad_seconds"] = s;
        out["em_dyad_voxels_per_s"] = double(denoised->activeVoxelCount()) / s;
        out["em_dyad_peak_bytes_over_baseline"] = double(peakResidentBytes() - baseline);
        out["em_dyad_input_grid_bytes"] = double(denoised->memUsage());
        out["em_dyad_checksum"] = resultChecksum(r.segmentation);
    }
    std::cout << out.dump(2) << std::endl;
    return 0;
}
