#pragma once
/// \file mesh_file.h
/// Reading and writing surface meshes; the format follows the file extension:
/// .off .obj .ply (ASCII and binary; written binary little-endian, with double
/// coordinates) .stl (ASCII and binary; written binary) .vtk (legacy polydata)
/// .mdl (MCell polygon list; write only; coordinates in um as MCell expects).
/// Writers are atomic (temporary file, then rename) and record provenance in a comment
/// (OFF/OBJ/PLY/VTK/MDL) or the header (binary STL).
#include "core/provenance.h"
#include "mesh/triangle_mesh.h"

#include <string>

namespace myomesh {

struct MeshWriteOptions {
    Provenance provenance;              ///< recorded in the file
    std::string surfaceName = "surface"; ///< MDL object name, VTK title
    /// MDL: one surface region per marker value, named regionPrefix + marker
    /// (or regionPrefix alone when there are no markers).
    std::string regionPrefix = "membrane";
};

/// True for extensions this module reads or writes (".off", ".obj", ...; case-insensitive).
bool isMeshPath(const std::string& path);

/// Reads a surface mesh. Throws Error(path, problem) on unreadable or malformed files
/// (bad counts, indices out of range, non-finite coordinates, non-triangle faces are
/// split into fans).
TriangleMesh readMesh(const std::string& path);

/// Writes \p mesh atomically; throws Error(path, problem).
void writeMesh(const std::string& path, const TriangleMesh& mesh, const MeshWriteOptions& options = {});

} // namespace myomesh
