#pragma once
/// \file thin.h
/// Topology-preserving sequential thinning (Palagyi, Sorantin, Balogh, Kuba, Halmai,
/// Erdohelyi and Hausegger 2001). Each pass has six sub-iterations, one per border
/// direction (U = +z, D = -z, N = +y, S = -y, E = +x, W = -x). A sub-iteration collects
/// the border points of its direction (the 6-neighbour that way is background) that are
/// simple and not end points, sorts them by (z, y, x), then deletes them one by one,
/// re-checking simplicity and the end-point condition at deletion time. Passes repeat
/// until one deletes nothing. Sequential deletion of simple points preserves topology
/// (26/6), and the result is the same for any thread count: only the collection runs in
/// parallel.
///
/// Cost follows the object: the working copy is a sparse bit set of the object's 8^3
/// blocks, and only a border list (object voxels with a background 6-neighbour, grown as
/// voxels are deleted) is ever scanned.
///
/// Modes: Curve keeps curve end points (one object 26-neighbour): tubes thin to centre
/// lines. Surface keeps, for good, every point found to be a 2D isthmus during collection
/// (isSurfaceIsthmus: the object is one voxel thick there, background on both sides):
/// sheets thin to their mid-surfaces; a sheet's rim recedes by about half its thickness.
#include <openvdb/openvdb.h>

#include <cstdint>

namespace myomesh {

enum class ThinningMode { Curve, Surface };

struct ThinningOptions {
    ThinningMode mode = ThinningMode::Curve;
    /// Curve mode: remove spurs (tip-junction branches of the skeleton graph) shorter than
    /// this many nm, repeatedly until none is left, re-thinning after each round. A spur is
    /// removed without its junction, so no component is ever split or lost. 0: no pruning.
    double minSpurLengthNm = 0.0;
};

struct ThinningReport {
    std::uint64_t inputVoxels = 0, skeletonVoxels = 0;
    int passes = 0;          ///< thinning passes (six sub-iterations each), over all rounds
    int prunedSpurs = 0;
};

/// The skeleton of the active voxels of \p mask: a BoolGrid (active voxels, value true)
/// with the mask's transform and metadata, named "skeleton". The result does not depend on
/// the thread count.
/// \param mask the object (its active voxels)
/// \param options curve or surface thinning, spur pruning
/// \param report (optional) voxel counts, passes, pruned spurs
openvdb::BoolGrid::Ptr skeletonize(const openvdb::BoolGrid& mask, const ThinningOptions& options = {},
                                   ThinningReport* report = nullptr);

} // namespace myomesh
