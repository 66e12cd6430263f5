#pragma once
/// \file network_warnings.h
/// Plausibility checks of a curve skeleton's network statistics.
#include "core/warnings.h"
#include "skeleton/skeleton_statistics.h"

#include <string>

namespace myomesh {

/// Tube length per volume (um per um^3) above which a T-tubule network is doubtful. T-tubules
/// run along every Z-disk (1.8-2 um apart) with transverse elements about every 0.5 um and
/// some axial ones: about 1-2 um of tube per um^3 of cell. The LM phantom has 0.63.
inline constexpr double kMaxNetworkLengthPerVolume = 3.0;

/// The plausibility warnings of a network.
/// \param summary         summarizeSkeleton's result
/// \param fieldVolumeNm3  the volume of the field the skeleton was taken from (the mask's
///                        index box times the voxel volume)
/// \param subject         what the warnings name (the mask's file)
Warnings networkWarnings(const SkeletonSummary& summary, double fieldVolumeNm3, const std::string& subject);

} // namespace myomesh
