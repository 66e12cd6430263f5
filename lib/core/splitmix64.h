#pragma once
/// \file splitmix64.h
/// Steele, Lea and Flood's splitmix64 step: a bijective 64-bit mix, for counter-based random
/// numbers (the phantoms) and hashing (the slabs' jitter and coordinate keys).
#include <cstdint>

namespace myomesh {

inline std::uint64_t splitmix64(std::uint64_t x)
{
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}

} // namespace myomesh
