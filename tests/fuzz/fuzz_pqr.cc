// libFuzzer target: the PQR reader (readPqr). Spheres that come back must have finite
// centres and finite positive radii (readPqr's promise). See fuzz_support.h.
#include "fuzz_support.h"
#include "model/pqr.h"

#include <cmath>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    using namespace myomesh_fuzz;
    fuzzOneFile(data, size, ".pqr", [](const std::string& path) {
        const myomesh::PseudoMolecule m = myomesh::readPqr(path);
        for (const myomesh::Sphere& s : m.spheres) {
            if (!std::isfinite(s.radiusNm) || !(s.radiusNm > 0.0)) contractBroken(path + ": a bad radius accepted");
            for (int i = 0; i < 3; ++i)
                if (!std::isfinite(s.centerNm[i])) contractBroken(path + ": a non-finite centre accepted");
        }
    });
    return 0;
}
