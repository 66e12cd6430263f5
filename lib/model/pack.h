#pragma once
/// \file pack.h
/// Sphere packings that turn a segmented object into a pseudo-molecule (the paper's
/// section 2.4; docs/meshing.md, `pack`).
///
/// Boundary packing: one sphere on every object voxel whose depth below the object's
/// boundary is h (within half a voxel). Depth is the distance from the voxel centre to the
/// nearest background voxel centre minus half a voxel (the boundary lies on voxel faces),
/// so the layer sits h inside the segmented surface and the density isosurface at offset
/// h (the sheet isovalue, paper eq. 4) lands back on it. A layer one voxel thick has
/// 1/s^2 spheres per unit area for any orientation, i.e. sheet spacing d = s.
///
/// Skeleton packing: a sphere per skeleton voxel (surface skeletons: a sheet of spacing s;
/// curve skeletons: a line), or spheres at equal arc length along each branch of the curve
/// skeleton's graph, which removes the staircase's uneven thickness; the surface offset is
/// the wanted half-thickness (jSR) or tube radius (LM T-tubules).
#include "core/warnings.h"
#include "model/pqr.h"

#include <openvdb/openvdb.h>

namespace myomesh {

struct BoundaryPackingOptions {
    double depthVoxels = 2.0;  ///< h, in voxels (of the smallest voxel size)
    double radiusVoxels = 1.0; ///< r0, in voxels
    double blobbyness = -0.5;  ///< B, recorded for the isovalue
};

/// Spheres on the layer at depth h of the active voxels of \p mask. Throws Error(subject)
/// when the object is nowhere that deep (too thin for h).
PseudoMolecule packBoundary(const openvdb::BoolGrid& mask, const BoundaryPackingOptions& options,
                            const std::string& subject = "mask");

enum class SkeletonPacking {
    Voxels,      ///< one sphere per skeleton voxel
    EqualSpacing ///< curve skeletons: spheres every spacing nm along each branch
};

struct SkeletonPackingOptions {
    SkeletonPacking packing = SkeletonPacking::Voxels;
    BlobShape shape = BlobShape::Line; ///< Line for curve skeletons, Sheet for surface skeletons
    double radiusNm = 0.0;     ///< r0; 0: one voxel
    double spacingNm = 0.0;    ///< EqualSpacing: sphere spacing; 0: r0
    double offsetNm = 0.0;     ///< surface offset (tube radius or half thickness); 0: from the mask
    double blobbyness = -0.5;
};

/// Spheres on the active voxels of \p skeleton, or along its branches. With \p mask (the
/// thinned object) and offsetNm 0, the offset is the mean local radius of the mask at the
/// skeleton voxels. Throws Error(subject) on an empty skeleton or a missing offset.
PseudoMolecule packSkeleton(const openvdb::BoolGrid& skeleton, const SkeletonPackingOptions& options,
                            const openvdb::BoolGrid* mask = nullptr, const std::string& subject = "skeleton");

/// Sheet thicknesses (nm) a junctional SR can have: tomograms of ventricular myocytes show
/// 10-30 nm lumens; 5-40 nm allows for the segmentation's voxels and blur.
inline constexpr double kMinSheetThicknessNm = 5.0, kMaxSheetThicknessNm = 40.0;

/// Warns when a sheet packing's thickness (twice the offset measured from the mask) lies
/// outside [kMinSheetThicknessNm, kMaxSheetThicknessNm]: a sheet of noise specks measures
/// about one voxel. Line packings and offsets given as options are not checked.
/// \param molecule  packSkeleton's result
/// \param offsetMeasured  whether the offset came from the mask (SkeletonPackingOptions::offsetNm 0)
/// \param subject  what the warning names (the skeleton's file)
Warnings sheetThicknessWarnings(const PseudoMolecule& molecule, bool offsetMeasured, const std::string& subject);

} // namespace myomesh
