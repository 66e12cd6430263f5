#pragma once
/// \file segmentation_warnings.h
/// Plausibility checks of a segmentation: the numbers that say a result is doubtful even when
/// every step ran. A class that takes most of the field, a class that found nothing, and a
/// class that is mostly specks are what thresholds fitted to the wrong image model give
/// (a microtubule tomogram read as a dyad: 60 % "T-tubule" and a jSR of noise specks; a
/// yeast stack whose contrast enhancement lifted the cytoplasm: 28 % "network").
#include "core/warnings.h"
#include "segment/multi_seeded_fast_marching.h"

#include <cstdint>
#include <string>

namespace myomesh {

struct SegmentationPlausibility {
    /// A class other than "background" above this share of the image's voxels is doubtful.
    /// T-tubules are 1-4 % of a ventricular myocyte's volume; the blur of light microscopy
    /// widens them a few times (the LM phantom: 10 %). Lm default 0.2; a dyad tomogram,
    /// cropped around its T-tubule, 0.5.
    double maxObjectFraction = 0.2;
    /// The class whose connected pieces are counted ("" for none; the em-dyad recipe: "jsr",
    /// a few cisternae beside the T-tubule).
    std::string piecesClass;
    /// More pieces of speckVoxels or more than this, or specks (smaller pieces) holding more
    /// than maxSpeckShare of the class, are doubtful.
    std::size_t maxPieces = 8;
    std::uint64_t speckVoxels = 64;
    double maxSpeckShare = 0.2;
};

/// The plausibility warnings of \p result.
/// \param result       a segmentation: its labels grid and per-class statistics
/// \param imageVoxels  the voxels of the image it segmented (the fractions' denominator)
/// \param limits       what counts as doubtful
/// \returns one warning per doubtful class (subject: the class name), empty when none is
Warnings segmentationWarnings(const SegmentationResult& result, std::uint64_t imageVoxels,
                              const SegmentationPlausibility& limits = {});

/// The face-connected pieces of the voxels of \p label in \p labels, largest first (their
/// voxel counts).
std::vector<std::uint64_t> labelPieceSizes(const openvdb::Int32Grid& labels, int label);

} // namespace myomesh
