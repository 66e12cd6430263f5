#pragma once
/// \file tet_mesh_file.h
/// Writing tetrahedral meshes; the format follows the extension:
/// - .node  TetGen set: .node, .ele (region attribute), .face (marker), 0-based
/// - .vtu   VTK XML unstructured grid (binary) with a `region` cell array (ParaView), and
///          the named regions as field data (one array per name: [id, 3])
/// - .msh   Gmsh 2.2 ASCII: tetrahedra and marked triangles, physical groups named in
///          $PhysicalNames (3D: regions, 2D: face markers); meshio and DOLFINx read it
/// - .xml   DOLFIN XML: the mesh with its <domains> (regions dim 3, face markers dim 2), and
///          <stem>_region.xml, a cell MeshFunction of the regions
/// - .mcsf .m  FETK/MC MCSF: vertices with chart 0, simplices with group 0, material =
///          region, face types = the marker of the face opposite each vertex (0 inside)
/// - .mdl   MCell: one POLYGON_LIST per face marker (coordinates in um), named after the
///          marker, with a surface region (`membrane` when the marker is named)
/// All writers are atomic (every file of a set is committed after all are written) and
/// record provenance in a comment; the TetGen set, DOLFIN XML and MCSF list the names of
/// the regions and markers in comments, having no other place for them.
#include "core/provenance.h"
#include "tetmesh/tet_mesh.h"

#include <map>
#include <set>
#include <string>
#include <vector>

namespace myomesh {

struct TetgenPlc;

enum class TetMeshFormat { TetGen, Vtu, Msh, DolfinXml, Mcsf, Mdl };

struct TetMeshWriteOptions {
    Provenance provenance;
    std::map<int, std::string> regionNames; ///< physical names (cytosol, jsr_lumen); default "region_<id>"
    std::map<int, std::string> markerNames; ///< (ttubule, jsr, bound); default "surface_<marker>"
};

/// Per region id: the markers of the marked faces the region lies inside of (one of its
/// tetrahedra on the inner side of the face; faces wind counter-clockwise seen from outside).
/// A region TetGen numbered itself, a component of a surface that no seed reached, lies
/// inside that surface's marker alone: this says whose it is.
std::map<int, std::set<int>> enclosingMarkers(const TetMesh& mesh);

/// True for extensions written here (case-insensitive).
bool isTetMeshPath(const std::string& path);

/// The format of \p path; throws Error(path, ...) for other extensions.
TetMeshFormat tetMeshFormatOf(const std::string& path);

/// Every file writeTetMesh(path) writes (.node gives .node .ele .face; .xml adds _region.xml).
std::vector<std::string> tetMeshOutputPaths(const std::string& path);

/// Writes \p mesh in the format of \p path's extension; throws Error(path, problem).
void writeTetMesh(const std::string& path, const TetMesh& mesh, const TetMeshWriteOptions& options = {});

/// Writes the PLC as a TetGen .poly file (0-based, facet markers = facet index + 1, holes,
/// regions with attribute and volume bound) so the `tetgen` program can mesh the same input.
void writeTetgenPoly(const std::string& path, const TetgenPlc& plc, const Provenance& provenance = {});

} // namespace myomesh
