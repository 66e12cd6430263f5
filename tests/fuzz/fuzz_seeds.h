#pragma once
/// \file fuzz_seeds.h
/// The seed-file targets (fuzz_seeds_csv, fuzz_seeds_json): readSeeds with an index-to-world
/// transform (voxel size 2 nm, origin 1 nm), so both the nm and the voxel-index forms are
/// read. Seeds that come back must have finite positions.
#include "fuzz_support.h"
#include "segment/seeds.h"

#include <cmath>

namespace myomesh_fuzz {

inline void fuzzSeeds(const std::uint8_t* data, std::size_t size, const std::string& suffix)
{
    static const openvdb::math::Transform::Ptr xform = [] {
        openvdb::math::Transform::Ptr t = openvdb::math::Transform::createLinearTransform(2.0);
        t->postTranslate(openvdb::Vec3d(1.0));
        return t;
    }();
    fuzzOneFile(data, size, suffix, [](const std::string& path) {
        for (const myomesh::Seed& s : myomesh::readSeeds(path, xform.get()))
            for (int i = 0; i < 3; ++i)
                if (!std::isfinite(s.positionNm[i])) contractBroken(path + ": a non-finite seed position accepted");
    });
}

} // namespace myomesh_fuzz
