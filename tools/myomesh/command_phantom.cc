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
};

void runPhantom(const PhantomArgs& args, const CommonFlags& flags)
{
    if (!(args.scale > 0.0) || args.scale > 64.0) throw Error("--scale", "must be in (0, 64]");
    PhantomOptions options;
    options.seed = args.seed;
    options.scale = args.scale;
    if (!args.dims.empty() && args.kind != "lm") throw Error("--dims", "only the lm phantom takes a stack size");
    options.dims = args.dims;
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
    addCommonFlags(*sub, flags);
    return {sub, [args, &flags] { runPhantom(*args, flags); }};
}

} // namespace myomesh::cli
