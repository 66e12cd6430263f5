#pragma once
/// \file multi_seeded_fast_marching.h
/// Multi-seeded fast marching segmentation (Bajaj, Yu and Auer 2003; Yu and Bajaj 2005;
/// docs/segmentation.md): fronts started at seeds of several classes grow together
/// with speed F = exp(-alpha |grad I|); fronts of one class merge, fronts of different
/// classes stop at their common boundary, per-class intensity ranges stop growth.
#include "segment/seeds.h"

#include <openvdb/openvdb.h>

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace myomesh {

/// A class of the segmentation: its name (seeds refer to it by name), its label (> 0) and
/// the intensity range its front may enter.
struct SegmentClass {
    std::string name;
    int label = 1;
    double minIntensity = -std::numeric_limits<double>::infinity();
    double maxIntensity = std::numeric_limits<double>::infinity();
};

enum class ArrivalUpdate {
    Eikonal,      ///< first-order upwind solution of |grad T| F = 1 with the voxel size per axis
    NodeWeighted, ///< T(v) = min_w T(w) + h_vw / F(w) (the original Dijkstra-like update)
};

/// What a voxel next to a frozen voxel of another class becomes.
enum class ContactVoxels {
    /// A boundary voxel (label -L): not counted in the class's volume, not expanded. The
    /// classes end a voxel apart, which keeps touching blurred objects (LM tubes) separate.
    Boundary,
    /// A class voxel (label L) that does not expand: counted, so a sheet a few voxels thick
    /// (the jSR) keeps the layer where it meets the other classes.
    Class,
};

struct FastMarchingOptions {
    /// Speed F = exp(-alpha |grad I|), |grad I| on intensities mapped to [0, 255] (active
    /// min -> 0, max -> 255), central differences per nm times the smallest voxel size (so
    /// per voxel for isotropic voxels; one-sided next to inactive voxels).
    double alpha = 0.1;
    ArrivalUpdate update = ArrivalUpdate::Eikonal;
    /// Stop when the smallest arrival time in the heap exceeds this (nm / speed units).
    double maxArrivalTime = std::numeric_limits<double>::infinity();
    ContactVoxels contact = ContactVoxels::Boundary;
    /// The name errors about seeds are reported under (the seeds file, for the CLI).
    std::string seedsSubject = "(seeds)";
};

struct SegmentClassStats {
    std::string name;
    int label = 0;
    std::uint64_t voxels = 0;         ///< voxels carrying the label (boundary voxels excluded)
    double volumeNm3 = 0.0;           ///< voxels x voxel volume
    /// Voxels this class's front reached outside its range and no other class took (they lie
    /// past the class's intensity threshold), and with ContactVoxels::Boundary its voxels next
    /// to another class: not part of its volume.
    std::uint64_t boundaryVoxels = 0;
    std::uint64_t seeds = 0;          ///< distinct seed voxels of the class
};

struct SegmentationResult {
    /// Grid "labels": a class voxel carries its class label, a boundary voxel the negative of
    /// the label of the front that reached it; unreached voxels are inactive (0). Transform
    /// and file_min/file_max copied from the input; metadata "class_<label>" = class name.
    openvdb::Int32Grid::Ptr labels;
    /// Grid "arrival_time": arrival times (nm for unit speed), active where reached.
    openvdb::FloatGrid::Ptr arrivalTime;
    std::vector<SegmentClassStats> classes; ///< in the order of the classes given
    std::uint64_t boundaryVoxels = 0;       ///< all boundary voxels
    std::uint64_t reachedVoxels = 0;        ///< class and boundary voxels
    double seconds = 0.0;                   ///< wall time of the march (speed image included)
};

/// The speed image F = exp(-alpha |grad I|) (see FastMarchingOptions::alpha), same active
/// voxels as \p image, computed in parallel over leaves.
template <typename GridT>
openvdb::FloatGrid::Ptr fastMarchingSpeed(const GridT& image, double alpha);

extern template openvdb::FloatGrid::Ptr fastMarchingSpeed<openvdb::FloatGrid>(const openvdb::FloatGrid&, double);

/// Multi-seeded fast marching over the active voxels of \p image.
///
/// All seeds start at arrival time 0 in their nearest voxel. The front is popped in the
/// order of (time, voxel, class), the voxel ordered by its leaf's place in the image's leaf
/// order (a function of the image's topology only) and its offset in the leaf, so that ties
/// are resolved the same way on every run. A front enters only the voxels within its class's
/// intensity range: a voxel it reaches outside the range gets no time from it and is left to
/// the other classes (the first class whose range admits it and whose front reaches it takes
/// it); one that no class takes ends as a boundary voxel (label -L) of the first front that
/// reached it. A popped voxel is frozen; when one of its 6-neighbours is a frozen class voxel
/// of another class it does not expand (its front reaches no new voxel from it: fronts stop
/// where they meet) and is a boundary voxel or a class voxel as options.contact says;
/// otherwise it is a class voxel of its front and its unfrozen active
/// 6-neighbours get a new tentative time from that class's frozen class voxels (so fronts of
/// one class merge and fronts of two classes never mix their times). A seed outside its
/// class's range starts no front. With \p speed given it is used instead of
/// fastMarchingSpeed(image, alpha) (it must cover the active voxels of the image).
///
/// Memory follows the front: the march keeps, per 8^3 leaf of the image that the front
/// reaches and that still has unfrozen active voxels, a 12 KB block (time, state, speed and
/// the per-axis smaller frozen neighbour times of each voxel: 24 bytes a voxel, from 2 MB
/// chunks asked to be backed by huge pages and unmapped at the end); a block whose active
/// voxels are all frozen goes straight into the output grids and its slot is reused, and
/// once an eighth of the blocks' memory is free the live blocks are packed into fewer chunks
/// and the rest unmapped. Without \p speed the speeds are computed into each block as it is
/// allocated (no speed grid beside the blocks, which with seeds all over a stack are nearly
/// all alive for most of the march). Plus a record per leaf (neighbour indices, masks) and
/// the front queue (8 bytes an entry: a small heap for the entries of the current time
/// bucket, unordered buckets of 8 KB pages for later times); nothing of the size of the
/// bounding box. Neighbours are found by offset arithmetic within a leaf and the
/// leaf-neighbour table across leaf faces; an update reads no neighbour of the voxel it
/// updates (its cell holds the neighbour times it needs), except where fronts of two classes
/// meet. The march is sequential, hence deterministic.
///
/// Errors (myomesh::Error): no seeds; "seed N at (x, y, z) nm is outside the volume";
/// "seed N: unknown class 'foo' (classes: a, b, c)"; "class 'x': its intensity range [a, b]
/// admits none of its seeds"; duplicate class names or labels, labels <= 0, an empty range,
/// alpha < 0 ("--alpha").
template <typename GridT>
SegmentationResult multiSeededFastMarching(const GridT& image, const std::vector<Seed>& seeds,
                                           const std::vector<SegmentClass>& classes,
                                           const FastMarchingOptions& options = {},
                                           const openvdb::FloatGrid* speed = nullptr);

extern template SegmentationResult multiSeededFastMarching<openvdb::FloatGrid>(
    const openvdb::FloatGrid&, const std::vector<Seed>&, const std::vector<SegmentClass>&, const FastMarchingOptions&,
    const openvdb::FloatGrid*);

/// The mask of the voxels labelled \p label (and, with \p includeBoundary, of the boundary
/// voxels -label too), with the labels' transform and metadata; grid name "mask".
openvdb::BoolGrid::Ptr classMask(const openvdb::Int32Grid& labels, int label, bool includeBoundary = false);

} // namespace myomesh
