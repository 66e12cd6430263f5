#pragma once
/// \file rasterize_density.h
/// The Gaussian (blobby) density of a pseudo-molecule, paper eq. 3:
///   F(x) = sum_i exp(B (|x - x_i|^2 / r_i^2 - 1)),  B < 0,
/// rasterized into a sparse FloatGrid (fog volume named "density", world units nm).
///
/// Each blob is truncated at the radius where dropping the rest changes the field at the
/// isosurface by at most a relative \c tolerance: for a sheet of blobs at distance h the
/// lost fraction beyond a cutoff rc is exp(B (rc^2 - h^2) / r^2), for a line it is
/// erfc(sqrt(-B (rc^2 - h^2)) / r), so rc follows in closed form (about 4.2 r for sheets
/// and 4.1 r for lines at the paper's parameters and tolerance 1e-3).
///
/// Parallel and deterministic: spheres are binned by the 8^3 leaf of their centre; each leaf
/// sums, in double precision, the spheres of the bins within reach in a fixed order (bin by
/// bin, then by input index), and leaves are added to the tree in a fixed order, so the grid
/// is bitwise the same for any thread count.
#include "model/pqr.h"

#include <openvdb/openvdb.h>

namespace myomesh {

struct DensityOptions {
    double blobbyness = -0.5;   ///< B (< 0); the molecule's recorded value is used when it has one
    double voxelSizeNm = 0.0;   ///< 0: the smallest sphere radius (one source voxel at the default radius)
    double tolerance = 1e-3;    ///< relative field error allowed at the isosurface
    double cutoffRadii = 0.0;   ///< blob cutoff in sphere radii; 0: from the tolerance
};

struct DensityReport {
    double cutoffRadii = 0.0;       ///< the cutoff used, in sphere radii
    double isovalue = 0.0;          ///< the lattice isovalue for the molecule's parameters (0 if unknown)
    double isovalueClosedForm = 0.0;
    std::uint64_t activeVoxels = 0;
    std::uint64_t sphereVoxelVisits = 0; ///< voxel updates (sum over spheres of voxels in their cutoff)
};

/// Cutoff radius in units of r for the shape, offset and tolerance (see above).
double blobCutoffRadii(const IsovalueParams& params, double tolerance);

/// The density grid of \p molecule. Grid metadata: blobbyness, cutoff_radii, and (when the
/// molecule records its packing) isovalue, isovalue_closed_form, shape, offset_nm,
/// spacing_nm, radius_nm.
/// \param molecule the spheres (nm)
/// \param options voxel size, blobbyness, tolerance
/// \param report (optional) the cutoff, the isovalues, the voxels touched
/// \param subject the file named in errors
/// \throws Error(subject, ...) on an empty molecule or bad options
openvdb::FloatGrid::Ptr rasterizeDensity(const PseudoMolecule& molecule, const DensityOptions& options,
                                         DensityReport* report = nullptr, const std::string& subject = "spheres");

/// The isovalue whose isosurface runs through the boundary of \p mask on average: the
/// geometric mean of the density at the midpoints of the mask's boundary faces (between an
/// object voxel centre and a background 6-neighbour's). The closed forms assume a flat layer
/// at a known depth; on curved objects (a convex shell of blobs has less field outside it,
/// by about the factor (R - h) / R) this puts the surface back on the segmented boundary.
/// Faces where the density is zero (parts thinner than the packing depth) are left out, with
/// a note when they are more than 1 %. Throws Error(subject) when they are the majority (the
/// mask is not the one the spheres were packed in).
double boundaryIsovalue(const openvdb::FloatGrid& density, const openvdb::BoolGrid& mask,
                        const std::string& subject = "density");

} // namespace myomesh
