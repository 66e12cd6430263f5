#include "io/check_vdb_layout.h"

#include "core/error.h"

#include <openvdb/openvdb.h>

#include <array>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <optional>
#include <vector>

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

namespace myomesh {

namespace {

// OpenVDB's per-grid compression flags and the metadata byte before compressed values
// (openvdb/io/Compression.h).
constexpr std::uint32_t kCompressZip = 0x1, kCompressActiveMask = 0x2, kCompressBlosc = 0x4;
enum : std::int8_t {
    kNoMaskOneInactive = 2,
    kMaskNoInactive = 3,
    kMaskOneInactive = 4,
    kMaskTwoInactive = 5,
    kNoMaskAllValues = 6
};

/// Reads fields of the file (mapped into memory: the walk visits every node's header, and a
/// stream's seeks each refilled its buffer, as slow as OpenVDB's whole read), each checked
/// to end within the current limit.
class LayoutReader {
public:
    LayoutReader(const std::string& path, const unsigned char* data, std::uint64_t size)
        : path_(path), data_(data), size_(size), limit_(size)
    {
    }
    template <typename T>
    T value(const char* what)
    {
        T v{};
        need(sizeof(T), what);
        std::memcpy(&v, data_ + pos_, sizeof(T));
        pos_ += sizeof(T);
        return v;
    }
    /// A uint32 length, then that many bytes: returned when \p keep, else skipped.
    std::string sized(const char* what, bool keep = false)
    {
        const auto n = value<std::uint32_t>(what);
        need(n, what);
        std::string s = keep ? std::string(reinterpret_cast<const char*>(data_ + pos_), n) : std::string();
        pos_ += n;
        return s;
    }
    void skip(std::uint64_t n, const char* what)
    {
        need(n, what);
        pos_ += n;
    }
    /// \p n bytes of a node mask: the number of bits set.
    std::uint64_t maskBitsOn(std::uint64_t n, const char* what)
    {
        need(n, what);
        std::uint64_t on = 0;
        for (std::uint64_t i = 0; i + 8 <= n; i += 8) {
            std::uint64_t word;
            std::memcpy(&word, data_ + pos_ + i, 8);
            on += std::uint64_t(__builtin_popcountll(word));
        }
        pos_ += n;
        return on;
    }
    std::uint64_t position() const { return pos_; }
    void seek(std::uint64_t pos) { pos_ = pos; }
    /// Fields read from now on must end by \p end (a grid's metadata before its tree, ...).
    void limit(std::uint64_t end) { limit_ = std::min(end, size_); }
    std::uint64_t room() const { return limit_ - std::min(limit_, pos_); }
    [[noreturn]] void corrupt(const std::string& what) const
    {
        throw Error(path_, "not a readable VDB file: corrupt: " + what);
    }

private:
    void need(std::uint64_t n, const char* what) const
    {
        if (pos_ > limit_ || n > limit_ - pos_)
            corrupt(std::string(what) + " runs past byte " + std::to_string(limit_) + ", where it must end");
    }
    const std::string& path_;
    const unsigned char* data_;
    std::uint64_t size_, limit_, pos_ = 0;
};

/// The file mapped read-only for the walk; unmapped when it ends.
class MappedFile {
public:
    explicit MappedFile(const std::string& path)
    {
        const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
        if (fd < 0) throw Error(path, "cannot open: " + systemErrorMessage(errno));
        struct stat st {};
        if (::fstat(fd, &st) != 0) {
            const int err = errno;
            ::close(fd);
            throw Error(path, "cannot open: " + systemErrorMessage(err));
        }
        size_ = std::uint64_t(st.st_size);
        if (size_ > 0) {
            void* p = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
            const int err = errno;
            ::close(fd);
            if (p == MAP_FAILED) throw Error(path, "cannot read: " + systemErrorMessage(err));
            data_ = static_cast<const unsigned char*>(p);
        } else {
            ::close(fd);
        }
    }
    ~MappedFile()
    {
        if (data_) ::munmap(const_cast<unsigned char*>(data_), size_);
    }
    MappedFile(const MappedFile&) = delete;
    MappedFile& operator=(const MappedFile&) = delete;
    const unsigned char* data() const { return data_; }
    std::uint64_t size() const { return size_; }

private:
    const unsigned char* data_ = nullptr;
    std::uint64_t size_ = 0;
};

/// The value size of OpenVDB's fixed-size metadata types: their readValue reads this many
/// bytes whatever the size field before them says, so a size field that differs would leave
/// this walk and OpenVDB at different places in the file.
std::optional<std::uint64_t> fixedMetadataBytes(const std::string& type)
{
    static const std::pair<const char*, std::uint64_t> sizes[] = {
        {"bool", 1},   {"int32", 4},  {"int64", 8},  {"float", 4},  {"double", 8}, {"vec2i", 8},
        {"vec2s", 8},  {"vec2d", 16}, {"vec3i", 12}, {"vec3s", 12}, {"vec3d", 24}, {"vec4i", 16},
        {"vec4s", 16}, {"vec4d", 32}, {"mat4s", 64}, {"mat4d", 128}};
    for (const auto& [name, bytes] : sizes)
        if (type == name) return bytes;
    return std::nullopt;
}

/// OpenVDB's delayed-load metadata ("__delayedload": a mask byte and a compressed size per
/// leaf): its readValue allocates for the leaf count and for the uncompressed size that a
/// blosc header inside states, and reads on past the value when its arrays say so. Each
/// array is a size (0: raw, 0xFFFFFFFF: absent, else that many blosc bytes) and its data;
/// a leaf takes at least its 64-byte mask in the file, which bounds the count.
constexpr std::uint64_t kMaxDelayedLoadPadding = 4096;

void checkDelayedLoadMetadata(LayoutReader& r)
{
    const auto bytes = r.value<std::uint32_t>("a delayed-load metadata value");
    if (bytes == 0) return;
    if (bytes > r.room()) r.corrupt("a delayed-load metadata value runs past its grid");
    const std::uint64_t end = r.position() + bytes;
    const auto leaves = r.value<std::uint32_t>("a delayed-load leaf count");
    if (std::uint64_t(leaves) > r.room() / 64 + 1)
        r.corrupt("a delayed-load metadata value counts " + std::to_string(leaves) + " leaves");
    const std::uint64_t elementBytes[2] = {1, 8};
    for (int array = 0; array < 2; ++array) {
        const auto stored = r.value<std::uint32_t>("a delayed-load array size");
        if (array == 1 && stored == 0xffffffffu) break;
        const std::uint64_t raw = std::uint64_t(leaves) * elementBytes[array];
        if (stored == 0) {
            r.skip(raw, "a delayed-load array");
            continue;
        }
        // A blosc buffer: 16-byte header whose bytes 4-7 are the uncompressed size.
        if (stored < 16) r.corrupt("a delayed-load array of " + std::to_string(stored) + " compressed bytes");
        r.skip(4, "a delayed-load array's header");
        const auto uncompressed = r.value<std::uint32_t>("a delayed-load array's header");
        // OpenVDB reserves what the header states (writers pad it a little past the array).
        if (uncompressed > raw + kMaxDelayedLoadPadding)
            r.corrupt("a delayed-load array that decompresses to " + std::to_string(uncompressed) + " bytes for " +
                      std::to_string(leaves) + " leaves");
        r.skip(stored - 8, "a delayed-load array");
    }
    if (r.position() > end) r.corrupt("a delayed-load metadata value whose arrays run past it");
    r.seek(end); // OpenVDB skips what follows the arrays within the value
}

/// A MetaMap: a count, then name, type and sized value each.
void skipMetaMap(LayoutReader& r, std::uint64_t room, const char* what)
{
    const auto count = r.value<std::int32_t>(what);
    if (count < 0 || std::uint64_t(count) > room / 12) r.corrupt(std::string("bad count in ") + what);
    for (std::int32_t m = 0; m < count; ++m) {
        r.sized("a metadata name");
        const std::string type = r.sized("a metadata type", true);
        const auto fixed = fixedMetadataBytes(type);
        const std::uint64_t start = r.position();
        if (type == "__delayedload") {
            checkDelayedLoadMetadata(r);
            continue;
        }
        r.sized("a metadata value");
        if (fixed && r.position() - start - 4 != *fixed)
            r.corrupt("a '" + type + "' metadata value of " + std::to_string(r.position() - start - 4) +
                      " bytes (it has " + std::to_string(*fixed) + ")");
    }
}

/// How a tree type's values are stored: their size, whether half floats apply, the leaf kind.
struct ValueLayout {
    std::uint64_t bytes = 0;
    std::uint64_t halfBytes = 0; ///< saved as half floats when the grid asks: 2 per component; 0 for integers
    enum class Leaf { Values, Bool, Mask } leaf = Leaf::Values;
};

/// The value layout of a standard (5, 4, 3) tree type such as "Tree_float_5_4_3".
std::optional<ValueLayout> valueLayout(const std::string& treeType)
{
    const std::string prefix = "Tree_", suffix = "_5_4_3";
    if (treeType.size() <= prefix.size() + suffix.size() || treeType.compare(0, prefix.size(), prefix) != 0 ||
        treeType.compare(treeType.size() - suffix.size(), suffix.size(), suffix) != 0)
        return std::nullopt;
    const std::string v = treeType.substr(prefix.size(), treeType.size() - prefix.size() - suffix.size());
    using L = ValueLayout::Leaf;
    if (v == "float") return ValueLayout{4, 2, L::Values};
    if (v == "double") return ValueLayout{8, 2, L::Values};
    if (v == "int32") return ValueLayout{4, 0, L::Values};
    if (v == "int64") return ValueLayout{8, 0, L::Values};
    if (v == "vec3s") return ValueLayout{12, 6, L::Values};
    if (v == "vec3d") return ValueLayout{24, 6, L::Values};
    if (v == "vec3i") return ValueLayout{12, 0, L::Values};
    if (v == "bool") return ValueLayout{1, 0, L::Bool};
    if (v == "mask") return ValueLayout{1, 0, L::Mask};
    return std::nullopt;
}

/// The serialized size of a transform's map (openvdb/math/Maps.h), or none for the maps
/// myomesh does not read (frustums).
std::optional<std::uint64_t> mapBytes(const std::string& type)
{
    if (type == "AffineMap" || type == "UnitaryMap") return 128;                         // a Mat4d
    if (type == "ScaleMap" || type == "UniformScaleMap") return 5 * 24;                  // five Vec3d
    if (type == "ScaleTranslateMap" || type == "UniformScaleTranslateMap") return 6 * 24; // six Vec3d
    if (type == "TranslationMap") return 24;
    return std::nullopt;
}

/// One grid's tree, walked as OpenVDB's readTopology and readBuffers read it.
class TreeWalk {
public:
    TreeWalk(LayoutReader& r, const ValueLayout& v, std::uint32_t compression, bool half, int grid)
        : r_(r), v_(v), compression_(compression), half_(half && v.halfBytes > 0), grid_(grid)
    {
    }

