// myomesh phantom em|lm --out DIR: synthetic test volumes with ground truth.
#include "commands.h"

#include "core/error.h"
#include "core/progress.h"
#include "phantom/phantom.h"

#include <iostream>
#include <memory>

namespace myomesh::cli {

namespace {

struct PhantomArgs {
    std::string kind, out;
    std::uint64_t seed = 1;
    double scale = 1.0;
    std::vector<int> dims;
    std::vector<double> voxelSize, psfSigma;
    PhantomOptions::LmImageModel lm;
};

void runPhantom(const PhantomArgs& args, const CommonFlags& flags)
{
    if (!(args.scale > 0.0) || args.scale > 64.0) throw Error("--scale", "must be in (0, 64]");
    PhantomOptions options;
    options.seed = args.seed;
    options.scale = args.scale;
    if (!args.dims.empty() && args.kind != "lm") throw Error("--dims", "only the lm phantom takes a stack size");
    options.dims = args.dims;
    options.lm = args.lm;
    if (!args.voxelSize.empty()) {
        if (args.kind != "lm") throw Error("--voxel-size", "only the lm phantom takes a voxel size");
        options.lm.voxelSizeNm = args.voxelSize.size() == 1 ? openvdb::Vec3d(args.voxelSize[0])
                                                            : openvdb::Vec3d(args.voxelSize[0], args.voxelSize[1], args.voxelSize[2]);
    }
    if (!args.psfSigma.empty()) {
        options.lm.psfSigmaXyNm = args.psfSigma[0];
        options.lm.psfSigmaZNm = args.psfSigma.size() > 1 ? args.psfSigma[1] : args.psfSigma[0];
    }
    const Phantom phantom = (args.kind == "em") ? makeEmPhantom(options) : makeLmPhantom(options);
    const std::vector<std::string> files = writePhantom(phantom, args.out);
    const std::string image = args.out + (args.kind == "em" ? "/image.mrc" : "/image.tif");
    const std::string truth = args.out + "/truth.json";
    if (flags.json) {
        nlohmann::json j;
        j["image"] = image;
        j["truth"] = truth;
        j["labels"] = args.out + "/labels.vdb";
        j["files"] = files;
        j["dims"] = phantom.truth.value("dims", nlohmann::json::array());
        j["voxel_size_nm"] = phantom.truth.value("voxel_size_nm", nlohmann::json::array());
        printJson(j);
    } else if (!isQuiet()) {
        std::cerr << "wrote the " << args.kind << " phantom to " << args.out << ":\n";
        for (const auto& f : files) std::cerr << "  " << f << "\n";
    }
}

} // namespace

Command addPhantomCommand(CLI::App& app, CommonFlags& flags)
{
    auto args = std::make_shared<PhantomArgs>();
    CLI::App* sub = app.add_subcommand("phantom", "Synthetic EM or LM volume with ground truth");
    sub->add_option("KIND", args->kind, "em (electron tomogram of a dyad) or lm (two-photon T-tubule network)")
        ->required()->check(CLI::IsMember({"em", "lm"}));
    sub->add_option("--out,-o", args->out, "Output folder")->required();
    sub->add_option("--seed", args->seed, "Random seed (same seed, same phantom)");
    sub->add_option("--scale", args->scale, "em: voxels per axis x S (finer voxels); lm: field of view along x x S");
    sub->add_option("--dims", args->dims, "lm: stack size X,Y,Z in voxels (the paper's stack: 358,181,85)")->delimiter(',')->expected(3);
    // lm: the image model (what real stacks vary in).
    sub->add_option("--voxel-size", args->voxelSize, "lm: voxel size in nm, X,Y,Z or one value (default 59)")->delimiter(',')->expected(1, 3);
    sub->add_option("--psf-sigma", args->psfSigma, "lm: PSF sigma in nm, XY,Z (default 120,350)")->delimiter(',')->expected(1, 2);
    sub->add_option("--tube-radius", args->lm.tubeRadiusNm, "lm: tube radius in nm")->capture_default_str();
    sub->add_option("--illumination-gradient", args->lm.illuminationGradient,
                    "lm: share the brightness falls across the field along y (0: even)")->capture_default_str();
    sub->add_option("--depth-attenuation", args->lm.depthAttenuationNm, "lm: brightness falls as exp(-z / this) (nm; 0: none)")
        ->capture_default_str();
    sub->add_option("--photons", args->lm.photons,
                    "lm: detector counts: Poisson with this many photons at intensity 1, uint16 (0: Gaussian noise, float)")
        ->capture_default_str();
    sub->add_option("--read-noise", args->lm.readNoiseCounts, "lm: Gaussian read noise with --photons (counts)")->capture_default_str();
    addCommonFlags(*sub, flags);
    return {sub, [args, &flags] { runPhantom(*args, flags); }};
}

} // namespace myomesh::cli
