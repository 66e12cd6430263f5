// myomesh enhance | bilateral | diffuse | preprocess: the pre-processing stage (the
// paper's section 2.2). preprocess chains the three in the paper's order.
#include "commands.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "core/progress.h"
#include "preprocess/bilateral_filter.h"
#include "preprocess/estimate_noise.h"
#include "preprocess/geometric_diffusion.h"
#include "preprocess/local_contrast_enhancement.h"

#include <chrono>
#include <iostream>
#include <memory>

namespace myomesh::cli {

namespace {

struct PreprocessArgs {
    std::string input, output;
    VolumeInputFlags in;
    LocalContrastOptions enhance;
    BilateralOptions bilateral;
    std::string rangeKernel = "gaussian";
    GeometricDiffusionOptions diffuse;
};

class Stopwatch {
public:
    double seconds() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count(); }

private:
    std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

openvdb::FloatGrid::Ptr readImage(const PreprocessArgs& args)
{
    VolumePtr volume = readVolume(args.input, args.in.toReadOptions());
    auto image = openvdb::GridBase::grid<openvdb::FloatGrid>(volume);
    if (!image)
        throw Error(args.input, "expected a grey-level image, got a " + valueTypeName(*volume) +
                                    " grid (a label volume or mask?)");
    return image;
}

void addEnhanceFlags(CLI::App& sub, PreprocessArgs& a)
{
    sub.add_option("--rate", a.enhance.rate, "Contrast enhancement: propagation rate in [0,1] (reach about 1/(1-r) voxels)")
        ->capture_default_str();
}

void addBilateralFlags(CLI::App& sub, PreprocessArgs& a)
{
    sub.add_option("--sigma-space", a.bilateral.sigmaSpace, "Bilateral: spatial sigma in voxels (of the smallest voxel size)")
        ->capture_default_str();
    sub.add_option("--sigma-range", a.bilateral.sigmaRange, "Bilateral: range sigma in intensity units (default: automatic)");
    sub.add_option("--range-factor", a.bilateral.rangeFactor, "Bilateral: automatic range sigma = factor x noise sigma")
        ->capture_default_str();
    sub.add_option("--radius", a.bilateral.radius, "Bilateral: window radius in voxels")->capture_default_str();
    sub.add_option("--range-kernel", a.rangeKernel, "Bilateral: gaussian or lorentzian")
        ->check(CLI::IsMember({"gaussian", "lorentzian"}))->capture_default_str();
}

void addDiffuseFlags(CLI::App& sub, PreprocessArgs& a)
{
    sub.add_option("--iterations", a.diffuse.iterations, "Diffusion: explicit time steps")->capture_default_str();
    sub.add_option("--dt", a.diffuse.dt, "Diffusion: time step in voxel units, at most 1/6")->capture_default_str();
    sub.add_option("--lambda", a.diffuse.lambda, "Diffusion: curvature scale in 1/voxel")->capture_default_str();
    sub.add_option("--normal-weight", a.diffuse.normalWeight, "Diffusion: coefficient across level sets in [0,1]")
        ->capture_default_str();
}

CLI::App* addStage(CLI::App& app, const std::string& name, const std::string& help, PreprocessArgs& a)
{
    CLI::App* sub = app.add_subcommand(name, help);
    sub->add_option("IN", a.input, "Input image volume")->required();
    sub->add_option("-o,--output", a.output, "Output volume (format from the extension)")->required();
    addVolumeInputFlags(*sub, a.in);
    return sub;
}

void writeResult(openvdb::FloatGrid& grid, const PreprocessArgs& args, const nlohmann::json& used)
{
    grid.insertMeta("myomesh_preprocess", openvdb::StringMetadata(used.dump()));
    writeVolume(grid, args.output);
}

/// Runs the named steps in order; prints seconds per step and the values used.
void runSteps(const PreprocessArgs& args, const CommonFlags& flags, bool enhance, bool bilateral, bool diffuse)
{
    volumeFormatOf(args.output);
    checkWritableOutput(args.output);
    if (diffuse && args.diffuse.iterations < 1) throw Error("--iterations", "must be at least 1"); // before any work
    openvdb::FloatGrid::Ptr image = readImage(args);

    nlohmann::json seconds = nlohmann::json::object(), used = nlohmann::json::object();
    // The noise estimate needs a 3x3x3 Laplacian: skip it on thinner volumes.
    const openvdb::Coord dims = volumeIndexBox(*image).dim();
    const bool canEstimateNoise = dims.x() >= 3 && dims.y() >= 3 && dims.z() >= 3;
    if (canEstimateNoise) used["noise_sigma_input"] = estimateNoise(*image).sigma;
    Stopwatch total;
    if (enhance) {
        Stopwatch t;
        auto r = localContrastEnhancement(*image, args.enhance);
        image = r.grid;
        seconds["enhance"] = t.seconds();
        used["rate"] = r.rate;
    }
    if (bilateral) {
        Stopwatch t;
        BilateralOptions o = args.bilateral;
        o.rangeKernel = args.rangeKernel == "lorentzian" ? RangeKernel::Lorentzian : RangeKernel::Gaussian;
        auto r = bilateralFilter(*image, o);
        image = r.grid;
        seconds["bilateral"] = t.seconds();
        used["sigma_space"] = r.sigmaSpace;
        used["radius"] = r.radius;
        used["sigma_range"] = r.sigmaRange;
        used["sigma_range_automatic"] = r.sigmaRangeAutomatic;
        if (r.sigmaRangeAutomatic) used["noise_sigma"] = r.noiseSigma;
        used["range_kernel"] = args.rangeKernel;
    }
    if (diffuse) {
        Stopwatch t;
        auto r = geometricDiffusion(*image, args.diffuse);
        image = r.grid;
        seconds["diffuse"] = t.seconds();
        used["iterations"] = r.iterations;
        used["dt"] = r.dt;
        used["lambda"] = r.lambda;
        used["normal_weight"] = r.normalWeight;
    }
    if (canEstimateNoise) used["noise_sigma_output"] = estimateNoise(*image).sigma;
    writeResult(*image, args, used);

    nlohmann::json j = used;
    j["output"] = args.output;
    if (seconds.size() == 1) j["seconds"] = seconds.begin().value();
    else {
        j["seconds"] = seconds;
        j["seconds_total"] = total.seconds();
    }
    if (flags.json) printJson(j);
    else if (!isQuiet()) {
        std::cerr << "wrote " << args.output;
        if (canEstimateNoise)
            std::cerr << ": noise sigma " << used["noise_sigma_input"].get<double>() << " -> "
                      << used["noise_sigma_output"].get<double>();
        if (used.contains("sigma_range")) std::cerr << ", range sigma " << used["sigma_range"].get<double>();
        std::cerr << "\n";
    }
}

} // namespace

std::vector<Command> addPreprocessCommands(CLI::App& app, CommonFlags& flags)
{
    std::vector<Command> commands;
    {
        auto a = std::make_shared<PreprocessArgs>();
        CLI::App* sub = addStage(app, "enhance", "Localized contrast enhancement (Yu & Bajaj 2004)", *a);
        addEnhanceFlags(*sub, *a);
        addCommonFlags(*sub, flags);
        commands.push_back({sub, [a, &flags] { runSteps(*a, flags, true, false, false); }});
    }
    {
        auto a = std::make_shared<PreprocessArgs>();
        CLI::App* sub = addStage(app, "bilateral", "Bilateral filter (automatic range sigma from the noise)", *a);
        addBilateralFlags(*sub, *a);
        addCommonFlags(*sub, flags);
        commands.push_back({sub, [a, &flags] { runSteps(*a, flags, false, true, false); }});
    }
    {
        auto a = std::make_shared<PreprocessArgs>();
        CLI::App* sub = addStage(app, "diffuse", "Anisotropic geometric diffusion (the paper's eq. 1)", *a);
        addDiffuseFlags(*sub, *a);
        addCommonFlags(*sub, flags);
        commands.push_back({sub, [a, &flags] { runSteps(*a, flags, false, false, true); }});
    }
    {
        auto a = std::make_shared<PreprocessArgs>();
        CLI::App* sub = addStage(app, "preprocess", "Enhance, then bilateral, then diffuse (the paper's chain)", *a);
        addEnhanceFlags(*sub, *a);
        addBilateralFlags(*sub, *a);
        addDiffuseFlags(*sub, *a);
        addCommonFlags(*sub, flags);
        commands.push_back({sub, [a, &flags] { runSteps(*a, flags, true, true, true); }});
    }
    return commands;
}

} // namespace myomesh::cli
