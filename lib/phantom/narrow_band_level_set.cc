/// \file narrow_band_level_set.cc
/// The phantoms' narrow-band level sets: the analytic distances' band, the rest inactive
/// at +-background.
#include "phantom/narrow_band_level_set.h"
#include "phantom/phantom.h"

#include "core/error.h"
#include "core/volume.h"

#include <openvdb/tools/Prune.h>
#include <openvdb/tree/LeafManager.h>

#include <algorithm>
#include <cmath>

namespace myomesh {
namespace phantom_detail {

openvdb::FloatGrid::Ptr narrowBandLevelSet(const openvdb::FloatGrid& field)
{
    using TreeT = openvdb::FloatTree;
    const std::string name = field.getName();
    const openvdb::CoordBBox box = volumeIndexBox(field);
    // Anisotropic voxels (an lm stack's z steps): the half-width counts the coarsest axis's.
    const openvdb::Vec3d size = voxelSizeNm(field);
    const double voxel = std::max({size.x(), size.y(), size.z()}), halfWidth = double(field.background()) / voxel;
    if (!(std::lround(halfWidth) >= 1) || std::abs(halfWidth - double(std::lround(halfWidth))) > 1e-4)
        throw Error(name, "background " + std::to_string(field.background()) +
                              " nm is not a whole number of voxels: not a level set's half-width");
    if (box.empty()) throw Error(name, "empty signed distance grid");

    openvdb::FloatGrid::Ptr levelSet = field.deepCopy();
    const float background = levelSet->background();
    // Tiles (uniform regions) are outside the band unless the field is below the background there.
    for (auto tile = levelSet->tree().beginValueOn(); tile; ++tile)
        if (!tile.isVoxelValue() && std::abs(*tile) >= background) tile.setActiveState(false);
    openvdb::tree::LeafManager<TreeT>(levelSet->tree()).foreach([&](TreeT::LeafNodeType& leaf, std::size_t) {
        for (openvdb::Index n = 0; n < TreeT::LeafNodeType::SIZE; ++n) {
            const float d = leaf.getValue(n);
            const bool inBand = leaf.isValueOn(n) && std::abs(d) < background && box.isInside(leaf.offsetToGlobalCoord(n));
            if (!inBand) leaf.setValueOff(n, std::copysign(background, d));
        }
    });
    // Inactive tiles too are +-background: a level set holds nothing else outside its band.
    for (auto tile = levelSet->tree().beginValueOff(); tile; ++tile)
        if (!tile.isVoxelValue()) tile.setValue(std::copysign(background, *tile));
    openvdb::tools::pruneLevelSet(levelSet->tree());
    levelSet->setGridClass(openvdb::GRID_LEVEL_SET);
    setVolumeIndexBox(*levelSet, box);
    return levelSet;
}

} // namespace phantom_detail

std::vector<openvdb::FloatGrid::Ptr> signedDistanceLevelSets(const Phantom& phantom)
{
    std::vector<openvdb::FloatGrid::Ptr> levelSets;
    for (const openvdb::FloatGrid::Ptr& field : phantom.signedDistances)
        levelSets.push_back(phantom_detail::narrowBandLevelSet(*field));
    return levelSets;
}

} // namespace myomesh
