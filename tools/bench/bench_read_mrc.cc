// Benchmark: read a generated MRC volume into a sparse grid.
// Reports MB/s against `cat FILE > /dev/null` on the same file in the same run, and the
// peak memory (max RSS) against the dense size. A second pass reads with background
// inactive (--inactive-below), the sparse policy a cell-wide stack uses.
//
// Usage: bench_read_mrc [FILE.mrc] [SIZE_MIB=1024] [sections|single]   (the file is generated
// if missing: 1024 x 512 sections, or one square section)
#include "core/progress.h"
#include "io/mrc.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <sys/resource.h>
#include <vector>

namespace {

double peakRssMiB()
{
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return double(u.ru_maxrss) / 1024.0;
}

double seconds(std::chrono::steady_clock::time_point t0)
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// A float32 MRC of nx*ny*nz with a smooth cell-like blob (20% of voxels above 0.5) and noise.
void generate(const std::string& path, int nx, int ny, int nz)
{
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) { std::perror(path.c_str()); std::exit(1); }
    unsigned char h[1024] = {};
    auto put = [&](int off, auto v) { std::memcpy(h + off, &v, sizeof v); };
    put(0, nx); put(4, ny); put(8, nz); put(12, 2);
    put(28, nx); put(32, ny); put(36, nz);
    put(40, float(nx * 35.0)); put(44, float(ny * 35.0)); put(48, float(nz * 35.0));
    put(64, 1); put(68, 2); put(72, 3);
    std::memcpy(h + 208, "MAP ", 4);
    h[212] = 0x44; h[213] = 0x44;
    std::fwrite(h, 1, 1024, f);
    std::vector<float> slice(std::size_t(nx) * ny);
    std::uint64_t state = 12345;
    for (int k = 0; k < nz; ++k) {
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < nx; ++i) {
                state = state * 6364136223846793005ULL + 1442695040888963407ULL;
                const double noise = double(state >> 40) / double(1ULL << 24) - 0.5;
                const double dx = (i - nx / 2.0) / (0.35 * nx), dy = (j - ny / 2.0) / (0.35 * ny),
                             dz = nz > 1 ? (k - nz / 2.0) / (0.35 * nz) : 0.0;
                const double inside = dx * dx + dy * dy + dz * dz < 1.0 ? 1.0 : 0.0;
                slice[std::size_t(j) * nx + i] = float(inside + 0.2 * noise);
            }
        std::fwrite(slice.data(), sizeof(float), slice.size(), f);
    }
    std::fclose(f);
}

} // namespace

int main(int argc, char** argv)
{
    const std::string path = argc > 1 ? argv[1] : "/tmp/myomesh-bench-1GiB.mrc";
    const double mib = argc > 2 ? std::atof(argv[2]) : 1024.0;
    // "sections": 1024 x 512 sections, as many as the size needs; "single": one square
    // section of the whole size (the shape whose slab must stay bounded).
    const std::string shape = argc > 3 ? argv[3] : "sections";
    const bool single = shape == "single";
    const int side = int(std::lround(std::sqrt(mib * 1024.0 * 1024.0 / 4.0)));
    const int nx = single ? side : 1024, ny = single ? side : 512;
    const int nz = single ? 1 : std::max(1, int(std::lround(mib * 1024.0 * 1024.0 / (4.0 * nx * ny))));
    if (!std::filesystem::exists(path)) {
        std::fprintf(stderr, "generating %s (%d x %d x %d float32)\n", path.c_str(), nx, ny, nz);
        generate(path, nx, ny, nz);
    }
    myomesh::setQuiet(true);
    const double bytes = double(std::filesystem::file_size(path));
    const double denseMiB = bytes / (1024.0 * 1024.0);

    auto t0 = std::chrono::steady_clock::now();
    const std::string cat = "cat '" + path + "' > /dev/null";
    if (std::system(cat.c_str()) != 0) return 1;
    const double catSeconds = seconds(t0);

    t0 = std::chrono::steady_clock::now();
    myomesh::VolumePtr sparse;
    {
        myomesh::ReadOptions o;
        o.active.lo = 0.5; // background (below 0.5) inactive
        sparse = myomesh::readMrc(path, o);
    }
    const double sparseSeconds = seconds(t0);
    const double sparseMemMiB = double(sparse->memUsage()) / (1024.0 * 1024.0);
    const double sparseActive = double(sparse->activeVoxelCount());
    sparse.reset();
    const double rssAfterSparse = peakRssMiB();

    t0 = std::chrono::steady_clock::now();
    myomesh::VolumePtr dense = myomesh::readMrc(path);
    const double denseSeconds = seconds(t0);
    const double denseMemMiB = double(dense->memUsage()) / (1024.0 * 1024.0);

    std::printf("file: %s, %.0f MiB (dense float32)\n", path.c_str(), denseMiB);
    std::printf("%-34s %10s %10s %14s %12s\n", "", "seconds", "MB/s", "vs cat", "grid MiB");
    std::printf("%-34s %10.3f %10.0f %14s %12s\n", "cat FILE > /dev/null", catSeconds, bytes / 1e6 / catSeconds, "1.00", "-");
    std::printf("%-34s %10.3f %10.0f %13.2fx %12.0f\n", "readMrc, all voxels active", denseSeconds, bytes / 1e6 / denseSeconds,
                denseSeconds / catSeconds, denseMemMiB);
    std::printf("%-34s %10.3f %10.0f %13.2fx %12.0f  (%.1f%% active)\n", "readMrc, background < 0.5 inactive", sparseSeconds,
                bytes / 1e6 / sparseSeconds, sparseSeconds / catSeconds, sparseMemMiB, 100.0 * sparseActive / (bytes / 4.0));
    std::printf("peak RSS after sparse read: %.0f MiB (%.2f x dense size)\n", rssAfterSparse, rssAfterSparse / denseMiB);
    std::printf("peak RSS after dense read:  %.0f MiB (%.2f x dense size)\n", peakRssMiB(), peakRssMiB() / denseMiB);
    return 0;
}
