// libFuzzer target: the CSV seed reader (readSeeds on a .csv file). See fuzz_seeds.h.
#include "fuzz_seeds.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    myomesh_fuzz::fuzzSeeds(data, size, ".csv");
    return 0;
}
