// libFuzzer target: the OBJ reader (readMesh on a .obj file). See fuzz_mesh.h.
#include "fuzz_mesh.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    myomesh_fuzz::fuzzMesh(data, size, ".obj");
    return 0;
}
