#include "service/ops/memory.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <memory>
#include <vector>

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

}  // namespace
}  // namespace lanecast::service
