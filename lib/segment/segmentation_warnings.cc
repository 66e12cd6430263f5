#include "segment/segmentation_warnings.h"

#include <openvdb/tools/LevelSetUtil.h>

#include <algorithm>
#include <cstdio>
#include <functional>

namespace myomesh {

namespace {

std::string percent(double fraction)
{
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.1f %%", 100.0 * fraction);
    return buffer;
}

/// A class that takes too much of the field, or nothing of it.
void checkClassShares(const SegmentationResult& result, std::uint64_t imageVoxels, const SegmentationPlausibility& limits,
                      Warnings& warnings)
{
    for (const SegmentClassStats& c : result.classes) {
        if (c.name == "background") continue;
        if (c.voxels == 0) {
            warnings.push_back({c.name, "no voxel was labelled " + c.name + " (" + std::to_string(c.seeds) +
                                            " seeds): check the class's thresholds or intensity range against the image"});
            continue;
        }
        const double share = imageVoxels ? double(c.voxels) / double(imageVoxels) : 0.0;
        if (share > limits.maxObjectFraction)
            warnings.push_back({c.name, c.name + " is " + percent(share) + " of the image (plausible: up to " +
                                            percent(limits.maxObjectFraction) +
                                            "): the thresholds or the pre-processing took background for it, or the "
                                            "image is not what the recipe expects; look at the labels over the image, and "
                                            "try weaker contrast enhancement (preprocess --rate) or explicit thresholds"});
    }
}

/// A class in many pieces, or mostly specks: noise labelled as the class.
void checkPieces(const SegmentationResult& result, const SegmentationPlausibility& limits, Warnings& warnings)
{
    if (limits.piecesClass.empty() || !result.labels) return;
    const auto c = std::find_if(result.classes.begin(), result.classes.end(),
                                [&](const SegmentClassStats& s) { return s.name == limits.piecesClass; });
    if (c == result.classes.end() || c->voxels == 0) return;
    const std::vector<std::uint64_t> pieces = labelPieceSizes(*result.labels, c->label);
    // A few voxel-sized crumbs at a sheet's rim are normal; what matters is how much of the
    // class the specks hold, and how many pieces are larger than specks.
    std::uint64_t speckVoxels = 0, specks = 0;
    for (std::uint64_t n : pieces)
        if (n < limits.speckVoxels) {
            speckVoxels += n;
            ++specks;
        }
    const std::size_t large = pieces.size() - specks;
    const double speckShare = double(speckVoxels) / double(c->voxels);
    if (large > limits.maxPieces || speckShare > limits.maxSpeckShare)
        warnings.push_back({c->name, c->name + " is in " + std::to_string(large) + " pieces of " +
                                         std::to_string(limits.speckVoxels) + " voxels or more (plausible: up to " +
                                         std::to_string(limits.maxPieces) + ") and " + std::to_string(specks) +
                                         " specks that hold " + percent(speckShare) + " of it (plausible: up to " +
                                         percent(limits.maxSpeckShare) + "): noise or texture labelled " + c->name +
                                         "; smooth more (preprocess) or fit the thresholds to the raw image"});
}

} // namespace

std::vector<std::uint64_t> labelPieceSizes(const openvdb::Int32Grid& labels, int label)
{
    openvdb::BoolGrid mask(false);
    mask.setTransform(labels.transform().copy());
    {
        auto access = mask.getAccessor();
        for (auto v = labels.cbeginValueOn(); v; ++v)
            if (*v == label) {
                if (v.isVoxelValue()) access.setValueOn(v.getCoord(), true);
                else {
                    openvdb::CoordBBox box;
                    v.getBoundingBox(box);
                    mask.tree().fill(box, true, true);
                }
            }
    }
    std::vector<openvdb::BoolGrid::Ptr> segments;
    openvdb::tools::segmentActiveVoxels(mask, segments);
    std::vector<std::uint64_t> sizes;
    sizes.reserve(segments.size());
    for (const auto& s : segments) sizes.push_back(s->activeVoxelCount());
    std::sort(sizes.begin(), sizes.end(), std::greater<>());
    return sizes;
}

Warnings segmentationWarnings(const SegmentationResult& result, std::uint64_t imageVoxels,
                              const SegmentationPlausibility& limits)
{
    Warnings warnings;
    checkClassShares(result, imageVoxels, limits, warnings);
    checkPieces(result, limits, warnings);
    return warnings;
}

} // namespace myomesh
