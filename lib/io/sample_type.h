#pragma once
/// \file sample_type.h
/// Sample types of volume files and their decoding into grid values.
#include <cstddef>
#include <cstdint>
#include <string>

namespace myomesh {

enum class SampleType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float16, Float32, Float64 };

std::size_t sampleBytes(SampleType t);
/// "int8", "uint8", ..., "float32", "float64".
std::string sampleTypeName(SampleType t);
/// Parses a name as written by sampleTypeName (also "float" = float32); throws Error on others.
SampleType parseSampleType(const std::string& name);
bool isFloatSample(SampleType t);

/// True on little-endian machines.
bool hostIsLittleEndian();

/// Decodes \p count samples of type \p type from \p bytes (byte-swapped when \p swap)
/// into \p out. Returns the index of the first sample that T cannot hold (NaN, Inf, or
/// a float beyond T's range; written as 0), or count when all are representable
/// (integer samples always are).
template <typename T>
std::size_t decodeSamples(const unsigned char* bytes, SampleType type, bool swap, std::size_t count, T* out);

/// IEEE 754 half to float.
float halfToFloat(std::uint16_t h);
/// Float to IEEE 754 half, round to nearest even.
std::uint16_t floatToHalf(float f);

} // namespace myomesh
