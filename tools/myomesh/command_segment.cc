// myomesh seeds | segment: automatic seeds and multi-seeded fast marching (the paper's
// section 2.3); `segment --preset em-dyad` is the paper's two-pass recipe.
#include "commands.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "core/progress.h"
#include "segment/multi_seeded_fast_marching.h"
#include "segment/seeds.h"
#include "segment/segment_em_dyad.h"
#include "segment/segmentation_warnings.h"

#include <cmath>
#include <iostream>
#include <limits>
#include <map>
#include <memory>

namespace myomesh::cli {

namespace {

struct SegmentArgs {
    std::string input, output, seedsPath, arrivalPath, preset, update = "eikonal", contact, fitImage;
    double psfSigma = std::numeric_limits<double>::quiet_NaN();
    VolumeInputFlags in;
    bool autoSeeds = false;
    std::vector<std::string> classes = {"background", "object"};
    std::vector<double> thresholds;
    double alpha = 0.1;
    std::vector<std::string> ranges; ///< NAME:LO:HI
};

openvdb::FloatGrid::Ptr readImage(const SegmentArgs& args)
{
    VolumePtr volume = readVolume(args.input, args.in.toReadOptions());
    auto image = openvdb::GridBase::grid<openvdb::FloatGrid>(volume);
    if (!image) throw Error(args.input, "expected a grey-level image, got a " + valueTypeName(*volume) + " grid");
    return image;
}

nlohmann::json seedsPerClass(const std::vector<Seed>& seeds)
{
    std::map<std::string, int> counts;
    for (const auto& s : seeds) ++counts[s.className];
    nlohmann::json j = nlohmann::json::object();
    for (const auto& [name, n] : counts) j[name] = n;
    return j;
}

nlohmann::json classesJson(const SegmentationResult& r)
{
    nlohmann::json list = nlohmann::json::array();
    for (const auto& c : r.classes)
        list.push_back({{"name", c.name}, {"label", c.label}, {"voxels", c.voxels}, {"volume_nm3", c.volumeNm3},
                        {"boundary_voxels", c.boundaryVoxels}, {"seeds", c.seeds}});
    return list;
}

/// The segmentation's plausibility warnings: a dyad tomogram (em-dyad) may be cropped
/// around its T-tubule and has a few jSR cisternae; otherwise the light-microscopy limits.
Warnings segmentWarnings(const SegmentArgs& args, const SegmentationResult& result, std::uint64_t imageVoxels)
{
    SegmentationPlausibility limits;
    Warnings warnings;
    if (args.preset == "em-dyad") {
        limits.maxObjectFraction = 0.5;
        limits.piecesClass = "jsr";
        if (args.fitImage.empty())
            warnings.push_back({"--fit-image", "the em-dyad thresholds were not fitted to the tomogram: the paper's rules "
                                               "on a raw image label specks and rims as jSR; give --fit-image with the "
                                               "raw tomogram when segmenting its pre-processed image"});
    }
    for (Warning& w : segmentationWarnings(result, imageVoxels, limits)) warnings.push_back(std::move(w));
    return warnings;
}

void runSeeds(const SegmentArgs& args, const CommonFlags& flags)
{
    checkWritableOutput(args.output);
    openvdb::FloatGrid::Ptr image = readImage(args);
    std::vector<Seed> seeds = detectSeeds(*image);
    const IntensityClassification c = classifySeedsByIntensity(seeds, *image, args.classes, args.thresholds);
    writeSeeds(args.output, seeds);
    if (flags.json) {
        nlohmann::json j;
        j["output"] = args.output;
        j["seeds"] = seedsPerClass(seeds);
        j["thresholds"] = c.thresholds;
        j["thresholds_automatic"] = c.automatic;
        printJson(j);
    } else if (!isQuiet()) {
        std::cerr << "wrote " << seeds.size() << " seeds to " << args.output << "\n";
    }
}

void runSegment(const SegmentArgs& args, const CommonFlags& flags)
{
    volumeFormatOf(args.output);
    checkWritableOutput(args.output);
    if (!args.arrivalPath.empty()) checkWritableOutput(args.arrivalPath);
    const int modes = int(!args.preset.empty()) + int(args.autoSeeds) + int(!args.seedsPath.empty() && args.preset.empty());
    if (modes == 0) throw Error("segment", "give --seeds FILE, --auto-seeds or --preset em-dyad");
    if (args.autoSeeds && !args.seedsPath.empty() && args.preset.empty())
        throw Error("--auto-seeds", "cannot be combined with --seeds (use --preset em-dyad --seeds FILE to add manual seeds)");
    // The fit is part of the em-dyad recipe only: elsewhere the option would be silently unused.
    if (args.preset != "em-dyad" && !args.fitImage.empty()) throw Error("--fit-image", "needs --preset em-dyad");
    if (args.fitImage.empty() && !std::isnan(args.psfSigma)) throw Error("--psf-sigma", "needs --fit-image");
    openvdb::FloatGrid::Ptr image = readImage(args);

    FastMarchingOptions marching;
    marching.alpha = args.alpha;
    marching.update = args.update == "node-weighted" ? ArrivalUpdate::NodeWeighted : ArrivalUpdate::Eikonal;
    if (!args.seedsPath.empty()) marching.seedsSubject = args.seedsPath;
    if (args.contact == "class") marching.contact = ContactVoxels::Class;

    SegmentationResult result;
    nlohmann::json extra = nlohmann::json::object();
    if (args.preset == "em-dyad") {
        EmDyadOptions o;
        o.marching = marching;
        o.marching.contact = args.contact == "boundary" ? ContactVoxels::Boundary : ContactVoxels::Class;
        if (!args.seedsPath.empty()) o.extraSeeds = readSeeds(args.seedsPath, &image->transform());
        openvdb::FloatGrid::Ptr linear;
        if (!args.fitImage.empty()) {
            SegmentArgs fitArgs = args;
            fitArgs.input = args.fitImage;
            linear = readImage(fitArgs);
            o.fitImage = linear.get();
        }
        o.blurFit.psfSigmaNm = args.psfSigma;
        EmDyadResult r = segmentEmDyad(*image, o);
        result = std::move(r.segmentation);
        extra["thresholds"] = {{"ttubule_seed_max", r.ttubuleSeedMax}, {"ttubule_max", r.ttubuleMax},
                               {"jsr_min", r.jsrMin}, {"jsr_max", r.jsrMax}, {"sr_level", r.srLevel}};
        if (!args.fitImage.empty()) {
            const BlurModelFitResult& f = r.blurFit;
            extra["blur_fit"] = {{"fitted", f.fitted}, {"psf_sigma_nm", f.psfSigmaNm},
                                 {"levels", {{"background", f.background}, {"ttubule", f.ttubule}, {"jsr", f.jsr}}},
                                 {"rule_thresholds", {{"ttubule_max", r.ruleTtubuleMax}, {"jsr_max", r.ruleJsrMax}}},
                                 {"rms_before", f.rmsBefore}, {"rms_after", f.rmsAfter},
                                 {"fit_voxels", f.fitVoxels}, {"seconds", f.seconds}};
        }
        extra["automatic_seeds"] = r.automaticSeeds;
        extra["seeds"] = seedsPerClass(r.seeds);
    } else if (args.autoSeeds) {
        AutomaticSegmentationOptions o;
        o.classNames = args.classes;
        o.thresholds = args.thresholds;
        o.marching = marching;
        AutomaticSegmentationResult r = segmentWithAutomaticSeeds(*image, o);
        result = std::move(r.segmentation);
        extra["seeds"] = seedsPerClass(r.seeds);
        extra["thresholds"] = r.classification.thresholds;
    } else {
        const std::vector<Seed> seeds = readSeeds(args.seedsPath, &image->transform());
        std::vector<SegmentClass> classes;
        for (const auto& s : seeds) {
            bool known = false;
            for (const auto& c : classes) known = known || c.name == s.className;
            if (!known) classes.push_back({s.className, int(classes.size()) + 1});
        }
        for (const std::string& range : args.ranges) { // NAME:LO:HI
            const auto a = range.find(':'), b = range.rfind(':');
            if (a == std::string::npos || a == b) throw Error("--range", "expected NAME:LO:HI, got '" + range + "'");
            const std::string name = range.substr(0, a);
            bool found = false;
            for (auto& c : classes)
                if (c.name == name) {
                    c.minIntensity = std::stod(range.substr(a + 1, b - a - 1));
                    c.maxIntensity = std::stod(range.substr(b + 1));
                    found = true;
                }
            if (!found) throw Error("--range", "unknown class '" + name + "' (not in the seeds file)");
        }
        result = multiSeededFastMarching(*image, seeds, classes, marching);
        extra["seeds"] = seedsPerClass(seeds);
    }
    writeVolume(*result.labels, args.output);
    if (!args.arrivalPath.empty()) writeVolume(*result.arrivalTime, args.arrivalPath);
    reportWarnings(segmentWarnings(args, result, image->activeVoxelCount()));

    if (flags.json) {
        nlohmann::json j = extra;
        j["output"] = args.output;
        j["classes"] = classesJson(result);
        j["boundary_voxels"] = result.boundaryVoxels;
        j["seconds"] = result.seconds;
        printJson(j);
    } else if (!isQuiet()) {
        std::cerr << "wrote " << args.output << "\n";
        if (extra.contains("blur_fit") && extra["blur_fit"]["fitted"].get<bool>()) {
            const auto& f = extra["blur_fit"];
            const auto& t = extra["thresholds"];
            std::cerr << "  thresholds fitted to " << args.fitImage << ": ttubule <= " << t["ttubule_max"].get<double>()
                      << " (rule " << f["rule_thresholds"]["ttubule_max"].get<double>() << "), jsr < "
                      << t["jsr_max"].get<double>() << " (rule " << f["rule_thresholds"]["jsr_max"].get<double>()
                      << "); PSF sigma " << f["psf_sigma_nm"].get<double>() << " nm\n";
        }
        for (const auto& c : result.classes)
            std::cerr << "  " << c.name << " (label " << c.label << "): " << c.voxels << " voxels, " << c.volumeNm3 << " nm^3\n";
    }
}

void addInput(CLI::App& sub, SegmentArgs& a)
{
    sub.add_option("IN", a.input, "Input image volume (pre-processed or not)")->required();
    sub.add_option("-o,--output", a.output, "Output file")->required();
    addVolumeInputFlags(sub, a.in);
    sub.add_option("--classes", a.classes, "Class names, dark to bright (automatic seeds)")->delimiter(',')->capture_default_str();
    sub.add_option("--thresholds", a.thresholds, "Intensity thresholds between the classes (default: multi-level Otsu)")
        ->delimiter(',');
}

} // namespace

std::vector<Command> addSegmentCommands(CLI::App& app, CommonFlags& flags)
{
    std::vector<Command> commands;
    {
        auto a = std::make_shared<SegmentArgs>();
        CLI::App* sub = app.add_subcommand("seeds", "Automatic seeds (critical points of a diffused gradient field), classified by intensity");
        addInput(*sub, *a);
        addCommonFlags(*sub, flags);
        commands.push_back({sub, [a, &flags] { runSeeds(*a, flags); }});
    }
    {
        auto a = std::make_shared<SegmentArgs>();
        CLI::App* sub = app.add_subcommand("segment", "Multi-seeded fast marching segmentation with competing classes");
        addInput(*sub, *a);
        sub->add_option("--seeds", a->seedsPath, "Seeds file (CSV x_nm,y_nm,z_nm,class or JSON)");
        sub->add_flag("--auto-seeds", a->autoSeeds, "Detect seeds automatically and classify them by intensity");
        sub->add_option("--preset", a->preset, "em-dyad: the paper's two-pass T-tubule / jSR recipe")
            ->check(CLI::IsMember({"em-dyad"}));
        sub->add_option("--alpha", a->alpha, "Speed exp(-alpha |grad I|), gradient on intensities scaled to [0,255]")
            ->capture_default_str();
        sub->add_option("--contact", a->contact,
                        "Voxels where two classes meet: boundary (label -L, not counted; the default) or class "
                        "(counted; the default with --preset em-dyad)")
            ->check(CLI::IsMember({"boundary", "class"}));
        sub->add_option("--update", a->update, "eikonal (first-order upwind) or node-weighted (the original update)")
            ->check(CLI::IsMember({"eikonal", "node-weighted"}))->capture_default_str();
        sub->add_option("--range", a->ranges, "Intensity range a class may grow into, NAME:LO:HI (with --seeds)");
        sub->add_option("--arrival", a->arrivalPath, "Also write the arrival-time grid here");
        sub->add_option("--fit-image", a->fitImage,
                        "With --preset em-dyad: the image before pre-processing; the T-tubule and jSR thresholds "
                        "are fitted to its blurred-label model");
        sub->add_option("--psf-sigma", a->psfSigma, "With --fit-image: the PSF's Gaussian sigma in nm (default: fitted)");
        addCommonFlags(*sub, flags);
        commands.push_back({sub, [a, &flags] { runSegment(*a, flags); }});
    }
    return commands;
}

} // namespace myomesh::cli
