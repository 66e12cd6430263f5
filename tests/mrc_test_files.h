#pragma once
// Writes small MRC files byte by byte (independently of the library's writer), so the
// reader is tested against files we know the layout of.
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

namespace myomesh::test {

struct MrcSpec {
    int nx = 4, ny = 3, nz = 2, mode = 2;
    int start[3] = {0, 0, 0};
    int m[3] = {0, 0, 0};          // 0: same as n
    float cellA[3] = {0, 0, 0};    // 0: n * 10 Å (1 nm voxels)
    int axes[3] = {1, 2, 3};
    float originA[3] = {0, 0, 0};
    bool bigEndian = false;
    bool stamp = true;
    bool imod = false;
    bool imodSigned = false;
    int nsymbt = 0;
    long truncateDataBy = 0;       // bytes cut from the end
};

inline void putBytes(std::vector<unsigned char>& b, std::size_t off, const void* v, std::size_t n, bool big)
{
    const unsigned char* p = static_cast<const unsigned char*>(v);
    for (std::size_t i = 0; i < n; ++i) b[off + i] = big ? p[n - 1 - i] : p[i];
}

/// Writes samples (already encoded little-endian-in-memory as the mode's type) into an MRC file.
template <typename S>
void writeMrcFile(const std::string& path, const MrcSpec& s, const std::vector<S>& samples)
{
    std::vector<unsigned char> h(1024, 0);
    auto i32 = [&](std::size_t off, std::int32_t v) { putBytes(h, off, &v, 4, s.bigEndian); };
    auto f32 = [&](std::size_t off, float v) { putBytes(h, off, &v, 4, s.bigEndian); };
    i32(0, s.nx); i32(4, s.ny); i32(8, s.nz); i32(12, s.mode);
    for (int a = 0; a < 3; ++a) i32(16 + 4 * a, s.start[a]);
    const int n[3] = {s.nx, s.ny, s.nz};
    for (int a = 0; a < 3; ++a) {
        // m and cella are along x, y, z: n along x is the count of the file axis mapped to x.
        int nAlong = 0;
        for (int f = 0; f < 3; ++f) if (s.axes[f] == a + 1) nAlong = n[f];
        const int m = s.m[a] ? s.m[a] : nAlong;
        i32(28 + 4 * a, m);
        f32(40 + 4 * a, s.cellA[a] != 0 ? s.cellA[a] : float(nAlong * 10));
        f32(52 + 4 * a, 90.0f);
        i32(64 + 4 * a, s.axes[a]);
        f32(196 + 4 * a, s.originA[a]);
    }
    i32(92, s.nsymbt);
    if (s.imod) { i32(152, 1146047817); i32(156, s.imodSigned ? 1 : 0); }
    std::memcpy(h.data() + 208, "MAP ", 4);
    if (s.stamp) {
        if (s.bigEndian) { h[212] = 0x11; h[213] = 0x11; }
        else { h[212] = 0x44; h[213] = 0x44; }
    }
    std::vector<unsigned char> data(samples.size() * sizeof(S));
    for (std::size_t i = 0; i < samples.size(); ++i) putBytes(data, i * sizeof(S), &samples[i], sizeof(S), s.bigEndian);
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(h.data()), 1024);
    std::vector<char> ext(std::size_t(s.nsymbt), 'x');
    out.write(ext.data(), std::streamsize(ext.size()));
    out.write(reinterpret_cast<const char*>(data.data()), std::streamsize(data.size() - std::size_t(s.truncateDataBy)));
}

} // namespace myomesh::test
