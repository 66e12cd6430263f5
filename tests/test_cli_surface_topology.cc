// Whether skeleton -> pack -> density -> surface keeps the tunnels of a perforated sheet, and
// the warning that says how many it closed or opened (surface --mask).
#include "io/vdb.h"
#include "mesh/surface_topology_warnings.h"
#include "skeleton/betti_numbers.h"
#include "test_support.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <random>
#include <string>

using namespace myomesh;
using namespace myomesh::test;

namespace {

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

MeshQuality closedSurface(long genus)
{
    MeshQuality q;
    q.triangles = 1000;
    q.components = 1;
    q.genus = genus;
    return q;
}

TEST(SurfaceTopologyWarnings, CountsClosedAndOpenedTunnels)
{
    EXPECT_TRUE(surfaceTopologyWarnings(closedSurface(9), 9, "s.ply", "mask.vdb").empty());
    Warnings w = surfaceTopologyWarnings(closedSurface(4), 9, "s.ply", "mask.vdb");
    ASSERT_EQ(w.size(), 1u);
    EXPECT_EQ(w[0].subject, "s.ply");
    EXPECT_TRUE(contains(w[0].message, "genus 4 where the mask mask.vdb has 9 tunnels")) << w[0].message;
    EXPECT_TRUE(contains(w[0].message, "5 of its tunnels are closed")) << w[0].message;
    w = surfaceTopologyWarnings(closedSurface(11), 9, "s.ply", "mask.vdb");
    ASSERT_EQ(w.size(), 1u);
    EXPECT_TRUE(contains(w[0].message, "2 tunnels are opened")) << w[0].message;
    // An open surface's genus means nothing: the quality warnings speak for it.
    MeshQuality open = closedSurface(0);
    open.boundaryEdges = 12;
    EXPECT_TRUE(surfaceTopologyWarnings(open, 9, "s.ply", "mask.vdb").empty());
}

/// A sheet \p thickness voxels thick and \p side voxels square in x and y, voxels of \p voxel
/// nm, with a 3 x 3 grid of round holes through it: radii \p radii nm (one per hole, in
/// order), centres jittered by up to 3 % of the side from the seed.
openvdb::BoolGrid::Ptr perforatedSheet(int side, int thickness, const std::vector<double>& radii, unsigned seed, double voxel)
{
    std::mt19937 random(seed);
    std::uniform_real_distribution<double> jitter(-0.03 * side, 0.03 * side);
    std::vector<std::array<double, 3>> holes; // x, y, r
    for (int i = 0; i < 9; ++i)
        holes.push_back({side * (i % 3 + 0.5) / 3 + jitter(random), side * (i / 3 + 0.5) / 3 + jitter(random), radii[std::size_t(i)] / voxel});
    auto grid = openvdb::BoolGrid::create(false);
    grid->setTransform(openvdb::math::Transform::createLinearTransform(voxel));
    grid->setGridClass(openvdb::GRID_UNKNOWN);
    auto acc = grid->getAccessor();
    for (int x = 0; x < side; ++x)
        for (int y = 0; y < side; ++y) {
            bool hole = false;
            for (const auto& h : holes) hole = hole || std::hypot(x + 0.5 - h[0], y + 0.5 - h[1]) < h[2];
            if (hole) continue;
            for (int z = 0; z < thickness; ++z) acc.setValue(openvdb::Coord(x, y, z), true);
        }
    return grid;
}

TEST(CliSurfaceTopology, PerforatedSheetTunnelsAreKeptOrCounted)
{
    // A 35 nm sheet with nine holes of 10-35 nm radius, two seeds, through the paper's chain
    // for sheets (as em-dyad runs it for the jSR). In 3.5 nm voxels (10 across the sheet) the
    // surface keeps all nine tunnels and nothing is said; in 17.5 nm voxels (2 across, the
    // narrow holes a voxel or so wide) blobs close some, and the warning counts them.
    struct Setting {
        int side, thickness;
        double voxel;
    };
    for (const Setting setting : {Setting{100, 10, 3.5}, Setting{24, 2, 17.5}})
    for (unsigned seed : {1u, 2u}) {
        ScratchDir dir;
        const std::string mask = dir.file("sheet.vdb");
        const std::vector<double> radii = {10, 12, 14, 16, 18, 21, 24, 28, 35}; // nm
        const auto sheet = perforatedSheet(setting.side, setting.thickness, radii, seed, setting.voxel);
        ASSERT_EQ(computeBettiNumbers(*sheet).b1, 9);
        writeVdb(*sheet, mask);
        const std::string chain[] = {
            "skeleton '" + mask + "' -o '" + dir.file("skeleton.vdb") + "' --mode surface -q",
            "pack '" + dir.file("skeleton.vdb") + "' -o '" + dir.file("sheet.pqr") + "' --mask '" + mask +
                "' --mode skeleton --shape sheet -q",
            "density '" + dir.file("sheet.pqr") + "' -o '" + dir.file("density.vdb") + "' --fit-to '" + mask + "' -q",
        };
        for (const std::string& command : chain) {
            const CommandResult r = runMyomesh(command);
            ASSERT_EQ(r.exitCode, 0) << command << "\n" << r.err;
        }
        const CommandResult r = runMyomesh("surface '" + dir.file("density.vdb") + "' -o '" + dir.file("sheet.ply") +
                                           "' --mask '" + mask + "' --json");
        ASSERT_EQ(r.exitCode, 0) << r.err;
        const auto j = nlohmann::json::parse(r.out);
        EXPECT_EQ(j["mask_betti"], nlohmann::json::array({1, 9, 0}));
        const long genus = j["genus"].get<long>();
        std::printf("%.1f nm voxels, seed %u: surface genus %ld of the sheet's 9 tunnels\n", setting.voxel, seed, genus);
        if (setting.voxel < 5) {
            EXPECT_EQ(genus, 9);
        }
        if (genus == 9) {
            EXPECT_TRUE(j["warnings"].empty()) << j["warnings"].dump();
        } else {
            ASSERT_EQ(j["warnings"].size(), 1u) << j["warnings"].dump();
            const std::string message = j["warnings"][0]["message"];
            EXPECT_TRUE(contains(message, "the surface has genus " + std::to_string(genus))) << message;
            EXPECT_TRUE(contains(message, genus < 9 ? std::to_string(9 - genus) + " of its tunnels are closed"
                                                    : std::to_string(genus - 9) + " tunnels are opened"))
                << message;
            EXPECT_TRUE(contains(r.err, "tunnels")) << r.err;
        }
        // --strict: a doubtful topology fails the command.
        const CommandResult strict = runMyomesh("surface '" + dir.file("density.vdb") + "' -o '" + dir.file("strict.ply") +
                                                "' --mask '" + mask + "' --strict -q");
        EXPECT_EQ(strict.exitCode, genus == 9 ? 0 : 1) << strict.err;
    }
}

} // namespace
