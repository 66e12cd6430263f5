// libFuzzer target: the OFF reader (readMesh on a .off file). See fuzz_mesh.h.
#include "fuzz_mesh.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    myomesh_fuzz::fuzzMesh(data, size, ".off");
    return 0;
}