    /// Tree::readTopology: a buffer count, then the root (tiles, then children).
    void topology()
    {
        // OpenVDB reads one buffer per leaf whatever the count says (with a warning).
        if (r_.value<std::int32_t>("a tree's buffer count") != 1) fail("a tree whose buffer count is not 1");
        r_.skip(v_.bytes, "a tree's background");
        const auto tiles = r_.value<std::uint32_t>("a root's tile count");
        const auto children = r_.value<std::uint32_t>("a root's child count");
        if (std::uint64_t(tiles) * (13 + v_.bytes) > r_.room()) fail("a root's tile count " + std::to_string(tiles));
        r_.skip(std::uint64_t(tiles) * (13 + v_.bytes), "a root's tiles");
        if (std::uint64_t(children) * 12 > r_.room()) fail("a root's child count " + std::to_string(children));
        std::optional<std::array<std::int32_t, 3>> previous;
        for (std::uint32_t c = 0; c < children; ++c) {
            std::array<std::int32_t, 3> origin;
            for (auto& x : origin) x = r_.value<std::int32_t>("a root child's origin");
            // OpenVDB keys the children by origin and reads their buffers in key order: a
            // repeated or unordered origin would pair buffers with the wrong nodes (and leak).
            if (previous && !(*previous < origin)) fail("a root's children are not in order");
            previous = origin;
            internalTopology(5);
        }
    }

