// myomesh skeleton MASK -o SKEL.vdb: topology-preserving thinning, the skeleton graph and
// the network statistics of the paper's section 4.3.
#include "commands.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "core/progress.h"
#include "skeleton/betti_numbers.h"
#include "skeleton/network_warnings.h"
#include "skeleton/read_mask.h"
#include "skeleton/skeleton_graph.h"
#include "skeleton/skeleton_statistics.h"
#include "skeleton/thin.h"

#include <chrono>
#include <iostream>
#include <memory>

namespace myomesh::cli {

namespace {

struct SkeletonArgs {
    std::string mask, output, mode = "curve", graphPath, branchesPath, swcPath, histogramPrefix;
    std::vector<double> voxelSize, axis;
    int label = -1;
    double pruneNm = 0.0, mergeJunctionsNm = 0.0;
    bool extendTips = false;
};

void runSkeleton(const SkeletonArgs& args, const CommonFlags& flags)
{
    volumeFormatOf(args.output);
    for (const std::string* p : {&args.output, &args.graphPath, &args.branchesPath, &args.swcPath})
        if (!p->empty()) checkWritableOutput(*p);
    std::optional<openvdb::Vec3d> voxelSize;
    if (!args.voxelSize.empty()) voxelSize = voxelSizeFromList(args.voxelSize, "--voxel-size");
    std::optional<openvdb::Vec3d> axis;
    if (!args.axis.empty()) {
        if (args.axis.size() != 3) throw Error("--axis", "expected X,Y,Z");
        openvdb::Vec3d a(args.axis[0], args.axis[1], args.axis[2]);
        if (!(a.length() > 0.0)) throw Error("--axis", "must be a non-zero vector");
        axis = a / a.length();
    }
    const auto start = std::chrono::steady_clock::now();
    openvdb::BoolGrid::Ptr mask = readMask(args.mask, args.label, voxelSize);

    ThinningOptions thinning;
    thinning.mode = args.mode == "surface" ? ThinningMode::Surface : ThinningMode::Curve;
    thinning.minSpurLengthNm = args.pruneNm;
    ThinningReport report;
    const auto thinStart = std::chrono::steady_clock::now();
    openvdb::BoolGrid::Ptr skeleton = skeletonize(*mask, thinning, &report);
    const double thinningSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - thinStart).count();
    writeVolume(*skeleton, args.output);

    nlohmann::json j;
    j["output"] = args.output;
    j["mode"] = args.mode;
    j["input_voxels"] = report.inputVoxels;
    j["skeleton_voxels"] = report.skeletonVoxels;
    j["pruned_spurs"] = report.prunedSpurs;
    j["input_betti"] = computeBettiNumbers(*mask).asArray();
    j["skeleton_betti"] = computeBettiNumbers(*skeleton).asArray();
    if (thinning.mode == ThinningMode::Curve) {
        SkeletonGraphOptions g;
        g.longAxis = axis;
        g.mask = mask;
        g.extendTipsByRadius = args.extendTips;
        g.mergeJunctionsWithinNm = args.mergeJunctionsNm;
        const SkeletonGraph graph = buildSkeletonGraph(*skeleton, g);
        const SkeletonSummary summary = summarizeSkeleton(graph);
        j.update(summaryToJson(summary));
        const openvdb::Vec3d voxel = voxelSizeNm(*mask);
        const double fieldNm3 = double(volumeIndexBox(*mask).volume()) * voxel.x() * voxel.y() * voxel.z();
        reportWarnings(networkWarnings(summary, fieldNm3, args.mask));
        if (!args.graphPath.empty()) writeGraphJson(graph, summary, args.graphPath);
        if (!args.branchesPath.empty()) writeBranchCsv(graph, args.branchesPath);
        if (!args.swcPath.empty()) writeSwc(graph, args.swcPath);
        if (!args.histogramPrefix.empty()) {
            writeOrientationHistogramCsv(summary, args.histogramPrefix + "orientation.csv");
            writeOrientationHistogramSvg(summary, args.histogramPrefix + "orientation.svg");
            writeLengthHistogramCsv(summary, args.histogramPrefix + "length.csv");
            writeLengthHistogramSvg(summary, args.histogramPrefix + "length.svg");
        }
    } else if (!args.graphPath.empty() || !args.branchesPath.empty() || !args.swcPath.empty()) {
        throw Error("--graph", "graphs, branch tables and SWC come from curve skeletons (--mode curve)");
    }
    j["thinning_seconds"] = thinningSeconds;
    j["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (flags.json) printJson(j);
    else if (!isQuiet()) {
        std::cerr << "wrote " << args.output << ": " << report.skeletonVoxels << " skeleton voxels of "
                  << report.inputVoxels;
        if (j.contains("branches"))
            std::cerr << "; " << j["branches"] << " branches, " << j["junctions"] << " junctions, total length "
                      << j["total_length_nm"] << " nm";
        std::cerr << "\n";
    }
}

} // namespace

Command addSkeletonCommand(CLI::App& app, CommonFlags& flags)
{
    auto a = std::make_shared<SkeletonArgs>();
    CLI::App* sub = app.add_subcommand("skeleton", "Thinning to a curve or surface skeleton, graph and network statistics");
    sub->add_option("MASK", a->mask, "Mask: bool or label VDB, or a 0/non-zero TIFF/MRC volume")->required();
    sub->add_option("-o,--output", a->output, "Skeleton volume (bool grid)")->required();
    sub->add_option("--mode", a->mode, "curve (tubes) or surface (sheets)")->check(CLI::IsMember({"curve", "surface"}))
        ->capture_default_str();
    sub->add_option("--label", a->label, "Use the voxels of this label of a label volume");
    sub->add_option("--voxel-size", a->voxelSize, "Voxel size in nm, X,Y,Z or one value")->delimiter(',')->expected(1, 3);
    sub->add_option("--axis", a->axis, "The cell's long axis X,Y,Z (default: the mask's principal axis)")->delimiter(',');
    sub->add_option("--prune", a->pruneNm, "Remove spurs shorter than this (nm)");
    sub->add_option("--merge-junctions", a->mergeJunctionsNm, "Merge junctions closer than this (nm)");
    sub->add_flag("--extend-tips", a->extendTips, "Extend tips by the local tube radius");
    sub->add_option("--graph", a->graphPath, "Write the graph as JSON");
    sub->add_option("--branches", a->branchesPath, "Write the per-branch table as CSV");
    sub->add_option("--swc", a->swcPath, "Write the graph as SWC");
    sub->add_option("--histograms", a->histogramPrefix, "Write orientation and length histograms (CSV, SVG) with this prefix");
    addCommonFlags(*sub, flags);
    return {sub, [a, &flags] { runSkeleton(*a, flags); }};
}

} // namespace myomesh::cli
