// libFuzzer target: the PLY reader (readMesh on a .ply file). See fuzz_mesh.h.
#include "fuzz_mesh.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    myomesh_fuzz::fuzzMesh(data, size, ".ply");
    return 0;
}
