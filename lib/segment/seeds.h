#pragma once
/// \file seeds.h
/// Seed points of the multi-seeded fast marching segmentation (docs/segmentation.md,
/// Seeds): reading and writing seed files, automatic seeds as the critical points of a
/// diffused gradient-vector field, and their classification by intensity and by distance to
/// an already segmented class.
#include <openvdb/openvdb.h>

#include <limits>
#include <string>
#include <vector>

namespace myomesh {

/// A seed: a world position in nm and the name of its class ("" = not classified yet).
struct Seed {
    openvdb::Vec3d positionNm{0.0};
    std::string className;
};

/// Reads seeds from a CSV or JSON file (chosen by extension: `.json` is JSON, anything
/// else CSV).
/// - CSV: lines starting with '#' and blank lines are skipped; the first other line is the
///   header, `x_nm,y_nm,z_nm,class` (world coordinates in nm) or `i,j,k,class` (voxel
///   indices); then one seed per line. The class column may be empty.
/// - JSON: {"seeds": [{"x_nm": .., "y_nm": .., "z_nm": .., "class": ..}, ...]} or with
///   "index": [i, j, k] in place of the coordinates.
/// Voxel indices are converted to nm with \p indexToWorld; without it they are an error.
/// Errors: myomesh::Error(path, "line N: ...") for CSV, Error(path, "seed N: ...") for JSON.
std::vector<Seed> readSeeds(const std::string& path, const openvdb::math::Transform* indexToWorld = nullptr);

/// Writes seeds as CSV, atomically: a comment line `# myomesh <version>: <command>` (the
/// process provenance), the header `x_nm,y_nm,z_nm,class`, one seed per line (17 significant
/// digits, so readSeeds gives back the same doubles).
void writeSeeds(const std::string& path, const std::vector<Seed>& seeds);

/// Which critical points of the diffused gradient-vector field become seeds.
enum class SeedExtrema {
    Maxima, ///< sources of v = -grad I (bright blobs): every 26-neighbour n has (n - x) . v(n) >= 0
    Minima, ///< sinks of v, i.e. sources of the field of -I (dark blobs): (n - x) . v(n) <= 0
    Both,   ///< both kinds (seeds for dark objects and for bright ones)
};

struct DetectSeedsOptions {
    int iterations = 10;      ///< diffusion iterations of the gradient-vector field (>= 0)
    double kappa = 2.0;       ///< angular weight w_n ~ exp(kappa (cos theta_n - 1))
    double rate = 0.15;       ///< w_n = rate * exp(...); 6 * rate <= 1 keeps the update a convex combination
    SeedExtrema extrema = SeedExtrema::Both;
};

/// Automatic seeds: critical points of a diffused gradient-vector field (Yu and Bajaj 2005).
///   v0 = -grad I / max |grad I|  (central differences per nm times the smallest voxel size,
///                                 one-sided next to inactive voxels),
///   v <- v + sum_{n in 6-nbrs} w_n (v_n - v),  w_n = rate exp(kappa (cos theta_n - 1)),
/// theta_n the angle between v0 at the voxel and at the neighbour (cos = 1 where either is 0).
/// A voxel is a source when every active 26-neighbour n has (n - x) . v(n) >= 0 (a sink: <= 0).
/// One seed per 26-connected cluster of sources (sinks): the cluster voxel nearest its
/// centroid, ties to the smallest linear index (z, then y, then x). Seeds are sorted by
/// linear index and unclassified (className ""); a voxel both a source and a sink (a flat
/// region) gives one seed. Over active voxels only, parallel over leaves, the same result for
/// any thread count. Memory: the image and two vector grids (v and the weights, 24 bytes an
/// active voxel); the diffusion updates v in place, a layer of leaves at a time. Errors: Error("(input)", ...) when the image has no active voxels.
template <typename GridT>
std::vector<Seed> detectSeeds(const GridT& image, const DetectSeedsOptions& options = {});

extern template std::vector<Seed> detectSeeds<openvdb::FloatGrid>(const openvdb::FloatGrid&, const DetectSeedsOptions&);

/// The nearest voxel of a world position (nm).
openvdb::Coord seedVoxel(const openvdb::GridBase& grid, const Seed& seed);

/// Multi-level Otsu thresholds of the active values: the k-1 thresholds (ascending) that
/// maximise the between-class variance of a 256-bin histogram over [min, max], and the k
/// class means. Exhaustive dynamic programming over the bins, O(k 256^2).
struct OtsuThresholds {
    std::vector<double> thresholds; ///< k - 1 values, ascending (bin edges)
    std::vector<double> means;      ///< k class means, ascending
};
template <typename GridT>
OtsuThresholds multiLevelOtsu(const GridT& image, int classes);

extern template OtsuThresholds multiLevelOtsu<openvdb::FloatGrid>(const openvdb::FloatGrid&, int);

/// The intensity classes used to classify seeds.
struct IntensityClassification {
    std::vector<std::string> names;   ///< dark to bright
    std::vector<double> thresholds;   ///< names.size() - 1, ascending: class i is [t_{i-1}, t_i)
    std::vector<double> means;        ///< class means (automatic thresholds only; else empty)
    bool automatic = false;           ///< thresholds from multiLevelOtsu
    std::vector<std::size_t> counts;  ///< seeds per class
};

/// Classifies seeds by the image intensity at their voxel into \p names (ordered dark to
/// bright): class i takes the intensities in [t_{i-1}, t_i) with the given \p thresholds
/// (names.size() - 1 ascending values), or, when \p thresholds is empty, the multi-level
/// Otsu thresholds of the image. Overwrites className. Errors: Error("--classes", ...) for
/// fewer than 2 names or a wrong number of thresholds or unsorted ones; Error("(seeds)",
/// "seed N at (x, y, z) nm is outside the volume") for a seed off the active voxels.
template <typename GridT>
IntensityClassification classifySeedsByIntensity(std::vector<Seed>& seeds, const GridT& image,
                                                 const std::vector<std::string>& names,
                                                 const std::vector<double>& thresholds = {});

extern template IntensityClassification classifySeedsByIntensity<openvdb::FloatGrid>(
    std::vector<Seed>&, const openvdb::FloatGrid&, const std::vector<std::string>&, const std::vector<double>&);

struct DistanceClassification {
    std::size_t inside = 0, near = 0, far = 0; ///< seeds in each case
};

/// Classifies seeds by their distance to the voxels of \p labels equal to \p classLabel (the
/// paper: seeds outside but within 45 nm of the T-tubule are jSR, the others background).
/// Distance: Euclidean, in nm with the grid's (anisotropic) voxel size, from the seed's
/// position to the nearest class voxel centre, found with a kd-tree over the class's
/// surface voxels (those with a 6-neighbour outside the class; the nearest class voxel of
/// any outside point is one of them), O(log n) per seed.
/// Seeds whose voxel is in the class become \p insideClass (unchanged when it is empty);
/// the others within \p maxDistanceNm (inclusive) become \p nearClass, the rest \p farClass.
/// An empty class makes every outside seed far.
DistanceClassification classifySeedsByDistance(std::vector<Seed>& seeds, const openvdb::Int32Grid& labels,
                                               int classLabel, double maxDistanceNm = 45.0,
                                               const std::string& nearClass = "jsr",
                                               const std::string& farClass = "background",
                                               const std::string& insideClass = "");

} // namespace myomesh
