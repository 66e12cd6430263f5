#pragma once
/// \file skeleton_statistics.h
/// Network statistics of a skeleton graph (the paper's Fig. 5: orientation of T-tubule
/// segments to the cell's long axis, and branch lengths) and the writers of the graph and
/// its tables.
///
/// Orientation is the angle of each smoothed segment to the long axis, 0 = axial, 90 =
/// transverse (the paper's Fig. 5A), weighted by segment length. Every text output starts
/// with the provenance line `myomesh <version>: <command>` (a `#` comment in CSV and SWC, a
/// "provenance" field in JSON, an XML comment in SVG); writes are atomic.
#include "skeleton/skeleton_graph.h"

#include <nlohmann/json.hpp>

#include <array>
#include <string>
#include <vector>

namespace myomesh {

struct LengthHistogram {
    double binWidthNm = 0.0;
    std::vector<double> edgesNm;  ///< bins + 1 edges, from 0
    std::vector<int> counts;      ///< branches per bin
};

struct SkeletonSummary {
    int branches = 0, junctions = 0, endpoints = 0, cycles = 0, components = 0, isolatedPoints = 0;
    double totalLengthNm = 0.0, meanBranchLengthNm = 0.0, medianBranchLengthNm = 0.0;
    /// Percent of segment length at 0-30, 30-60 and 60-90 degrees to the long axis
    /// (60-90 = within 30 degrees of the transverse plane).
    std::array<double, 3> orientationFractions{0.0, 0.0, 0.0};
    /// Percent of segment length per 10-degree bin of the angle to the long axis: [0,10), ..., [80,90].
    std::array<double, 9> orientationHistogram{};
    LengthHistogram lengthHistogram;
    openvdb::Vec3d longAxis{1.0, 0.0, 0.0};
};

/// Counts, lengths and histograms. Length bins: Freedman-Diaconis width rounded to 1, 2 or
/// 5 x 10^k nm (Sturges' rule when the quartiles coincide), from 0 to the longest branch.
SkeletonSummary summarizeSkeleton(const SkeletonGraph& graph);

/// The summary as the JSON fields of `skeleton --json` (cli.md).
nlohmann::json summaryToJson(const SkeletonSummary& summary);

/// Nodes, branches (with their polylines) and the summary as JSON.
nlohmann::json graphToJson(const SkeletonGraph& graph, const SkeletonSummary& summary);
void writeGraphJson(const SkeletonGraph& graph, const SkeletonSummary& summary, const std::string& path);

/// SWC (Cannon et al. 1998): `id type x y z radius parent`, coordinates in nm. Types:
/// 5 fork point (junction), 6 end point (tip), 0 undefined (path points and isolated
/// points). One tree per component, rooted at its first tip (else its first node). A loop is
/// broken at one edge to make a tree; each broken edge is listed in a comment.
void writeSwc(const SkeletonGraph& graph, const std::string& path);

/// Per-branch table like Fiji AnalyzeSkeleton's and skan's: skeleton_id, branch_id,
/// node_src, node_dst, their coordinates in nm, branch_length_nm, euclidean_length_nm,
/// voxel_path_length_nm, branch_type, mean_orientation_deg.
void writeBranchCsv(const SkeletonGraph& graph, const std::string& path);

/// Histogram tables: bin_lo_deg,bin_hi_deg,percent_length and bin_lo_nm,bin_hi_nm,branches.
void writeOrientationHistogramCsv(const SkeletonSummary& summary, const std::string& path);
void writeLengthHistogramCsv(const SkeletonSummary& summary, const std::string& path);

/// Bar charts with axes, labels and units (the length chart marks the mean and median).
std::string orientationHistogramSvg(const SkeletonSummary& summary);
std::string lengthHistogramSvg(const SkeletonSummary& summary);
void writeOrientationHistogramSvg(const SkeletonSummary& summary, const std::string& path);
void writeLengthHistogramSvg(const SkeletonSummary& summary, const std::string& path);

} // namespace myomesh
