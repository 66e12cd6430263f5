#include "segment/segment_em_dyad.h"

#include "core/error.h"

#include <openvdb/tools/Prune.h>

#include <algorithm>
#include <chrono>

namespace myomesh {

using openvdb::Int32Grid;

template <typename GridT>
AutomaticSegmentationResult segmentWithAutomaticSeeds(const GridT& image, const AutomaticSegmentationOptions& options)
{
    AutomaticSegmentationResult result;
    result.seeds = detectSeeds(image, options.seeds);
    result.classification = classifySeedsByIntensity(result.seeds, image, options.classNames, options.thresholds);
    const auto& c = result.classification;
    const std::size_t k = options.classNames.size();
    std::vector<double> growth(k - 1);
    for (std::size_t i = 0; i + 1 < k; ++i)
        growth[i] = c.automatic ? 0.5 * (c.means[i] + c.means[i + 1]) : c.thresholds[i];
    for (std::size_t i = 0; i < k; ++i) {
        SegmentClass s;
        s.name = options.classNames[i];
        s.label = int(i + 1);
        if (i > 0) s.minIntensity = growth[i - 1];
        if (i + 1 < k) s.maxIntensity = growth[i];
        result.classes.push_back(s);
    }
    // A class that got no seed is simply absent from the march.
    result.segmentation = multiSeededFastMarching(image, result.seeds, result.classes, options.marching);
    return result;
}

template AutomaticSegmentationResult segmentWithAutomaticSeeds<openvdb::FloatGrid>(const openvdb::FloatGrid&,
                                                                                   const AutomaticSegmentationOptions&);

template <typename GridT>
EmDyadResult segmentEmDyad(const GridT& image, const EmDyadOptions& options)
{
    const auto start = std::chrono::steady_clock::now();
    EmDyadResult result;
    for (const Seed& s : options.extraSeeds)
        if (s.className != "ttubule" && s.className != "jsr" && s.className != "background")
            throw Error(options.marching.seedsSubject,
                        "unknown class '" + s.className + "' (classes: ttubule, jsr, background)");
    if (!(options.jsrDistanceNm >= 0.0)) throw Error("--jsr-distance", "must be >= 0");
    if (options.fitImage) checkFitImage(image, *options.fitImage);

    const bool anyAutomatic = std::isnan(options.ttubuleSeedMax) || std::isnan(options.ttubuleMax) ||
        std::isnan(options.jsrMin) || std::isnan(options.jsrMax);
    if (anyAutomatic) result.otsu = multiLevelOtsu(image, 3);
    const auto& m = result.otsu.means;
    auto pick = [&](double given, double automatic) { return std::isnan(given) ? automatic : given; };
    result.ttubuleSeedMax = pick(options.ttubuleSeedMax, anyAutomatic ? result.otsu.thresholds[0] : 0.0);
    result.ttubuleMax = pick(options.ttubuleMax, anyAutomatic ? 0.5 * (m[0] + m[2]) : 0.0);

    // Pass 1: T-tubule against everything else.
    std::vector<Seed> automatic = detectSeeds(image, options.seeds);
    result.automaticSeeds = automatic.size();
    classifySeedsByIntensity(automatic, image, {"ttubule", "background"}, {result.ttubuleSeedMax});
    std::vector<Seed> first = automatic;
    for (Seed s : options.extraSeeds) {
        if (s.className == "jsr") s.className = "background";
        first.push_back(s);
    }
    const std::vector<SegmentClass> twoClasses = {{"ttubule", 1, -std::numeric_limits<double>::infinity(), result.ttubuleMax},
                                                  {"background", 3}};
    const SegmentationResult pass1 = multiSeededFastMarching(image, first, twoClasses, options.marching);
    result.firstPassTtubuleVoxels = pass1.classes[0].voxels;

    // Pass 2: the automatic seeds by distance to the T-tubule; manual seeds keep their class.
    classifySeedsByDistance(automatic, *pass1.labels, 1, options.jsrDistanceNm, "jsr", "background", "ttubule");
    result.seeds = automatic;
    result.seeds.insert(result.seeds.end(), options.extraSeeds.begin(), options.extraSeeds.end());

    // The SR level: the median intensity of the jSR seeds in the Otsu middle class (the SR's
    // own minima; the middle class mean m1 is pulled up by the blurred edges of the T-tubule).
    if (anyAutomatic) {
        std::vector<double> levels;
        auto acc = image.getConstAccessor();
        for (const Seed& s : automatic)
            if (s.className == "jsr") {
                const double v = double(acc.getValue(seedVoxel(image, s)));
                if (v >= result.otsu.thresholds[0] && v < result.otsu.thresholds[1]) levels.push_back(v);
            }
        if (!levels.empty()) {
            std::nth_element(levels.begin(), levels.begin() + levels.size() / 2, levels.end());
            result.srLevel = levels[levels.size() / 2];
        } else {
            result.srLevel = m[1];
        }
    }
    result.jsrMin = pick(options.jsrMin, anyAutomatic ? 0.5 * (m[0] + result.srLevel) : 0.0);
    result.jsrMax = pick(options.jsrMax, anyAutomatic ? 0.5 * (result.srLevel + m[2]) : 0.0);

    // Pass 3: the three classes together.
    auto threeClasses = [&] {
        return std::vector<SegmentClass>{{"ttubule", 1, -std::numeric_limits<double>::infinity(), result.ttubuleMax},
                                         {"jsr", 2, result.jsrMin, result.jsrMax},
                                         {"background", 3, result.jsrMax, std::numeric_limits<double>::infinity()}};
    };
    const auto speed = fastMarchingSpeed(image, options.marching.alpha);
    result.segmentation = multiSeededFastMarching(image, result.seeds, threeClasses(), options.marching, speed.get());
    result.ruleTtubuleMax = result.ttubuleMax;
    result.ruleJsrMax = result.jsrMax;

    // Pass 4: the thresholds where the linear image's edges are (blur_model_fit.h), the march again.
    if (options.fitImage) {
        BlurModelFitInput fit;
        fit.ttubuleMax = result.ttubuleMax;
        fit.jsrMin = result.jsrMin;
        fit.jsrMax = result.jsrMax;
        // Each automatic threshold between the levels of its two classes; a given one stays.
        const bool autoTt = std::isnan(options.ttubuleMax), autoJsr = std::isnan(options.jsrMax);
        fit.ttubuleLo = autoTt ? m[0] : result.ttubuleMax;
        fit.ttubuleHi = autoTt ? m[2] : result.ttubuleMax;
        fit.jsrLo = autoJsr ? result.srLevel : result.jsrMax;
        fit.jsrHi = autoJsr ? m[2] : result.jsrMax;
        result.blurFit = fitThresholdsToBlurModel(image, *options.fitImage, *result.segmentation.labels, fit, options.blurFit);
        if (result.blurFit.fitted) {
            result.ttubuleMax = result.blurFit.ttubuleMax;
            result.jsrMax = result.blurFit.jsrMax;
            result.segmentation = multiSeededFastMarching(image, result.seeds, threeClasses(), options.marching, speed.get());
        }
    }

    // Drop the background class: its voxels and its boundary voxels become inactive (0).
    auto& labels = *result.segmentation.labels;
    for (auto leaf = labels.tree().beginLeaf(); leaf; ++leaf)
        for (openvdb::Index n = 0; n < Int32Grid::TreeType::LeafNodeType::SIZE; ++n)
            if (leaf->isValueOn(n) && (leaf->getValue(n) == 3 || leaf->getValue(n) == -3)) leaf->setValueOff(n, 0);
    openvdb::tools::pruneInactive(labels.tree());
    labels.removeMeta("class_3");
    auto& times = *result.segmentation.arrivalTime;
    times.tree().topologyIntersection(labels.tree());
    for (auto leaf = times.tree().beginLeaf(); leaf; ++leaf)
        for (auto it = leaf->beginValueOff(); it; ++it) it.setValue(0.0f);
    openvdb::tools::pruneInactive(times.tree());
    result.background = result.segmentation.classes[2];
    result.segmentation.classes.pop_back();
    result.segmentation.boundaryVoxels -= result.background.boundaryVoxels;
    result.segmentation.reachedVoxels -= result.background.voxels + result.background.boundaryVoxels;
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return result;
}

template EmDyadResult segmentEmDyad<openvdb::FloatGrid>(const openvdb::FloatGrid&, const EmDyadOptions&);

} // namespace myomesh
