#include "tests/support/counting_allocator.hpp"

#include <cerrno>

namespace {
thread_local bool armed = false;
thread_local std::size_t allocations = 0;
[[maybe_unused]] void count() {
  if (armed) ++allocations;
}
}  // namespace

#if LANECAST_ALLOCATOR_IS_OURS
// glibc's own implementations, which the replacements forward to (glibc's free releases what
// they return). operator new, std::vector, Eigen and OpenBLAS all end here.
extern "C" {
void* __libc_malloc(std::size_t size) noexcept;
void* __libc_calloc(std::size_t n, std::size_t size) noexcept;
void* __libc_realloc(void* p, std::size_t size) noexcept;
void* __libc_memalign(std::size_t alignment, std::size_t size) noexcept;

void* malloc(std::size_t size) noexcept {
  count();
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) noexcept {
  count();
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t size) noexcept {
  count();
  return __libc_realloc(p, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) noexcept {
  count();
  return __libc_memalign(alignment, size);
}
void* memalign(std::size_t alignment, std::size_t size) noexcept {
  count();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) noexcept {
  count();
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
}
#endif

namespace lanecast::testing {

void start_counting_allocations() {
  allocations = 0;
  armed = true;
}

std::size_t stop_counting_allocations() {
  armed = false;
  return allocations;
}

}  // namespace lanecast::testing
