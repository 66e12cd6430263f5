#pragma once
/// \file betti_numbers.h
/// Betti numbers of a voxel object in 26/6 topology, i.e. of the union of the object's
/// closed unit cubes: b0 = components (26-connected), b2 = cavities (6-components of the
/// background that do not reach outside the object's bounding box), b1 = tunnels,
/// b1 = b0 + b2 - chi with chi the Euler characteristic of the cubical complex
/// (vertices - edges + faces - cubes of the union, each counted once).
///
/// Cost: b0 and chi follow the active voxels; b2 visits the background voxels of the 8^3
/// blocks that hold object voxels plus one node per empty block of the padded bounding box.
#include <openvdb/openvdb.h>

#include <array>
#include <cstdint>

namespace myomesh {

struct BettiNumbers {
    std::int64_t b0 = 0, b1 = 0, b2 = 0;
    std::int64_t eulerCharacteristic = 0;
    std::array<std::int64_t, 3> asArray() const { return {b0, b1, b2}; }
    bool operator==(const BettiNumbers& o) const { return b0 == o.b0 && b1 == o.b1 && b2 == o.b2; }
};

/// Betti numbers of the active voxels of \p object (values are ignored).
BettiNumbers computeBettiNumbers(const openvdb::BoolGrid& object);

/// Euler characteristic of the union of closed cubes of the active voxels.
std::int64_t eulerCharacteristic(const openvdb::BoolGrid& object);

} // namespace myomesh
