#pragma once
/// \file block_arena.h
/// The fast-marching blocks' memory (internal to the segmentation stage): fixed-size blocks
/// carved from 2 MB mappings, handed out and given back, and packed into fewer mappings as
/// they are given back.
#include <sys/mman.h>

#include <algorithm>
#include <bitset>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <new>
#include <unordered_map>
#include <vector>

namespace myomesh::segment_detail {

/// A 2 MB-aligned mapping of 2 MB (4 MB mapped, the ends beyond the aligned chunk unmapped),
/// asked to be backed by a huge page where the system allows it; give it back with
/// munmap(chunk, kHugeChunkBytes).
constexpr std::size_t kHugeChunkBytes = std::size_t(2) << 20;
inline void* mapHugeChunk()
{
    const std::size_t span = 2 * kHugeChunkBytes;
    void* p = mmap(nullptr, span, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::bad_alloc();
    const std::uintptr_t start = reinterpret_cast<std::uintptr_t>(p);
    const std::uintptr_t aligned = (start + kHugeChunkBytes - 1) & ~std::uintptr_t(kHugeChunkBytes - 1);
    if (aligned > start) munmap(p, aligned - start);
    if (aligned + kHugeChunkBytes < start + span)
        munmap(reinterpret_cast<void*>(aligned + kHugeChunkBytes), start + span - aligned - kHugeChunkBytes);
    void* chunk = reinterpret_cast<void*>(aligned);
#ifdef MADV_HUGEPAGE
    madvise(chunk, kHugeChunkBytes, MADV_HUGEPAGE);
#endif
    return chunk;
}

/// Blocks of type BlockT (trivially copyable and destructible, at most 2 MB) carved
/// from 2 MB chunks, mapped as needed and asked to be backed by huge pages where the system
/// allows it (the march jumps between many blocks, and with 4 KB pages most of its time would
/// go to TLB misses). Given-back blocks are reused first. Once an eighth of the arena is free
/// (and at least 16 chunks), compact() moves the blocks of the emptiest chunks into the free
/// slots of the others and unmaps the emptied chunks: a march from seeds all over a stack has
/// every leaf's block alive at the start and gives them back all over it, so chunks seldom
/// empty of themselves, and without packing the output grids that grow as blocks retire would
/// add to the arena instead of taking its place. The chunks are unmapped at the end (not kept
/// by malloc), so that a second march (the em-dyad recipe's pass 3) does not add its arena to
/// the first one's.
template <typename BlockT>
class BlockArena {
public:
    static constexpr std::size_t kChunkBytes = kHugeChunkBytes;
    static constexpr std::size_t kPerChunk = kChunkBytes / sizeof(BlockT);
    static_assert(kPerChunk > 0, "a block fits a chunk");
    BlockArena() = default;
    BlockArena(const BlockArena&) = delete;
    BlockArena& operator=(const BlockArena&) = delete;
    ~BlockArena()
    {
        for (void* c : chunks_) munmap(c, kChunkBytes);
    }
    BlockT* make()
    {
        if (free_.empty()) addChunk();
        BlockT* b = free_.back();
        free_.pop_back();
        return b;
    }
    /// The bytes mapped: 2 MB a chunk.
    std::size_t mappedBytes() const { return chunks_.size() * kChunkBytes; }
    void giveBack(BlockT* b) { free_.push_back(b); }
    /// Whether compact() would pay: an eighth of the arena free, and at least 16 chunks of it.
    bool wantsCompaction() const
    {
        return free_.size() >= 16 * kPerChunk && free_.size() * 8 >= chunks_.size() * kPerChunk;
    }
    /// Empties the chunks with the fewest blocks alive into the other chunks' free slots
    /// (lowest chunk and slot first), as many chunks as those slots take, unmaps them, and
    /// calls \p moved(block) for each block moved (a byte copy of the old one).
    template <typename MovedF>
    void compact(MovedF moved)
    {
        // Emptying a chunk takes its live blocks' worth of the other chunks' free slots and
        // removes its own free slots from the pool: kPerChunk free slots a chunk, whatever it holds.
        const std::size_t emptied = free_.size() / kPerChunk;
        if (emptied == 0) return;
        // Which slots are free, per chunk: the free list, read once here rather than kept up
        // to date by every make() and giveBack().
        std::unordered_map<std::uintptr_t, std::size_t> chunkAt; // chunk base -> chunks_ index
        for (std::size_t k = 0; k < chunks_.size(); ++k) chunkAt.emplace(address(chunks_[k]), k);
        std::vector<std::bitset<kPerChunk>> isFree(chunks_.size());
        for (const BlockT* b : free_) {
            const std::size_t k = chunkAt.at(address(b) & ~std::uintptr_t(kChunkBytes - 1));
            isFree[k].set(std::size_t(b - block(k, 0)));
        }
        std::vector<std::size_t> order(chunks_.size());
        for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
        std::stable_sort(order.begin(), order.end(),
                         [&](std::size_t a, std::size_t b) { return isFree[a].count() > isFree[b].count(); });
        std::vector<bool> empty(chunks_.size(), false);
        for (std::size_t i = 0; i < emptied; ++i) empty[order[i]] = true;
        std::vector<BlockT*> slots; // the kept chunks' free slots, lowest first
        for (std::size_t k = 0; k < chunks_.size(); ++k)
            if (!empty[k])
                for (std::size_t s = 0; s < kPerChunk; ++s)
                    if (isFree[k].test(s)) slots.push_back(block(k, s));
        std::size_t next = 0;
        for (std::size_t k = 0; k < chunks_.size(); ++k) {
            if (!empty[k]) continue;
            for (std::size_t s = 0; s < kPerChunk; ++s)
                if (!isFree[k].test(s)) {
                    BlockT* to = slots[next++];
                    std::memcpy(static_cast<void*>(to), block(k, s), sizeof(BlockT));
                    moved(to);
                }
            munmap(chunks_[k], kChunkBytes);
        }
        std::vector<void*> kept;
        for (std::size_t k = 0; k < chunks_.size(); ++k)
            if (!empty[k]) kept.push_back(chunks_[k]);
        chunks_.swap(kept);
        free_.assign(slots.rbegin(), slots.rend() - std::ptrdiff_t(next)); // popped lowest first
    }

private:
    static std::uintptr_t address(const void* p) { return reinterpret_cast<std::uintptr_t>(p); }
    BlockT* block(std::size_t chunk, std::size_t slot) const { return static_cast<BlockT*>(chunks_[chunk]) + slot; }
    void addChunk()
    {
        chunks_.push_back(mapHugeChunk());
        for (std::size_t s = kPerChunk; s-- > 0;) free_.push_back(block(chunks_.size() - 1, s));
    }
    std::vector<void*> chunks_; // blocks are trivially destructible: unmapped with their chunk
    std::vector<BlockT*> free_;
};

} // namespace myomesh::segment_detail
