// libFuzzer target: the VDB reader (readVolume on a .vdb file). See fuzz_support.h.
#include "fuzz_volume.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    myomesh_fuzz::fuzzVolume(data, size, ".vdb");
    return 0;
}
