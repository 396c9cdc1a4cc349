// Hands the heap's free pages back to the kernel. glibc keeps memory freed in the middle of its
// heaps resident; after a large transient allocation (a model file's JSON tree) that would stay
// as resident memory for good, one high-water mark per thread that loaded.
#pragma once

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace lanecast::service {

inline void return_free_memory() {
#if defined(__GLIBC__)
  malloc_trim(0);
#endif
}

}  // namespace lanecast::service
