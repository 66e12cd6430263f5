#pragma once
/// \file blur_model_fit.h
/// The em-dyad thresholds fitted to a blurred-label model of the linear image
/// (docs/segmentation.md, "Thresholds fitted to the image").
///
/// A tomogram is, to first order, piecewise-constant class levels blurred by the point
/// spread function plus noise: I = G_sigma * (mu_B + (mu_T - mu_B) 1_T + (mu_J - mu_B) 1_J) + n.
/// The pre-processed image the march runs on is not linear in that model (the contrast
/// enhancement and the edge-preserving filters move edges), so a threshold half-way between
/// its class means is not where the edge is. Here the two thresholds that place the
/// T-tubule / background and jSR / background boundaries in the pre-processed image are the
/// ones whose segmentation, rendered through the model, best matches the linear image (the
/// input before pre-processing) in the least-squares sense (maximum likelihood under white
/// Gaussian noise). The levels and sigma are fitted too, so nothing is set by hand.
#include <openvdb/openvdb.h>

#include <cstdint>
#include <limits>

namespace myomesh {

struct BlurModelFitOptions {
    /// Gaussian PSF sigma in nm; NaN: fitted (golden-section search in [0.25, 3] voxels of
    /// the smallest voxel size).
    double psfSigmaNm = std::numeric_limits<double>::quiet_NaN();
    /// How far (voxels, 6-connected) a boundary may move from the march's: the band whose
    /// voxels the thresholds re-decide.
    int bandVoxels = 2;
    /// Rounds of (T-tubule threshold, jSR threshold) coordinate descent. With the levels
    /// fitted for every labelling the two hardly interact: a second round moves the volumes
    /// by less than 0.05 % on the EM phantom.
    int rounds = 1;
};

/// What the march found and where each threshold may go, in the segmented image's units.
struct BlurModelFitInput {
    double ttubuleMax = 0.0;  ///< the march's T-tubule threshold (I <= it)
    double jsrMin = 0.0;      ///< the jSR's lower threshold (kept)
    double jsrMax = 0.0;      ///< the march's jSR threshold (I < it)
    double ttubuleLo = 0.0, ttubuleHi = 0.0; ///< the T-tubule threshold is searched in [lo, hi]
    double jsrLo = 0.0, jsrHi = 0.0;         ///< the jSR threshold in [lo, hi]
};

struct BlurModelFitResult {
    bool fitted = false;        ///< false: nothing to fit (no T-tubule voxel); thresholds unchanged
    double psfSigmaNm = 0.0;    ///< sigma used (fitted or given)
    double background = 0.0, ttubule = 0.0, jsr = 0.0; ///< class levels in the linear image
    double ttubuleMax = 0.0, jsrMax = 0.0;              ///< fitted thresholds (segmented image's units)
    double rmsBefore = 0.0, rmsAfter = 0.0; ///< rms model residual with the march's and the fitted thresholds
    std::uint64_t fitVoxels = 0;  ///< voxels of the fit region (within bandVoxels + 6 of the classes)
    double seconds = 0.0;
};

/// Fits the T-tubule and jSR thresholds of \p image (the image the march ran on) to the
/// blurred-label model of \p linear (the same voxels before pre-processing: same transform
/// and index space). \p labels: the march's labels, 1 = T-tubule, 2 = jSR, anything else
/// background. Within the band (bandVoxels of each class) a voxel is T-tubule when
/// image <= ttubuleMax, else jSR when jsrMin <= image < jsrMax; outside it keeps its class
/// (band voxels of the other class excepted). The model's levels are a least-squares fit
/// for each labelling; each threshold is found by adding the band voxels in the order of
/// their intensity and updating the residual exactly (a sweep), the minimum taken from a
/// parabola fitted to the residual over half an interface layer around the smallest value.
/// The PSF sigma, when not given, is the one that best fits the march's labels on the
/// T-tubule's edge away from the jSR (farther than 6 voxels). Works on a dense copy of the
/// classes' bounding box plus a margin (about 30 bytes a voxel); the blurs are parallel over
/// z slices, everything else sequential, so the result is the same for any thread count.
/// Errors: myomesh::Error when \p linear has another voxel size than \p image.
/// Errors (myomesh::Error "--fit-image") when \p linear is not on the voxels of \p image
/// (voxel size, origin).
void checkFitImage(const openvdb::FloatGrid& image, const openvdb::FloatGrid& linear);

BlurModelFitResult fitThresholdsToBlurModel(const openvdb::FloatGrid& image, const openvdb::FloatGrid& linear,
                                            const openvdb::Int32Grid& labels, const BlurModelFitInput& input,
                                            const BlurModelFitOptions& options = {});

} // namespace myomesh
