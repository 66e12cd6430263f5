#pragma once
/// \file mrc.h
/// MRC2014 / CCP4 maps. Reads modes 0 (int8, or uint8 when the IMOD flags say unsigned),
/// 1 (int16), 2 (float32), 6 (uint16) and 12 (float16), either byte order (machine
/// stamp), any axis order (mapc, mapr, maps), skipping the extended header. Voxel size is
/// cella/(mx,my,mz), Å in the file and nm in myomesh; the grid index of the first voxel
/// is (nxstart, nystart, nzstart) and the world position of index 0 is the header origin.
/// Writes mode 2 for float grids (or the requested type), 1 or 2 for int32 and 0 for bool,
/// little-endian, x/y/z axis order, with provenance in the labels.
#include "io/volume_file.h"

#include <string>
#include <vector>

namespace myomesh {

struct MrcHeader {
    int nx = 0, ny = 0, nz = 0; ///< columns, rows, sections
    int mode = 2;
    int nxstart = 0, nystart = 0, nzstart = 0;
    int mx = 0, my = 0, mz = 0;
    float cella[3] = {0, 0, 0}; ///< Å
    int mapc = 1, mapr = 2, maps = 3;
    float dmin = 0, dmax = 0, dmean = 0, rms = 0;
    int ispg = 0;
    int nsymbt = 0;             ///< extended header bytes
    float origin[3] = {0, 0, 0}; ///< Å
    bool littleEndian = true;
    bool imodSignedBytes = false; ///< IMOD stamp present and its flags say bytes are signed
    bool imodStamp = false;
    std::vector<std::string> labels;

    SampleType sampleType() const; ///< throws if the mode is not supported
};

/// Reads and checks the 1024-byte header. Throws Error naming the file.
MrcHeader readMrcHeader(const std::string& path);

VolumePtr readMrc(const std::string& path, const ReadOptions& options = {});
void writeMrc(const openvdb::GridBase& grid, const std::string& path, const WriteOptions& options = {});

} // namespace myomesh
