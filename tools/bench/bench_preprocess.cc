// Benchmark of the pre-processing filters on one n^3 float volume (default 256^3):
// bilateral, geometric diffusion (per iteration) and contrast enhancement, each with 1
// and 2 threads; voxels per second against a STREAM-like copy in the same run; peak
// memory against the input grid. Prints one JSON object (tools/bench/run_preprocess.sh
// puts it beside ITK's and scikit-image's figures).
//
// Usage: bench_preprocess [--size N] [--iterations K] [--write-raw PATH.raw]
#include "bench_common.h"

#include "core/progress.h"
#include "preprocess/bilateral_filter.h"
#include "preprocess/geometric_diffusion.h"
#include "preprocess/local_contrast_enhancement.h"

#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <iostream>

using namespace myomesh;
using namespace myomesh::bench;

int main(int argc, char** argv)
{
    int n = 256, iterations = 5;
    std::string rawPath;
    for (int a = 1; a < argc; ++a) {
        if (!std::strcmp(argv[a], "--size") && a + 1 < argc) n = std::atoi(argv[++a]);
        else if (!std::strcmp(argv[a], "--iterations") && a + 1 < argc) iterations = std::atoi(argv[++a]);
        else if (!std::strcmp(argv[a], "--write-raw") && a + 1 < argc) rawPath = argv[++a];
    }
    openvdb::initialize();
    setQuiet(true);
    const std::uint64_t baseline = residentBytes();
    std::vector<float> dense = syntheticEmVolume(n);
    if (!rawPath.empty()) { // for the peers: raw float32, x fastest, plus a MetaImage header for ITK
        std::ofstream(rawPath, std::ios::binary).write(reinterpret_cast<const char*>(dense.data()), std::streamsize(dense.size() * 4));
        std::ofstream mhd(rawPath.substr(0, rawPath.size() - 4) + ".mhd");
        mhd << "ObjectType = Image\nNDims = 3\nDimSize = " << n << " " << n << " " << n
            << "\nElementType = MET_FLOAT\nElementSpacing = 1 1 1\nElementByteOrderMSB = False\nElementDataFile = "
            << rawPath.substr(rawPath.find_last_of('/') + 1) << "\n";
    }
    openvdb::FloatGrid::Ptr input = denseToGrid(dense, n);
    dense.clear();
    dense.shrink_to_fit();
    const double inputBytes = double(input->memUsage());
    const double voxels = double(n) * n * n;

    nlohmann::json out;
    out["size"] = n;
    out["voxels"] = voxels;
    out["input_grid_bytes"] = inputBytes;
    const double bandwidth = copyBandwidth(std::size_t(voxels) * sizeof(float));
    out["copy_bandwidth_bytes_per_s"] = bandwidth;
    out["copy_voxels_per_s"] = bandwidth / 8.0; // a copy reads and writes 4 bytes per voxel

    BilateralOptions bilateral;
    bilateral.sigmaSpace = 1.0;
    bilateral.radius = 2;
    bilateral.sigmaRange = 0.24; // fixed, as for the peers
    GeometricDiffusionOptions diffusion;
    diffusion.iterations = iterations;
    LocalContrastOptions enhance;

    struct Filter {
        std::string name;
        double perRunDivisor; // seconds are reported per this many units (diffusion: per iteration)
        std::function<openvdb::FloatGrid::Ptr()> run;
    };
    std::vector<Filter> filters = {
        {"bilateral", 1.0, [&] { return bilateralFilter(*input, bilateral).grid; }},
        {"diffusion_per_iteration", double(iterations), [&] { return geometricDiffusion(*input, diffusion).grid; }},
        {"enhance", 1.0, [&] { return localContrastEnhancement(*input, enhance).grid; }},
    };
    for (const auto& f : filters) {
        nlohmann::json r;
        for (int threads : {1, 2}) {
            tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
            resetPeakRss();
            const auto t0 = std::chrono::steady_clock::now();
            openvdb::FloatGrid::Ptr result = f.run();
            const double s = secondsSince(t0) / f.perRunDivisor;
            const double peak = double(peakResidentBytes() - baseline);
            result.reset();
            r["seconds_" + std::to_string(threads) + "t"] = s;
            r["voxels_per_s_" + std::to_string(threads) + "t"] = voxels / s;
            r["peak_over_input_" + std::to_string(threads) + "t"] = peak / inputBytes;
        }
        r["speedup_2t"] = r["seconds_1t"].get<double>() / r["seconds_2t"].get<double>();
        r["fraction_of_copy_rate_2t"] = r["voxels_per_s_2t"].get<double>() / out["copy_voxels_per_s"].get<double>();
        out[f.name] = r;
    }
    std::cout << out.dump(2) << std::endl;
    return 0;
}