    /// Tree::readBuffers: every leaf's buffer, in the order the topology listed the leaves.
    void buffers()
    {
        for (const std::uint64_t active : leafActive_) {
            switch (v_.leaf) {
            case ValueLayout::Leaf::Values:
                r_.skip(64, "a leaf's value mask");
                compressedValues(512, active, 64);
                break;
            case ValueLayout::Leaf::Bool: r_.skip(64 + 12 + 64, "a bool leaf's masks"); break;
            case ValueLayout::Leaf::Mask: r_.skip(64 + 12, "a mask leaf's mask"); break;
            }
        }
    }

private:
    [[noreturn]] void fail(const std::string& what) const { r_.corrupt("grid " + std::to_string(grid_) + ": " + what); }

    /// An internal node of 2^(3 log2Dim) entries: child mask, value mask, compressed values,
    /// then its children in child-mask order (leaves below the 16^3 nodes).
    void internalTopology(int log2Dim)
    {
        const std::uint64_t entries = std::uint64_t(1) << (3 * log2Dim), maskBytes = entries / 8;
        std::vector<std::uint64_t> childMask(entries / 64);
        for (auto& word : childMask) word = r_.value<std::uint64_t>("an internal node's child mask");
        const std::uint64_t active = r_.maskBitsOn(maskBytes, "an internal node's value mask");
        compressedValues(entries, active, maskBytes);
        for (std::uint64_t w = 0; w < childMask.size(); ++w)
            for (std::uint64_t bits = childMask[w]; bits; bits &= bits - 1) {
                if (log2Dim == 5) internalTopology(4);
                else leafTopology();
            }
    }

