#pragma once
/// \file mesh_file.h
/// Reading and writing surface meshes; the format follows the file extension:
/// .off .obj .ply (ASCII and binary; written binary little-endian, float coordinates unless
/// MeshWriteOptions::plyDouble) .stl (ASCII and binary; written binary) .vtk (legacy
/// polydata) .mdl (MCell polygon list; write only; coordinates in um as MCell expects).
/// Writers are atomic (temporary file, then rename) and record provenance in a comment
/// (OFF/OBJ/PLY/VTK/MDL) or the header (binary STL), with the surface's name and the unit of
/// the coordinates (`name: ttubule`, `units: um`), which readMesh reads back.
#include "core/provenance.h"
#include "mesh/triangle_mesh.h"

#include <string>

namespace myomesh {

struct MeshWriteOptions {
    Provenance provenance; ///< recorded in the file
    /// The surface's name (a class: ttubule, jsr): OBJ object, MDL object, PLY/OFF comment,
    /// VTK title, STL header. Empty: unknown, recorded nowhere; OBJ and MDL, which need one,
    /// write "surface".
    std::string surfaceName;
    /// MDL: one surface region per marker value, named regionPrefix + marker
    /// (or regionPrefix alone when there are no markers).
    std::string regionPrefix = "membrane";
    /// Length unit of the written coordinates (the mesh is in nm): "nm", "um", "mm" or "m"
    /// (meshUnitNm). Recorded in the file; MDL is always in um, as MCell expects.
    std::string unit = "nm";
    /// PLY: double coordinates (exact) instead of float, which more readers take (vdb_tool
    /// rejects double).
    bool plyDouble = false;
};

/// What a mesh file states about itself, beside the mesh.
struct MeshFileInfo {
    std::string name;        ///< the surface name it records ("" when none)
    std::string unit = "nm"; ///< the unit its coordinates are in, as recorded ("nm" when none is)
};

/// Nanometres per mesh export unit: "nm" 1, "um" (or "µm") 1000, "mm" 1e6, "m" 1e9; 0 for
/// anything else.
double meshUnitNm(const std::string& unit);

/// True for extensions this module reads or writes (".off", ".obj", ...; case-insensitive).
bool isMeshPath(const std::string& path);

/// Reads a surface mesh, in nm: coordinates a file records in another unit (`units: um`,
/// as writeMesh writes it) are scaled to nm. \p info, when given, receives the recorded name
/// and unit. Throws Error(path, problem) on unreadable or malformed files (bad counts,
/// indices out of range, non-finite coordinates, an unknown recorded unit); non-triangle
/// faces are split into fans.
/// \param path the file; its extension chooses the format
/// \param info (optional) the recorded name and unit
TriangleMesh readMesh(const std::string& path, MeshFileInfo* info = nullptr);

/// Writes \p mesh atomically.
/// \param path the file; its extension chooses the format
/// \param mesh the surface (nm), with markers when it has them
/// \param options name, unit, PLY precision, provenance
/// \throws Error(path, problem) for an unknown extension or unit, a bad MDL name, a failed write.
void writeMesh(const std::string& path, const TriangleMesh& mesh, const MeshWriteOptions& options = {});

} // namespace myomesh
