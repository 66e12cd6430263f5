#pragma once
/// \file fuzz_mesh.h
/// The mesh targets (fuzz_off, fuzz_obj, fuzz_ply, fuzz_stl, fuzz_vtk): readMesh on a file
/// of the target's extension. A mesh that comes back must keep readMesh's promises: finite
/// coordinates, vertex indices in range, one marker per triangle or none.
#include "fuzz_support.h"
#include "mesh/mesh_file.h"

#include <cmath>

namespace myomesh_fuzz {

inline void checkMesh(const myomesh::TriangleMesh& mesh, const std::string& path)
{
    for (const myomesh::Vec3& v : mesh.vertices)
        for (int i = 0; i < 3; ++i)
            if (!std::isfinite(v[i])) contractBroken(path + ": a non-finite coordinate accepted");
    const long long n = static_cast<long long>(mesh.vertices.size());
    for (const myomesh::Triangle& t : mesh.triangles)
        for (int i : t)
            if (i < 0 || i >= n) contractBroken(path + ": vertex index " + std::to_string(i) + " out of range accepted");
    if (!mesh.markers.empty() && mesh.markers.size() != mesh.triangles.size())
        contractBroken(path + ": " + std::to_string(mesh.markers.size()) + " markers for " +
                       std::to_string(mesh.triangles.size()) + " triangles");
}

inline void fuzzMesh(const std::uint8_t* data, std::size_t size, const std::string& suffix)
{
    fuzzOneFile(data, size, suffix, [](const std::string& path) { checkMesh(myomesh::readMesh(path), path); });
}

} // namespace myomesh_fuzz
