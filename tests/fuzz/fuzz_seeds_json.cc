// libFuzzer target: the JSON seed reader (readSeeds on a .json file). See fuzz_seeds.h.
#include "fuzz_seeds.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    myomesh_fuzz::fuzzSeeds(data, size, ".json");
    return 0;
}
