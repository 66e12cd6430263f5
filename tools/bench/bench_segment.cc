// Benchmark of multi-seeded fast marching on one n^3 volume (default 256^3): one seed at
// the centre, one class, the speed image F = exp(-alpha |grad I|) given, the whole volume
// reached; and the three-class em-dyad recipe on the EM phantom at --scale S. Writes the
// speed image as raw + MetaImage for ITK's FastMarchingImageFilter
// (tools/bench/run_segment.sh). Prints JSON.
//
// Usage: bench_segment [--size N] [--scale S] [--write-speed PATH.raw]
#include "bench_common.h"

#include "core/progress.h"
#include "phantom/phantom.h"
#include "preprocess/bilateral_filter.h"
#include "segment/multi_seeded_fast_marching.h"
#include "segment/segment_em_dyad.h"

#include <nlohmann/json.hpp>

#include <cstring>
#include <fstream>
#include <iostream>

using namespace myomesh;
using namespace myomesh::bench;

int main(int argc, char** argv)
{
    int n = 256;
    double scale = 4.0;
    std::string speedPath;
    for (int a = 1; a < argc; ++a) {
        if (!std::strcmp(argv[a], "--size") && a + 1 < argc) n = std::atoi(argv[++a]);
        else if (!std::strcmp(argv[a], "--scale") && a + 1 < argc) scale = std::atof(argv[++a]);
        else if (!std::strcmp(argv[a], "--write-speed") && a + 1 < argc) speedPath = argv[++a];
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
        const auto t0 = std::chrono::steady_clock::now();
        SegmentationResult r = multiSeededFastMarching(*image, {seed}, classes, {}, speed.get());
        const double s = secondsSince(t0);
        out["one_seed_size"] = n;
        out["one_seed_seconds"] = s;
        out["one_seed_reached_voxels"] = r.reachedVoxels;
        out["one_seed_voxels_per_s"] = double(r.reachedVoxels) / s;
    }
    {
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
    }
    std::cout << out.dump(2) << std::endl;
    return 0;
}
