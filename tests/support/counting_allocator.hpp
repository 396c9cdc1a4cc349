// Counts the allocations a test's thread makes. counting_allocator.cpp replaces the C allocator's
// entry points (forwarding to glibc's), so every allocation counts: operator new, the standard
// library, Eigen, OpenBLAS. Only the allocation tests' binaries link it: the replacement applies
// to everything a binary links. Sanitizer builds own the allocator: there nothing is counted and
// the tests skip.
#pragma once

#include <cstddef>

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define LANECAST_ALLOCATOR_IS_OURS 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || \
    __has_feature(memory_sanitizer)
#define LANECAST_ALLOCATOR_IS_OURS 0
#endif
#endif
#ifndef LANECAST_ALLOCATOR_IS_OURS
#define LANECAST_ALLOCATOR_IS_OURS 1
#endif

namespace lanecast::testing {

inline constexpr bool kAllocationsCounted = LANECAST_ALLOCATOR_IS_OURS != 0;

void start_counting_allocations();
std::size_t stop_counting_allocations();  // how many this thread made since the start

// Counts the allocations `f` makes on this thread.
template <typename F>
std::size_t allocations_of(F&& f) {
  start_counting_allocations();
  f();
  return stop_counting_allocations();
}

}  // namespace lanecast::testing
