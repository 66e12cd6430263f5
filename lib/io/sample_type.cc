#include "io/sample_type.h"

#include "core/error.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>

namespace myomesh {

std::size_t sampleBytes(SampleType t)
{
    switch (t) {
    case SampleType::Int8: case SampleType::UInt8: return 1;
    case SampleType::Int16: case SampleType::UInt16: case SampleType::Float16: return 2;
    case SampleType::Int32: case SampleType::UInt32: case SampleType::Float32: return 4;
    case SampleType::Float64: return 8;
    }
    return 0;
}

std::string sampleTypeName(SampleType t)
{
    switch (t) {
    case SampleType::Int8: return "int8";
    case SampleType::UInt8: return "uint8";
    case SampleType::Int16: return "int16";
    case SampleType::UInt16: return "uint16";
    case SampleType::Int32: return "int32";
    case SampleType::UInt32: return "uint32";
    case SampleType::Float16: return "float16";
    case SampleType::Float32: return "float32";
    case SampleType::Float64: return "float64";
    }
    return "?";
}

SampleType parseSampleType(const std::string& name)
{
    for (SampleType t : {SampleType::Int8, SampleType::UInt8, SampleType::Int16, SampleType::UInt16, SampleType::Int32,
                         SampleType::UInt32, SampleType::Float16, SampleType::Float32, SampleType::Float64})
        if (name == sampleTypeName(t)) return t;
    if (name == "float") return SampleType::Float32;
    if (name == "double") return SampleType::Float64;
    throw Error("--dtype", "unknown sample type '" + name +
                "' (expected int8, uint8, int16, uint16, int32, uint32, float16, float32 or float64)");
}

bool isFloatSample(SampleType t)
{
    return t == SampleType::Float16 || t == SampleType::Float32 || t == SampleType::Float64;
}

bool hostIsLittleEndian()
{
    const std::uint16_t one = 1;
    unsigned char c;
    std::memcpy(&c, &one, 1);
    return c == 1;
}

float halfToFloat(std::uint16_t h)
{
    const std::uint32_t sign = std::uint32_t(h & 0x8000u) << 16;
    const std::uint32_t exponent = (h >> 10) & 0x1fu;
    std::uint32_t mantissa = h & 0x3ffu;
    std::uint32_t bits;
    if (exponent == 0) {
        if (mantissa == 0) {
            bits = sign;
        } else { // subnormal: normalise
            int e = -1;
            do { ++e; mantissa <<= 1; } while ((mantissa & 0x400u) == 0);
            bits = sign | (std::uint32_t(127 - 15 - e) << 23) | ((mantissa & 0x3ffu) << 13);
        }
    } else if (exponent == 31) {
        bits = sign | 0x7f800000u | (mantissa << 13);
    } else {
        bits = sign | ((exponent + 127 - 15) << 23) | (mantissa << 13);
    }
    float f;
    std::memcpy(&f, &bits, 4);
    return f;
}

std::uint16_t floatToHalf(float f)
{
    std::uint32_t x;
    std::memcpy(&x, &f, 4);
    const std::uint16_t sign = std::uint16_t((x >> 16) & 0x8000u);
    const std::uint32_t absx = x & 0x7fffffffu;
    if (absx >= 0x7f800000u) return std::uint16_t(sign | 0x7c00u | (absx > 0x7f800000u ? 0x200u : 0u));
    if (absx >= 0x477ff000u) return std::uint16_t(sign | 0x7c00u); // overflow to infinity
    if (absx < 0x38800000u) { // zero or subnormal in half: units of 2^-24, exact product
        float a;
        std::memcpy(&a, &absx, 4);
        return std::uint16_t(sign | std::uint16_t(std::nearbyint(a * 16777216.0f)));
    }
    std::uint32_t r = ((absx >> 13) - (112u << 10));
    const std::uint32_t rem = absx & 0x1fffu;
    if (rem > 0x1000u || (rem == 0x1000u && (r & 1u))) ++r;
    return std::uint16_t(sign | r);
}

namespace {

template <typename S>
inline S loadSample(const unsigned char* p, bool swap)
{
    unsigned char b[sizeof(S)];
    if (swap) {
        for (std::size_t i = 0; i < sizeof(S); ++i) b[i] = p[sizeof(S) - 1 - i];
    } else {
        std::memcpy(b, p, sizeof(S));
    }
    S s;
    std::memcpy(&s, b, sizeof(S));
    return s;
}

/// Whether floating-point sample \p s converts to T without undefined behaviour: finite,
/// and within T's range when T is narrower (float from double, int32 from a float).
template <typename T, typename S>
inline bool representable(S s)
{
    if (!std::isfinite(s)) return false;
    if constexpr (std::is_same_v<T, bool>) return true;
    else if constexpr (std::is_integral_v<T>)
        return s > double(std::numeric_limits<T>::min()) - 1.0 && s < double(std::numeric_limits<T>::max()) + 1.0;
    else return double(s) >= -double(std::numeric_limits<T>::max()) && double(s) <= double(std::numeric_limits<T>::max());
}

template <typename T, typename S>
std::size_t decodeAs(const unsigned char* bytes, bool swap, std::size_t count, T* out)
{
    std::size_t firstBad = count;
    for (std::size_t i = 0; i < count; ++i) {
        const S s = loadSample<S>(bytes + i * sizeof(S), swap);
        if constexpr (std::is_floating_point_v<S>) {
            if (!representable<T>(s)) {
                if (firstBad == count) firstBad = i;
                out[i] = T(0);
                continue;
            }
        }
        if constexpr (std::is_same_v<T, bool>) out[i] = (s != S(0));
        else out[i] = static_cast<T>(s);
    }
    return firstBad;
}

} // namespace

template <typename T>
std::size_t decodeSamples(const unsigned char* bytes, SampleType type, bool swap, std::size_t count, T* out)
{
    switch (type) {
    case SampleType::Int8: return decodeAs<T, std::int8_t>(bytes, swap, count, out);
    case SampleType::UInt8: return decodeAs<T, std::uint8_t>(bytes, swap, count, out);
    case SampleType::Int16: return decodeAs<T, std::int16_t>(bytes, swap, count, out);
    case SampleType::UInt16: return decodeAs<T, std::uint16_t>(bytes, swap, count, out);
    case SampleType::Int32: return decodeAs<T, std::int32_t>(bytes, swap, count, out);
    case SampleType::UInt32: return decodeAs<T, std::uint32_t>(bytes, swap, count, out);
    case SampleType::Float32: return decodeAs<T, float>(bytes, swap, count, out);
    case SampleType::Float64: return decodeAs<T, double>(bytes, swap, count, out);
    case SampleType::Float16: {
        std::size_t firstBad = count;
        for (std::size_t i = 0; i < count; ++i) {
            const float f = halfToFloat(loadSample<std::uint16_t>(bytes + 2 * i, swap));
            if (!representable<T>(f)) {
                if (firstBad == count) firstBad = i;
                out[i] = T(0);
                continue;
            }
            if constexpr (std::is_same_v<T, bool>) out[i] = (f != 0.0f);
            else out[i] = static_cast<T>(f);
        }
        return firstBad;
    }
    }
    return count;
}

template std::size_t decodeSamples<float>(const unsigned char*, SampleType, bool, std::size_t, float*);
template std::size_t decodeSamples<std::int32_t>(const unsigned char*, SampleType, bool, std::size_t, std::int32_t*);
template std::size_t decodeSamples<bool>(const unsigned char*, SampleType, bool, std::size_t, bool*);

} // namespace myomesh
