#include "io/grid_stream_builder.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstdint>
#include <type_traits>

namespace myomesh {

namespace {
constexpr int kLeafDim = 8;

int floorDiv(int a, int b)
{
    const std::int64_t x = a; // 64 bits: -INT_MIN does not overflow
    return int(x >= 0 ? x / b : -((-x + b - 1) / b));
}
} // namespace

template <typename GridT>
GridStreamBuilder<GridT>::GridStreamBuilder(const StreamLayout& layout, const ActiveRange& active, ValueT background,
                                            openvdb::BoolGrid::ConstPtr mask)
    : layout_(layout)
    , active_(active)
    , mask_(std::move(mask))
    , grid_(GridT::create(background))
{
}

template <typename GridT>
int GridStreamBuilder<GridT>::leafBoundaryAfter(int fileAxis, int index) const
{
    const int counts[3] = {layout_.columns, layout_.rows, layout_.sections};
    const int start = layout_.start[fileAxis];
    const int next = (floorDiv(start + index, kLeafDim) + 1) * kLeafDim - start;
    return std::min(next, counts[fileAxis]);
}

template <typename GridT>
openvdb::CoordBBox GridStreamBuilder<GridT>::indexBox() const
{
    openvdb::Coord lo, hi;
    const int counts[3] = {layout_.columns, layout_.rows, layout_.sections};
    const int axes[3] = {layout_.columnAxis, layout_.rowAxis, layout_.sectionAxis};
    for (int f = 0; f < 3; ++f) {
        lo[axes[f]] = layout_.start[f];
        hi[axes[f]] = layout_.start[f] + counts[f] - 1;
    }
    return openvdb::CoordBBox(lo, hi);
}

template <typename GridT>
void GridStreamBuilder<GridT>::addSection(const ValueT* values)
{
    const std::size_t sectionSize = std::size_t(layout_.columns) * std::size_t(layout_.rows);
    if (!slab_) slab_.reset(new ValueT[sectionSize * std::size_t(std::min(kLeafDim, layout_.sections))]);
    if (slabCount_ == 0) slabFirst_ = sectionsAdded_;
    std::copy(values, values + sectionSize, slab_.get() + std::size_t(slabCount_) * sectionSize);
    ++slabCount_;
    ++sectionsAdded_;
    const int index = layout_.start[2] + sectionsAdded_ - 1; // index of this section along its axis
    const bool leafRowComplete = ((index + 1) % kLeafDim == 0);
    if (leafRowComplete || sectionsAdded_ == layout_.sections) flush();
}

template <typename GridT>
void GridStreamBuilder<GridT>::flush()
{
    addLeaves(slab_.get(), slabFirst_, slabCount_, 0, layout_.rows);
    slabCount_ = 0;
}

template <typename GridT>
void GridStreamBuilder<GridT>::addBand(int firstSection, int sectionCount, int firstRow, int rowCount,
                                       const ValueT* values)
{
    addLeaves(values, firstSection, sectionCount, firstRow, rowCount);
}

template <typename GridT>
void GridStreamBuilder<GridT>::addLeaves(const ValueT* slab, int firstSection, int slabCount, int firstRow,
                                         int bandRows)
{
    using LeafT = typename GridT::TreeType::LeafNodeType;
    const int nc = layout_.columns, nr = bandRows;
    const int c0 = layout_.start[0], r0 = layout_.start[1] + firstRow;
    const int s0 = layout_.start[2] + firstSection;
    // Leaf blocks along columns and rows that this band touches.
    const int bc0 = floorDiv(c0, kLeafDim), bc1 = floorDiv(c0 + nc - 1, kLeafDim);
    const int br0 = floorDiv(r0, kLeafDim), br1 = floorDiv(r0 + nr - 1, kLeafDim);
    const int bs = floorDiv(s0, kLeafDim);
    const int nbc = bc1 - bc0 + 1, nbr = br1 - br0 + 1;
    std::vector<LeafT*> leaves(std::size_t(nbc) * std::size_t(nbr), nullptr);
    const ValueT background = grid_->background();
    const std::size_t sectionSize = std::size_t(nc) * std::size_t(nr);
    const bool useRange = !active_.all();

    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.size()), [&](const tbb::blocked_range<std::size_t>& r) {
        std::unique_ptr<openvdb::BoolGrid::ConstAccessor> maskAccess;
        if (mask_) maskAccess.reset(new openvdb::BoolGrid::ConstAccessor(mask_->getConstAccessor()));
        for (std::size_t b = r.begin(); b != r.end(); ++b) {
            const int bc = bc0 + int(b % std::size_t(nbc)), br = br0 + int(b / std::size_t(nbc));
            openvdb::Coord origin;
            origin[layout_.columnAxis] = bc * kLeafDim;
            origin[layout_.rowAxis] = br * kLeafDim;
            origin[layout_.sectionAxis] = bs * kLeafDim;
            auto leaf = std::make_unique<LeafT>(origin, background, false);
            // Offsets within a leaf: x * 64 + y * 8 + z; the stride of each file axis.
            const openvdb::Index strides[3] = {64, 8, 1};
            const openvdb::Index colStride = strides[layout_.columnAxis], rowStride = strides[layout_.rowAxis],
                                 secStride = strides[layout_.sectionAxis];
            const int colBegin = std::max(c0, bc * kLeafDim), colEnd = std::min(c0 + nc, (bc + 1) * kLeafDim);
            const int rowBegin = std::max(r0, br * kLeafDim), rowEnd = std::min(r0 + nr, (br + 1) * kLeafDim);
            ValueT* values = nullptr;
            if constexpr (!std::is_same_v<ValueT, bool>) values = leaf->buffer().data();
            auto& activeMask = leaf->getValueMask();
            bool any = false;
            for (int ls = 0; ls < slabCount; ++ls) {
                const int s = s0 + ls;
                const openvdb::Index secOffset = openvdb::Index(s & (kLeafDim - 1)) * secStride;
                for (int row = rowBegin; row < rowEnd; ++row) {
                    const ValueT* line = slab + std::size_t(ls) * sectionSize + std::size_t(row - r0) * std::size_t(nc);
                    const openvdb::Index rowOffset = secOffset + openvdb::Index(row & (kLeafDim - 1)) * rowStride;
                    for (int col = colBegin; col < colEnd; ++col) {
                        const ValueT v = line[col - c0];
                        if (useRange && (double(v) < active_.lo || double(v) > active_.hi)) continue;
                        if (maskAccess) {
                            openvdb::Coord ijk;
                            ijk[layout_.columnAxis] = col;
                            ijk[layout_.rowAxis] = row;
                            ijk[layout_.sectionAxis] = s;
                            if (!maskAccess->isValueOn(ijk)) continue;
                        }
                        const openvdb::Index offset = rowOffset + openvdb::Index(col & (kLeafDim - 1)) * colStride;
                        if constexpr (std::is_same_v<ValueT, bool>) leaf->setValueOnly(offset, v);
                        else values[offset] = v; // raw buffer: no per-voxel out-of-core check
                        activeMask.setOn(offset);
                        any = true;
                    }
                }
            }
            if (any) leaves[b] = leaf.release();
        }
    });
    for (LeafT* leaf : leaves)
        if (leaf) grid_->tree().addLeaf(leaf);
}

template <typename GridT>
typename GridT::Ptr GridStreamBuilder<GridT>::finish()
{
    if (slabCount_) flush();
    setVolumeIndexBox(*grid_, indexBox());
    return grid_;
}

template class GridStreamBuilder<openvdb::FloatGrid>;
template class GridStreamBuilder<openvdb::Int32Grid>;
template class GridStreamBuilder<openvdb::BoolGrid>;

} // namespace myomesh
