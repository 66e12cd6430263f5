#include "core/volume.h"

#include "core/error.h"

#include <cmath>
#include <cstdio>
#include <mutex>

namespace myomesh {

void initializeOpenVdb()
{
    static std::once_flag once;
    std::call_once(once, [] { openvdb::initialize(); });
}

openvdb::math::Transform::Ptr makeTransformNm(const openvdb::Vec3d& voxelSizeNm, const openvdb::Vec3d& originNm)
{
    openvdb::math::Mat4d m = openvdb::math::Mat4d::identity();
    m.setToScale(voxelSizeNm);
    m.setTranslation(originNm);
    return openvdb::math::Transform::createLinearTransform(m);
}

namespace {
std::string shortNumber(double v)
{
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.6g", v);
    return buffer;
}
} // namespace

void checkTransformNm(const std::string& subject, const openvdb::Vec3d& voxelSizeNm, const openvdb::Vec3d& originNm)
{
    for (int a = 0; a < 3; ++a) {
        const double v = voxelSizeNm[a];
        if (!(v >= kMinVoxelSizeNm && v <= kMaxVoxelSizeNm))
            throw Error(subject, std::string("voxel size along ") + "xyz"[a] + " is " + shortNumber(v) +
                                     " nm (expected a finite size in [1e-4, 1e9] nm)");
        if (!(std::fabs(originNm[a]) <= kMaxOriginNm))
            throw Error(subject, std::string("origin along ") + "xyz"[a] + " is " + shortNumber(originNm[a]) +
                                     " nm (expected a finite value within +-1e15 nm)");
    }
}

openvdb::Vec3d voxelSizeNm(const openvdb::GridBase& grid)
{
    return grid.transform().voxelSize();
}

openvdb::Vec3d originNm(const openvdb::GridBase& grid)
{
    return grid.transform().indexToWorld(openvdb::Vec3d(0.0));
}

void setVoxelSizeNm(openvdb::GridBase& grid, const openvdb::Vec3d& voxelSize)
{
    const openvdb::Vec3d origin = originNm(grid);
    grid.setTransform(makeTransformNm(voxelSize, origin));
}

openvdb::CoordBBox volumeIndexBox(const openvdb::GridBase& grid)
{
    auto lo = grid.getMetadata<openvdb::Vec3IMetadata>(meta::kFileMin);
    auto hi = grid.getMetadata<openvdb::Vec3IMetadata>(meta::kFileMax);
    if (lo && hi) {
        const openvdb::Vec3i a = lo->value(), b = hi->value();
        return openvdb::CoordBBox(openvdb::Coord(a.x(), a.y(), a.z()), openvdb::Coord(b.x(), b.y(), b.z()));
    }
    return grid.evalActiveVoxelBoundingBox();
}

void setVolumeIndexBox(openvdb::GridBase& grid, const openvdb::CoordBBox& box)
{
    grid.insertMeta(meta::kFileMin, openvdb::Vec3IMetadata(box.min().asVec3i()));
    grid.insertMeta(meta::kFileMax, openvdb::Vec3IMetadata(box.max().asVec3i()));
}

void stampProvenance(openvdb::GridBase& grid, const Provenance& provenance)
{
    grid.insertMeta(meta::kVersion, openvdb::StringMetadata(provenance.version));
    grid.insertMeta(meta::kCommand, openvdb::StringMetadata(provenance.commandLine));
    grid.insertMeta(meta::kParameters, openvdb::StringMetadata(provenance.parameters.dump()));
}

std::string valueTypeName(const openvdb::GridBase& grid)
{
    return visitVolume(grid, [](const auto& g) -> std::string {
        using T = typename std::decay_t<decltype(g)>::ValueType;
        if constexpr (std::is_same_v<T, float>) return "float";
        else if constexpr (std::is_same_v<T, int32_t>) return "int32";
        else return "bool";
    });
}

} // namespace myomesh
