#include "service/ops/memory.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string_view>
#include <thread>
#include <vector>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace lanecast::service {
namespace {

// Makes `p` look used, so that the compiler cannot leave out the allocation behind it.
void keep(const void* p) { asm volatile("" : : "g"(p) : "memory"); }

TEST(ResidentBytes, RisesWhenPagesAreTouched) {
  const std::optional<double> before = resident_bytes();
  ASSERT_TRUE(before.has_value());
  EXPECT_GT(*before, 0.0);
  constexpr std::size_t kBytes = 64u << 20;
  std::vector<char> block(kBytes);
  std::memset(block.data(), 1, block.size());  // resident only once written
  keep(block.data());
  const std::optional<double> after = resident_bytes();
  ASSERT_TRUE(after.has_value());
  EXPECT_GT(*after - *before, 0.9 * static_cast<double>(kBytes));
}

TEST(HeapFigures, FollowAllocationsAndFrees) {
  const std::optional<HeapFigures> before = heap_figures();
  if (!before) GTEST_SKIP() << "no glibc heap figures (another C library, or a sanitizer's heap)";
  // Small blocks, below the threshold at which glibc maps a block on its own.
  constexpr std::size_t kBlocks = 4096;
  constexpr std::size_t kBlockBytes = 1024;
  std::vector<std::unique_ptr<char[]>> blocks;
  for (std::size_t i = 0; i < kBlocks; ++i) {
    blocks.emplace_back(new char[kBlockBytes]);
    keep(blocks.back().get());
  }
  const HeapFigures held = heap_figures().value();
  const double bytes = static_cast<double>(kBlocks * kBlockBytes);
  EXPECT_GE(held.in_use_bytes - before->in_use_bytes, bytes);
  EXPECT_LT(held.in_use_bytes - before->in_use_bytes, 1.2 * bytes);
  blocks.clear();
  const HeapFigures freed = heap_figures().value();
  EXPECT_LT(freed.in_use_bytes - before->in_use_bytes, 0.1 * bytes);

  // A large block is mapped on its own.
  auto large = std::make_unique<char[]>(32u << 20);
  keep(large.get());
  EXPECT_GE(heap_figures().value().mmapped_bytes - before->mmapped_bytes, 32.0 * (1 << 20));
}

#if defined(__GLIBC__)
// The heaps glibc has made so far, from its own report (malloc_info's <heap nr=...> elements).
int heap_count() {
  char* text = nullptr;
  std::size_t size = 0;
  std::FILE* out = open_memstream(&text, &size);
  if (out == nullptr) return -1;
  const bool written = malloc_info(0, out) == 0;
  std::fclose(out);
  int heaps = 0;
  for (std::string_view rest(text, size); written;) {
    const std::size_t at = rest.find("<heap nr=");
    if (at == std::string_view::npos) break;
    ++heaps;
    rest.remove_prefix(at + 1);
  }
  std::free(text);
  return written ? heaps : -1;
}
#endif

TEST(LimitHeapArenas, ThreadsAllocatingTogetherMakeNoNewHeap) {
  EXPECT_FALSE(limit_heap_arenas(0));
  if (!heap_figures()) GTEST_SKIP() << "not glibc's heap (another C library, or a sanitizer's)";
#if defined(__GLIBC__)
  ASSERT_TRUE(limit_heap_arenas(1));
  const int before = heap_count();
  ASSERT_GT(before, 0);
  // Four threads alive at once, each holding blocks: without the limit, each would get a heap.
  std::vector<std::thread> threads;
  std::vector<std::unique_ptr<char[]>> held(4);
  std::atomic<int> holding{0};
  for (std::size_t t = 0; t < held.size(); ++t) {
    threads.emplace_back([&, t] {
      held[t].reset(new char[4096]);
      keep(held[t].get());
      holding.fetch_add(1);
      while (holding.load() < static_cast<int>(held.size())) std::this_thread::yield();
    });
  }
  for (std::thread& thread : threads) thread.join();
  EXPECT_EQ(heap_count(), before);
#endif
}

}  // namespace
}  // namespace lanecast::service
