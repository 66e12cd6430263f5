#pragma once
/// \file compare_network.h
/// Scores a skeleton's network against a reference network (a phantom's truth, an SWC
/// tracing, another tool's graph): how much of each lies near the other (length recall and
/// precision at a tolerance), which tips and junctions match, the branch counts, the branch
/// length and orientation distributions side by side with a distance between them, and the
/// Betti numbers of both graphs.
///
/// Networks are read as polylines between nodes, in nm:
/// - a myomesh graph (`skeleton --graph`): each branch's smoothed path (`smoothed_nm`, else
///   `points_nm`) and its `length_nm`; nodes by kind;
/// - a phantom's truth.json (`phantom lm`): the `segments` between `nodes` (straight tubes),
///   the `branches` (chains of nodes between tips and junctions) with their `length_nm`;
/// - SWC (`id type x y z radius parent`): points joined to their parents; branches are the
///   chains between points of degree other than 2; coordinates in um unless a header comment
///   says "in nm" (as myomesh's writer does) or the caller gives the unit.
#include <nlohmann/json.hpp>
#include <openvdb/openvdb.h>

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace myomesh {

/// A network as polylines: each branch runs from node \c node0 to node \c node1 through its
/// points (both end points included); nodes are tips (degree 1), junctions (degree >= 3) or
/// other (isolated points, cycle points).
struct Network {
    enum class NodeKind { Tip, Junction, Other };
    struct Node {
        openvdb::Vec3d positionNm{0.0};
        NodeKind kind = NodeKind::Other;
    };
    struct Branch {
        int node0 = -1, node1 = -1;
        std::vector<openvdb::Vec3d> pointsNm;
        double lengthNm = 0; ///< the source's length (else the polyline's)
        std::vector<int> interiorNodes; ///< nodes the branch runs through (a truth chain's degree-2 nodes)
    };
    std::vector<Node> nodes;
    std::vector<Branch> branches;
};

/// Reads a network from a myomesh graph JSON, a phantom truth.json or an SWC file (by content:
/// JSON with `branches` and `nodes` holding `points_nm`, JSON with `segments`, else SWC).
/// \param swcNmPerUnit SWC coordinates' unit in nm (default: 1 when a header comment says
///        "in nm", else 1000, the SWC convention of um)
/// \throws Error(path, ...) for an unreadable file, a JSON of neither kind, malformed entries
///         (node indices out of range, non-finite coordinates), an SWC line that is not seven
///         numbers or names a parent that does not exist, or an empty network.
Network readNetwork(const std::string& path, std::optional<double> swcNmPerUnit = std::nullopt);

/// The same for a graph JSON or a truth.json parsed already (the run report's truth).
/// \throws Error(subject, ...) as readNetwork does
Network networkFromJson(const nlohmann::json& json, const std::string& subject);

struct CompareNetworkOptions {
    double toleranceNm = 300;  ///< a point is matched when the other network passes within this
    double sampleSpacingNm = 0; ///< along the polylines for recall and precision (0: tolerance / 20, at most 25 nm)
    openvdb::Vec3d longAxis{1, 0, 0}; ///< the cell's long axis, for the orientations
    /// Bin edges of the branch length histograms (nm); the last bin is open.
    std::vector<double> lengthBinEdgesNm{0, 500, 1000, 1500, 2000, 2500, 3000, 3500, 4000};
};

/// Summary of one network's branches.
struct NetworkBranchStatistics {
    std::size_t branches = 0, tips = 0, junctions = 0;
    double totalLengthNm = 0, meanLengthNm = 0, medianLengthNm = 0;
    /// Share of the total length (percent) in the orientation bins 0-30, 30-60, 60-90 degrees
    /// to the long axis (each polyline segment weighted by its length).
    std::array<double, 3> orientationPercent{0, 0, 0};
    std::vector<std::size_t> lengthHistogram; ///< branch counts per length bin
    std::int64_t b0 = 0, b1 = 0; ///< components and independent cycles of the graph
};

struct NetworkComparison {
    double toleranceNm = 0;
    /// Share of the reference's length within the tolerance of the skeleton, and the reverse.
    double lengthRecall = 0, lengthPrecision = 0;
    double totalLengthRatio = 0;  ///< skeleton total / reference total
    double branchCountRatio = 0;  ///< skeleton branches / reference branches
    /// Tips and junctions matched one to one (nearest pairs first) within the tolerance.
    std::size_t tipsMatched = 0, junctionsMatched = 0;
    /// The first Wasserstein distance between the two branch length distributions (nm) and
    /// the Kolmogorov-Smirnov statistic (largest difference of the cumulative shares).
    double lengthWassersteinNm = 0, lengthKolmogorovSmirnov = 0;
    /// Largest difference of the orientation shares (percentage points).
    double orientationMaxDifferencePoints = 0;
    NetworkBranchStatistics skeleton, reference;
    std::vector<double> lengthBinEdgesNm;
};

/// Compares \p skeleton with \p reference (both in nm).
/// \throws Error("--tolerance", ...) for a tolerance or spacing that is not positive and finite.
NetworkComparison compareNetworks(const Network& skeleton, const Network& reference, const CompareNetworkOptions& options = {});

/// The comparison as JSON (`compare-network --json`, the run report).
nlohmann::json networkComparisonJson(const NetworkComparison& comparison);

} // namespace myomesh
