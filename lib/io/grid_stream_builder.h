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

    /// Adds the next section: columns * rows values, columns fastest. Buffers up to 8
    /// sections (at most the file's count).
    void addSection(const ValueT* values);

    /// Adds a band of rows of up to 8 sections at once, without buffering, for readers that
    /// can seek (a huge section is then never held whole).
    /// \param firstSection, sectionCount  file sections [first, first + count): within one
    ///        leaf depth, i.e. from one leafBoundaryAfter() of the section axis to the next
    /// \param firstRow, rowCount  file rows [first, first + count), from one row leaf
    ///        boundary to another (or the file's ends)
    /// \param values  sectionCount * rowCount * columns values: columns fastest, then rows,
    ///        then sections
    /// Bands and addSection() are not mixed in one file.
    void addBand(int firstSection, int sectionCount, int firstRow, int rowCount, const ValueT* values);

    /// The smallest file index after \p index (0-based) at which a leaf node begins along
    /// the file axis \p fileAxis (0 columns, 1 rows, 2 sections), or the axis's count.
    int leafBoundaryAfter(int fileAxis, int index) const;

    /// The finished grid (identity transform; the reader sets it and the metadata).
    typename GridT::Ptr finish();

    /// The index box of the whole file (in x, y, z).
    openvdb::CoordBBox indexBox() const;

private:
    void flush();
    void addLeaves(const ValueT* values, int firstSection, int sectionCount, int firstRow, int rowCount);

    StreamLayout layout_;
    ActiveRange active_;
    openvdb::BoolGrid::ConstPtr mask_;
    typename GridT::Ptr grid_;
    std::unique_ptr<ValueT[]> slab_; // up to 8 sections (addSection only)
    int sectionsAdded_ = 0;
    int slabFirst_ = 0;  // section index (0-based) of slab_[0]
    int slabCount_ = 0;
};

extern template class GridStreamBuilder<openvdb::FloatGrid>;
extern template class GridStreamBuilder<openvdb::Int32Grid>;
extern template class GridStreamBuilder<openvdb::BoolGrid>;

} // namespace myomesh
