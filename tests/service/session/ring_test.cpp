#include "service/session/ring.hpp"

#include <deque>
#include <random>

#include <gtest/gtest.h>

namespace lanecast::service {
namespace {

std::vector<int> contents(const Ring<int>& ring) {
  std::vector<int> out;
  ring.copy_to(out);
  return out;
}

TEST(Ring, KeepsTheNewestValuesOldestFirst) {
  Ring<int> ring(3);
  EXPECT_TRUE(ring.empty());
  for (int v = 1; v <= 5; ++v) ring.push_back(v);
  EXPECT_TRUE(ring.full());
  EXPECT_EQ(contents(ring), (std::vector<int>{3, 4, 5}));
  EXPECT_EQ(ring[0], 3);
  EXPECT_EQ(ring.back(), 5);
  ring.clear();
  EXPECT_TRUE(ring.empty());
  ring.push_back(9);
  EXPECT_EQ(contents(ring), (std::vector<int>{9}));
}

TEST(Ring, ANewCapacityKeepsTheNewestThatFit) {
  Ring<int> ring(4);
  for (int v = 1; v <= 6; ++v) ring.push_back(v);  // 3 4 5 6, wrapped
  ring.set_capacity(2);
  EXPECT_EQ(contents(ring), (std::vector<int>{5, 6}));
  ring.set_capacity(5);
  EXPECT_EQ(contents(ring), (std::vector<int>{5, 6}));
  for (int v = 7; v <= 10; ++v) ring.push_back(v);
  EXPECT_EQ(contents(ring), (std::vector<int>{6, 7, 8, 9, 10}));
}

TEST(Ring, CopyToReplacesWhatTheOutputHeld) {
  Ring<int> ring(2);
  ring.push_back(1);
  std::vector<int> out{7, 7, 7, 7};
  ring.copy_to(out);
  EXPECT_EQ(out, (std::vector<int>{1}));
}

TEST(Ring, APaddedCopyRepeatsTheOldestValueForThoseBeforeIt) {
  Ring<int> ring(7);
  std::vector<int> out{9};
  ring.push_back(1);
  ring.copy_every_padded_to(out, 3, 3);
  EXPECT_EQ(out, (std::vector<int>{1, 1, 1}));
  for (int v = 2; v <= 5; ++v) ring.push_back(v);  // 1..5: the span of 3 every 3 is 7
  ring.copy_every_padded_to(out, 3, 3);
  EXPECT_EQ(out, (std::vector<int>{1, 2, 5}));
  for (int v = 6; v <= 9; ++v) ring.push_back(v);  // 3..9, full: no padding
  ring.copy_every_padded_to(out, 3, 3);
  EXPECT_EQ(out, (std::vector<int>{3, 6, 9}));
  std::vector<int> plain;
  ring.copy_every_to(plain, 3, 3);
  EXPECT_EQ(plain, out);
}

// The spec is a deque trimmed to the capacity after every push. (Values start at 1, so a default
// 0 is told apart.)
TEST(Ring, MatchesABoundedDequeUnderRandomOperations) {
  std::mt19937 rng(7);
  Ring<int> ring(5);
  std::deque<int> reference;
  std::size_t capacity = 5;
  for (int op = 1; op <= 20000; ++op) {
    const auto kind = rng() % 20;
    if (kind == 0) {
      ring.clear();
      reference.clear();
    } else if (kind == 1) {
      capacity = 1 + rng() % 8;
      ring.set_capacity(capacity);
      while (reference.size() > capacity) reference.pop_front();
    } else if (kind == 2) {
      int& slot = ring.emplace_back();
      ASSERT_EQ(slot, 0);  // a default value, not the overwritten one
      slot = op;
      reference.push_back(op);
      if (reference.size() > capacity) reference.pop_front();
    } else {
      ring.push_back(op);
      reference.push_back(op);
      if (reference.size() > capacity) reference.pop_front();
    }
    ASSERT_EQ(ring.size(), reference.size());
    ASSERT_EQ(ring.capacity(), capacity);
    for (std::size_t i = 0; i < reference.size(); ++i) ASSERT_EQ(ring[i], reference[i]);
  }
}

}  // namespace
}  // namespace lanecast::service