    void leafTopology()
    {
        const std::uint64_t on = r_.maskBitsOn(64, "a leaf's value mask");
        leafActive_.push_back(on);
    }

    /// io::readCompressedValues for \p count values of which \p active are on: a metadata byte,
    /// inactive values and a selection mask as it says, then the data, whose chunk size must be
    /// the value count's (bloscFromStream and unzipFromStream read that many bytes into the
    /// node's buffer before comparing).
    void compressedValues(std::uint64_t count, std::uint64_t active, std::uint64_t maskBytes)
    {
        const auto metadata = r_.value<std::int8_t>("a node's compression metadata");
        if (metadata == kNoMaskOneInactive || metadata == kMaskOneInactive || metadata == kMaskTwoInactive)
            r_.skip(v_.bytes * (metadata == kMaskTwoInactive ? 2 : 1), "a node's inactive values");
        if (metadata == kMaskNoInactive || metadata == kMaskOneInactive || metadata == kMaskTwoInactive)
            r_.skip(maskBytes, "a node's selection mask");
        const bool maskCompressed = (compression_ & kCompressActiveMask) && metadata != kNoMaskAllValues;
        const std::uint64_t values = maskCompressed ? active : count;
        const std::uint64_t bytes = values * (half_ ? v_.halfBytes : v_.bytes);
        if (half_ && values == 0) return; // HalfReader reads nothing for no values (HalfWriter wrote nothing)
        if (compression_ & (kCompressBlosc | kCompressZip)) {
            const auto chunk = r_.value<std::int64_t>("a compressed chunk's size");
            if (chunk <= 0) {
                if (std::uint64_t(-chunk) != bytes)
                    fail("an uncompressed chunk of " + std::to_string(-chunk) + " bytes where the node holds " +
                         std::to_string(bytes));
                r_.skip(bytes, "a chunk");
            } else {
                r_.skip(std::uint64_t(chunk), "a compressed chunk");
            }
        } else {
            r_.skip(bytes, "a node's values");
        }
    }

