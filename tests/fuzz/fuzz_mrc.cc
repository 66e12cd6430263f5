// libFuzzer target: the MRC2014 reader (readVolume on a .mrc file). See fuzz_support.h.
#include "fuzz_volume.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    myomesh_fuzz::fuzzVolume(data, size, ".mrc");
    return 0;
}
