// myomesh compare-network GRAPH REFERENCE: a skeleton's network scored against a reference
// (a phantom's truth, an SWC tracing, another graph).
#include "commands.h"

#include "core/error.h"
#include "skeleton/compare_network.h"

#include <cstdio>

namespace myomesh::cli {

namespace {

struct CompareNetworkArgs {
    std::string skeleton, reference;
    CompareNetworkOptions options;
    std::vector<double> axis;
    std::optional<double> swcNmPerUnit;
};

void runCompareNetwork(const CompareNetworkArgs& a, const CommonFlags& flags)
{
    CompareNetworkOptions o = a.options;
    if (!a.axis.empty()) {
        if (a.axis.size() != 3) throw Error("--axis", "expected X,Y,Z");
        o.longAxis = openvdb::Vec3d(a.axis[0], a.axis[1], a.axis[2]);
    }
    const Network skeleton = readNetwork(a.skeleton, a.swcNmPerUnit);
    const Network reference = readNetwork(a.reference, a.swcNmPerUnit);
    const NetworkComparison c = compareNetworks(skeleton, reference, o);
    nlohmann::json j = networkComparisonJson(c);
    j["skeleton_file"] = a.skeleton;
    j["reference_file"] = a.reference;
    if (flags.json) {
        printJson(j);
        return;
    }
    std::printf("length within %g nm: recall %.4f (of the reference's %.6g nm), precision %.4f (of the skeleton's %.6g nm)\n",
                c.toleranceNm, c.lengthRecall, c.reference.totalLengthNm, c.lengthPrecision, c.skeleton.totalLengthNm);
    std::printf("branches %zu vs %zu (ratio %.3f); tips matched %zu of %zu (skeleton %zu); junctions matched %zu of %zu (skeleton %zu)\n",
                c.skeleton.branches, c.reference.branches, c.branchCountRatio, c.tipsMatched, c.reference.tips, c.skeleton.tips,
                c.junctionsMatched, c.reference.junctions, c.skeleton.junctions);
    std::printf("branch length mean %.1f vs %.1f nm, median %.1f vs %.1f nm; Wasserstein %.1f nm, KS %.3f\n",
                c.skeleton.meanLengthNm, c.reference.meanLengthNm, c.skeleton.medianLengthNm, c.reference.medianLengthNm,
                c.lengthWassersteinNm, c.lengthKolmogorovSmirnov);
    std::printf("orientation 0-30/30-60/60-90 deg: %.1f/%.1f/%.1f %% vs %.1f/%.1f/%.1f %% (largest difference %.1f points)\n",
                c.skeleton.orientationPercent[0], c.skeleton.orientationPercent[1], c.skeleton.orientationPercent[2],
                c.reference.orientationPercent[0], c.reference.orientationPercent[1], c.reference.orientationPercent[2],
                c.orientationMaxDifferencePoints);
    std::printf("betti (b0, b1): (%lld, %lld) vs (%lld, %lld)\n", (long long)c.skeleton.b0, (long long)c.skeleton.b1,
                (long long)c.reference.b0, (long long)c.reference.b1);
}

} // namespace

Command addCompareNetworkCommand(CLI::App& app, CommonFlags& flags)
{
    auto a = std::make_shared<CompareNetworkArgs>();
    CLI::App* sub = app.add_subcommand("compare-network", "Score a skeleton's network against a reference (truth.json, SWC or graph)");
    sub->add_option("SKELETON", a->skeleton, "Network to score: a graph JSON (skeleton --graph), an SWC file or a truth.json")->required();
    sub->add_option("REFERENCE", a->reference, "Reference network: a phantom's truth.json, an SWC tracing or a graph JSON")->required();
    sub->add_option("--tolerance", a->options.toleranceNm, "Distance within which length, tips and junctions match (nm)")->capture_default_str();
    sub->add_option("--spacing", a->options.sampleSpacingNm, "Sample spacing along the polylines (nm; 0: tolerance / 20, at most 25)");
    sub->add_option("--axis", a->axis, "The cell's long axis X,Y,Z for the orientations (default 1,0,0)")->delimiter(',');
    sub->add_option("--swc-unit", a->swcNmPerUnit, "SWC coordinates' unit in nm (default: 1 when the file says 'in nm', else 1000: um)");
    addCommonFlags(*sub, flags);
    return {sub, [a, &flags] { runCompareNetwork(*a, flags); }};
}

} // namespace myomesh::cli
