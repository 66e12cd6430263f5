#pragma once
/// \file release_freed_memory.h
/// releaseFreedMemory(): hands the heap's free pages back to the system. glibc keeps freed
/// blocks for reuse, so a stage that frees large temporaries and then maps new memory (the
/// march's block arena) would otherwise peak at the sum of the two.
#include <malloc.h>

namespace myomesh {

inline void releaseFreedMemory()
{
#if defined(__GLIBC__)
    malloc_trim(0);
#endif
}

} // namespace myomesh
