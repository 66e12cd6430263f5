#include "tetmesh/tet_mesh_file.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "tetmesh/tetrahedralize.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <set>
#include <unordered_map>
#include <vector>

namespace myomesh {

namespace {

std::string lowerExtension(const std::string& path)
{
    const auto slash = path.find_last_of('/');
    const auto dot = path.find_last_of('.');
    if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
    std::string ext = path.substr(dot);
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return ext;
}

std::string withoutExtension(const std::string& path)
{
    const auto slash = path.find_last_of('/');
    const auto dot = path.find_last_of('.');
    if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return path;
    return path.substr(0, dot);
}

/// One output text file: written to a temporary file, renamed by commit().
class TextFile {
public:
    explicit TextFile(const std::string& path) : out_(path)
    {
        file_ = std::fopen(out_.temporaryPath().c_str(), "w");
        if (!file_) throw Error(path, "cannot write: " + systemErrorMessage(errno));
        std::setvbuf(file_, nullptr, _IOFBF, 1 << 20);
    }
    ~TextFile()
    {
        if (file_) std::fclose(file_);
    }
    TextFile(const TextFile&) = delete;
    TextFile& operator=(const TextFile&) = delete;

    void print(const char* format, ...) __attribute__((format(printf, 2, 3)))
    {
        va_list args;
        va_start(args, format);
        std::vfprintf(file_, format, args);
        va_end(args);
    }
    void put(const std::string& s) { std::fwrite(s.data(), 1, s.size(), file_); }
    /// Flushes and closes; throws on write errors. Call for every file of a set before commit().
    void close()
    {
        const bool bad = std::ferror(file_) != 0;
        const int closed = std::fclose(file_);
        file_ = nullptr;
        if (bad || closed != 0) throw Error(out_.path(), "cannot write: " + systemErrorMessage(errno));
    }
    void commit() { out_.commit(); }

private:
    AtomicOutput out_;
    std::FILE* file_ = nullptr;
};

/// Base64 (RFC 4648, padded) of \p size bytes.
std::string base64(const unsigned char* data, std::size_t size)
{
    static const char digits[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out((size + 2) / 3 * 4, '=');
    char* o = out.data();
    std::size_t i = 0;
    for (; i + 3 <= size; i += 3, o += 4) {
        const std::uint32_t v = (std::uint32_t(data[i]) << 16) | (std::uint32_t(data[i + 1]) << 8) | data[i + 2];
        o[0] = digits[v >> 18];
        o[1] = digits[(v >> 12) & 63];
        o[2] = digits[(v >> 6) & 63];
        o[3] = digits[v & 63];
    }
    if (i < size) { // one or two bytes left: the rest of the quartet stays '='
        const bool two = i + 1 < size;
        const std::uint32_t v = (std::uint32_t(data[i]) << 16) | (two ? std::uint32_t(data[i + 1]) << 8 : 0);
        o[0] = digits[v >> 18];
        o[1] = digits[(v >> 12) & 63];
        if (two) o[2] = digits[(v >> 6) & 63];
    }
    return out;
}

/// One base64 stream written as it comes, 48 kB at a time: a whole array's stream in memory
/// (with its copies) took more than the mesh itself for a cell's 61 M tetrahedra.
class Base64Stream {
public:
    explicit Base64Stream(TextFile& file) : file_(file) { pending_.reserve(kChunk); }
    void write(const void* data, std::size_t size)
    {
        const unsigned char* p = static_cast<const unsigned char*>(data);
        while (size > 0) {
            const std::size_t n = std::min(size, kChunk - pending_.size());
            pending_.insert(pending_.end(), p, p + n);
            p += n, size -= n;
            if (pending_.size() == kChunk) file_.put(base64(pending_.data(), kChunk)), pending_.clear();
        }
    }
    /// The last bytes, padded, and the line's end.
    void finish()
    {
        file_.put(base64(pending_.data(), pending_.size()) + "\n");
        pending_.clear();
    }

private:
    static constexpr std::size_t kChunk = 3 * 16384; // whole quartets until the end
    TextFile& file_;
    std::vector<unsigned char> pending_;
};

/// A DataArray's \p count values valueAt(i) in VTK XML's inline binary form (header_type
/// UInt64, no compression): the byte count and the values, base64-encoded as one stream,
/// as VTK reads them.
template <typename T, typename ValueAt>
void putVtkBinary(TextFile& file, std::size_t count, ValueAt valueAt)
{
    Base64Stream out(file);
    const std::uint64_t bytes = count * sizeof(T);
    out.write(&bytes, sizeof bytes);
    std::vector<T> buffer;
    buffer.reserve(4096);
    for (std::size_t i = 0; i < count; ++i) {
        buffer.push_back(static_cast<T>(valueAt(i)));
        if (buffer.size() == 4096) out.write(buffer.data(), buffer.size() * sizeof(T)), buffer.clear();
    }
    out.write(buffer.data(), buffer.size() * sizeof(T));
    out.finish();
}

/// Provenance as comment lines with the given prefix.
std::string provenanceLines(const Provenance& p, const std::string& prefix)
{
    return prefix + " " + p.summary() + "\n" + prefix + " parameters: " + p.parameters.dump() + "\n";
}

/// XML comments may not contain "--" (command lines do).
std::string xmlComment(const Provenance& p)
{
    std::string s = p.summary() + "; parameters: " + p.parameters.dump();
    for (std::size_t k = s.find("--"); k != std::string::npos; k = s.find("--", k)) s.replace(k, 2, "- -");
    if (!s.empty() && s.back() == '-') s += ' ';
    return "<!-- " + s + " -->\n";
}

std::string regionName(const TetMeshWriteOptions& o, int id)
{
    const auto it = o.regionNames.find(id);
    return it != o.regionNames.end() ? it->second : "region_" + std::to_string(id);
}

std::string markerName(const TetMeshWriteOptions& o, int marker)
{
    const auto it = o.markerNames.find(marker);
    return it != o.markerNames.end() ? it->second : "surface_" + std::to_string(marker);
}

/// Text for an XML attribute value.
std::string xmlEscaped(const std::string& s)
{
    std::string r;
    for (char c : s) {
        if (c == '&') r += "&amp;";
        else if (c == '<') r += "&lt;";
        else if (c == '>') r += "&gt;";
        else if (c == '"') r += "&quot;";
        else if (c == '\n' || c == '\r') r += ' ';
        else r += c;
    }
    return r;
}

/// A Gmsh physical name: quoted, with no escapes, so no '"' or line end inside.
std::string mshName(std::string s)
{
    for (char& c : s)
        if (c == '"' || c == '\n' || c == '\r') c = '_';
    return s;
}

/// The names of the mesh's regions and face markers as comment lines ("<prefix> region 1:
/// cytosol"), for the formats that have no other place for them; "" when none is named.
std::string nameComments(const TetMesh& mesh, const TetMeshWriteOptions& o, const std::string& prefix)
{
    std::string s;
    for (int r : std::set<int>(mesh.regions.begin(), mesh.regions.end()))
        if (o.regionNames.count(r)) s += prefix + " region " + std::to_string(r) + ": " + o.regionNames.at(r) + "\n";
    for (int m : std::set<int>(mesh.faceMarkers.begin(), mesh.faceMarkers.end()))
        if (o.markerNames.count(m)) s += prefix + " face marker " + std::to_string(m) + ": " + o.markerNames.at(m) + "\n";
    for (char& c : s)
        if (c == '\r') c = ' ';
    return s;
}

void checkMesh(const std::string& path, const TetMesh& mesh)
{
    if (mesh.regions.size() != mesh.tetrahedra.size()) throw Error(path, "the mesh needs one region per tetrahedron");
    if (mesh.faceMarkers.size() != mesh.faces.size()) throw Error(path, "the mesh needs one marker per face");
}

/// For each marked face: a tetrahedron that has it and the local index of the vertex
/// opposite it (the face's local number in DOLFIN and MC).
/// Calls \p visit(face, tetrahedron, local) for each tetrahedron side that is a marked face
/// (mesh.faces[face]); local k is the side opposite the tetrahedron's vertex k.
template <typename Visit>
void forEachMarkedFaceSide(const TetMesh& mesh, Visit&& visit)
{
    struct Key {
        int a, b, c;
        bool operator==(const Key& o) const { return a == o.a && b == o.b && c == o.c; }
    };
    struct Hash {
        std::size_t operator()(const Key& k) const
        {
            return std::hash<long long>()((static_cast<long long>(k.a) * 73856093LL) ^ (static_cast<long long>(k.b) * 19349663LL) ^
                                          (static_cast<long long>(k.c) * 83492791LL));
        }
    };
    auto sorted = [](int a, int b, int c) {
        int v[3] = {a, b, c};
        std::sort(v, v + 3);
        return Key{v[0], v[1], v[2]};
    };
    std::unordered_map<Key, int, Hash> wanted; // face -> index in mesh.faces
    wanted.reserve(mesh.faces.size());
    for (std::size_t f = 0; f < mesh.faces.size(); ++f) wanted.emplace(sorted(mesh.faces[f][0], mesh.faces[f][1], mesh.faces[f][2]), static_cast<int>(f));
    for (std::size_t t = 0; t < mesh.tetrahedra.size(); ++t) {
        const Tetrahedron& tet = mesh.tetrahedra[t];
        for (int k = 0; k < 4; ++k) {
            const auto it = wanted.find(sorted(tet[(k + 1) % 4], tet[(k + 2) % 4], tet[(k + 3) % 4]));
            if (it != wanted.end()) visit(it->second, static_cast<int>(t), k);
        }
    }
}

/// For each marked face, the first tetrahedron (in order) that has it and its local side.
std::vector<std::pair<int, int>> faceCells(const TetMesh& mesh, const std::string& path)
{
    std::vector<std::pair<int, int>> cells(mesh.faces.size(), {-1, -1});
    forEachMarkedFaceSide(mesh, [&](int face, int t, int k) {
        if (cells[std::size_t(face)].first < 0) cells[std::size_t(face)] = {t, k};
    });
    for (const auto& c : cells)
        if (c.first < 0) throw Error(path, "a marked face is not a face of any tetrahedron");
    return cells;
}

void writeTetgenSet(const std::string& path, const TetMesh& mesh, const TetMeshWriteOptions& o)
{
    const std::string stem = withoutExtension(path);
    TextFile node(stem + ".node"), ele(stem + ".ele"), face(stem + ".face");
    const std::string comment = provenanceLines(o.provenance, "#") + nameComments(mesh, o, "#");
    node.put(comment);
    node.print("%zu 3 0 0\n", mesh.points.size());
    for (std::size_t i = 0; i < mesh.points.size(); ++i)
        node.print("%zu %.17g %.17g %.17g\n", i, mesh.points[i][0], mesh.points[i][1], mesh.points[i][2]);
    ele.put(comment);
    ele.print("%zu 4 1\n", mesh.tetrahedra.size());
    for (std::size_t t = 0; t < mesh.tetrahedra.size(); ++t) {
        const Tetrahedron& tet = mesh.tetrahedra[t];
        ele.print("%zu %d %d %d %d %d\n", t, tet[0], tet[1], tet[2], tet[3], mesh.regions[t]);
    }
    face.put(comment);
    face.print("%zu 1\n", mesh.faces.size());
    for (std::size_t f = 0; f < mesh.faces.size(); ++f)
        face.print("%zu %d %d %d %d\n", f, mesh.faces[f][0], mesh.faces[f][1], mesh.faces[f][2], mesh.faceMarkers[f]);
    node.close();
    ele.close();
    face.close();
    node.commit();
    ele.commit();
    face.commit();
}

void writeVtu(const std::string& path, const TetMesh& mesh, const TetMeshWriteOptions& o)
{
    // Binary (base64): four fifths of the ASCII file, about half its writing time; streamed,
    // so the writing needs no copy of the mesh.
    const std::vector<Tetrahedron>& tets = mesh.tetrahedra;
    TextFile f(path);
    f.put("<?xml version=\"1.0\"?>\n");
    f.put(xmlComment(o.provenance));
    f.put("<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<UnstructuredGrid>\n");
    // Region names as field data, one array per name holding [id, 3] (meshio's field_data of
    // a Gmsh file, so both read alike; ParaView lists them in the Information panel).
    std::string fieldData;
    for (int r : std::set<int>(mesh.regions.begin(), mesh.regions.end()))
        if (o.regionNames.count(r))
            fieldData += "<DataArray type=\"Int32\" Name=\"" + xmlEscaped(o.regionNames.at(r)) + "\" NumberOfTuples=\"2\" format=\"ascii\">" +
                         std::to_string(r) + " 3</DataArray>\n";
    if (!fieldData.empty()) f.put("<FieldData>\n" + fieldData + "</FieldData>\n");
    f.print("<Piece NumberOfPoints=\"%zu\" NumberOfCells=\"%zu\">\n", mesh.points.size(), tets.size());
    f.put("<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"binary\">\n");
    putVtkBinary<double>(f, 3 * mesh.points.size(), [&](std::size_t i) { return mesh.points[i / 3][int(i % 3)]; });
    f.put("</DataArray>\n</Points>\n<Cells>\n<DataArray type=\"Int32\" Name=\"connectivity\" format=\"binary\">\n");
    putVtkBinary<std::int32_t>(f, 4 * tets.size(), [&](std::size_t i) { return tets[i / 4][i % 4]; });
    f.put("</DataArray>\n<DataArray type=\"Int32\" Name=\"offsets\" format=\"binary\">\n");
    putVtkBinary<std::int32_t>(f, tets.size(), [](std::size_t t) { return 4 * (t + 1); });
    f.put("</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"binary\">\n");
    putVtkBinary<std::uint8_t>(f, tets.size(), [](std::size_t) { return 10; }); // VTK_TETRA
    f.put("</DataArray>\n</Cells>\n<CellData Scalars=\"region\">\n<DataArray type=\"Int32\" Name=\"region\" format=\"binary\">\n");
    putVtkBinary<std::int32_t>(f, tets.size(), [&](std::size_t t) { return mesh.regions[t]; });
    f.put("</DataArray>\n</CellData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    f.close();
    f.commit();
}

void writeMsh(const std::string& path, const TetMesh& mesh, const TetMeshWriteOptions& o)
{
    TextFile f(path);
    f.put("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n");
    // Gmsh and meshio skip sections they do not know.
    f.put("$Comments\n" + provenanceLines(o.provenance, "") + "$EndComments\n");
    const std::set<int> regions(mesh.regions.begin(), mesh.regions.end());
    const std::set<int> markers(mesh.faceMarkers.begin(), mesh.faceMarkers.end());
    f.print("$PhysicalNames\n%zu\n", regions.size() + markers.size());
    for (int m : markers) f.print("2 %d \"%s\"\n", m, mshName(markerName(o, m)).c_str());
    for (int r : regions) f.print("3 %d \"%s\"\n", r, mshName(regionName(o, r)).c_str());
    f.put("$EndPhysicalNames\n");
    f.print("$Nodes\n%zu\n", mesh.points.size());
    for (std::size_t i = 0; i < mesh.points.size(); ++i)
        f.print("%zu %.17g %.17g %.17g\n", i + 1, mesh.points[i][0], mesh.points[i][1], mesh.points[i][2]);
    f.put("$EndNodes\n");
    f.print("$Elements\n%zu\n", mesh.faces.size() + mesh.tetrahedra.size());
    std::size_t id = 1;
    // Element tags: physical group, then elementary entity (the same number).
    for (std::size_t k = 0; k < mesh.faces.size(); ++k, ++id) {
        const Triangle& t = mesh.faces[k];
        f.print("%zu 2 2 %d %d %d %d %d\n", id, mesh.faceMarkers[k], mesh.faceMarkers[k], t[0] + 1, t[1] + 1, t[2] + 1);
    }
    for (std::size_t k = 0; k < mesh.tetrahedra.size(); ++k, ++id) {
        const Tetrahedron& t = mesh.tetrahedra[k];
        f.print("%zu 4 2 %d %d %d %d %d %d\n", id, mesh.regions[k], mesh.regions[k], t[0] + 1, t[1] + 1, t[2] + 1, t[3] + 1);
    }
    f.put("$EndElements\n");
    f.close();
    f.commit();
}

void writeDolfinXml(const std::string& path, const TetMesh& mesh, const TetMeshWriteOptions& o)
{
    const std::vector<std::pair<int, int>> cells = faceCells(mesh, path);
    TextFile f(path), regionFile(withoutExtension(path) + "_region.xml");
    std::string comment = xmlComment(o.provenance);
    // DOLFIN's mesh_value_collection has no place for a value's name: a comment has them.
    std::string names = nameComments(mesh, o, "");
    for (std::size_t k = names.find("--"); k != std::string::npos; k = names.find("--", k)) names.replace(k, 2, "- -");
    if (!names.empty()) comment += "<!--\n" + names + "-->\n";
    f.put("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    f.put(comment);
    f.put("<dolfin xmlns:dolfin=\"http://fenicsproject.org\">\n  <mesh celltype=\"tetrahedron\" dim=\"3\">\n");
    f.print("    <vertices size=\"%zu\">\n", mesh.points.size());
    for (std::size_t i = 0; i < mesh.points.size(); ++i)
        f.print("      <vertex index=\"%zu\" x=\"%.17g\" y=\"%.17g\" z=\"%.17g\"/>\n", i, mesh.points[i][0], mesh.points[i][1], mesh.points[i][2]);
    f.print("    </vertices>\n    <cells size=\"%zu\">\n", mesh.tetrahedra.size());
    // Vertices ascending (DOLFIN's local ordering), so local facet k is opposite v_k.
    std::vector<Tetrahedron> sortedTets(mesh.tetrahedra);
    for (std::size_t t = 0; t < sortedTets.size(); ++t) {
        Tetrahedron& s = sortedTets[t];
        std::sort(s.begin(), s.end());
        f.print("      <tetrahedron index=\"%zu\" v0=\"%d\" v1=\"%d\" v2=\"%d\" v3=\"%d\"/>\n", t, s[0], s[1], s[2], s[3]);
    }
    f.put("    </cells>\n    <domains>\n");
    f.print("      <mesh_value_collection name=\"region\" type=\"uint\" dim=\"3\" size=\"%zu\">\n", mesh.tetrahedra.size());
    for (std::size_t t = 0; t < mesh.tetrahedra.size(); ++t)
        f.print("        <value cell_index=\"%zu\" local_entity=\"0\" value=\"%d\"/>\n", t, mesh.regions[t]);
    f.put("      </mesh_value_collection>\n");
    f.print("      <mesh_value_collection name=\"marker\" type=\"uint\" dim=\"2\" size=\"%zu\">\n", mesh.faces.size());
    for (std::size_t k = 0; k < mesh.faces.size(); ++k) {
        const auto [t, local] = cells[k];
        const int opposite = mesh.tetrahedra[t][local];
        const Tetrahedron& s = sortedTets[t];
        const int sortedLocal = static_cast<int>(std::find(s.begin(), s.end(), opposite) - s.begin());
        f.print("        <value cell_index=\"%d\" local_entity=\"%d\" value=\"%d\"/>\n", t, sortedLocal, mesh.faceMarkers[k]);
    }
    f.put("      </mesh_value_collection>\n    </domains>\n  </mesh>\n</dolfin>\n");

    regionFile.put("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    regionFile.put(comment);
    regionFile.print("<dolfin xmlns:dolfin=\"http://fenicsproject.org\">\n  <mesh_function type=\"uint\" dim=\"3\" size=\"%zu\">\n",
                     mesh.tetrahedra.size());
    for (std::size_t t = 0; t < mesh.tetrahedra.size(); ++t)
        regionFile.print("    <entity index=\"%zu\" value=\"%d\"/>\n", t, mesh.regions[t]);
    regionFile.put("  </mesh_function>\n</dolfin>\n");
    f.close();
    regionFile.close();
    f.commit();
    regionFile.commit();
}

void writeMcsf(const std::string& path, const TetMesh& mesh, const TetMeshWriteOptions& o)
{
    // FETK takes every nonzero face type for a boundary condition (odd Dirichlet, even
    // Neumann): a marked face between two tetrahedra (a membrane inside the domain, the jSR's
    // against the cytosol) is interior and gets 0; faces on the domain's boundary keep their
    // marker on their one tetrahedron.
    std::vector<std::array<int, 4>> faceTypes(mesh.tetrahedra.size(), {0, 0, 0, 0});
    std::vector<int> sides(mesh.faces.size(), 0);
    std::vector<std::pair<int, int>> cells(mesh.faces.size(), {-1, -1});
    forEachMarkedFaceSide(mesh, [&](int face, int t, int k) {
        if (sides[std::size_t(face)]++ == 0) cells[std::size_t(face)] = {t, k};
    });
    for (std::size_t k = 0; k < mesh.faces.size(); ++k) {
        if (sides[k] == 0) throw Error(path, "a marked face is not a face of any tetrahedron");
        if (sides[k] == 1) faceTypes[std::size_t(cells[k].first)][std::size_t(cells[k].second)] = mesh.faceMarkers[k];
    }
    TextFile f(path);
    f.put(provenanceLines(o.provenance, "%"));
    f.put(nameComments(mesh, o, "%"));
    f.put("\nmcsf_begin=1;\n\n");
    f.put("      dim=3;         % intrinsic manifold dimension\n");
    f.put("    dimii=3;         % imbedding manifold dimension\n");
    f.print(" vertices=%zu;         %% number of vertices\n", mesh.points.size());
    f.print("simplices=%zu;         %% number of simplices\n\n", mesh.tetrahedra.size());
    f.put("vert=[\n%-------- ---- ----------------- ----------------- -----------------\n");
    f.put("% Vert-ID Chrt X-Coordinate      Y-Coordinate      Z-Coordinate\n");
    f.put("%-------- ---- ----------------- ----------------- -----------------\n");
    for (std::size_t i = 0; i < mesh.points.size(); ++i)
        f.print("%zu 0 %.17g %.17g %.17g\n", i, mesh.points[i][0], mesh.points[i][1], mesh.points[i][2]);
    f.put("];\n\nsimp=[\n%-------- ---- ---- ------------------- ---------------------------------------\n");
    f.put("% Simp-ID Grp  Mat  Face-Types          Vertex-Numbers\n");
    f.put("%-------- ---- ---- ------------------- ---------------------------------------\n");
    for (std::size_t t = 0; t < mesh.tetrahedra.size(); ++t) {
        const Tetrahedron& tet = mesh.tetrahedra[t];
        const auto& ft = faceTypes[t];
        f.print("%zu 0 %d %d %d %d %d %d %d %d %d\n", t, mesh.regions[t], ft[0], ft[1], ft[2], ft[3], tet[0], tet[1], tet[2], tet[3]);
    }
    f.put("];\n\nmcsf_end=1;\n");
    f.close();
    f.commit();
}

void writeMdl(const std::string& path, const TetMesh& mesh, const TetMeshWriteOptions& o)
{
    TextFile f(path);
    std::string comment = provenanceLines(o.provenance, "");
    for (std::size_t k = comment.find("*/"); k != std::string::npos; k = comment.find("*/", k)) comment.replace(k, 2, "* /");
    f.put("/* " + comment + "   Coordinates in um. */\n\n");
    const std::set<int> markers(mesh.faceMarkers.begin(), mesh.faceMarkers.end());
    for (int m : markers) {
        std::vector<int> local(mesh.points.size(), -1);
        std::vector<int> used;
        std::vector<Triangle> tris;
        for (std::size_t k = 0; k < mesh.faces.size(); ++k) {
            if (mesh.faceMarkers[k] != m) continue;
            Triangle t;
            for (int j = 0; j < 3; ++j) {
                int& l = local[mesh.faces[k][j]];
                if (l < 0) {
                    l = static_cast<int>(used.size());
                    used.push_back(mesh.faces[k][j]);
                }
                t[j] = l;
            }
            tris.push_back(t);
        }
        const std::string name = markerName(o, m);
        // MDL identifiers (the lexer's VAR): a letter, then letters, digits, '_' or '.'.
        bool identifier = !name.empty() && std::isalpha(static_cast<unsigned char>(name[0]));
        for (char c : name) identifier = identifier && (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.');
        if (!identifier)
            throw Error(path, "cannot write: MDL object name '" + name + "' must start with a letter and hold only letters, digits, '_' and '.'");
        f.print("%s POLYGON_LIST\n{\n  VERTEX_LIST\n  {\n", name.c_str());
        for (int v : used) f.print("    [%.17g, %.17g, %.17g]\n", mesh.points[v][0] * 1e-3, mesh.points[v][1] * 1e-3, mesh.points[v][2] * 1e-3);
        f.put("  }\n  ELEMENT_CONNECTIONS\n  {\n");
        for (const Triangle& t : tris) f.print("    [%d, %d, %d]\n", t[0], t[1], t[2]);
        // A named surface's region is its membrane (MCell: ttubule[membrane]); else the marker's.
        const std::string region = o.markerNames.count(m) ? "membrane" : "marker_" + std::to_string(m);
        f.print("  }\n  DEFINE_SURFACE_REGIONS\n  {\n    %s\n    {\n      ELEMENT_LIST = [ALL_ELEMENTS]\n    }\n  }\n}\n\n",
                region.c_str());
    }
    f.close();
    f.commit();
}

} // namespace

std::map<int, std::set<int>> enclosingMarkers(const TetMesh& mesh)
{
    std::map<int, std::set<int>> inside;
    forEachMarkedFaceSide(mesh, [&](int face, int t, int k) {
        const Triangle& f = mesh.faces[std::size_t(face)];
        const Vec3& a = mesh.points[std::size_t(f[0])];
        const Vec3 outward = OpenMesh::cross(mesh.points[std::size_t(f[1])] - a, mesh.points[std::size_t(f[2])] - a);
        const Vec3& opposite = mesh.points[std::size_t(mesh.tetrahedra[std::size_t(t)][std::size_t(k)])];
        if (OpenMesh::dot(outward, opposite - a) < 0) inside[mesh.regions[std::size_t(t)]].insert(mesh.faceMarkers[std::size_t(face)]);
    });
    return inside;
}

bool isTetMeshPath(const std::string& path)
{
    const std::string e = lowerExtension(path);
    return e == ".node" || e == ".vtu" || e == ".msh" || e == ".xml" || e == ".mcsf" || e == ".m" || e == ".mdl";
}

TetMeshFormat tetMeshFormatOf(const std::string& path)
{
    const std::string e = lowerExtension(path);
    if (e == ".node") return TetMeshFormat::TetGen;
    if (e == ".vtu") return TetMeshFormat::Vtu;
    if (e == ".msh") return TetMeshFormat::Msh;
    if (e == ".xml") return TetMeshFormat::DolfinXml;
    if (e == ".mcsf" || e == ".m") return TetMeshFormat::Mcsf;
    if (e == ".mdl") return TetMeshFormat::Mdl;
    throw Error(path, "unknown tetrahedral mesh format (expected .vtu .msh .node .xml .mcsf .m .mdl)");
}

std::vector<std::string> tetMeshOutputPaths(const std::string& path)
{
    const std::string stem = withoutExtension(path);
    switch (tetMeshFormatOf(path)) {
    case TetMeshFormat::TetGen: return {stem + ".node", stem + ".ele", stem + ".face"};
    case TetMeshFormat::DolfinXml: return {path, stem + "_region.xml"};
    default: return {path};
    }
}

void writeTetMesh(const std::string& path, const TetMesh& mesh, const TetMeshWriteOptions& options)
{
    const TetMeshFormat format = tetMeshFormatOf(path);
    checkMesh(path, mesh);
    switch (format) {
    case TetMeshFormat::TetGen: writeTetgenSet(path, mesh, options); break;
    case TetMeshFormat::Vtu: writeVtu(path, mesh, options); break;
    case TetMeshFormat::Msh: writeMsh(path, mesh, options); break;
    case TetMeshFormat::DolfinXml: writeDolfinXml(path, mesh, options); break;
    case TetMeshFormat::Mcsf: writeMcsf(path, mesh, options); break;
    case TetMeshFormat::Mdl: writeMdl(path, mesh, options); break;
    }
}

void writeTetgenPoly(const std::string& path, const TetgenPlc& plc, const Provenance& provenance)
{
    TextFile f(path);
    f.put(provenanceLines(provenance, "#"));
    f.print("# part 1: nodes\n%zu 3 0 0\n", plc.points.size());
    for (std::size_t i = 0; i < plc.points.size(); ++i)
        f.print("%zu %.17g %.17g %.17g\n", i, plc.points[i][0], plc.points[i][1], plc.points[i][2]);
    f.print("# part 2: facets (marker = facet index + 1)\n%zu 1\n", plc.facets.size());
    for (std::size_t k = 0; k < plc.facets.size(); ++k)
        f.print("1 0 %zu\n3 %d %d %d\n", k + 1, plc.facets[k][0], plc.facets[k][1], plc.facets[k][2]);
    f.print("# part 3: holes\n%zu\n", plc.holes.size());
    for (std::size_t h = 0; h < plc.holes.size(); ++h)
        f.print("%zu %.17g %.17g %.17g\n", h, plc.holes[h][0], plc.holes[h][1], plc.holes[h][2]);
    f.print("# part 4: regions (x y z attribute max-volume)\n%zu\n", plc.regions.size());
    for (std::size_t r = 0; r < plc.regions.size(); ++r) {
        const TetgenPlc::Region& g = plc.regions[r];
        f.print("%zu %.17g %.17g %.17g %d %.17g\n", r, g.point[0], g.point[1], g.point[2], g.id, g.maxVolume > 0 ? g.maxVolume : -1.0);
    }
    f.close();
    f.commit();
}

} // namespace myomesh
