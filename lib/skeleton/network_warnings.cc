#include "skeleton/network_warnings.h"

#include <cstdio>

namespace myomesh {

Warnings networkWarnings(const SkeletonSummary& summary, double fieldVolumeNm3, const std::string& subject)
{
    Warnings warnings;
    if (summary.branches == 0) {
        warnings.push_back({subject, "the skeleton has no branch: the segmentation holds no tube network"});
        return warnings;
    }
    if (fieldVolumeNm3 > 0.0) {
        const double density = (summary.totalLengthNm * 1e-3) / (fieldVolumeNm3 * 1e-9); // um / um^3
        if (density > kMaxNetworkLengthPerVolume) {
            char text[256];
            std::snprintf(text, sizeof text,
                          "%.4g um of network in %.4g um^3 is %.3g um per um^3 (a T-tubule network has about 1-2, "
                          "plausible up to %.3g): the segmentation holds more than tubes; check its foreground share",
                          summary.totalLengthNm * 1e-3, fieldVolumeNm3 * 1e-9, density, kMaxNetworkLengthPerVolume);
            warnings.push_back({subject, text});
        }
    }
    return warnings;
}

} // namespace myomesh
