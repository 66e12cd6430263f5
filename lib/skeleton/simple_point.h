#pragma once
/// \file simple_point.h
/// Simple points of 26/6 digital topology (object 26-connected, background 6-connected)
/// and the end-point conditions of curve and surface thinning, on the 27-bit
/// neighbourhood word of a voxel: bit (dx+1) + 3 (dy+1) + 9 (dz+1), the centre is bit 13.
///
/// A voxel is simple (Bertrand and Malandain 1994) when its object 26-neighbours form
/// exactly one 26-component and its background 6-neighbours lie in exactly one 6-component
/// of the background within the 18-neighbourhood. The test is direct, not a lookup table:
/// the components are flood fills on the 27-bit word itself, each step a 26- (or 6-)
/// dilation done with shifts and masks, so a test is a few dozen integer operations
/// (about 20 ns), no table to build (a 2^26-entry table is 8 MiB and seconds of start-up)
/// and no cache misses.
#include <cstdint>

namespace myomesh {

/// True if the centre voxel of neighbourhood \p config is simple (the centre bit is ignored).
bool isSimplePoint(std::uint32_t config);

/// Curve end point: exactly one object 26-neighbour.
bool isCurveEndPoint(std::uint32_t config);

/// 2D isthmus (Bertrand and Couprie 2006): the background 6-neighbours lie in two or more
/// 6-components of the background within the 18-neighbourhood, i.e. the object is a sheet
/// one voxel thick here (with background on both sides). Surface thinning keeps every
/// point once it has been an isthmus, so sheets keep their extent. (The simpler surface
/// end condition, "an opposite pair of background 6-neighbours", also holds on the ridges
/// of a staircase face and grows fins: on the EM phantom's curved jSR it left 38% of the
/// skeleton more than a voxel off the mid-surface.)
bool isSurfaceIsthmus(std::uint32_t config);

/// Some opposite pair of 6-neighbours (x-1/x+1, y-1/y+1 or z-1/z+1) are both background:
/// the object is one voxel thick here along an axis (a thinness check for surface skeletons).
bool isThinAlongAnAxis(std::uint32_t config);

/// Number of object 26-neighbours.
int objectNeighbourCount(std::uint32_t config);

} // namespace myomesh
