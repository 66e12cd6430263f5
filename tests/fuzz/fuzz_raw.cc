// libFuzzer target: the raw reader with its JSON sidecar (readVolume on FILE.raw, layout
// from FILE.raw.json). The input is the sidecar's text, a NUL byte, then the samples;
// without a NUL the whole input is the sidecar and the samples are empty.
#include "fuzz_volume.h"

#include <cstring>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    using namespace myomesh_fuzz;
    quietLibrary();
    static const std::string path = tempPath(".raw"), sidecar = path + ".json";
    static const bool registered = (removeAtExit(path), removeAtExit(sidecar), true);
    (void)registered;
    const void* nul = size ? std::memchr(data, 0, size) : nullptr;
    const std::size_t split = nul ? std::size_t(static_cast<const std::uint8_t*>(nul) - data) : size;
    writeFile(sidecar, data, split);
    writeFile(path, data + std::min(size, split + 1), size - std::min(size, split + 1));
    expectReaderContract([&] { checkVolume(myomesh::readVolume(path), path); }, {path, sidecar});
    return 0;
}
