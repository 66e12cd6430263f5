#pragma once
/// \file grid_stream_builder.h
/// Builds a sparse grid from a volume streamed section by section (the way volume files
/// store it), without a dense copy: sections are buffered only until a row of leaf
/// nodes (8 sections) is complete, then turned into leaves in parallel and added to the
/// tree in a fixed order (deterministic for any thread count).
///
/// The file's columns, rows and sections may run along any permutation of x, y, z
/// (MRC's mapc, mapr, maps).
#include "core/volume.h"

#include <openvdb/openvdb.h>

#include <memory>
#include <string>
#include <vector>

namespace myomesh {

struct StreamLayout {
    int columns = 0, rows = 0, sections = 0;             ///< counts along the file's axes
    int columnAxis = 0, rowAxis = 1, sectionAxis = 2;    ///< grid axis (0=x,1=y,2=z) of each
    openvdb::Coord start{0, 0, 0};                       ///< index of the first column, row, section (c,r,s order)
};

template <typename GridT>
class GridStreamBuilder {
public:
    using ValueT = typename GridT::ValueType;

    /// \param active  voxels outside [lo, hi] become background (inactive)
    /// \param mask    optional: only voxels active in the mask stay active (same index space)
    GridStreamBuilder(const StreamLayout& layout, const ActiveRange& active, ValueT background,
                      openvdb::BoolGrid::ConstPtr mask = nullptr);

    /// Adds the next section: columns * rows values, columns fastest.
    void addSection(const ValueT* values);

    /// The finished grid (identity transform; the reader sets it and the metadata).
    typename GridT::Ptr finish();

    /// The index box of the whole file (in x, y, z).
    openvdb::CoordBBox indexBox() const;

private:
    void flush();

    StreamLayout layout_;
    ActiveRange active_;
    openvdb::BoolGrid::ConstPtr mask_;
    typename GridT::Ptr grid_;
    std::unique_ptr<ValueT[]> slab_; // up to 8 sections
    int sectionsAdded_ = 0;
    int slabFirst_ = 0;  // section index (0-based) of slab_[0]
    int slabCount_ = 0;
};

extern template class GridStreamBuilder<openvdb::FloatGrid>;
extern template class GridStreamBuilder<openvdb::Int32Grid>;
extern template class GridStreamBuilder<openvdb::BoolGrid>;

} // namespace myomesh
