#include "mesh/mesh_file.h"

#include "core/atomic_output.h"
#include "core/error.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

namespace myomesh {

namespace {

namespace fs = std::filesystem;

enum class MeshFormat { Off, Obj, Ply, Stl, Vtk, Mdl, Unknown };

std::string lowerCase(std::string s)
{
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return s;
}

MeshFormat formatOf(const std::string& path)
{
    const std::string ext = lowerCase(fs::path(path).extension().string());
    if (ext == ".off") return MeshFormat::Off;
    if (ext == ".obj") return MeshFormat::Obj;
    if (ext == ".ply") return MeshFormat::Ply;
    if (ext == ".stl") return MeshFormat::Stl;
    if (ext == ".vtk") return MeshFormat::Vtk;
    if (ext == ".mdl") return MeshFormat::Mdl;
    return MeshFormat::Unknown;
}

const char* kFormatList = ".off, .obj, .ply, .stl, .vtk or .mdl";

bool equalsNoCase(std::string_view a, std::string_view b)
{
    if (a.size() != b.size()) return false;
    for (std::size_t i = 0; i < a.size(); ++i)
        if (std::tolower(static_cast<unsigned char>(a[i])) != std::tolower(static_cast<unsigned char>(b[i])))
            return false;
    return true;
}

struct FileCloser {
    void operator()(std::FILE* f) const
    {
        if (f) std::fclose(f);
    }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

/// The whole file in memory: parsing a buffer is much faster than stream extraction.
std::string readFileBytes(const std::string& path)
{
    std::error_code ec;
    if (fs::is_directory(path, ec)) throw Error(path, "cannot open: is a directory");
    FilePtr file(std::fopen(path.c_str(), "rb"));
    if (!file) throw Error(path, "cannot open: " + systemErrorMessage(errno));
    // Sized from the file first: appending chunks would copy a 1.4 GB surface twice over as
    // the string doubles. A file whose size is unknown (a pipe) grows chunk by chunk.
    std::string bytes;
    const std::uintmax_t size = fs::is_regular_file(path, ec) ? fs::file_size(path, ec) : 0;
    if (!ec && size > 0) bytes.resize(std::size_t(size));
    std::size_t filled = 0, n;
    while (filled < bytes.size() && (n = std::fread(&bytes[filled], 1, bytes.size() - filled, file.get())) > 0) filled += n;
    bytes.resize(filled);
    char chunk[1 << 16];
    while ((n = std::fread(chunk, 1, sizeof chunk, file.get())) > 0) bytes.append(chunk, n);
    if (std::ferror(file.get())) throw Error(path, "read error: " + systemErrorMessage(errno));
    return bytes;
}

/// Coordinates beyond this magnitude are rejected: the cubes a volume sums, and the squares
/// of edge lengths, must stay finite in double precision.
constexpr double kMaxCoordinate = 1e30;

/// A coordinate a mesh can hold: finite and within +-kMaxCoordinate.
inline bool usableCoordinate(double v) { return std::isfinite(v) && std::fabs(v) <= kMaxCoordinate; }

const char* const kUnusableCoordinate = "non-finite coordinate, or one beyond +-1e30";

/// Parses a whole token as a double (std::from_chars does not take a leading '+').
bool parseDouble(std::string_view s, double& v)
{
    if (!s.empty() && s[0] == '+') s.remove_prefix(1);
    if (s.empty()) return false;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool parseInteger(std::string_view s, long long& v)
{
    if (!s.empty() && s[0] == '+') s.remove_prefix(1);
    if (s.empty()) return false;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

/// Tokenizer over a text buffer that knows the current line number, for error messages.
/// word() crosses line ends; lineWord() stays on the current line. \p comment starts a
/// comment that runs to the end of the line ('\0': no comments).
class TextScanner {
public:
    TextScanner(const std::string& path, const char* begin, const char* end, char comment, std::size_t firstLine = 1)
        : path_(path), p_(begin), end_(end), comment_(comment), line_(firstLine)
    {
    }

    std::size_t line() const { return line_; }
    const char* position() const { return p_; }
    std::size_t remaining() const { return std::size_t(end_ - p_); }

    /// Fails unless \p count items of at least \p bytesEach bytes fit in the rest of the text:
    /// checked before allocating for a count a header announces.
    void requireRoom(std::uint64_t count, std::uint64_t bytesEach, const char* what)
    {
        if (count > (std::uint64_t(remaining()) + 1) / bytesEach)
            fail("truncated: " + std::to_string(count) + " " + what + " announced, but only " +
                 std::to_string(remaining()) + " bytes follow");
    }

    [[noreturn]] void fail(const std::string& what) const
    {
        throw Error(path_, "line " + std::to_string(line_) + ": " + what);
    }

    /// The next token, crossing line ends; empty at the end of the file.
    std::string_view word()
    {
        for (;;) {
            skipBlanks();
            if (p_ >= end_) return {};
            if (*p_ == '\n') {
                ++line_;
                ++p_;
                continue;
            }
            break;
        }
        return take();
    }

    /// The next token of the current line; empty at the line end.
    std::string_view lineWord()
    {
        skipBlanks();
        if (p_ >= end_ || *p_ == '\n') return {};
        return take();
    }

    /// Moves past the end of the current line.
    void skipLine()
    {
        const char* nl = static_cast<const char*>(std::memchr(p_, '\n', std::size_t(end_ - p_)));
        if (!nl) {
            p_ = end_;
            return;
        }
        p_ = nl + 1;
        ++line_;
    }

    /// Moves to the first token of the next line that has one (skipping blank and comment
    /// lines); false at the end of the file. Call it at the start of a line.
    bool nextContentLine()
    {
        for (;;) {
            skipBlanks();
            if (p_ >= end_) return false;
            if (*p_ == '\n') {
                ++line_;
                ++p_;
                continue;
            }
            return true;
        }
    }

    /// The rest of the current line (without the line end), consumed.
    std::string_view restOfLine()
    {
        const char* start = p_;
        const char* nl = static_cast<const char*>(std::memchr(p_, '\n', std::size_t(end_ - p_)));
        const char* stop = nl ? nl : end_;
        std::string_view s(start, std::size_t(stop - start));
        if (!s.empty() && s.back() == '\r') s.remove_suffix(1);
        p_ = stop;
        return s;
    }

    double number(std::string_view token, const char* what)
    {
        double v;
        if (token.empty()) fail(std::string("missing ") + what);
        if (!parseDouble(token, v)) fail(std::string("bad ") + what + " '" + std::string(token) + "'");
        return v;
    }
    /// A finite coordinate from the current line (lineMode) or the next token.
    double coordinate(bool lineMode)
    {
        const double v = number(lineMode ? lineWord() : word(), "coordinate");
        if (!usableCoordinate(v)) fail(kUnusableCoordinate);
        return v;
    }
    long long integer(std::string_view token, const char* what)
    {
        long long v;
        if (token.empty()) fail(std::string("missing ") + what);
        if (!parseInteger(token, v)) fail(std::string("bad ") + what + " '" + std::string(token) + "'");
        return v;
    }

private:
    void skipBlanks()
    {
        while (p_ < end_) {
            const char c = *p_;
            if (c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v') {
                ++p_;
            } else if (comment_ && c == comment_) {
                const char* nl = static_cast<const char*>(std::memchr(p_, '\n', std::size_t(end_ - p_)));
                p_ = nl ? nl : end_;
            } else {
                break;
            }
        }
    }
    std::string_view take()
    {
        const char* start = p_;
        while (p_ < end_) {
            const char c = *p_;
            if (c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v' ||
                (comment_ && c == comment_))
                break;
            ++p_;
        }
        return std::string_view(start, std::size_t(p_ - start));
    }

    const std::string& path_;
    const char* p_;
    const char* end_;
    char comment_;
    std::size_t line_;
};

/// Appends polygon \p poly (vertex indices) as a fan of triangles.
inline void addFan(TriangleMesh& mesh, const std::vector<int>& poly, std::vector<int>* markers = nullptr, int marker = 0)
{
    for (std::size_t k = 1; k + 1 < poly.size(); ++k) {
        mesh.triangles.push_back({poly[0], poly[k], poly[k + 1]});
        if (markers) markers->push_back(marker);
    }
}

// ---------------------------------------------------------------------------------------
// OFF

TriangleMesh readOff(const std::string& path, const std::string& text)
{
    TextScanner in(path, text.data(), text.data() + text.size(), '#');
    if (!in.nextContentLine()) throw Error(path, "empty file (expected an OFF header)");
    const std::string_view magic = in.lineWord();
    // OFF variants with per-vertex colours or normals (COFF, NOFF, ...) keep x y z first.
    if (magic.size() < 3 || magic.substr(magic.size() - 3) != "OFF")
        in.fail("not an OFF file (first word '" + std::string(magic) + "', expected OFF)");
    std::string_view token = in.lineWord();
    if (token.empty()) {
        in.skipLine();
        if (!in.nextContentLine()) in.fail("truncated: missing vertex and face counts");
        token = in.lineWord();
    }
    const long long nv = in.integer(token, "vertex count");
    const long long nf = in.integer(in.lineWord(), "face count");
    if (nv < 0 || nf < 0 || nv > std::numeric_limits<int>::max() || nf > std::numeric_limits<int>::max())
        in.fail("bad counts " + std::to_string(nv) + " " + std::to_string(nf));
    in.skipLine();

    // Reserved no further than the rest of the file can hold (a vertex line takes at least
    // 6 bytes, "0 0 0\n", a face 8): a header's counts alone allocate nothing.
    const std::size_t rest = in.remaining();
    TriangleMesh mesh;
    mesh.vertices.reserve(std::min<std::size_t>(std::size_t(nv), rest / 6 + 1));
    for (long long i = 0; i < nv; ++i) {
        if (!in.nextContentLine())
            in.fail("truncated: expected " + std::to_string(nv) + " vertices, found " + std::to_string(i));
        Vec3 v;
        for (int k = 0; k < 3; ++k) v[k] = in.coordinate(true);
        mesh.vertices.push_back(v);
        in.skipLine();
    }
    mesh.triangles.reserve(std::min<std::size_t>(std::size_t(nf), in.remaining() / 8 + 1));
    std::vector<int> poly;
    for (long long f = 0; f < nf; ++f) {
        if (!in.nextContentLine())
            in.fail("truncated: expected " + std::to_string(nf) + " faces, found " + std::to_string(f));
        const long long n = in.integer(in.lineWord(), "face vertex count");
        if (n < 3) in.fail("face " + std::to_string(f) + " has " + std::to_string(n) + " vertices (need at least 3)");
        poly.clear();
        for (long long k = 0; k < n; ++k) {
            const long long idx = in.integer(in.lineWord(), "vertex index");
            if (idx < 0 || idx >= nv)
                in.fail("face " + std::to_string(f) + ": vertex index " + std::to_string(idx) + " out of range [0, " +
                        std::to_string(nv) + ")");
            poly.push_back(int(idx));
        }
        addFan(mesh, poly);
        in.skipLine();
    }
    return mesh;
}

// ---------------------------------------------------------------------------------------
// OBJ

TriangleMesh readObj(const std::string& path, const std::string& text)
{
    TextScanner in(path, text.data(), text.data() + text.size(), '#');
    TriangleMesh mesh;
    std::vector<int> poly;
    std::size_t faces = 0;
    while (in.nextContentLine()) {
        const std::string_view key = in.lineWord();
        if (key == "v") {
            Vec3 v;
            for (int k = 0; k < 3; ++k) v[k] = in.coordinate(true);
            if (mesh.vertices.size() >= std::size_t(std::numeric_limits<int>::max())) in.fail("too many vertices");
            mesh.vertices.push_back(v);
        } else if (key == "f") {
            poly.clear();
            const long long nv = static_cast<long long>(mesh.vertices.size());
            for (std::string_view t = in.lineWord(); !t.empty(); t = in.lineWord()) {
                const std::string_view first = t.substr(0, t.find('/')); // v, v/vt, v//vn, v/vt/vn
                long long idx = in.integer(first, "vertex index");
                if (idx < 0) idx += nv; // relative to the vertices read so far
                else idx -= 1;
                if (idx < 0 || idx >= nv)
                    in.fail("face " + std::to_string(faces) + ": vertex index " + std::string(first) +
                            " out of range (" + std::to_string(nv) + " vertices so far)");
                poly.push_back(int(idx));
            }
            if (poly.size() < 3)
                in.fail("face " + std::to_string(faces) + " has " + std::to_string(poly.size()) +
                        " vertices (need at least 3)");
            addFan(mesh, poly);
            ++faces;
        }
        // vn, vt, g, o, s, usemtl, l, p: not part of a triangle surface.
        in.skipLine();
    }
    return mesh;
}

// ---------------------------------------------------------------------------------------
// PLY

enum class PlyType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64, None };

PlyType plyType(std::string_view s)
{
    if (s == "char" || s == "int8") return PlyType::Int8;
    if (s == "uchar" || s == "uint8") return PlyType::UInt8;
    if (s == "short" || s == "int16") return PlyType::Int16;
    if (s == "ushort" || s == "uint16") return PlyType::UInt16;
    if (s == "int" || s == "int32") return PlyType::Int32;
    if (s == "uint" || s == "uint32") return PlyType::UInt32;
    if (s == "float" || s == "float32") return PlyType::Float32;
    if (s == "double" || s == "float64") return PlyType::Float64;
    return PlyType::None;
}

std::size_t plySize(PlyType t)
{
    switch (t) {
    case PlyType::Int8:
    case PlyType::UInt8: return 1;
    case PlyType::Int16:
    case PlyType::UInt16: return 2;
    case PlyType::Int32:
    case PlyType::UInt32:
    case PlyType::Float32: return 4;
    case PlyType::Float64: return 8;
    case PlyType::None: break;
    }
    return 0;
}

struct PlyProperty {
    std::string name;
    PlyType type = PlyType::None;
    bool list = false;
    PlyType countType = PlyType::None;
};

struct PlyElement {
    std::string name;
    std::size_t count = 0;
    std::vector<PlyProperty> properties;
};

template <typename T>
T loadBytes(const unsigned char* p, bool swap)
{
    unsigned char b[sizeof(T)];
    std::memcpy(b, p, sizeof(T));
    if (swap) std::reverse(b, b + sizeof(T));
    T v;
    std::memcpy(&v, b, sizeof(T));
    return v;
}

bool hostLittleEndian()
{
    const std::uint16_t one = 1;
    unsigned char b;
    std::memcpy(&b, &one, 1);
    return b == 1;
}

/// Values of a binary PLY body, each converted to double (exact for all PLY integer types).
class PlyBinarySource {
public:
    PlyBinarySource(const std::string& path, const unsigned char* p, const unsigned char* end, bool bigEndian)
        : path_(path), p_(p), end_(end), swap_(bigEndian == hostLittleEndian())
    {
    }
    void setLocation(const std::string* element, std::size_t index)
    {
        element_ = element;
        index_ = index;
    }
    [[noreturn]] void fail(const std::string& what) const
    {
        throw Error(path_, *element_ + " " + std::to_string(index_) + ": " + what);
    }
    double next(PlyType t)
    {
        const std::size_t n = plySize(t);
        if (std::size_t(end_ - p_) < n) fail("truncated file");
        double v = 0;
        switch (t) {
        case PlyType::Int8: v = double(loadBytes<std::int8_t>(p_, swap_)); break;
        case PlyType::UInt8: v = double(loadBytes<std::uint8_t>(p_, swap_)); break;
        case PlyType::Int16: v = double(loadBytes<std::int16_t>(p_, swap_)); break;
        case PlyType::UInt16: v = double(loadBytes<std::uint16_t>(p_, swap_)); break;
        case PlyType::Int32: v = double(loadBytes<std::int32_t>(p_, swap_)); break;
        case PlyType::UInt32: v = double(loadBytes<std::uint32_t>(p_, swap_)); break;
        case PlyType::Float32: v = double(loadBytes<float>(p_, swap_)); break;
        case PlyType::Float64: v = loadBytes<double>(p_, swap_); break;
        case PlyType::None: break;
        }
        p_ += n;
        return v;
    }

private:
    const std::string& path_;
    const unsigned char* p_;
    const unsigned char* end_;
    bool swap_;
    const std::string* element_ = nullptr;
    std::size_t index_ = 0;
};

class PlyAsciiSource {
public:
    PlyAsciiSource(TextScanner& in) : in_(in) {}
    void setLocation(const std::string*, std::size_t) {}
    [[noreturn]] void fail(const std::string& what) const { in_.fail(what); }
    double next(PlyType)
    {
        const std::string_view t = in_.word();
        if (t.empty()) in_.fail("truncated file");
        return in_.number(t, "value");
    }

private:
    TextScanner& in_;
};

/// An integer-valued property value (counts, indices, markers) as an int.
template <typename Source>
long long integerValue(Source& src, double v, const char* what)
{
    if (!(v == std::floor(v)) || std::fabs(v) > double(std::numeric_limits<int>::max()))
        src.fail(std::string("bad ") + what);
    return static_cast<long long>(v);
}

template <typename Source>
void readPlyBody(Source& src, const std::vector<PlyElement>& elements, TriangleMesh& mesh)
{
    std::vector<int> poly;
    std::vector<double> scalars;
    bool haveVertices = false;
    for (const PlyElement& e : elements) {
        const bool isVertex = e.name == "vertex", isFace = e.name == "face";
        int xyz[3] = {-1, -1, -1}, indexList = -1, markerProp = -1;
        for (std::size_t k = 0; k < e.properties.size(); ++k) {
            const PlyProperty& p = e.properties[k];
            if (isVertex && !p.list) {
                if (p.name == "x") xyz[0] = int(k);
                if (p.name == "y") xyz[1] = int(k);
                if (p.name == "z") xyz[2] = int(k);
            }
            if (isFace && p.list && (p.name == "vertex_indices" || p.name == "vertex_index")) indexList = int(k);
            if (isFace && !p.list && p.name == "marker") markerProp = int(k);
        }
        // readPly checked that the vertex element has x, y, z and the face element a list.
        if (isVertex) {
            mesh.vertices.resize(e.count);
            haveVertices = true;
        }
        if (isFace) mesh.triangles.reserve(e.count);
        if (isFace && markerProp >= 0) mesh.markers.reserve(e.count);
        scalars.assign(e.properties.size(), 0.0);
        for (std::size_t i = 0; i < e.count; ++i) {
            src.setLocation(&e.name, i);
            poly.clear();
            for (std::size_t k = 0; k < e.properties.size(); ++k) {
                const PlyProperty& p = e.properties[k];
                if (!p.list) {
                    scalars[k] = src.next(p.type);
                    continue;
                }
                const long long n = integerValue(src, src.next(p.countType), "list length");
                if (n < 0) src.fail("negative list length");
                const bool keep = int(k) == indexList;
                if (keep && n < 3)
                    src.fail("face " + std::to_string(i) + " has " + std::to_string(n) +
                             " vertices (need at least 3)");
                for (long long m = 0; m < n; ++m) {
                    const double v = src.next(p.type);
                    if (!keep) continue;
                    const long long idx = integerValue(src, v, "vertex index");
                    if (!haveVertices || idx < 0 || idx >= static_cast<long long>(mesh.vertices.size()))
                        src.fail("face " + std::to_string(i) + ": vertex index " + std::to_string(idx) +
                                 " out of range [0, " + std::to_string(mesh.vertices.size()) + ")");
                    poly.push_back(int(idx));
                }
            }
            if (isVertex) {
                Vec3& v = mesh.vertices[i];
                for (int c = 0; c < 3; ++c) {
                    v[c] = scalars[std::size_t(xyz[c])];
                    if (!usableCoordinate(v[c])) src.fail(kUnusableCoordinate);
                }
            } else if (isFace) {
                const int marker =
                    markerProp >= 0 ? int(integerValue(src, scalars[std::size_t(markerProp)], "marker")) : 0;
                addFan(mesh, poly, markerProp >= 0 ? &mesh.markers : nullptr, marker);
            }
        }
    }
}

/// Throws when the elements' counts promise more than \p bodyBytes can hold, before any
/// allocation: a binary value takes its type's size, an ASCII value at least 2 bytes, and a
/// face's index list at least 3 entries.
void checkPlyBodySize(const std::string& path, const std::vector<PlyElement>& elements, bool ascii,
                      std::size_t bodyBytes)
{
    long double need = 0;
    for (const PlyElement& e : elements) {
        std::uint64_t perElement = 0;
        for (const PlyProperty& p : e.properties) {
            const bool indices = e.name == "face" && p.list && (p.name == "vertex_indices" || p.name == "vertex_index");
            if (ascii) perElement += 2 + (indices ? 6 : 0);
            else perElement += plySize(p.list ? p.countType : p.type) + (indices ? 3 * plySize(p.type) : 0);
        }
        need += (long double)perElement * (long double)e.count;
    }
    if (need > (long double)bodyBytes + 1)
        throw Error(path, "truncated: the PLY header announces elements of at least " +
                              std::to_string((unsigned long long)std::min<long double>(need, 1e19L)) +
                              " bytes, the body has " + std::to_string(bodyBytes));
}

TriangleMesh readPly(const std::string& path, const std::string& bytes)
{
    // The header is text up to the line "end_header".
    const char* begin = bytes.data();
    const char* end = begin + bytes.size();
    TextScanner header(path, begin, end, '\0');
    if (!header.nextContentLine() || header.lineWord() != "ply") throw Error(path, "not a PLY file (no 'ply' magic)");
    header.skipLine();
    enum { Ascii, Little, Big, Unset } format = Unset;
    std::vector<PlyElement> elements;
    bool ended = false;
    while (!ended) {
        if (!header.nextContentLine()) header.fail("truncated header (no end_header)");
        const std::string_view key = header.lineWord();
        if (key == "format") {
            const std::string_view f = header.lineWord();
            if (f == "ascii") format = Ascii;
            else if (f == "binary_little_endian") format = Little;
            else if (f == "binary_big_endian") format = Big;
            else header.fail("unknown PLY format '" + std::string(f) + "'");
        } else if (key == "element") {
            PlyElement e;
            e.name = std::string(header.lineWord());
            const long long n = header.integer(header.lineWord(), "element count");
            if (n < 0 || n > std::numeric_limits<int>::max()) header.fail("bad element count");
            e.count = std::size_t(n);
            elements.push_back(std::move(e));
        } else if (key == "property") {
            if (elements.empty()) header.fail("property before any element");
            PlyProperty p;
            std::string_view t = header.lineWord();
            if (t == "list") {
                p.list = true;
                p.countType = plyType(header.lineWord());
                t = header.lineWord();
                if (p.countType == PlyType::None || p.countType == PlyType::Float32 ||
                    p.countType == PlyType::Float64)
                    header.fail("bad list count type");
            }
            p.type = plyType(t);
            if (p.type == PlyType::None) header.fail("unknown property type '" + std::string(t) + "'");
            p.name = std::string(header.lineWord());
            if (p.name.empty()) header.fail("property without a name");
            elements.back().properties.push_back(std::move(p));
        } else if (key == "end_header") {
            ended = true;
        } else if (key != "comment" && key != "obj_info") {
            header.fail("unexpected header line '" + std::string(key) + "'");
        }
        header.skipLine();
    }
    if (format == Unset) throw Error(path, "PLY header has no format line");
    bool haveVertex = false;
    for (const PlyElement& e : elements) {
        if (e.name == "vertex") {
            haveVertex = true;
            for (const char* axis : {"x", "y", "z"}) {
                int found = 0;
                for (const PlyProperty& p : e.properties) found += !p.list && p.name == axis;
                if (found != 1)
                    throw Error(path, std::string("PLY vertex element has ") + std::to_string(found) + " '" + axis +
                                          "' properties (expected one each of x, y and z)");
            }
        }
        if (e.name == "face" && e.count > 0) {
            bool list = false;
            for (const PlyProperty& p : e.properties)
                if (p.list && (p.name == "vertex_indices" || p.name == "vertex_index")) list = true;
            if (!list) throw Error(path, "PLY face element lacks a vertex_indices list");
        }
    }
    if (!haveVertex) throw Error(path, "PLY file has no vertex element");

    // The body starts right after the end_header line.
    const std::size_t headerLines = header.line();
    const char* body = header.position();
    checkPlyBodySize(path, elements, format == Ascii, std::size_t(end - body));
    TriangleMesh mesh;
    if (format == Ascii) {
        TextScanner in(path, body, end, '\0', headerLines);
        PlyAsciiSource src(in);
        readPlyBody(src, elements, mesh);
    } else {
        PlyBinarySource src(path, reinterpret_cast<const unsigned char*>(body),
                            reinterpret_cast<const unsigned char*>(end), format == Big);
        readPlyBody(src, elements, mesh);
    }
    return mesh;
}

// ---------------------------------------------------------------------------------------
// STL

/// Merges corners with bit-identical coordinates into shared vertices (STL stores each
/// facet's corners separately). -0 and +0 are merged.
class VertexWelder {
public:
    explicit VertexWelder(TriangleMesh& mesh, std::size_t expected) : mesh_(mesh) { map_.reserve(expected); }
    int index(Vec3 p)
    {
        Key key;
        for (int k = 0; k < 3; ++k) {
            if (p[k] == 0) p[k] = 0.0;
            std::memcpy(&key.bits[std::size_t(k)], &p[k], sizeof(double));
        }
        auto [it, inserted] = map_.emplace(key, int(mesh_.vertices.size()));
        if (inserted) mesh_.vertices.push_back(p);
        return it->second;
    }

private:
    struct Key {
        std::array<std::uint64_t, 3> bits;
        bool operator==(const Key& o) const { return bits == o.bits; }
    };
    struct KeyHash {
        std::size_t operator()(const Key& k) const
        {
            std::uint64_t h = 0x9e3779b97f4a7c15ull;
            for (std::uint64_t b : k.bits) {
                h ^= b + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
                h *= 0xff51afd7ed558ccdull;
            }
            return std::size_t(h ^ (h >> 33));
        }
    };
    TriangleMesh& mesh_;
    std::unordered_map<Key, int, KeyHash> map_;
};

TriangleMesh readStlBinary(const std::string& path, const std::string& bytes, std::size_t count)
{
    TriangleMesh mesh;
    mesh.triangles.reserve(count);
    VertexWelder weld(mesh, count / 2 + 16);
    const unsigned char* p = reinterpret_cast<const unsigned char*>(bytes.data()) + 84;
    const bool swap = !hostLittleEndian();
    for (std::size_t f = 0; f < count; ++f, p += 50) {
        Triangle t;
        for (int c = 0; c < 3; ++c) {
            Vec3 v;
            for (int k = 0; k < 3; ++k) {
                v[k] = double(loadBytes<float>(p + 12 + 12 * c + 4 * k, swap));
                if (!usableCoordinate(v[k]))
                    throw Error(path, "facet " + std::to_string(f) + ": " + kUnusableCoordinate);
            }
            t[std::size_t(c)] = weld.index(v);
        }
        mesh.triangles.push_back(t);
    }
    return mesh;
}

TriangleMesh readStlAscii(const std::string& path, const std::string& text)
{
    TextScanner in(path, text.data(), text.data() + text.size(), '\0');
    TriangleMesh mesh;
    VertexWelder weld(mesh, 1024);
    auto expect = [&](std::string_view got, const char* want) {
        if (!equalsNoCase(got, want))
            in.fail(got.empty() ? std::string("truncated: expected '") + want + "'"
                                : "expected '" + std::string(want) + "', found '" + std::string(got) + "'");
    };
    expect(in.word(), "solid");
    in.restOfLine(); // solid name
    std::vector<int> poly;
    std::size_t facets = 0;
    for (;;) {
        const std::string_view w = in.word();
        if (w.empty()) in.fail("truncated: missing 'endsolid'");
        if (equalsNoCase(w, "endsolid")) {
            in.restOfLine();
            const std::string_view next = in.word();
            if (next.empty()) break;
            expect(next, "solid"); // several solids in one file
            in.restOfLine();
            continue;
        }
        expect(w, "facet");
        expect(in.word(), "normal");
        for (int k = 0; k < 3; ++k) in.number(in.word(), "normal component");
        expect(in.word(), "outer");
        expect(in.word(), "loop");
        poly.clear();
        std::string_view t = in.word();
        while (equalsNoCase(t, "vertex")) {
            Vec3 v;
            for (int k = 0; k < 3; ++k) v[k] = in.coordinate(false);
            poly.push_back(weld.index(v));
            t = in.word();
        }
        expect(t, "endloop");
        expect(in.word(), "endfacet");
        if (poly.size() < 3)
            in.fail("facet " + std::to_string(facets) + " has " + std::to_string(poly.size()) +
                    " vertices (need at least 3)");
        addFan(mesh, poly);
        ++facets;
    }
    return mesh;
}

/// Binary STL: 80-byte header, uint32 count, 50 bytes per facet. Binary files may start
/// with "solid" too, so the size decides.
bool isBinaryStl(const std::string& bytes)
{
    if (bytes.size() < 84) return false;
    const std::uint32_t count =
        loadBytes<std::uint32_t>(reinterpret_cast<const unsigned char*>(bytes.data()) + 80, !hostLittleEndian());
    return bytes.size() == 84 + 50 * std::uint64_t(count);
}

TriangleMesh readStl(const std::string& path, const std::string& bytes)
{
    if (isBinaryStl(bytes))
        return readStlBinary(path, bytes, loadBytes<std::uint32_t>(reinterpret_cast<const unsigned char*>(bytes.data()) + 80,
                                                                   !hostLittleEndian()));
    std::size_t start = 0;
    while (start < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[start]))) ++start;
    if (bytes.size() - start >= 5 && equalsNoCase(std::string_view(bytes).substr(start, 5), "solid"))
        return readStlAscii(path, bytes);
    if (bytes.size() >= 84) {
        const std::uint32_t count = loadBytes<std::uint32_t>(reinterpret_cast<const unsigned char*>(bytes.data()) + 80,
                                                             !hostLittleEndian());
        throw Error(path, "binary STL size mismatch: header says " + std::to_string(count) + " facets (" +
                              std::to_string(84 + 50 * std::uint64_t(count)) + " bytes), file has " +
                              std::to_string(bytes.size()) + " bytes (truncated?)");
    }
    throw Error(path, "not an STL file (too short for binary STL and no 'solid' keyword)");
}

// ---------------------------------------------------------------------------------------
// VTK (legacy ASCII POLYDATA)

TriangleMesh readVtk(const std::string& path, const std::string& text)
{
    TextScanner in(path, text.data(), text.data() + text.size(), '\0');
    const std::string_view first = in.restOfLine();
    if (first.find("vtk DataFile") == std::string_view::npos) in.fail("not a legacy VTK file (no '# vtk DataFile' line)");
    in.skipLine();
    in.restOfLine(); // title
    in.skipLine();
    const std::string_view encoding = in.word();
    if (equalsNoCase(encoding, "BINARY")) in.fail("binary legacy VTK is not supported (write it as ASCII)");
    if (!equalsNoCase(encoding, "ASCII")) in.fail("expected ASCII, found '" + std::string(encoding) + "'");
    if (!equalsNoCase(in.word(), "DATASET")) in.fail("expected DATASET POLYDATA");
    const std::string_view kind = in.word();
    if (!equalsNoCase(kind, "POLYDATA")) in.fail("dataset is '" + std::string(kind) + "', expected POLYDATA");

    TriangleMesh mesh;
    auto count = [&](const char* what) {
        const long long n = in.integer(in.word(), what);
        if (n < 0 || n > std::numeric_limits<int>::max()) in.fail(std::string("bad ") + what);
        return std::size_t(n);
    };
    bool havePoints = false;
    std::size_t cellsBeforePolygons = 0; // VERTICES and LINES come first in CELL_DATA order
    std::vector<std::size_t> polygonTriangles; // triangles made from each polygon (fans)
    std::vector<int> poly;
    auto addPolygon = [&](std::size_t cell) {
        if (poly.size() < 3)
            in.fail("polygon " + std::to_string(cell) + " has " + std::to_string(poly.size()) +
                    " vertices (need at least 3)");
        addFan(mesh, poly);
        polygonTriangles.push_back(poly.size() - 2);
    };
    auto index = [&](std::size_t cell) {
        const long long idx = in.integer(in.word(), "point index");
        if (!havePoints || idx < 0 || idx >= static_cast<long long>(mesh.vertices.size()))
            in.fail("polygon " + std::to_string(cell) + ": point index " + std::to_string(idx) + " out of range [0, " +
                    std::to_string(mesh.vertices.size()) + ")");
        return int(idx);
    };
    for (std::string_view key = in.word(); !key.empty(); key = in.word()) {
        if (equalsNoCase(key, "POINTS")) {
            const std::size_t n = count("point count");
            in.word(); // data type: float, double, ...
            in.requireRoom(n, 6, "points");
            mesh.vertices.resize(n);
            for (std::size_t i = 0; i < n; ++i)
                for (int k = 0; k < 3; ++k) mesh.vertices[i][k] = in.coordinate(false);
            havePoints = true;
        } else if (equalsNoCase(key, "POLYGONS") || equalsNoCase(key, "VERTICES") || equalsNoCase(key, "LINES") ||
                   equalsNoCase(key, "TRIANGLE_STRIPS")) {
            const bool polygons = equalsNoCase(key, "POLYGONS");
            if (equalsNoCase(key, "TRIANGLE_STRIPS")) in.fail("TRIANGLE_STRIPS are not supported");
            const std::size_t n = count("cell count");
            const std::size_t size = count("cell list size");
            if (n == 0) {
                if (size != 0) in.fail("cell list size " + std::to_string(size) + " for no cells");
                continue;
            }
            const std::string_view peek = in.word();
            if (equalsNoCase(peek, "OFFSETS")) {
                // Format 5.1: n offsets, then CONNECTIVITY with size indices.
                in.word();
                in.requireRoom(n, 2, "offsets");
                std::vector<long long> offsets(n);
                for (std::size_t i = 0; i < n; ++i) offsets[i] = in.integer(in.word(), "offset");
                if (!equalsNoCase(in.word(), "CONNECTIVITY")) in.fail("expected CONNECTIVITY");
                in.word();
                if (n == 0 || offsets[0] != 0 || static_cast<std::size_t>(offsets[n - 1]) != size)
                    in.fail("offsets do not match the connectivity size");
                for (std::size_t c = 0; c + 1 < n; ++c) {
                    const long long len = offsets[c + 1] - offsets[c];
                    if (len < 0) in.fail("decreasing offsets");
                    poly.clear();
                    for (long long m = 0; m < len; ++m) {
                        if (polygons) poly.push_back(index(c));
                        else in.integer(in.word(), "point index");
                    }
                    if (polygons) addPolygon(c);
                    else ++cellsBeforePolygons;
                }
            } else {
                std::size_t used = 0;
                for (std::size_t c = 0; c < n; ++c) {
                    const long long len = in.integer(c == 0 ? peek : in.word(), "cell vertex count");
                    if (len < 0) in.fail("negative cell vertex count");
                    used += std::size_t(len) + 1;
                    poly.clear();
                    for (long long m = 0; m < len; ++m) {
                        if (polygons) poly.push_back(index(c));
                        else in.integer(in.word(), "point index");
                    }
                    if (polygons) addPolygon(c);
                    else ++cellsBeforePolygons;
                }
                if (used != size)
                    in.fail("cell list size " + std::to_string(size) + " does not match its contents (" +
                            std::to_string(used) + ")");
            }
        } else if (equalsNoCase(key, "CELL_DATA")) {
            const std::size_t n = count("cell data count");
            if (n != cellsBeforePolygons + polygonTriangles.size())
                in.fail("CELL_DATA count " + std::to_string(n) + " differs from the number of cells (" +
                        std::to_string(cellsBeforePolygons + polygonTriangles.size()) + ")");
            // Look for SCALARS marker; skip other scalar arrays; stop at anything else.
            for (std::string_view a = in.word(); equalsNoCase(a, "SCALARS"); a = in.word()) {
                const std::string_view name = in.word();
                in.word(); // type
                std::string_view t = in.word();
                long long components = 1;
                if (!equalsNoCase(t, "LOOKUP_TABLE")) {
                    components = in.integer(t, "component count");
                    t = in.word();
                }
                if (!equalsNoCase(t, "LOOKUP_TABLE")) in.fail("expected LOOKUP_TABLE");
                in.word(); // table name
                const bool isMarker = name == "marker" && components == 1;
                if (isMarker) mesh.markers.reserve(mesh.triangles.size());
                for (std::size_t c = 0; c < n; ++c) {
                    for (long long k = 0; k < components; ++k) {
                        const std::string_view v = in.word();
                        if (!isMarker) {
                            in.number(v, "cell value");
                            continue;
                        }
                        const long long m = in.integer(v, "marker");
                        if (c >= cellsBeforePolygons)
                            mesh.markers.insert(mesh.markers.end(), polygonTriangles[c - cellsBeforePolygons], int(m));
                    }
                }
                if (isMarker) break;
            }
            break; // nothing after the cell data is needed
        } else if (equalsNoCase(key, "POINT_DATA") || equalsNoCase(key, "FIELD")) {
            break;
        } else {
            in.fail("unexpected keyword '" + std::string(key) + "'");
        }
    }
    if (!havePoints) throw Error(path, "VTK file has no POINTS");
    return mesh;
}

// ---------------------------------------------------------------------------------------
// Name and unit labels ("name: ttubule", "units: um"), as the writers record them

std::string_view trimmedView(std::string_view s)
{
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
    return s;
}

/// Takes a "name: X" or "units: X" label from \p text (one comment, or one "; " part of a
/// title) into \p info.
void takeLabel(std::string_view text, MeshFileInfo& info)
{
    text = trimmedView(text);
    for (const auto& [key, field] : {std::pair<std::string_view, std::string*>{"name:", &info.name}, {"units:", &info.unit}})
        if (text.size() > key.size() && text.substr(0, key.size()) == key) {
            const std::string_view value = trimmedView(text.substr(key.size()));
            if (!value.empty()) *field = std::string(value);
        }
}

/// The labels of a title or header that holds them as "; "-separated parts (VTK, STL).
void takeLabelParts(std::string_view text, MeshFileInfo& info)
{
    for (std::size_t at = 0; at <= text.size();) {
        const std::size_t end = std::min(text.find("; ", at), text.size());
        takeLabel(text.substr(at, end - at), info);
        at = end + 2;
    }
}

/// The lines of \p text up to \p stop(line) (exclusive) or the end, with \p visit(line).
template <typename Visit, typename Stop>
void forEachLeadingLine(const std::string& text, Stop&& stop, Visit&& visit)
{
    for (std::size_t at = 0; at < text.size();) {
        std::size_t end = text.find('\n', at);
        if (end == std::string::npos) end = text.size();
        const std::string_view line = trimmedView(std::string_view(text).substr(at, end - at));
        if (stop(line)) return;
        visit(line);
        at = end + 1;
    }
}

/// The labels a mesh file records: OFF and OBJ "# name: X" / "# units: X" comments before
/// the data (OBJ's name is its first `o`), PLY "comment name: X" header lines, the VTK title
/// and the STL header ("name: X; units: X; ..."; an ASCII STL's name follows "solid").
MeshFileInfo readMeshLabels(MeshFormat format, const std::string& bytes)
{
    MeshFileInfo info;
    auto comment = [&](std::string_view line) {
        if (!line.empty() && line[0] == '#') takeLabel(line.substr(1), info);
    };
    switch (format) {
    case MeshFormat::Off: {
        bool magicSeen = false; // the labels lie between the "OFF" line and the counts
        forEachLeadingLine(
            bytes,
            [&](std::string_view line) {
                if (line.empty() || line[0] == '#') return false;
                if (magicSeen) return true;
                magicSeen = true;
                return false;
            },
            comment);
        break;
    }
    case MeshFormat::Obj: {
        bool named = false;
        forEachLeadingLine(
            bytes, [](std::string_view line) { return line.size() > 1 && line[0] == 'v' && std::isspace(static_cast<unsigned char>(line[1])); },
            [&](std::string_view line) {
                comment(line);
                if (!named && line.size() > 2 && line[0] == 'o' && std::isspace(static_cast<unsigned char>(line[1]))) {
                    info.name = std::string(trimmedView(line.substr(2)));
                    named = true;
                }
            });
        break;
    }
    case MeshFormat::Ply:
        forEachLeadingLine(
            bytes, [](std::string_view line) { return line == "end_header"; },
            [&](std::string_view line) {
                if (line.substr(0, 8) == "comment ") takeLabel(line.substr(8), info);
            });
        break;
    case MeshFormat::Vtk: {
        const std::size_t a = bytes.find('\n');
        if (a != std::string::npos) takeLabelParts(std::string_view(bytes).substr(a + 1, bytes.find('\n', a + 1) - a - 1), info);
        break;
    }
    case MeshFormat::Stl: {
        if (isBinaryStl(bytes)) {
            const std::string_view header(bytes.data(), 80);
            takeLabelParts(header.substr(0, std::min(header.find('\0'), header.size())), info);
        } else {
            const std::size_t start = bytes.find_first_not_of(" \t\r\n");
            const std::size_t end = start == std::string::npos ? start : bytes.find('\n', start);
            if (start != std::string::npos && end != std::string::npos && end > start + 5)
                info.name = std::string(trimmedView(std::string_view(bytes).substr(start + 5, end - start - 5)));
        }
        break;
    }
    default: break;
    }
    return info;
}

// ---------------------------------------------------------------------------------------
// Writing

/// Buffered output to a FILE, numbers formatted with std::to_chars (shortest text that
/// reads back to the same double).
class TextWriter {
public:
    TextWriter(const std::string& path, std::FILE* file) : path_(path), file_(file) { buffer_.reserve(kChunk + 256); }
    const std::string& path() const { return path_; }
    TextWriter& operator<<(std::string_view s)
    {
        buffer_.append(s.data(), s.size());
        maybeFlush();
        return *this;
    }
    TextWriter& operator<<(char c)
    {
        buffer_.push_back(c);
        return *this;
    }
    TextWriter& operator<<(double v)
    {
        char b[32];
        const auto r = std::to_chars(b, b + sizeof b, v);
        buffer_.append(b, r.ptr);
        maybeFlush();
        return *this;
    }
    TextWriter& operator<<(long long v)
    {
        char b[24];
        const auto r = std::to_chars(b, b + sizeof b, v);
        buffer_.append(b, r.ptr);
        maybeFlush();
        return *this;
    }
    TextWriter& operator<<(int v) { return *this << static_cast<long long>(v); }
    TextWriter& operator<<(std::size_t v) { return *this << static_cast<long long>(v); }
    void flush()
    {
        if (!buffer_.empty() && std::fwrite(buffer_.data(), 1, buffer_.size(), file_) != buffer_.size())
            throw Error(path_, "cannot write: " + systemErrorMessage(errno));
        buffer_.clear();
    }

private:
    static constexpr std::size_t kChunk = 1 << 20;
    void maybeFlush()
    {
        if (buffer_.size() >= kChunk) flush();
    }
    const std::string& path_;
    std::FILE* file_;
    std::string buffer_;
};

/// Text on one line (comments and titles must not break the format).
std::string oneLine(std::string s)
{
    for (char& c : s)
        if (c == '\n' || c == '\r') c = ' ';
    return s;
}

void checkMesh(const std::string& path, const TriangleMesh& mesh)
{
    const long long nv = static_cast<long long>(mesh.vertices.size());
    for (std::size_t i = 0; i < mesh.triangles.size(); ++i)
        for (int v : mesh.triangles[i])
            if (v < 0 || v >= nv)
                throw Error(path, "cannot write: triangle " + std::to_string(i) + " has vertex index " +
                                      std::to_string(v) + " out of range [0, " + std::to_string(nv) + ")");
    if (!mesh.markers.empty() && mesh.markers.size() != mesh.triangles.size())
        throw Error(path, "cannot write: " + std::to_string(mesh.markers.size()) + " markers for " +
                              std::to_string(mesh.triangles.size()) + " triangles");
    for (std::size_t i = 0; i < mesh.vertices.size(); ++i)
        for (int k = 0; k < 3; ++k)
            if (!std::isfinite(mesh.vertices[i][k]))
                throw Error(path, "cannot write: vertex " + std::to_string(i) + " has a non-finite coordinate");
}

/// A vertex in the export unit: the mesh's nm divided by \p nmPerUnit (exact for 1).
inline Vec3 exported(const Vec3& v, double nmPerUnit) { return nmPerUnit == 1.0 ? v : v / nmPerUnit; }

/// The labels readMesh reads back, one per comment line: "name: X" (when known), "units: X".
std::string labelComments(const char* prefix, const MeshWriteOptions& options)
{
    std::string s;
    if (!options.surfaceName.empty()) s += prefix + ("name: " + oneLine(options.surfaceName)) + "\n";
    return s + prefix + "units: " + options.unit + "\n";
}

/// The labels as "; "-separated parts, then the provenance summary (VTK title, STL header).
std::string labelParts(const MeshWriteOptions& options)
{
    std::string s = options.surfaceName.empty() ? "" : "name: " + oneLine(options.surfaceName) + "; ";
    return s + "units: " + options.unit + "; " + oneLine(options.provenance.summary());
}

void writeOff(TextWriter& out, const TriangleMesh& mesh, const MeshWriteOptions& options, double nmPerUnit)
{
    out << "OFF\n# " << oneLine(options.provenance.summary()) << "\n# " << options.provenance.toJson() << "\n";
    out << labelComments("# ", options);
    out << mesh.vertices.size() << ' ' << mesh.triangles.size() << " 0\n";
    for (const Vec3& p : mesh.vertices) {
        const Vec3 v = exported(p, nmPerUnit);
        out << v[0] << ' ' << v[1] << ' ' << v[2] << '\n';
    }
    for (const Triangle& t : mesh.triangles) out << "3 " << t[0] << ' ' << t[1] << ' ' << t[2] << '\n';
}

void writeObj(TextWriter& out, const TriangleMesh& mesh, const MeshWriteOptions& options, double nmPerUnit)
{
    out << "# " << oneLine(options.provenance.summary()) << "\n# " << options.provenance.toJson() << "\n";
    out << "# units: " << options.unit << "\n";
    // The object's name is the name Blender and Houdini give the imported object.
    out << "o " << (options.surfaceName.empty() ? std::string("surface") : oneLine(options.surfaceName)) << '\n';
    for (const Vec3& p : mesh.vertices) {
        const Vec3 v = exported(p, nmPerUnit);
        out << "v " << v[0] << ' ' << v[1] << ' ' << v[2] << '\n';
    }
    for (const Triangle& t : mesh.triangles) out << "f " << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
}

void writeVtk(TextWriter& out, const TriangleMesh& mesh, const MeshWriteOptions& options, double nmPerUnit)
{
    // The title line is the only comment the legacy format has (at most 255 characters).
    std::string title = labelParts(options);
    if (title.size() > 255) title.resize(255);
    out << "# vtk DataFile Version 3.0\n" << title << "\nASCII\nDATASET POLYDATA\n";
    out << "POINTS " << mesh.vertices.size() << " double\n";
    for (const Vec3& p : mesh.vertices) {
        const Vec3 v = exported(p, nmPerUnit);
        out << v[0] << ' ' << v[1] << ' ' << v[2] << '\n';
    }
    out << "POLYGONS " << mesh.triangles.size() << ' ' << 4 * mesh.triangles.size() << '\n';
    for (const Triangle& t : mesh.triangles) out << "3 " << t[0] << ' ' << t[1] << ' ' << t[2] << '\n';
    if (!mesh.markers.empty()) {
        out << "CELL_DATA " << mesh.triangles.size() << "\nSCALARS marker int 1\nLOOKUP_TABLE default\n";
        for (int m : mesh.markers) out << m << '\n';
    }
}

/// MDL comments are C style and nest; keep "*/" and "/*" in the text from closing or
/// opening one.
std::string mdlComment(const std::string& s)
{
    std::string r = oneLine(s);
    for (std::size_t at = r.find("*/"); at != std::string::npos; at = r.find("*/", at)) r.replace(at, 2, "* /");
    for (std::size_t at = r.find("/*"); at != std::string::npos; at = r.find("/*", at)) r.replace(at, 2, "/ *");
    return r;
}

/// MDL identifiers (the lexer's VAR): a letter, then letters, digits, '_' or '.'.
void checkMdlName(const std::string& path, const std::string& name, const char* what)
{
    bool ok = !name.empty() && std::isalpha(static_cast<unsigned char>(name[0]));
    for (char c : name) ok = ok && (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.');
    if (!ok)
        throw Error(path, std::string("cannot write: MDL ") + what + " '" + name +
                              "' must start with a letter and hold only letters, digits, '_' and '.'");
}

/// An MDL element list of sorted triangle ids; runs of three or more as "a TO b".
void writeMdlElementList(TextWriter& out, const std::vector<int>& ids)
{
    out << "[";
    std::size_t items = 0;
    for (std::size_t i = 0; i < ids.size();) {
        std::size_t j = i;
        while (j + 1 < ids.size() && ids[j + 1] == ids[j] + 1) ++j;
        if (j < i + 2) j = i; // a pair is written as two items
        if (items) out << (items % 16 == 0 ? ",\n        " : ", ");
        out << ids[i];
        if (j > i) out << " TO " << ids[j];
        ++items;
        i = j + 1;
    }
    out << "]";
}

void writeMdl(TextWriter& out, const TriangleMesh& mesh, const MeshWriteOptions& options)
{
    out << "/* " << mdlComment(options.provenance.summary()) << " */\n";
    out << "/* " << mdlComment(options.provenance.toJson()) << " */\n";
    out << "/* coordinates in micrometres (the mesh is in nm) */\n";
    const std::string object = options.surfaceName.empty() ? "surface" : options.surfaceName;
    checkMdlName(out.path(), object, "object name");
    checkMdlName(out.path(), options.regionPrefix, "region prefix");
    out << object << " POLYGON_LIST\n{\n  VERTEX_LIST\n  {\n";
    for (const Vec3& v : mesh.vertices)
        out << "    [" << v[0] / 1000.0 << ", " << v[1] / 1000.0 << ", " << v[2] / 1000.0 << "]\n";
    out << "  }\n  ELEMENT_CONNECTIONS\n  {\n";
    for (const Triangle& t : mesh.triangles) out << "    [" << t[0] << ", " << t[1] << ", " << t[2] << "]\n";
    out << "  }\n  DEFINE_SURFACE_REGIONS\n  {\n";
    if (mesh.markers.empty()) {
        out << "    " << options.regionPrefix << "\n    {\n      ELEMENT_LIST = [ALL_ELEMENTS]\n    }\n";
    } else {
        std::vector<int> values = mesh.markers;
        std::sort(values.begin(), values.end());
        values.erase(std::unique(values.begin(), values.end()), values.end());
        std::vector<std::vector<int>> members(values.size());
        for (std::size_t i = 0; i < mesh.markers.size(); ++i) {
            const auto at = std::lower_bound(values.begin(), values.end(), mesh.markers[i]) - values.begin();
            members[std::size_t(at)].push_back(int(i));
        }
        for (std::size_t r = 0; r < values.size(); ++r) {
            // MDL names cannot contain '-': negative markers become "m" + |marker|.
            const std::string suffix =
                values[r] < 0 ? "m" + std::to_string(-static_cast<long long>(values[r])) : std::to_string(values[r]);
            out << "    " << options.regionPrefix << suffix << "\n    {\n      ELEMENT_LIST = ";
            writeMdlElementList(out, members[r]);
            out << "\n    }\n";
        }
    }
    out << "  }\n}\n";
}

template <typename T>
void storeLittle(T v, unsigned char* out)
{
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    if (!hostLittleEndian()) std::reverse(b, b + sizeof(T));
    std::memcpy(out, b, sizeof(T));
}

/// Little-endian binary output through a 1 MiB buffer; errors name the file.
class BinaryWriter {
public:
    BinaryWriter(const std::string& path, std::FILE* file) : path_(path), file_(file) { chunk_.reserve(kChunk); }
    template <typename T>
    void put(T v)
    {
        unsigned char b[sizeof v];
        storeLittle(v, b);
        bytes(b, sizeof v);
    }
    void bytes(const void* data, std::size_t n)
    {
        const auto* p = static_cast<const unsigned char*>(data);
        chunk_.insert(chunk_.end(), p, p + n);
        if (chunk_.size() >= kChunk) flush();
    }
    void flush()
    {
        if (!chunk_.empty() && std::fwrite(chunk_.data(), 1, chunk_.size(), file_) != chunk_.size())
            throw Error(path_, "cannot write: " + systemErrorMessage(errno));
        chunk_.clear();
    }

private:
    static constexpr std::size_t kChunk = std::size_t(1) << 20;
    const std::string& path_;
    std::FILE* file_;
    std::vector<unsigned char> chunk_;
};

/// Binary little-endian PLY: float coordinates (what most readers take; vdb_tool refuses
/// double) or doubles (exact), a face list of uchar-counted ints, and the markers as a face
/// property when there are any.
void writePlyBinary(const std::string& path, std::FILE* file, const TriangleMesh& mesh, const MeshWriteOptions& options,
                    double nmPerUnit)
{
    const bool markers = !mesh.markers.empty();
    std::string header = "ply\nformat binary_little_endian 1.0\ncomment " + oneLine(options.provenance.summary()) +
                         "\ncomment " + oneLine(options.provenance.toJson()) + "\n" + labelComments("comment ", options);
    const std::string type = options.plyDouble ? "double" : "float";
    header += "element vertex " + std::to_string(mesh.vertices.size()) + "\nproperty " + type + " x\nproperty " + type +
              " y\nproperty " + type + " z\n";
    header += "element face " + std::to_string(mesh.triangles.size()) + "\nproperty list uchar int vertex_indices\n";
    if (markers) header += "property int marker\n";
    header += "end_header\n";
    BinaryWriter out(path, file);
    out.bytes(header.data(), header.size());
    for (const Vec3& p : mesh.vertices) {
        const Vec3 v = exported(p, nmPerUnit);
        for (int k = 0; k < 3; ++k) {
            if (options.plyDouble) out.put(double(v[k]));
            else out.put(float(v[k]));
        }
    }
    for (std::size_t i = 0; i < mesh.triangles.size(); ++i) {
        out.put(std::uint8_t(3));
        for (int k = 0; k < 3; ++k) out.put(std::int32_t(mesh.triangles[i][k]));
        if (markers) out.put(std::int32_t(mesh.markers[i]));
    }
    out.flush();
}

void writeStlBinary(const std::string& path, std::FILE* file, const TriangleMesh& mesh, const MeshWriteOptions& options,
                    double nmPerUnit)
{
    if (mesh.triangles.size() > std::numeric_limits<std::uint32_t>::max())
        throw Error(path, "cannot write: too many triangles for STL");
    unsigned char header[84] = {};
    // The labels and the provenance summary in the 80-byte header; never starting with
    // "solid", which would make readers take the file for ASCII ("name: ..." or "units: ...").
    const std::string text = labelParts(options);
    std::memcpy(header, text.data(), std::min<std::size_t>(80, text.size()));
    storeLittle(std::uint32_t(mesh.triangles.size()), header + 80);
    BinaryWriter out(path, file);
    out.bytes(header, sizeof header);
    for (const Triangle& t : mesh.triangles) {
        const Vec3 a = exported(mesh.vertices[std::size_t(t[0])], nmPerUnit);
        const Vec3 b = exported(mesh.vertices[std::size_t(t[1])], nmPerUnit);
        const Vec3 c = exported(mesh.vertices[std::size_t(t[2])], nmPerUnit);
        Vec3 n = OpenMesh::cross(b - a, c - a);
        const double len = n.norm();
        if (len > 0) n /= len;
        unsigned char rec[50] = {};
        for (int k = 0; k < 3; ++k) {
            storeLittle(float(n[k]), rec + 4 * k);
            storeLittle(float(a[k]), rec + 12 + 4 * k);
            storeLittle(float(b[k]), rec + 24 + 4 * k);
            storeLittle(float(c[k]), rec + 36 + 4 * k);
        }
        out.bytes(rec, sizeof rec);
    }
    out.flush();
}

} // namespace

double meshUnitNm(const std::string& unit)
{
    if (unit == "nm") return 1.0;
    if (unit == "um" || unit == "\xC2\xB5m" /* µm */) return 1e3;
    if (unit == "mm") return 1e6;
    if (unit == "m") return 1e9;
    return 0.0;
}

bool isMeshPath(const std::string& path) { return formatOf(path) != MeshFormat::Unknown; }

TriangleMesh readMesh(const std::string& path, MeshFileInfo* info)
{
    const MeshFormat format = formatOf(path);
    if (format == MeshFormat::Unknown)
        throw Error(path, std::string("unknown mesh format (expected ") + kFormatList + ")");
    if (format == MeshFormat::Mdl) throw Error(path, "MDL is write-only (read .off, .obj, .ply, .stl or .vtk)");
    const std::string bytes = readFileBytes(path);
    TriangleMesh mesh;
    switch (format) {
    case MeshFormat::Off: mesh = readOff(path, bytes); break;
    case MeshFormat::Obj: mesh = readObj(path, bytes); break;
    case MeshFormat::Ply: mesh = readPly(path, bytes); break;
    case MeshFormat::Stl: mesh = readStl(path, bytes); break;
    case MeshFormat::Vtk: mesh = readVtk(path, bytes); break;
    default: throw Error(path, "unknown mesh format");
    }
    const MeshFileInfo labels = readMeshLabels(format, bytes);
    // A file exported in um (for Blender) read back is in nm again, not 1000 times too small.
    const double nmPerUnit = meshUnitNm(labels.unit);
    if (nmPerUnit == 0.0)
        throw Error(path, "the file records units '" + labels.unit + "', not a mesh unit myomesh reads (nm, um, mm or m)");
    if (nmPerUnit != 1.0)
        for (Vec3& v : mesh.vertices) {
            v *= nmPerUnit;
            for (int k = 0; k < 3; ++k)
                if (!usableCoordinate(v[k])) throw Error(path, std::string(kUnusableCoordinate) + " in nm");
        }
    if (info) *info = labels;
    return mesh;
}

void writeMesh(const std::string& path, const TriangleMesh& mesh, const MeshWriteOptions& options)
{
    const MeshFormat format = formatOf(path);
    if (format == MeshFormat::Unknown)
        throw Error(path, std::string("unknown mesh format (expected ") + kFormatList + ")");
    checkMesh(path, mesh);
    const double nmPerUnit = meshUnitNm(options.unit);
    if (nmPerUnit == 0.0) throw Error(path, "cannot write: unknown unit '" + options.unit + "' (expected nm, um, mm or m)");
    AtomicOutput output(path);
    {
        FilePtr file(std::fopen(output.temporaryPath().c_str(), "wb"));
        if (!file) throw Error(path, "cannot write: " + systemErrorMessage(errno));
        if (format == MeshFormat::Stl) {
            writeStlBinary(path, file.get(), mesh, options, nmPerUnit);
        } else if (format == MeshFormat::Ply) {
            writePlyBinary(path, file.get(), mesh, options, nmPerUnit);
        } else {
            TextWriter out(path, file.get());
            switch (format) {
            case MeshFormat::Off: writeOff(out, mesh, options, nmPerUnit); break;
            case MeshFormat::Obj: writeObj(out, mesh, options, nmPerUnit); break;
            case MeshFormat::Vtk: writeVtk(out, mesh, options, nmPerUnit); break;
            case MeshFormat::Mdl: writeMdl(out, mesh, options); break;
            default: break;
            }
            out.flush();
        }
        if (std::fflush(file.get()) != 0) throw Error(path, "cannot write: " + systemErrorMessage(errno));
        std::FILE* f = file.release();
        if (std::fclose(f) != 0) throw Error(path, "cannot write: " + systemErrorMessage(errno));
    }
    output.commit();
}

} // namespace myomesh