    LayoutReader& r_;
    ValueLayout v_;
    std::uint32_t compression_;
    bool half_;
    int grid_;
    std::vector<std::uint64_t> leafActive_;
};

/// One grid from its offsets: compression flags, metadata and transform before blockPos, the
/// tree's topology up to blockPos and its buffers up to endPos.
void checkGrid(LayoutReader& r, const std::string& type, bool instance, std::uint64_t gridPos, std::uint64_t blockPos,
               std::uint64_t endPos, int g)
{
    r.seek(gridPos);
    r.limit(blockPos);
    const auto compression = r.value<std::uint32_t>("a grid's compression flags");
    skipMetaMap(r, blockPos - gridPos, "a grid's metadata");
    if (instance) return; // shares its parent's tree: no tree of its own
    const std::string map = r.sized("a grid's transform type", true);
    const auto mapSize = mapBytes(map);
    if (!mapSize) r.corrupt("grid " + std::to_string(g) + " has a transform of type '" + map + "', which myomesh does not read");
    r.skip(*mapSize, "a grid's transform");

    const std::string halfSuffix = "_HalfFloat";
    const bool half = type.size() > halfSuffix.size() &&
                      type.compare(type.size() - halfSuffix.size(), halfSuffix.size(), halfSuffix) == 0;
    const auto layout = valueLayout(half ? type.substr(0, type.size() - halfSuffix.size()) : type);
    if (!layout)
        r.corrupt("grid " + std::to_string(g) + " has type '" + type +
                  "', which myomesh does not read (float, double, int32, int64, vec3, bool and mask grids)");
    // OpenVDB reads the buffers right after the topology, and the next grid from its own
    // offset: the writer's offsets are exactly where each part ends, and a reader that
    // seeks to an offset the file states would walk elsewhere than OpenVDB.
    TreeWalk tree(r, *layout, compression, half, g);
    tree.topology();
    if (r.position() != blockPos)
        r.corrupt("grid " + std::to_string(g) + "'s topology ends at byte " + std::to_string(r.position()) +
                  ", its buffers are said to start at " + std::to_string(blockPos));
    r.limit(endPos);
    tree.buffers();
    if (r.position() != endPos)
        r.corrupt("grid " + std::to_string(g) + "'s buffers end at byte " + std::to_string(r.position()) +
                  ", the grid is said to end at " + std::to_string(endPos));
}

} // namespace

void checkVdbLayout(const std::string& path)
{
    const MappedFile file(path);
    const std::uint64_t size = file.size();
    LayoutReader r(path, file.data(), size);
    if ((r.value<std::int64_t>("the header") & 0xffffffff) != openvdb::OPENVDB_MAGIC)
        throw Error(path, "not a readable VDB file: no VDB magic number");
    const auto version = r.value<std::uint32_t>("the header");
    if (version < openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION) return;
    r.skip(8, "the header");                         // library major and minor version
    // Without grid offsets (a stream saved to a file) OpenVDB reads every grid as it opens the
    // file, with nothing to check the grids against: refused (io::File always writes them).
    if (r.value<char>("the header") == 0)
        throw Error(path, "not a readable VDB file: it has no grid offsets (an OpenVDB stream saved as a file); "
                          "rewrite it with openvdb::io::File (vdb_tool, Houdini and Blender write those)");
    r.skip(36, "the header");                        // UUID
    skipMetaMap(r, size, "the file metadata");
    const auto gridCount = r.value<std::int32_t>("the grid count");
    if (gridCount < 0 || std::uint64_t(gridCount) > size / 32) r.corrupt("bad grid count " + std::to_string(gridCount));
    for (std::int32_t g = 0; g < gridCount; ++g) {
        r.limit(size);
        r.sized("a grid name");
        const std::string type = r.sized("a grid type", true);
        const bool instance = !r.sized("a grid's instance parent", true).empty();
        const std::uint64_t descriptorEnd = r.position() + 24;
        const auto gridPos = r.value<std::int64_t>("a grid offset");
        const auto blockPos = r.value<std::int64_t>("a grid offset");
        const auto endPos = r.value<std::int64_t>("a grid offset");
        if (gridPos < std::int64_t(descriptorEnd) || blockPos < gridPos || endPos < blockPos ||
            std::uint64_t(endPos) > size)
            r.corrupt("grid " + std::to_string(g) + " has offsets " + std::to_string(gridPos) + ", " +
                      std::to_string(blockPos) + ", " + std::to_string(endPos) + " outside its place in the file's " +
                      std::to_string(size) + " bytes");
        checkGrid(r, type, instance, std::uint64_t(gridPos), std::uint64_t(blockPos), std::uint64_t(endPos), g);
        r.limit(size);
        r.seek(std::uint64_t(endPos));
    }
}

} // namespace myomesh
