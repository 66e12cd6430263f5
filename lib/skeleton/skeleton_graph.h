#pragma once
/// \file skeleton_graph.h
/// The graph of a curve skeleton (AnalyzeSkeleton / skan conventions). Skeleton voxels are
/// joined by 26-adjacency with edges of physical length (the grid transform's voxel size,
/// anisotropic allowed). Voxels with more than two neighbours form junction voxels; each
/// 26-connected cluster of them is one junction node at its centroid. Voxels with one
/// neighbour are tips. Branches are the voxel paths between nodes; a component made of
/// degree-2 voxels only is one branch of type cycle (with one cycle-point node).
///
/// Lengths: a branch polyline runs from its first node's position through its voxel
/// centres to its last node's position (so junction ends are measured from the junction
/// centroid). The thinned path is a digital curve: it steps in a staircase and wobbles by up
/// to a voxel about the tube's axis, so the raw path is long (a digital line at 8 degrees to
/// a grid axis is ~5% too long; the raw 26-edge sum is kept as voxelPathLengthNm), and so is
/// any polyline through its voxel centres (Douglas-Peucker within 0.75 voxel keeps the wobble
/// as vertices: +3% on digital tubes, tori and helices).
/// Gaussian smoothing removes the staircase but shrinks every bend and arc. The branch length
/// is the length of the l1 trend filter of the path (in index space, ends pinned): the curve
/// closest to the voxel centres with the least total turning, weighted by
/// lengthFitPenaltyVoxels. It is piecewise straight with few kinks, so straight runs become
/// straight, bends stay, and arcs keep their radius. Orientation is measured on the
/// Gaussian-smoothed path (sigma 2 steps, ends pinned): the angle of each segment to the
/// cell's long axis, in [0, 90] degrees (90 = transverse), length-weighted.
#include <openvdb/openvdb.h>

#include <optional>
#include <string>
#include <vector>

