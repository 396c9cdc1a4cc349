// The batcher allocates nothing per window once it has seen its largest step: the queue's ring,
// its ego index and the window buffers are all reused (tests/support/counting_allocator.hpp counts
// every allocation of this thread).
#include <gtest/gtest.h>

#include "service/inference/batcher.hpp"
#include "service/inference/ego_decisions.hpp"
#include "tests/support/counting_allocator.hpp"

namespace lanecast::service {
namespace {

using lanecast::testing::allocations_of;

// One step of lanecastd's producer and a worker, on this thread: 48 egos' windows of 5 scenes,
// some superseded, one ego unregistered and back, with new ids every step.
class Step {
 public:
  explicit Step(Batcher& batcher) : batcher_(batcher), windows_(48) {}

  void run() {
    ++step_;
    for (std::size_t i = 0; i < windows_.size(); ++i) {
      WindowRequest& w = windows_[i];
      w.ego_id = static_cast<std::int32_t>(1000 * (step_ % 5) + static_cast<std::int64_t>(i) + 1);
      w.source_time_ns = step_;
      w.scenes.resize(5);  // the producer fills the buffer it was handed back
    }
    batcher_.push_all(windows_);
    for (std::size_t i = 0; i < 4; ++i) windows_[i].scenes.resize(5);
    batcher_.push_all(std::span<WindowRequest>(windows_.data(), 4), /*release=*/true);  // supersede
    batcher_.push_unregister(windows_[10].ego_id, 0);
    while (batcher_.size() > 0) (void)batcher_.pop_batch(batch_);
  }

 private:
  Batcher& batcher_;
  std::vector<WindowRequest> windows_;
  std::vector<QueueEntry> batch_;
  std::int64_t step_ = 0;
};

TEST(Allocations, TheBatcherAllocatesNothingPerWindowInSteadyState) {
  if (!lanecast::testing::kAllocationsCounted) GTEST_SKIP() << "a sanitizer owns the allocator";
  Batcher batcher(16, std::chrono::microseconds(0));
  Step step(batcher);
  for (int i = 0; i < 10; ++i) step.run();  // the ring, the index and the buffers reach their size
  EXPECT_EQ(allocations_of([&] {
              for (int i = 0; i < 50; ++i) step.run();
            }),
            0U);
}

// The decision rule per ego: once an ego's node exists, its windows allocate nothing; an ego that
// leaves hands its node to the next new one.
TEST(Allocations, TheDecisionRuleAllocatesNothingPerWindowOrForANewEgoInSteadyState) {
  if (!lanecast::testing::kAllocationsCounted) GTEST_SKIP() << "a sanitizer owns the allocator";
  EgoDecisions decisions;
  const core::DecisionRule rule{0.6, 0.3, 3, 5};
  std::int32_t next_id = 1;
  const auto cycle = [&] {
    for (std::int32_t ego = next_id; ego < next_id + 100; ++ego) {
      for (int frame = 0; frame < 5; ++frame) (void)decisions.decide(ego, rule, 0.1 * frame);
    }
    for (std::int32_t ego = next_id; ego < next_id + 100; ++ego) decisions.forget(ego);
    next_id += 100;  // new ids every time, as a fleet renews them
  };
  for (int i = 0; i < 3; ++i) cycle();
  EXPECT_EQ(allocations_of([&] {
              for (int i = 0; i < 20; ++i) cycle();
            }),
            0U);
  EXPECT_GT(allocations_of([&] { (void)EgoDecisions().decide(1, rule, 0.5); }), 0U);
}

TEST(Allocations, TheCounterSeesTheBatchersFirstAllocations) {
  if (!lanecast::testing::kAllocationsCounted) GTEST_SKIP() << "a sanitizer owns the allocator";
  // The test above would pass vacuously if nothing were counted.
  Batcher batcher(16, std::chrono::microseconds(0));
  Step step(batcher);
  EXPECT_GT(allocations_of([&] { step.run(); }), 0U);
}

}  // namespace
}  // namespace lanecast::service
