#include "io/vdb.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "core/progress.h"
#include "io/length_unit.h"
#include "io/write_support.h"

#include <openvdb/io/File.h>
#include <openvdb/tools/ValueTransformer.h>

#include <algorithm>
#include <cerrno>
#include <filesystem>
#include <fstream>
#include <new>

namespace myomesh {

namespace {

/// Copies values of a grid of another value type into a myomesh grid type.
template <typename OutGridT, typename InGridT>
typename OutGridT::Ptr narrowGrid(const InGridT& in)
{
    using OutT = typename OutGridT::ValueType;
    auto out = OutGridT::create(OutT(in.background()));
    openvdb::tools::transformValues(in.cbeginValueOn(), *out,
        [](const typename InGridT::ValueOnCIter& it, typename OutGridT::Accessor& acc) {
            if (it.isVoxelValue()) acc.setValue(it.getCoord(), OutT(*it));
            else {
                openvdb::CoordBBox box;
                it.getBoundingBox(box);
                acc.tree().fill(box, OutT(*it), true);
            }
        });
    out->setTransform(in.transform().copy());
    for (auto m = in.beginMeta(); m != in.endMeta(); ++m) out->insertMeta(m->first, *m->second);
    out->setName(in.getName());
    return out;
}

VolumePtr toMyomeshType(const openvdb::GridBase::Ptr& grid, const std::string& path)
{
    if (grid->isType<openvdb::FloatGrid>() || grid->isType<openvdb::Int32Grid>() || grid->isType<openvdb::BoolGrid>())
        return grid;
    if (auto g = openvdb::GridBase::grid<openvdb::DoubleGrid>(grid)) return narrowGrid<openvdb::FloatGrid>(*g);
    if (auto g = openvdb::GridBase::grid<openvdb::Int64Grid>(grid)) return narrowGrid<openvdb::Int32Grid>(*g);
    if (auto g = openvdb::GridBase::grid<openvdb::MaskGrid>(grid)) {
        auto out = openvdb::BoolGrid::create(false);
        out->tree().topologyUnion(g->tree());
        out->tree().voxelizeActiveTiles();
        for (auto it = out->tree().beginLeaf(); it; ++it)
            for (auto v = it->beginValueOn(); v; ++v) v.setValue(true);
        out->setTransform(g->transform().copy());
        for (auto m = g->beginMeta(); m != g->endMeta(); ++m) out->insertMeta(m->first, *m->second);
        out->setName(g->getName());
        return out;
    }
    throw Error(path, "grid '" + grid->getName() + "' has value type " + grid->valueType() +
                          " (myomesh reads float, double, int32, int64, bool and mask grids)");
}

/// Reads the fields of a VDB file's layout, each checked against the file's length.
class VdbLayoutReader {
public:
    VdbLayoutReader(const std::string& path, std::ifstream& in, std::uint64_t size) : path_(path), in_(in), size_(size) {}
    template <typename T>
    T value(const char* what)
    {
        T v{};
        need(sizeof(T), what);
        in_.read(reinterpret_cast<char*>(&v), sizeof(T));
        return v;
    }
    /// A string (uint32 length, then the bytes) or a metadata value, skipped.
    void skipSized(const char* what)
    {
        const auto n = value<std::uint32_t>(what);
        need(n, what);
        in_.seekg(std::streamoff(n), std::ios_base::cur);
    }
    void skip(std::uint64_t n, const char* what)
    {
        need(n, what);
        in_.seekg(std::streamoff(n), std::ios_base::cur);
    }
    std::uint64_t position() { return std::uint64_t(in_.tellg()); }
    void seek(std::uint64_t pos) { in_.seekg(std::streamoff(pos)); }
    /// Lengths read from now on must end by \p end (a grid's metadata, before its tree).
    void limit(std::uint64_t end) { size_ = end; }
    [[noreturn]] void corrupt(const std::string& what) const
    {
        throw Error(path_, "not a readable VDB file: corrupt: " + what);
    }

private:
    void need(std::uint64_t n, const char* what)
    {
        const std::uint64_t here = std::uint64_t(in_.tellg());
        if (!in_ || here > size_ || n > size_ - here)
            corrupt(std::string(what) + " runs past byte " + std::to_string(size_) + ", where it must end");
    }
    const std::string& path_;
    std::ifstream& in_;
    std::uint64_t size_;
};

/// A grid's own metadata (after its compression flags, before its transform and tree) must
/// lie between its grid offset and its block offset: OpenVDB allocates each string a length
/// field asks for (a corrupted one asked for 1.9 GB).
void checkGridMetadata(VdbLayoutReader& r, std::uint32_t version, std::uint64_t gridPos, std::uint64_t blockPos, int g)
{
    r.seek(gridPos);
    r.limit(blockPos);
    if (version >= openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION) r.skip(4, "a grid's compression flags");
    const auto count = r.value<std::int32_t>("a grid's metadata");
    if (count < 0 || std::uint64_t(count) > (blockPos - gridPos) / 12)
        r.corrupt("grid " + std::to_string(g) + " has a bad metadata count " + std::to_string(count));
    for (std::int32_t m = 0; m < count; ++m) {
        r.skipSized("a grid's metadata name");
        r.skipSized("a grid's metadata type");
        r.skipSized("a grid's metadata value");
    }
}

/// Walks a VDB file's header, metadata and grid descriptors, checking that every length and
/// offset lies within the file: OpenVDB trusts them, and one corrupted byte in an offset
/// made it read for 86 s and allocate 4.3 GB before it failed. Files older than format 220
/// or without grid offsets are left to OpenVDB.
void checkVdbLayout(const std::string& path)
{
    std::error_code ec;
    const std::uint64_t size = std::filesystem::file_size(path, ec);
    if (ec) throw Error(path, "cannot open: " + ec.message());
    std::ifstream in(path, std::ios_base::binary);
    if (!in) throw Error(path, "cannot open: " + systemErrorMessage(errno));
    VdbLayoutReader r(path, in, size);
    if ((r.value<std::int64_t>("the header") & 0xffffffff) != openvdb::OPENVDB_MAGIC)
        throw Error(path, "not a readable VDB file: no VDB magic number");
    const auto version = r.value<std::uint32_t>("the header");
    if (version < openvdb::OPENVDB_FILE_VERSION_SELECTIVE_COMPRESSION) return;
    r.skip(8, "the header");                 // library major and minor version
    if (r.value<char>("the header") == 0) return; // no grid offsets: a stream, read in order
    r.skip(36, "the header");                // UUID
    const auto metadataCount = r.value<std::int32_t>("the file metadata");
    if (metadataCount < 0 || std::uint64_t(metadataCount) > size / 12) r.corrupt("bad file metadata count");
    for (std::int32_t m = 0; m < metadataCount; ++m) {
        r.skipSized("a metadata name");
        r.skipSized("a metadata type");
        r.skipSized("a metadata value");
    }
    const auto gridCount = r.value<std::int32_t>("the grid count");
    if (gridCount < 0 || std::uint64_t(gridCount) > size / 32) r.corrupt("bad grid count " + std::to_string(gridCount));
    for (std::int32_t g = 0; g < gridCount; ++g) {
        r.skipSized("a grid name");
        r.skipSized("a grid type");
        r.skipSized("a grid's instance parent");
        const std::uint64_t descriptorEnd = r.position() + 24;
        const auto gridPos = r.value<std::int64_t>("a grid offset");
        const auto blockPos = r.value<std::int64_t>("a grid offset");
        const auto endPos = r.value<std::int64_t>("a grid offset");
        if (gridPos < std::int64_t(descriptorEnd) || blockPos < gridPos || endPos < blockPos ||
            std::uint64_t(endPos) > size)
            r.corrupt("grid " + std::to_string(g) + " has offsets " + std::to_string(gridPos) + ", " +
                      std::to_string(blockPos) + ", " + std::to_string(endPos) + " outside its place in the file's " +
                      std::to_string(size) + " bytes");
        checkGridMetadata(r, version, std::uint64_t(gridPos), std::uint64_t(blockPos), g);
        r.limit(size);
        r.seek(std::uint64_t(endPos));
    }
}

openvdb::GridPtrVecPtr openAndReadAll(const std::string& path)
{
    initializeOpenVdb();
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw Error(path, "cannot open: No such file or directory");
    checkVdbLayout(path);
    try {
        openvdb::io::File file(path);
        file.open(false);
        openvdb::GridPtrVecPtr grids = file.getGrids();
        file.close();
        if (!grids || grids->empty()) throw Error(path, "the VDB file holds no grids");
        return grids;
    } catch (const Error&) {
        throw;
    } catch (const std::bad_alloc&) {
        // OpenVDB allocates a compressed block's size as the file states it, unchecked.
        throw Error(path, "not a readable VDB file: a size in a grid's tree asks for more memory than there is "
                          "(a corrupt file)");
    } catch (const std::exception& e) {
        throw Error(path, std::string("not a readable VDB file: ") + e.what());
    }
}

/// Transforms in another length unit (a `units` metadata of "um", "mm", "A", ...: other tools
/// write VDBs in micrometres) scaled to nm, so that 0.5 um voxels are not read as 0.5 nm.
void convertUnitsToNm(openvdb::GridBase& grid, const std::string& path)
{
    const auto units = grid.getMetadata<openvdb::StringMetadata>(meta::kUnits);
    if (!units) {
        // Microscopy voxels are 0.1 nm (cryo-EM) to a few um: a smaller one without a unit
        // is most likely in um or mm.
        const openvdb::Vec3d voxel = grid.transform().voxelSize();
        const double smallest = std::min({voxel.x(), voxel.y(), voxel.z()});
        if (smallest < 0.1)
            note(path + ": grid '" + grid.getName() + "' states no units and its voxel is " +
                 io_detail::formatNumber(smallest) + ", read as nm; if the file is in um, give --voxel-size in nm");
        return;
    }
    const double nmPerUnit = lengthUnitToNm(units->value());
    if (nmPerUnit == 0.0)
        throw Error(path, "grid '" + grid.getName() + "' has units '" + units->value() +
                              "', not a length unit myomesh knows (nm, um, mm, cm, m, Angstrom, pm)");
    if (nmPerUnit == 1.0) return;
    grid.transform().postScale(nmPerUnit);
    grid.insertMeta(meta::kUnits, openvdb::StringMetadata("nm"));
    grid.insertMeta("units_in_file", openvdb::StringMetadata(units->value()));
    note(path + ": grid '" + grid.getName() + "' is in " + units->value() + ": its transform is scaled by " +
         io_detail::formatNumber(nmPerUnit) + " to nm");
}

void finishRead(openvdb::GridBase& grid, const std::string& path, const ReadOptions& options)
{
    convertUnitsToNm(grid, path);
    if (options.voxelSizeNm) setVoxelSizeNm(grid, *options.voxelSizeNm);
    if (!grid.getMetadata<openvdb::StringMetadata>(meta::kSourceFile))
        grid.insertMeta(meta::kSourceFile, openvdb::StringMetadata(path));
    if (!options.modality.empty()) grid.insertMeta(meta::kModality, openvdb::StringMetadata(options.modality));
    if (!grid.getMetadata<openvdb::StringMetadata>(meta::kUnits))
        grid.insertMeta(meta::kUnits, openvdb::StringMetadata("nm"));
}

} // namespace

std::vector<VolumePtr> readVdbGrids(const std::string& path)
{
    std::vector<VolumePtr> out;
    const openvdb::GridPtrVecPtr grids = openAndReadAll(path);
    for (const auto& g : *grids) {
        out.push_back(toMyomeshType(g, path));
        convertUnitsToNm(*out.back(), path);
    }
    return out;
}

VolumePtr readVdb(const std::string& path, const ReadOptions& options)
{
    openvdb::GridPtrVecPtr grids = openAndReadAll(path);
    openvdb::GridBase::Ptr chosen;
    if (options.gridName.empty()) {
        chosen = grids->front();
        if (grids->size() > 1) {
            std::string names;
            for (const auto& g : *grids) names += (names.empty() ? "'" : ", '") + g->getName() + "'";
            note(path + ": holds " + std::to_string(grids->size()) + " grids (" + names + "); reading the first, '" +
                 chosen->getName() + "' (choose one with --grid)");
        }
    } else {
        std::string names;
        for (const auto& g : *grids) {
            if (g->getName() == options.gridName) chosen = g;
            names += (names.empty() ? "" : ", ") + g->getName();
        }
        if (!chosen) throw Error(path, "no grid named '" + options.gridName + "' (grids: " + names + ")");
    }
    VolumePtr grid = toMyomeshType(chosen, path);
    // The default (float) keeps label and mask grids as they are; other requests convert.
    if (options.valueType != VolumeValueType::Float) grid = convertVolume(*grid, options.valueType);
    if (!options.active.all() || options.mask) {
        visitVolume(*grid, [&](auto& g) {
            g.tree().voxelizeActiveTiles();
            std::unique_ptr<openvdb::BoolGrid::ConstAccessor> maskAccess;
            if (options.mask) maskAccess.reset(new openvdb::BoolGrid::ConstAccessor(options.mask->getConstAccessor()));
            for (auto leaf = g.tree().beginLeaf(); leaf; ++leaf)
                for (auto v = leaf->beginValueOn(); v; ++v) {
                    const double x = double(*v);
                    if (x < options.active.lo || x > options.active.hi ||
                        (maskAccess && !maskAccess->isValueOn(v.getCoord())))
                        v.setValueOff();
                }
            g.pruneGrid();
        });
    }
    finishRead(*grid, path, options);
    return grid;
}

namespace {

openvdb::GridBase::Ptr prepareForWrite(const openvdb::GridBase& grid, const WriteOptions& options, const std::string& path)
{
    // A shallow copy: shares the tree, has its own metadata, name and class.
    openvdb::GridBase::Ptr copy = openvdb::ConstPtrCast<openvdb::GridBase>(grid.copyGrid());
    const bool isFloat = grid.isType<openvdb::FloatGrid>();
    std::string cls = options.gridClass;
    if (cls.empty()) cls = (grid.getGridClass() == openvdb::GRID_LEVEL_SET) ? "levelset" : "fog";
    if (cls == "levelset" || cls == "level_set") {
        if (!isFloat) throw Error(path, "only float grids can be written as level sets");
        copy->setGridClass(openvdb::GRID_LEVEL_SET);
    } else if (cls == "fog") {
        copy->setGridClass(isFloat ? openvdb::GRID_FOG_VOLUME : openvdb::GRID_UNKNOWN);
    } else {
        throw Error("--grid-class", "unknown grid class '" + cls + "' (expected fog or levelset)");
    }
    std::string name = options.gridName;
    if (name.empty()) name = grid.getName();
    if (name.empty()) {
        if (isFloat) name = (copy->getGridClass() == openvdb::GRID_LEVEL_SET) ? "surface" : "density";
        else if (grid.isType<openvdb::Int32Grid>()) name = "labels";
        else name = "mask";
    }
    copy->setName(name);
    copy->insertMeta(meta::kUnits, openvdb::StringMetadata("nm"));
    stampProvenance(*copy, options.provenance);
    return copy;
}

/// openvdb::io::File::write does not check its stream, so a full disk gives a truncated file
/// and no error. This archive writes the same seekable layout to a stream the caller owns
/// and checks.
class CheckedVdbArchive : public openvdb::io::Archive {
public:
    void writeSeekable(std::ostream& os, const openvdb::GridPtrVec& grids, const openvdb::MetaMap& meta) const
    {
        Archive::write(os, grids, /*seekable=*/true, meta);
    }
};

} // namespace

void writeVdbGrids(const std::vector<VolumeConstPtr>& grids, const std::string& path, const WriteOptions& options)
{
    initializeOpenVdb();
    AtomicOutput output(path);
    openvdb::GridPtrVec out;
    for (const auto& g : grids) out.push_back(prepareForWrite(*g, options, path));
    openvdb::MetaMap fileMeta;
    fileMeta.insertMeta(meta::kVersion, openvdb::StringMetadata(options.provenance.version));
    fileMeta.insertMeta(meta::kCommand, openvdb::StringMetadata(options.provenance.commandLine));
    std::ofstream stream(output.temporaryPath(), std::ios_base::out | std::ios_base::binary);
    if (!stream) throw Error(path, "cannot write: " + systemErrorMessage(errno));
    try {
        CheckedVdbArchive().writeSeekable(stream, out, fileMeta);
    } catch (const std::exception& e) {
        throw Error(path, std::string("cannot write: ") + e.what());
    }
    stream.close();
    if (stream.fail()) throw Error(path, "cannot write: " + systemErrorMessage(errno));
    output.commit();
}

void writeVdb(const openvdb::GridBase& grid, const std::string& path, const WriteOptions& options)
{
    writeVdbGrids({grid.copyGrid()}, path, options);
}

} // namespace myomesh
