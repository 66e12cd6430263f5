// Tests of the fast-marching block arena: blocks handed out and given back, and packing the
// live blocks into fewer chunks with their contents and a pointer to each moved block.
#include "segment/block_arena.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <map>
#include <set>
#include <vector>

namespace {

using myomesh::segment_detail::BlockArena;

struct Block { // 8 KB: 256 to a chunk
    std::uint32_t id;
    std::uint32_t fill[2047];
};

void write(Block& b, std::uint32_t id)
{
    b.id = id;
    for (std::uint32_t i = 0; i < 2047; ++i) b.fill[i] = id * 2654435761u + i;
}

bool intact(const Block& b, std::uint32_t id)
{
    if (b.id != id) return false;
    for (std::uint32_t i = 0; i < 2047; ++i)
        if (b.fill[i] != id * 2654435761u + i) return false;
    return true;
}

TEST(BlockArena, PacksTheLiveBlocksAndUnmapsTheRest)
{
    using Arena = BlockArena<Block>;
    static_assert(Arena::kPerChunk == 256, "8 KB blocks, 2 MB chunks");
    Arena arena;
    std::map<std::uint32_t, Block*> live;
    const std::uint32_t n = 40 * 256;
    for (std::uint32_t id = 0; id < n; ++id) {
        Block* b = arena.make();
        write(*b, id);
        live[id] = b;
    }
    EXPECT_EQ(arena.mappedBytes(), 40u * Arena::kChunkBytes);
    EXPECT_FALSE(arena.wantsCompaction());
    // Give back three blocks of four, all over the arena, and a whole chunk's worth more from
    // the first chunks, so that chunks differ in how full they are.
    for (std::uint32_t id = 0; id < n; ++id)
        if (id % 4 != 0 || id < 512) {
            arena.giveBack(live[id]);
            live.erase(id);
        }
    ASSERT_TRUE(arena.wantsCompaction());
    const std::size_t liveCount = live.size(); // 38 chunks of 64, 2432 blocks
    std::set<Block*> moved;
    arena.compact([&](Block* b) {
        EXPECT_TRUE(moved.insert(b).second);
        live.at(b->id) = b;
    });
    // 2432 live blocks fit 10 chunks: the free slots allow emptying floor(7808 / 256) = 30.
    EXPECT_EQ(arena.mappedBytes(), 10u * Arena::kChunkBytes);
    EXPECT_FALSE(moved.empty());
    EXPECT_EQ(live.size(), liveCount);
    std::set<Block*> distinct;
    for (const auto& [id, b] : live) {
        EXPECT_TRUE(intact(*b, id)) << id;
        EXPECT_TRUE(distinct.insert(b).second);
    }
    // The free slots left are handed out again, none of them a live block's, before a new
    // chunk is mapped.
    const std::size_t spare = 10 * 256 - liveCount;
    for (std::size_t i = 0; i < spare; ++i) {
        Block* b = arena.make();
        EXPECT_TRUE(distinct.insert(b).second);
        write(*b, n + std::uint32_t(i));
    }
    EXPECT_EQ(arena.mappedBytes(), 10u * Arena::kChunkBytes);
    arena.make();
    EXPECT_EQ(arena.mappedBytes(), 11u * Arena::kChunkBytes);
    for (const auto& [id, b] : live) EXPECT_TRUE(intact(*b, id)) << id;
}

TEST(BlockArena, NothingToPackLeavesEveryBlockInPlace)
{
    BlockArena<Block> arena;
    std::vector<Block*> blocks;
    for (std::uint32_t id = 0; id < 300; ++id) {
        blocks.push_back(arena.make());
        write(*blocks.back(), id);
    }
    arena.giveBack(blocks[5]); // 213 free slots: less than a chunk
    arena.compact([](Block*) { ADD_FAILURE() << "no block should move"; });
    EXPECT_EQ(arena.mappedBytes(), 2u * BlockArena<Block>::kChunkBytes);
    for (std::uint32_t id = 0; id < 300; ++id) EXPECT_TRUE(id == 5 || intact(*blocks[id], id)) << id;
    EXPECT_EQ(arena.make(), blocks[5]); // the given-back block first
}

} // namespace
