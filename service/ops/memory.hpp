// The process's memory as the kernel and the allocator see it, for /metrics, and handing the
// heap's free pages back to the kernel.
#pragma once

#include <optional>

namespace lanecast::service {

// Hands the heap's free pages back to the kernel. glibc keeps memory freed in the middle of its
// heaps resident; after a large transient allocation (a model file's JSON tree) that would stay
// as resident memory for good, one high-water mark per thread that loaded.
void return_free_memory();

// Limits the allocator to `arenas` heaps (glibc's M_ARENA_MAX; its default is eight per CPU).
// Each heap keeps what is freed in it for the threads that allocate from it: with several, one
// heap's free memory is of no use to the others' threads. Call it before the threads start.
// False where the allocator is not glibc's.
bool limit_heap_arenas(int arenas);

// Resident set size in bytes (/proc/self/statm); nothing where that cannot be read.
std::optional<double> resident_bytes();

// glibc's view of its heaps (mallinfo2, summed over every arena), nothing with another C library.
// Reading it walks the free lists of every arena under that arena's lock: for a scrape every few
// seconds, not for a hot path.
struct HeapFigures {
  double in_use_bytes = 0.0;   // handed out by malloc and not freed (thread caches included)
  double free_bytes = 0.0;     // free inside the heaps: resident unless trimmed
  double mmapped_bytes = 0.0;  // large blocks mapped on their own
};
// Nothing under a sanitizer, whose allocator replaces glibc's.
std::optional<HeapFigures> heap_figures();

}  // namespace lanecast::service
