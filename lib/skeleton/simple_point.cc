#include "skeleton/simple_point.h"

namespace myomesh {
namespace {

constexpr std::uint32_t kAll = (1u << 27) - 1;
constexpr std::uint32_t kCentre = 1u << 13;

// Bits of the 3x3x3 word whose x (y, z) coordinate is 0 or 2.
constexpr std::uint32_t axisPlane(int axis, int value)
{
    std::uint32_t m = 0;
    for (int b = 0; b < 27; ++b) {
        const int coord[3] = {b % 3, b / 3 % 3, b / 9};
        if (coord[axis] == value) m |= 1u << b;
    }
    return m;
}
constexpr std::uint32_t kX0 = axisPlane(0, 0), kX2 = axisPlane(0, 2);
constexpr std::uint32_t kY0 = axisPlane(1, 0), kY2 = axisPlane(1, 2);
constexpr std::uint32_t kZ0 = axisPlane(2, 0), kZ2 = axisPlane(2, 2);

// The 18-neighbourhood without the centre: every bit with at most two non-central coordinates.
constexpr std::uint32_t n18()
{
    std::uint32_t m = 0;
    for (int b = 0; b < 27; ++b) {
        const int off = (b % 3 != 1) + (b / 3 % 3 != 1) + (b / 9 != 1);
        if (off >= 1 && off <= 2) m |= 1u << b;
    }
    return m;
}
constexpr std::uint32_t kN18 = n18();
constexpr std::uint32_t kN6 = (1u << 4) | (1u << 10) | (1u << 12) | (1u << 14) | (1u << 16) | (1u << 22);

inline std::uint32_t shiftX(std::uint32_t m) { return ((m & ~kX2) << 1) | ((m & ~kX0) >> 1); }
inline std::uint32_t shiftY(std::uint32_t m) { return ((m & ~kY2) << 3) | ((m & ~kY0) >> 3); }
inline std::uint32_t shiftZ(std::uint32_t m) { return ((m & ~kZ2) << 9) | ((m & ~kZ0) >> 9); }

inline std::uint32_t dilate26(std::uint32_t m)
{
    m |= shiftX(m);
    m |= shiftY(m);
    return m | shiftZ(m);
}
inline std::uint32_t dilate6(std::uint32_t m) { return m | shiftX(m) | shiftY(m) | shiftZ(m); }

inline std::uint32_t lowestBit(std::uint32_t m) { return m & (~m + 1); }

} // namespace

bool isSimplePoint(std::uint32_t config)
{
    const std::uint32_t object = config & kAll & ~kCentre;
    if (!object) return false; // isolated point
    // One 26-component of object neighbours (the centre is not in `object`, so fills
    // never pass through it).
    std::uint32_t component = lowestBit(object);
    for (;;) {
        const std::uint32_t grown = dilate26(component) & object;
        if (grown == component) break;
        component = grown;
    }
    if (component != object) return false;
    // One 6-component of the background within N18 holding every background 6-neighbour.
    const std::uint32_t background = ~config & kN18;
    const std::uint32_t background6 = background & kN6;
    if (!background6) return false; // interior point
    component = lowestBit(background6);
    for (;;) {
        const std::uint32_t grown = dilate6(component) & background;
        if (grown == component) break;
        component = grown;
    }
    return (component & background6) == background6;
}

int objectNeighbourCount(std::uint32_t config)
{
    std::uint32_t x = config & kAll & ~kCentre;
    int n = 0;
    for (; x; x &= x - 1) ++n; // few bits: cheaper than the libgcc popcount of baseline x86-64
    return n;
}

bool isCurveEndPoint(std::uint32_t config) { return objectNeighbourCount(config) == 1; }

bool isSurfaceIsthmus(std::uint32_t config)
{
    const std::uint32_t background = ~config & kN18;
    const std::uint32_t background6 = background & kN6;
    if (!background6) return false;
    std::uint32_t component = lowestBit(background6);
    for (;;) {
        const std::uint32_t grown = dilate6(component) & background;
        if (grown == component) break;
        component = grown;
    }
    return (component & background6) != background6;
}

bool isThinAlongAnAxis(std::uint32_t config)
{
    const bool xPair = !(config & (1u << 12)) && !(config & (1u << 14));
    const bool yPair = !(config & (1u << 10)) && !(config & (1u << 16));
    const bool zPair = !(config & (1u << 4)) && !(config & (1u << 22));
    return xPair || yPair || zPair;
}

} // namespace myomesh
