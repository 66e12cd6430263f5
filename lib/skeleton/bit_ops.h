#pragma once
/// \file bit_ops.h
/// Private to lib/skeleton: bit operations on 8^3 blocks of voxels held as eight 64-bit words.
#include <cstdint>

namespace myomesh::skeleton_detail {

/// Bits set in \p x. SWAR, not __builtin_popcountll: the build targets baseline x86-64,
/// where the builtin is a libgcc call several times slower.
inline int popcount64(std::uint64_t x)
{
    x -= (x >> 1) & 0x5555555555555555ULL;
    x = (x & 0x3333333333333333ULL) + ((x >> 2) & 0x3333333333333333ULL);
    x = (x + (x >> 4)) & 0x0F0F0F0F0F0F0F0FULL;
    return int((x * 0x0101010101010101ULL) >> 56);
}

/// Transpose of an 8x8 bit matrix, byte i = row i, bit j = column j (Hacker's Delight 7-3).
inline std::uint64_t transpose8x8(std::uint64_t x)
{
    std::uint64_t t = (x ^ (x >> 7)) & 0x00AA00AA00AA00AAULL;
    x ^= t ^ (t << 7);
    t = (x ^ (x >> 14)) & 0x0000CCCC0000CCCCULL;
    x ^= t ^ (t << 14);
    t = (x ^ (x >> 28)) & 0x00000000F0F0F0F0ULL;
    return x ^ t ^ (t << 28);
}

/// Swaps the first and last axes of a block: in[a] bit 8 y + b becomes out[b] bit 8 y + a.
/// OpenVDB leaf masks are x-major (word x: bit 8 y + z); the skeleton code's blocks are
/// z-major (word z: bit 8 y + x); the same function converts both ways.
inline void transposeXZ(const std::uint64_t in[8], std::uint64_t out[8])
{
    for (int b = 0; b < 8; ++b) out[b] = 0;
    for (int y = 0; y < 8; ++y) {
        std::uint64_t m = 0;
        for (int a = 0; a < 8; ++a) m |= ((in[a] >> (8 * y)) & 0xFF) << (8 * a);
        if (!m) continue;
        m = transpose8x8(m);
        for (int b = 0; b < 8; ++b) out[b] |= ((m >> (8 * b)) & 0xFF) << (8 * y);
    }
}

} // namespace myomesh::skeleton_detail
