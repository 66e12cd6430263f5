// myomesh isovalue: the paper's eqs. 4-5 and the exact lattice value.
#include "commands.h"

#include "model/isovalue.h"

#include <cstdio>
#include <memory>

namespace myomesh::cli {

namespace {

struct IsovalueArgs {
    std::string shape = "sheet";
    IsovalueParams params;
};

void runIsovalue(IsovalueArgs args, const CommonFlags& flags)
{
    args.params.shape = args.shape == "line" ? BlobShape::Line : BlobShape::Sheet;
    const Isovalue iso = computeIsovalue(args.params);
    if (flags.json) {
        nlohmann::json j;
        j["shape"] = args.shape;
        j["equation"] = args.shape == "line" ? 5 : 4;
        j["closed_form"] = iso.closedForm;
        j["lattice"] = iso.lattice;
        j["lattice_min"] = iso.latticeMin;
        j["lattice_max"] = iso.latticeMax;
        j["relative_difference"] = (iso.lattice - iso.closedForm) / iso.closedForm;
        printJson(j);
        return;
    }
    std::printf("closed form (eq. %d): %.6g\nlattice sum:          %.6g (%.6g to %.6g along the layer)\n",
                args.shape == "line" ? 5 : 4, iso.closedForm, iso.lattice, iso.latticeMin, iso.latticeMax);
}

} // namespace

Command addIsovalueCommand(CLI::App& app, CommonFlags& flags)
{
    auto args = std::make_shared<IsovalueArgs>();
    CLI::App* sub = app.add_subcommand("isovalue", "Isovalue of a blobby sheet or line of spheres (the paper's eqs. 4-5)");
    sub->add_option("--shape", args->shape, "sheet (eq. 4) or line (eq. 5)")->check(CLI::IsMember({"sheet", "line"}))
        ->capture_default_str();
    sub->add_option("--radius", args->params.radius, "Sphere radius r0 in nm")->capture_default_str();
    sub->add_option("--spacing", args->params.spacing, "Sphere spacing d in nm")->capture_default_str();
    sub->add_option("--offset", args->params.offset, "Surface offset h from the sphere centres in nm")->capture_default_str();
    sub->add_option("--blobbyness", args->params.blobbyness, "Blobbyness B (< 0)")->capture_default_str();
    addCommonFlags(*sub, flags);
    return {sub, [args, &flags] { runIsovalue(*args, flags); }};
}

} // namespace myomesh::cli
