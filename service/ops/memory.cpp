#include "service/ops/memory.hpp"

#include <unistd.h>

#include <fstream>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

// Under a sanitizer, malloc is the sanitizer's own: glibc's figures would describe a heap that
// nobody uses.
#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define LANECAST_SANITIZED_HEAP 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define LANECAST_SANITIZED_HEAP 1
#endif

namespace lanecast::service {

void return_free_memory() {
#if defined(__GLIBC__)
  malloc_trim(0);
#endif
}

bool limit_heap_arenas(int arenas) {
#if defined(__GLIBC__) && !defined(LANECAST_SANITIZED_HEAP)
  return arenas > 0 && mallopt(M_ARENA_MAX, arenas) == 1;
#else
  (void)arenas;
  return false;
#endif
}

std::optional<double> resident_bytes() {
  std::ifstream statm("/proc/self/statm");
  double size_pages = 0.0;
  double resident_pages = 0.0;
  if (!(statm >> size_pages >> resident_pages)) return std::nullopt;
  const long page = sysconf(_SC_PAGESIZE);
  if (page <= 0) return std::nullopt;
  return resident_pages * static_cast<double>(page);
}

std::optional<HeapFigures> heap_figures() {
#if defined(__GLIBC__) && !defined(LANECAST_SANITIZED_HEAP)
  const struct mallinfo2 m = mallinfo2();
  HeapFigures f;
  f.in_use_bytes = static_cast<double>(m.uordblks);
  f.free_bytes = static_cast<double>(m.fordblks);
  f.mmapped_bytes = static_cast<double>(m.hblkhd);
  return f;
#else
  return std::nullopt;
#endif
}

}  // namespace lanecast::service
