#pragma once
/// \file pqr.h
/// Pseudo-molecules: spheres with a centre and a radius, and their PQR files.
///
/// PQR is the PDB-like format of APBS and PDB2PQR: one `ATOM` record per sphere with
/// whitespace-separated fields serial, atom name, residue name, residue number, x, y, z,
/// charge, radius. Molecular tools read its lengths as Angstrom, so the file holds
/// Angstrom (10 x nm); myomesh reads them back into nm. REMARK lines carry the provenance
/// and the packing's parameters (shape, offset, spacing, radius), so `density` can pick
/// the isovalue without being told.
#include "core/provenance.h"
#include "model/isovalue.h"

#include <openvdb/Types.h>

#include <optional>
#include <string>
#include <vector>

namespace myomesh {

struct Sphere {
    openvdb::Vec3d centerNm{0.0};
    double radiusNm = 1.0;
};

/// Spheres and what they model: the layer shape and the surface offset the isovalue is for.
struct PseudoMolecule {
    std::vector<Sphere> spheres;
    /// The isovalue parameters the packing was made for (radius, spacing, offset, shape);
    /// empty when unknown (a PQR file from elsewhere).
    std::optional<IsovalueParams> isovalueParams;
    std::string residueName = "PSM"; ///< PQR residue name (3 letters)
};

/// Writes \p molecule as PQR atomically; throws Error(path, ...).
void writePqr(const std::string& path, const PseudoMolecule& molecule, const Provenance& provenance);

/// Reads a PQR file (ATOM/HETATM records; x, y, z and radius in Angstrom). Throws
/// Error(path, ...) naming the line on malformed records, non-finite values or radii <= 0.
PseudoMolecule readPqr(const std::string& path);

} // namespace myomesh