namespace myomesh {

enum class NodeKind { Tip, Junction, Isolated, CyclePoint };
enum class BranchType { TipTip, TipJunction, JunctionJunction, Cycle };

const char* nodeKindName(NodeKind kind);     ///< "tip", "junction", "isolated", "cycle_point"
const char* branchTypeName(BranchType type); ///< "tip-tip", "tip-junction", "junction-junction", "cycle"

struct SkeletonNode {
    NodeKind kind = NodeKind::Tip;
    openvdb::Vec3d positionNm{0.0};      ///< tip voxel centre (moved out when tips are extended) or junction centroid
    std::vector<openvdb::Coord> voxels;  ///< the node's skeleton voxels
    int component = 0;                   ///< skeleton component (26-connected), 0-based
    double radiusNm = 0.0;               ///< local radius of the mask (0 without a mask)
};

struct SkeletonBranch {
    BranchType type = BranchType::TipTip;
    int node0 = -1, node1 = -1; ///< end nodes; a tip-junction branch starts at its tip; a cycle: its cycle point twice
    int component = 0;
    std::vector<openvdb::Coord> voxels;     ///< path voxels between the end nodes (node voxels excluded)
    std::vector<openvdb::Vec3d> pointsNm;   ///< node0 position, the path voxel centres, node1 position
    std::vector<openvdb::Vec3d> smoothedNm; ///< pointsNm smoothed along the path (ends pinned)
    std::vector<double> radiiNm;            ///< local mask radius per point of pointsNm (empty without a mask)
    double lengthNm = 0.0;           ///< length of the l1 trend filter of the polyline (see above)
    double voxelPathLengthNm = 0.0;  ///< length of the raw polyline (sum of 26-edge lengths)
    double euclideanLengthNm = 0.0;  ///< distance between the end nodes (0 for a cycle)
    double meanOrientationDeg = 0.0; ///< length-weighted angle of the smoothed segments to the long axis
};

struct SkeletonGraph {
    std::vector<SkeletonNode> nodes;
    std::vector<SkeletonBranch> branches;
    int components = 0;
    std::uint64_t voxels = 0;
    openvdb::Vec3d longAxis{1.0, 0.0, 0.0}; ///< unit vector the orientations are measured against
    openvdb::Vec3d voxelSizeNm{1.0};
};

struct SkeletonGraphOptions {
    /// The cell's long axis. Default: the principal axis of `mask` if given, else of the skeleton.
    std::optional<openvdb::Vec3d> longAxis;
    /// The object that was thinned (optional): local radii, the principal axis, tip extension.
    openvdb::BoolGrid::ConstPtr mask;
    /// Sigma, in path steps, of the Gaussian smoothing of smoothedNm (orientations, resampling).
    double smoothingSteps = 2.0;
    /// Branch length: the length of the l1 trend filter of the polyline, which minimises
    /// 1/2 sum |x_i - p_i|^2 + lambda sum |x_(i-1) - 2 x_i + x_(i+1)| in voxel units (p the
    /// polyline in index space, ends pinned); this is lambda. A kink survives where the
    /// points on either side pull harder than lambda: a one-voxel wobble does not, a bend does.
    /// 1 voxel: on digital tubes of radius 1.6-3 voxels (straight at any angle, tori, helices,
    /// bends) the lengths come out +0.1 % on average, rms 0.8 % (0.5 to 2 give the same within
    /// about 0.3 %; docs/skeletons.md).
    double lengthFitPenaltyVoxels = 1.0;
    /// Thinning stops a tube's tip about one radius short of the object's end; with a mask
    /// given, move each tip outwards along the branch by the local radius there. Off by default
    /// (for a network whose true tips are tube centres, leave it off).
    bool extendTipsByRadius = false;
    /// Junction-junction branches shorter than this (nm) merge their two junctions into one
    /// (thinning can split one crossing into two close junctions). 0: no merging.
    double mergeJunctionsWithinNm = 0.0;
};

/// The graph of the active voxels of a curve skeleton (see above).
/// \param skeleton a curve skeleton (skeletonize), its transform in nm
/// \param options the long axis, the mask (radii, tip extension), smoothing, junction merging
SkeletonGraph buildSkeletonGraph(const openvdb::BoolGrid& skeleton, const SkeletonGraphOptions& options = {});

/// Unit principal axis (largest variance) of the active voxel centres in nm; its largest
/// component is positive. (1,0,0) for an empty grid.
openvdb::Vec3d principalAxis(const openvdb::BoolGrid& mask);

/// Length of the polyline through \p points (the sum of its segments; 0 for fewer than two).
double polylineLength(const std::vector<openvdb::Vec3d>& points);

/// Angle in degrees, in [0, 90], between direction \p d and the axis \p unitAxis.
double angleToAxisDeg(const openvdb::Vec3d& d, const openvdb::Vec3d& unitAxis);

/// Points in nm at equal arc length along the smoothed branch, both ends included, with the
/// spacing closest to \p spacingNm that divides the length evenly (at least 2 points).
std::vector<openvdb::Vec3d> resampleBranch(const SkeletonBranch& branch, double spacingNm);

/// Local radius of \p mask at voxel \p c: the distance in nm from c's centre to the nearest
/// background voxel centre minus half the smallest voxel size, searched up to \p maxVoxels away.
double localRadiusNm(const openvdb::BoolGrid& mask, const openvdb::Coord& c, int maxVoxels = 32);

/// Local half thickness of a sheet-like \p mask at voxel \p c: half the sum of the distances
/// from c to the background on both sides, along the direction to the nearest background
/// voxel and opposite it (each minus half a voxel). Unlike localRadiusNm it is not biased low
/// where c is off the sheet's middle (a sheet an even number of voxels thick).
double localHalfThicknessNm(const openvdb::BoolGrid& mask, const openvdb::Coord& c, int maxVoxels = 32);

} // namespace myomesh
