#pragma once
/// \file check_vdb_layout.h
/// Checks a VDB file's layout before OpenVDB reads it. OpenVDB trusts every length and offset
/// in a file: one corrupted byte in an offset made it read for 86 s and allocate 4.3 GB, a
/// string length 1.9 GB, and a compressed chunk's size field overflowed a node's buffer
/// (`io::bloscFromStream` reads an "uncompressed" chunk before it compares its size), which
/// corrupts the heap. The walk reads what OpenVDB would read, in the same order, without
/// allocating for any of it: the header, the file metadata, each grid's descriptor, offsets,
/// metadata and transform, and its tree (root tiles and children, internal node masks and
/// their compressed values, leaf masks and buffers), and checks each length against the room
/// it must fit in and each chunk's size against the node's value count.
#include <string>

namespace myomesh {

/// \param path  a .vdb file
/// \throws Error(path, "not a readable VDB file: ...") at the first field that does not fit,
///         and for files without grid offsets (OpenVDB streams saved to a file); files older
///         than format 222 (before node mask compression) and instanced grids' shared trees
///         are left to OpenVDB
void checkVdbLayout(const std::string& path);

} // namespace myomesh
