#pragma once
/// \file segment_em_dyad.h
/// Segmentation recipes built on automatic seeds and multi-seeded fast marching:
/// - segmentWithAutomaticSeeds: one pass, seeds classified into intensity classes
///   (`segment --auto-seeds`);
/// - segmentEmDyad: the paper's two-pass recipe for a T-tubule and its jSR in an electron
///   tomogram (section 2.3, Fig. 1; `segment --preset em-dyad`).
#include "segment/blur_model_fit.h"
#include "segment/multi_seeded_fast_marching.h"
#include "segment/seeds.h"

#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace myomesh {

struct AutomaticSegmentationOptions {
    DetectSeedsOptions seeds;
    /// Class names, dark to bright; labels 1, 2, ... in this order.
    std::vector<std::string> classNames = {"background", "object"};
    /// names.size() - 1 ascending thresholds; empty: automatic (multi-level Otsu).
    std::vector<double> thresholds;
    FastMarchingOptions marching;
};

struct AutomaticSegmentationResult {
    SegmentationResult segmentation;
    std::vector<Seed> seeds;                 ///< the classified automatic seeds
    IntensityClassification classification;  ///< seed thresholds (and class means when automatic)
    std::vector<SegmentClass> classes;       ///< the classes marched, with their growth ranges
};

/// One pass: detectSeeds, classifySeedsByIntensity into the named classes, then
/// multiSeededFastMarching. Class i grows over the intensities between the growth
/// thresholds g_{i-1} and g_i (open-ended for the darkest and brightest class): with
/// automatic thresholds g_i is the midpoint of the Otsu means of classes i and i+1 (where a
/// blurred edge between the two sits), with given thresholds g_i = t_i.
template <typename GridT>
AutomaticSegmentationResult segmentWithAutomaticSeeds(const GridT& image, const AutomaticSegmentationOptions& options = {});

extern template AutomaticSegmentationResult segmentWithAutomaticSeeds<openvdb::FloatGrid>(
    const openvdb::FloatGrid&, const AutomaticSegmentationOptions&);

struct EmDyadOptions {
    DetectSeedsOptions seeds;
    /// The march of all three passes. Voxels where two classes meet are class voxels by
    /// default here, so that the jSR sheet (4-5 voxels thick) keeps its contact layers.
    FastMarchingOptions marching = [] {
        FastMarchingOptions m;
        m.contact = ContactVoxels::Class;
        return m;
    }();
    double jsrDistanceNm = 45.0; ///< seeds outside but within this of the T-tubule become jSR
    /// Intensity thresholds; NaN = automatic from the 3-level Otsu of the image (thresholds
    /// t0 < t1, class means m0 < m1 < m2: T-tubule, SR and edges, background) and the SR
    /// level s (the median intensity of the jSR seeds of pass 2 in [t0, t1): the SR's own
    /// minima; m1 when there are none):
    double ttubuleSeedMax = std::numeric_limits<double>::quiet_NaN(); ///< seeds below it are T-tubule seeds (auto: t0)
    double ttubuleMax = std::numeric_limits<double>::quiet_NaN();     ///< T-tubule grows over I <= it (auto: (m0 + m2) / 2)
    double jsrMin = std::numeric_limits<double>::quiet_NaN();         ///< jSR grows over [jsrMin, jsrMax]: auto (m0 + s) / 2,
    double jsrMax = std::numeric_limits<double>::quiet_NaN();         ///<   (s + m2) / 2; the background over I >= jsrMax
    /// Manual seeds with classes `ttubule`, `jsr` or `background`, added to the automatic
    /// ones and never reclassified (the paper's fix for an SR island: a seed of its own).
    /// In the first pass jSR seeds compete as background.
    std::vector<Seed> extraSeeds;
    /// The linear image: the same voxels before pre-processing (the tomogram as read). When
    /// given, the automatic T-tubule and jSR thresholds (ttubuleMax, jsrMax) are fitted to it
    /// after pass 3 (fitThresholdsToBlurModel: the thresholds whose labels, blurred by the
    /// fitted PSF, best match it) and pass 3 is marched again with them. Not owned.
    const openvdb::FloatGrid* fitImage = nullptr;
    BlurModelFitOptions blurFit;
};

struct EmDyadResult {
    /// The final segmentation: labels 1 = ttubule, 2 = jsr, boundary voxels -1, -2. The
    /// background class's voxels (and its boundary voxels) are inactive (0). `classes` lists
    /// ttubule and jsr only; the background's stats are in `background`.
    SegmentationResult segmentation;
    SegmentClassStats background;
    std::vector<Seed> seeds;             ///< all seeds of the third pass with their final classes
    OtsuThresholds otsu;                 ///< the 3-level Otsu of the image (when any threshold is automatic)
    double ttubuleSeedMax = 0.0, ttubuleMax = 0.0, jsrMin = 0.0, jsrMax = 0.0; ///< thresholds used
    double srLevel = 0.0;                ///< the SR level s (automatic thresholds only)
    /// The thresholds of the rule above, before the fit (equal to ttubuleMax, jsrMax without one).
    double ruleTtubuleMax = 0.0, ruleJsrMax = 0.0;
    BlurModelFitResult blurFit;          ///< the fit (fitted = false without options.fitImage)
    std::uint64_t firstPassTtubuleVoxels = 0;
    std::size_t automaticSeeds = 0;
    double seconds = 0.0;                ///< wall time of the whole recipe
};

/// The paper's two-pass recipe:
/// 1. automatic seeds (detectSeeds, minima and maxima); those darker than ttubuleSeedMax are
///    `ttubule`, the others `background`; march the two classes (T-tubule over I <= ttubuleMax,
///    background unrestricted);
/// 2. seeds inside the T-tubule of pass 1 become `ttubule`; the others within jsrDistanceNm of
///    it become `jsr`, the rest `background` (classifySeedsByDistance);
/// 3. march the three classes together (labels 1, 2 and 3; T-tubule over I <= ttubuleMax,
///    jSR over [jsrMin, jsrMax], background over I >= jsrMax, so that it does not take the
///    blurred edges of the darker classes, the fronts compete where the ranges overlap) and
///    drop the background class from the labels;
/// 4. with options.fitImage: fit ttubuleMax and jsrMax (those that are automatic) to the
///    linear image's blurred-label model and march pass 3 again with them.
/// The voxel size comes from the image's transform. The image may be pre-processed or not;
/// on a noisy tomogram denoise first (bilateral filter).
template <typename GridT>
EmDyadResult segmentEmDyad(const GridT& image, const EmDyadOptions& options = {});

extern template EmDyadResult segmentEmDyad<openvdb::FloatGrid>(const openvdb::FloatGrid&, const EmDyadOptions&);

} // namespace myomesh
