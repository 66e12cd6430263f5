#pragma once
/// \file active_tiles.h
/// The active tiles of a tree (uniform regions above the leaf level, every voxel on) and the
/// 8^3 blocks they cover: the voxel sets of the skeleton stage hold tiles as full blocks.
#include <openvdb/openvdb.h>

#include <vector>

namespace myomesh {

/// Calls f(origin) for each 8^3 block of the tile \p box (whose corners are multiples of 8).
template <typename F>
void forEachBlockOf(const openvdb::CoordBBox& box, F&& f)
{
    for (int z = box.min().z(); z <= box.max().z(); z += 8)
        for (int y = box.min().y(); y <= box.max().y(); y += 8)
            for (int x = box.min().x(); x <= box.max().x(); x += 8) f(openvdb::Coord(x, y, z));
}

/// Appends the active tiles of \p tree to \p tiles and the origins of their blocks to
/// \p blockOrigins (visiting tiles only, not their voxels).
template <typename TreeT>
void collectActiveTiles(const TreeT& tree, std::vector<openvdb::CoordBBox>& tiles, std::vector<openvdb::Coord>& blockOrigins)
{
    auto it = tree.cbeginValueOn();
    it.setMaxDepth(it.getLeafDepth() - 1);
    for (; it; ++it) {
        if (it.isVoxelValue()) continue;
        openvdb::CoordBBox box;
        it.getBoundingBox(box);
        tiles.push_back(box);
        forEachBlockOf(box, [&](const openvdb::Coord& o) { blockOrigins.push_back(o); });
    }
}

} // namespace myomesh
