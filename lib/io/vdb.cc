#include "io/vdb.h"

#include "core/atomic_output.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/warnings.h"
#include "io/check_vdb_layout.h"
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
    if (grid[meta::kUnits] && !grid.getMetadata<openvdb::StringMetadata>(meta::kUnits))
        throw Error(path, "grid '" + grid.getName() + "' has a 'units' metadata of type " + grid[meta::kUnits]->typeName() +
                              ", not a string naming a length unit");
    const auto units = grid.getMetadata<openvdb::StringMetadata>(meta::kUnits);
    if (!units) {
        // Microscopy voxels are 0.1 nm (cryo-EM) to a few um: a smaller one without a unit
        // is most likely in um or mm.
        const openvdb::Vec3d voxel = grid.transform().voxelSize();
        const double smallest = std::min({voxel.x(), voxel.y(), voxel.z()});
        if (smallest < 0.1)
            raiseWarning({path, "grid '" + grid.getName() + "' states no units and its voxel is " +
                                    io_detail::formatNumber(smallest) +
                                    ", read as nm; if the file is in um, give --voxel-size in nm"});
        return;
    }
    const double nmPerUnit = lengthUnitToNm(units->value());
    if (nmPerUnit == 0.0)
        throw Error(path, "grid '" + grid.getName() + "' has units '" + units->value() +
                              "', not a length unit myomesh knows (nm, um, mm, cm, m, Angstrom, pm)");
    if (nmPerUnit == 1.0) return;
    grid.transform().postScale(nmPerUnit);
    const std::string unitsInFile = units->value();
    grid.insertMeta(meta::kUnits, openvdb::StringMetadata("nm"));
    grid.removeMeta("units_in_file");
    grid.insertMeta("units_in_file", openvdb::StringMetadata(unitsInFile));
    note(path + ": grid '" + grid.getName() + "' is in " + units->value() + ": its transform is scaled by " +
         io_detail::formatNumber(nmPerUnit) + " to nm");
}

void finishRead(openvdb::GridBase& grid, const std::string& path, const ReadOptions& options)
{
    convertUnitsToNm(grid, path);
    if (options.voxelSizeNm) setVoxelSizeNm(grid, *options.voxelSizeNm);
    checkTransformNm(path, voxelSizeNm(grid), originNm(grid));
    // A foreign file may hold these names with other types, which insertMeta refuses.
    if (!grid.getMetadata<openvdb::StringMetadata>(meta::kSourceFile)) {
        grid.removeMeta(meta::kSourceFile);
        grid.insertMeta(meta::kSourceFile, openvdb::StringMetadata(path));
    }
    if (!options.modality.empty()) {
        grid.removeMeta(meta::kModality);
        grid.insertMeta(meta::kModality, openvdb::StringMetadata(options.modality));
    }
    if (!grid.getMetadata<openvdb::StringMetadata>(meta::kUnits))
        grid.insertMeta(meta::kUnits, openvdb::StringMetadata("nm"));
}

/// What OpenVDB throws after the read (a foreign file's metadata of unexpected types, ...),
/// as an Error naming the file.
template <typename Read>
auto namingTheFile(const std::string& path, Read&& read)
{
    try {
        return read();
    } catch (const openvdb::Exception& e) {
        throw Error(path, std::string("not a readable VDB file: ") + e.what());
    }
}

std::vector<VolumePtr> readAllGrids(const std::string& path)
{
    std::vector<VolumePtr> out;
    const openvdb::GridPtrVecPtr grids = openAndReadAll(path);
    for (const auto& g : *grids) {
        out.push_back(toMyomeshType(g, path));
        convertUnitsToNm(*out.back(), path);
        checkTransformNm(path, voxelSizeNm(*out.back()), originNm(*out.back()));
    }
    return out;
}

VolumePtr readChosenGrid(const std::string& path, const ReadOptions& options)
{
    openvdb::GridPtrVecPtr grids = openAndReadAll(path);
    openvdb::GridBase::Ptr chosen;
    if (options.gridName.empty()) {
        chosen = grids->front();
        if (grids->size() > 1) {
            std::string names;
            for (const auto& g : *grids) names += (names.empty() ? "'" : ", '") + g->getName() + "'";
            raiseWarning({path, "holds " + std::to_string(grids->size()) + " grids (" + names + "); reading the first, '" +
                                    chosen->getName() + "' (choose one with --grid)"});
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

} // namespace

std::vector<VolumePtr> readVdbGrids(const std::string& path)
{
    return namingTheFile(path, [&] { return readAllGrids(path); });
}

VolumePtr readVdb(const std::string& path, const ReadOptions& options)
{
    return namingTheFile(path, [&] { return readChosenGrid(path, options); });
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
    // Another unit scales a copy of the transform: the reader scales it back from `units`.
    const double nmPerUnit = options.lengthUnit == "nm" ? 1.0 : lengthUnitToNm(options.lengthUnit);
    if (!(nmPerUnit >= 1.0))
        throw Error(path, "cannot write: unknown length unit '" + options.lengthUnit + "' (expected nm, um, mm or m)");
    if (nmPerUnit != 1.0) {
        copy->setTransform(grid.transform().copy());
        copy->transform().postScale(1.0 / nmPerUnit);
    }
    copy->insertMeta(meta::kUnits, openvdb::StringMetadata(options.lengthUnit));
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
