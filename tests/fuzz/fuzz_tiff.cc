// libFuzzer target: the TIFF reader (readVolume on a .tif file). See fuzz_support.h.
#include "fuzz_volume.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    myomesh_fuzz::fuzzVolume(data, size, ".tif");
    return 0;
}
