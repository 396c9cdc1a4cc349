#include "service/inference/batcher.hpp"

#include <thread>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

namespace lanecast::service {
namespace {

using std::chrono::microseconds;

WindowRequest request(std::int32_t ego, std::int64_t t) {
  WindowRequest r;
  r.ego_id = ego;
  r.source_time_ns = t;
  return r;
}

// The ego and source time of each entry of the next batch (time -1: an unregister).
using Taken = std::vector<std::pair<std::int32_t, std::int64_t>>;
Taken next_batch(Batcher& batcher) {
  std::vector<QueueEntry> batch;
  EXPECT_TRUE(batcher.pop_batch(batch));
  Taken taken;
  for (const QueueEntry& e : batch) {
    taken.emplace_back(e.request.ego_id,
                       e.kind == QueueEntry::Kind::kUnregister ? -1 : e.request.source_time_ns);
  }
  return taken;
}

TEST(Batcher, ANewerWindowSupersedesTheQueuedOneInPlace) {
  Batcher batcher(8, microseconds(0));
  EXPECT_FALSE(batcher.push(request(1, 10)));
  EXPECT_FALSE(batcher.push(request(2, 10)));
  EXPECT_TRUE(batcher.push(request(1, 20)));
  EXPECT_EQ(next_batch(batcher), (Taken{{1, 20}, {2, 10}}));  // ego 1 kept its place in line
}

// After a short pause of the input an ego's late windows arrive back to back: while the queue is
// short, a newer one queues behind its ego's waiting window instead of replacing it. Before the
// worker's first batch nothing is measured, and the backlog counts as short.
TEST(Batcher, WithAShortBacklogTheNewerWindowQueuesBehindTheWaitingOne) {
  Batcher batcher(8, microseconds(0), true, std::chrono::milliseconds(10));
  EXPECT_FALSE(batcher.push(request(1, 10)));
  EXPECT_FALSE(batcher.push(request(2, 10)));
  EXPECT_FALSE(batcher.push(request(1, 20)));
  EXPECT_EQ(next_batch(batcher), (Taken{{1, 10}, {2, 10}, {1, 20}}));
}

// The backlog is the entries queued times what an entry of the worker's recent batches took:
// here 1 ms, so with 10 entries queued a newer window supersedes at 10 ms.
TEST(Batcher, AWindowSupersedesOnceTheQueueHoldsSupersedeBacklogOfWork) {
  using std::chrono::milliseconds;
  Batcher batcher(64, microseconds(0), true, milliseconds(10));
  std::vector<QueueEntry> batch;
  for (int ego = 1; ego <= 2; ++ego) batcher.push(request(ego, 0));
  ASSERT_TRUE(batcher.pop_batch(batch));
  ASSERT_EQ(batch.size(), 2U);
  for (int ego = 1; ego <= 9; ++ego) batcher.push(request(ego, 10));
  EXPECT_EQ(batcher.backlog(), milliseconds(0));                    // nothing measured yet
  ASSERT_TRUE(batcher.pop_batch(batch, {milliseconds(2), {}, 2}));  // two entries took 2 ms
  ASSERT_EQ(batch.size(), 9U);
  for (int ego = 1; ego <= 9; ++ego) EXPECT_FALSE(batcher.push(request(ego, 30)));
  EXPECT_EQ(batcher.backlog(), milliseconds(9));
  EXPECT_FALSE(batcher.push(request(1, 40)));  // 9 queued, 9 ms: behind its waiting window
  EXPECT_TRUE(batcher.push(request(2, 40)));   // 10 queued, 10 ms: in its waiting one's place
  Taken expected{{1, 30}, {2, 40}};
  for (int ego = 3; ego <= 9; ++ego) expected.emplace_back(ego, 30);
  expected.emplace_back(1, 40);
  EXPECT_EQ(next_batch(batcher), expected);
}

// Runs `batches` batches of `entries` windows (egos 1..entries), each reported to have taken
// `wall`, `cpu` of it the worker's own; leaves `entries` windows queued.
void run_batches(Batcher& batcher, int batches, int entries, std::chrono::nanoseconds wall,
                 std::chrono::nanoseconds cpu) {
  std::vector<QueueEntry> batch;
  for (int ego = 1; ego <= entries; ++ego) batcher.push(request(ego, 0));
  ASSERT_TRUE(batcher.pop_batch(batch));
  for (int b = 0; b < batches; ++b) {
    for (int ego = 1; ego <= entries; ++ego) batcher.push(request(ego, b + 1));
    ASSERT_TRUE(batcher.pop_batch(batch, {wall, cpu, static_cast<std::size_t>(entries)}));
    ASSERT_EQ(batch.size(), static_cast<std::size_t>(entries));
  }
  for (int ego = 1; ego <= entries; ++ego) batcher.push(request(ego, batches + 1));
}

// The backlog counts the worker's CPU time per entry, scaled by its share of a CPU over its last
// ~second of work: a batch slowed by the threads it shares a CPU with (a catch-up after a pause)
// or by a preemption barely moves it. (Wall time per entry of the last ~8 batches, as before,
// would put it at 15 ms: a short backlog taken for a long one, and windows shed.)
TEST(Batcher, ABatchSlowedByOtherThreadsBarelyMovesTheBacklog) {
  using std::chrono::milliseconds;
  Batcher batcher(64, microseconds(0), true, milliseconds(100));
  run_batches(batcher, 100, 10, milliseconds(10), milliseconds(10));      // 1 ms per entry
  EXPECT_NEAR(static_cast<double>(batcher.backlog().count()), 1e7, 1e3);  // 10 ms, to rounding
  std::vector<QueueEntry> batch;
  ASSERT_TRUE(batcher.pop_batch(batch));
  for (int ego = 1; ego <= 10; ++ego) batcher.push(request(ego, 200));
  ASSERT_TRUE(batcher.pop_batch(batch, {milliseconds(50), milliseconds(10), 10}));  // 40 ms waited
  for (int ego = 1; ego <= 10; ++ego) batcher.push(request(ego, 300));
  EXPECT_GT(batcher.backlog(), milliseconds(10));
  EXPECT_LT(batcher.backlog(), milliseconds(11));
}

// A worker that gets half a CPU for long takes twice its CPU time per entry, and the backlog
// follows within about a second of its work: sustained overload on a shared CPU still sheds.
TEST(Batcher, AWorkerGivenHalfACpuForLongHasItsBacklogDoubled) {
  using std::chrono::milliseconds;
  Batcher batcher(64, microseconds(0), true, milliseconds(100));
  run_batches(batcher, 200, 10, milliseconds(10), milliseconds(10));  // a whole CPU: 10 ms
  std::vector<QueueEntry> batch;
  ASSERT_TRUE(batcher.pop_batch(batch));
  run_batches(batcher, 150, 10, milliseconds(20), milliseconds(10));  // 3 s of its work
  EXPECT_GT(batcher.backlog(), milliseconds(18));
  EXPECT_LE(batcher.backlog(), milliseconds(20));
}

// However short the backlog, at most kMaxWaitingPerEgo windows of an ego wait: a newer one then
// supersedes the newest. The count starts again after an unregister and once the ego's windows
// were taken.
TEST(Batcher, AtMostFourWindowsOfAnEgoWaitAcrossUnregistersAndTakes) {
  static_assert(Batcher::kMaxWaitingPerEgo == 4);
  Batcher batcher(64, microseconds(0), true, std::chrono::seconds(1));
  for (int t = 1; t <= 4; ++t) EXPECT_FALSE(batcher.push(request(1, t))) << t;
  EXPECT_TRUE(batcher.push(request(1, 5)));
  EXPECT_TRUE(batcher.push(request(1, 6)));
  batcher.push_unregister(1, 0);
  for (int t = 7; t <= 10; ++t) EXPECT_FALSE(batcher.push(request(1, t))) << t;
  EXPECT_TRUE(batcher.push(request(1, 11)));
  EXPECT_EQ(next_batch(batcher),
            (Taken{{1, 1}, {1, 2}, {1, 3}, {1, 6}, {1, -1}, {1, 7}, {1, 8}, {1, 9}, {1, 11}}));
  // All taken: four may wait again (a count left over from before would supersede sooner).
  for (int t = 12; t <= 15; ++t) EXPECT_FALSE(batcher.push(request(1, t))) << t;
  EXPECT_TRUE(batcher.push(request(1, 16)));
  // Taken in part: the ones still waiting count.
  Batcher small(2, microseconds(0), true, std::chrono::seconds(1));
  for (int t = 1; t <= 4; ++t) EXPECT_FALSE(small.push(request(1, t)));
  EXPECT_EQ(next_batch(small), (Taken{{1, 1}, {1, 2}}));
  EXPECT_FALSE(small.push(request(1, 5)));
  EXPECT_FALSE(small.push(request(1, 6)));
  EXPECT_TRUE(small.push(request(1, 7)));
  // Windows from before an unregister, taken, do not count against the ones after it.
  Batcher other(2, microseconds(0), true, std::chrono::seconds(1));
  EXPECT_FALSE(other.push(request(1, 1)));
  EXPECT_FALSE(other.push(request(1, 2)));
  other.push_unregister(1, 0);
  EXPECT_FALSE(other.push(request(1, 3)));
  EXPECT_EQ(next_batch(other), (Taken{{1, 1}, {1, 2}}));
  for (int t = 4; t <= 6; ++t) EXPECT_FALSE(other.push(request(1, t))) << t;  // 3..6 wait
  EXPECT_TRUE(other.push(request(1, 7)));
}

// The queue wait in /metrics runs from this stamp; a superseding window carries its own.
TEST(Batcher, StampsEachWindowWithTheTimeItJoinedTheQueue) {
  Batcher batcher(8, microseconds(0));
  const std::int64_t before = steady_now_ns();
  batcher.push(request(1, 10));
  std::this_thread::sleep_for(std::chrono::milliseconds(2));
  const std::int64_t between = steady_now_ns();
  batcher.push(request(1, 20));
  const std::int64_t after = steady_now_ns();
  std::vector<QueueEntry> batch;
  ASSERT_TRUE(batcher.pop_batch(batch));
  ASSERT_EQ(batch.size(), 1U);
  EXPECT_GE(batch[0].request.queued_ns, between);
  EXPECT_LE(batch[0].request.queued_ns, after);
  EXPECT_GT(batch[0].request.queued_ns, before);
}

TEST(Batcher, TakesAtMostMaxBatchInArrivalOrder) {
  Batcher batcher(3, microseconds(0));
  for (int ego = 1; ego <= 5; ++ego) batcher.push(request(ego, 1));
  std::vector<QueueEntry> batch;
  ASSERT_TRUE(batcher.pop_batch(batch));
  ASSERT_EQ(batch.size(), 3U);
  EXPECT_EQ(batch[2].request.ego_id, 3);
  ASSERT_TRUE(batcher.pop_batch(batch));
  ASSERT_EQ(batch.size(), 2U);
  EXPECT_EQ(batch[0].request.ego_id, 4);
  // A window pushed after its ego's was taken queues anew.
  EXPECT_FALSE(batcher.push(request(1, 2)));
  EXPECT_EQ(batcher.size(), 1U);
}

TEST(Batcher, PushAllQueuesInOrderAndSupersedesWithinAndAcrossBulks) {
  Batcher batcher(8, microseconds(0));
  EXPECT_FALSE(batcher.push(request(1, 10)));
  std::vector<WindowRequest> bulk = {request(2, 10), request(1, 20), request(3, 10),
                                     request(2, 20)};
  EXPECT_EQ(batcher.push_all(bulk), 2U);
  EXPECT_EQ(batcher.push_all({}), 0U);
  EXPECT_EQ(next_batch(batcher), (Taken{{1, 20}, {2, 20}, {3, 10}}));
}

TEST(Batcher, ABulkThatFillsABatchWakesAWaitingWorker) {
  Batcher batcher(4, std::chrono::hours(1));
  batcher.push(request(1, 1));  // the worker waits for three more, up to an hour
  std::vector<QueueEntry> batch;
  std::thread worker([&] { ASSERT_TRUE(batcher.pop_batch(batch)); });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));  // the worker is waiting
  std::vector<WindowRequest> bulk = {request(2, 1), request(3, 1), request(4, 1), request(5, 1)};
  EXPECT_EQ(batcher.push_all(bulk), 0U);  // the queue was not empty: only the full batch wakes it
  worker.join();                          // without that wake-up it would wait the hour
  ASSERT_EQ(batch.size(), 4U);
  EXPECT_EQ(batch[0].request.ego_id, 1);
  EXPECT_EQ(batcher.size(), 1U);
}

TEST(Batcher, WaitsAtMostMaxDelayForABatchToFill) {
  Batcher batcher(64, microseconds(20'000));
  batcher.push(request(1, 1));
  const auto start = std::chrono::steady_clock::now();
  std::vector<QueueEntry> batch;
  ASSERT_TRUE(batcher.pop_batch(batch));
  const auto waited = std::chrono::steady_clock::now() - start;
  EXPECT_EQ(batch.size(), 1U);
  EXPECT_GE(waited, microseconds(15'000));     // it did wait for more...
  EXPECT_LT(waited, std::chrono::seconds(5));  // ...and gave up (generous bound for a noisy VM)
}

TEST(Batcher, AFullBatchIsTakenWithoutWaiting) {
  Batcher batcher(2, std::chrono::hours(1));
  batcher.push(request(1, 1));
  batcher.push(request(2, 1));
  std::vector<QueueEntry> batch;
  ASSERT_TRUE(batcher.pop_batch(batch));
  EXPECT_EQ(batch.size(), 2U);
}

// A release covers everything queued at the time, however many batches it takes: the rest of a
// step's windows after a full batch must not wait max_delay. What comes later waits as usual.
TEST(Batcher, AReleaseLetsEveryQueuedWindowGoInAsManyBatchesAsItTakes) {
  Batcher batcher(4, std::chrono::seconds(20));
  for (int ego = 1; ego <= 10; ++ego) batcher.push(request(ego, 1));
  batcher.release();
  std::vector<QueueEntry> batch;
  const auto released = std::chrono::steady_clock::now();
  for (const std::size_t size : {4U, 4U, 2U}) {
    ASSERT_TRUE(batcher.pop_batch(batch));
    EXPECT_EQ(batch.size(), size);
  }
  // A spent release would have held the last two for the full 20 s.
  EXPECT_LT(std::chrono::steady_clock::now() - released, std::chrono::seconds(10));
  batcher.push(request(11, 2));
  std::thread stopper([&batcher] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    batcher.stop();
  });
  const auto start = std::chrono::steady_clock::now();
  ASSERT_TRUE(batcher.pop_batch(batch));
  EXPECT_GE(std::chrono::steady_clock::now() - start, std::chrono::milliseconds(40));  // waited
  EXPECT_EQ(batch.size(), 1U);
  stopper.join();
}

// lanecastd queues a drained take's windows with push_all(release): one wake-up, and they go at
// once to a worker that was waiting for its first window.
TEST(Batcher, PushAllWithReleaseWakesAWaitingWorkerForEveryWindowQueued) {
  Batcher batcher(64, std::chrono::hours(1));
  std::vector<QueueEntry> batch;
  std::thread worker([&] { ASSERT_TRUE(batcher.pop_batch(batch)); });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));  // the worker waits for a window
  std::vector<WindowRequest> bulk = {request(1, 1), request(2, 1), request(3, 1)};
  EXPECT_EQ(batcher.push_all(bulk, /*release=*/true), 0U);
  worker.join();  // without the release it would wait the hour for a fuller batch
  EXPECT_EQ(batch.size(), 3U);
  // An empty bulk with release still releases what is queued.
  batcher.push(request(4, 2));
  EXPECT_EQ(batcher.push_all({}, /*release=*/true), 0U);
  ASSERT_TRUE(batcher.pop_batch(batch));
  ASSERT_EQ(batch.size(), 1U);
  EXPECT_EQ(batch[0].request.ego_id, 4);
}

// The queue is a ring that grows: order, superseding in place and unregisters hold across its
// wrap-around and its growth.
TEST(Batcher, KeepsOrderAndSupersedesAcrossTheRingsWrapAndGrowth) {
  Batcher batcher(7, microseconds(0));
  std::vector<QueueEntry> batch;
  std::int32_t next_ego = 1;
  std::int32_t expected_ego = 1;
  for (int round = 0; round < 40; ++round) {
    // More in than out until the backlog is several times the ring's first length.
    const int in = round < 30 ? 10 : 0;
    for (int k = 0; k < in; ++k) batcher.push(request(next_ego++, round));
    // The newest ego's window superseded: in place, at the back.
    if (in > 0) {
      EXPECT_TRUE(batcher.push(request(next_ego - 1, 1000 + round)));
    }
    if (batcher.size() == 0) continue;
    ASSERT_TRUE(batcher.pop_batch(batch));
    for (const QueueEntry& e : batch) {
      ASSERT_EQ(e.request.ego_id, expected_ego);
      ++expected_ego;
    }
  }
  batcher.push_unregister(5000, 0);
  batcher.push(request(5000, 1));
  while (batcher.size() > 0) {
    ASSERT_TRUE(batcher.pop_batch(batch));
    for (const QueueEntry& e : batch) {
      if (e.kind == QueueEntry::Kind::kUnregister) {
        EXPECT_EQ(expected_ego, next_ego);
        EXPECT_EQ(e.request.ego_id, 5000);
        continue;
      }
      if (e.request.ego_id == 5000) {
        EXPECT_EQ(expected_ego, next_ego);
        continue;
      }
      ASSERT_EQ(e.request.ego_id, expected_ego);
      // The last window of every round's pushes was superseded by its 1000 + round one.
      if (e.request.source_time_ns >= 1000) {
        EXPECT_EQ((e.request.ego_id - 1) % 10, 9);
      }
      ++expected_ego;
    }
  }
  EXPECT_EQ(expected_ego, next_ego);
}

TEST(Batcher, UnregisterComesAfterTheEgosWindowAndALaterWindowQueuesBehindIt) {
  Batcher batcher(8, microseconds(0));
  batcher.push(request(1, 10));
  batcher.push_unregister(1, 0);
  EXPECT_FALSE(batcher.push(request(1, 30)));
  std::vector<QueueEntry> batch;
  ASSERT_TRUE(batcher.pop_batch(batch));
  ASSERT_EQ(batch.size(), 3U);
  EXPECT_EQ(batch[0].kind, QueueEntry::Kind::kPredict);
  EXPECT_EQ(batch[1].kind, QueueEntry::Kind::kUnregister);
  EXPECT_EQ(batch[2].request.source_time_ns, 30);
}

TEST(Batcher, StopWakesAWaitingWorkerAndDrainsWhatIsLeft) {
  Batcher batcher(8, std::chrono::hours(1));
  std::vector<QueueEntry> batch;
  bool got = true;
  std::thread worker([&] { got = batcher.pop_batch(batch); });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  batcher.stop();
  worker.join();
  EXPECT_FALSE(got);

  Batcher other(8, std::chrono::hours(1));
  other.push(request(1, 1));
  other.stop();
  ASSERT_TRUE(other.pop_batch(batch));  // no waiting after stop
  EXPECT_EQ(batch.size(), 1U);
  EXPECT_FALSE(other.pop_batch(batch));
}

}  // namespace
}  // namespace lanecast::service

namespace lanecast::service {
namespace {

TEST(Batcher, WithoutSupersedingEveryWindowQueues) {
  Batcher batcher(8, std::chrono::microseconds(0), /*supersede=*/false);
  WindowRequest a;
  a.ego_id = 1;
  WindowRequest b = a;
  EXPECT_FALSE(batcher.push(std::move(a)));
  EXPECT_FALSE(batcher.push(std::move(b)));
  EXPECT_EQ(batcher.size(), 2U);
}

}  // namespace
}  // namespace lanecast::service

namespace lanecast::service {
namespace {

WindowRequest with_scenes(std::int32_t ego, std::int64_t t, std::size_t frames) {
  WindowRequest r = request(ego, t);
  r.scenes.resize(frames);
  return r;
}

// Window buffers circulate: the next pop_batch takes back the last batch's, and a push hands one
// to the request it moved from.
TEST(Batcher, ATakenBatchsBuffersGoBackToTheProducer) {
  Batcher batcher(8, microseconds(0));
  std::vector<WindowRequest> a{with_scenes(1, 10, 3)};
  const core::Scene* buffer = a[0].scenes.data();
  batcher.push_all(a);
  EXPECT_EQ(a[0].scenes.capacity(), 0U);  // nothing to recycle yet
  std::vector<QueueEntry> batch;
  ASSERT_TRUE(batcher.pop_batch(batch));
  ASSERT_EQ(batch.size(), 1U);
  EXPECT_EQ(batch[0].request.scenes.data(), buffer);

  std::vector<WindowRequest> b{with_scenes(2, 10, 3)};
  batcher.push_all(b);
  ASSERT_TRUE(batcher.pop_batch(batch));  // recycles the first batch
  ASSERT_EQ(batch.size(), 1U);
  EXPECT_EQ(batch[0].request.ego_id, 2);
  std::vector<WindowRequest> c{with_scenes(3, 10, 3)};
  batcher.push_all(c);
  EXPECT_EQ(c[0].scenes.data(), buffer);
  EXPECT_GE(c[0].scenes.capacity(), 3U);
}

TEST(Batcher, ASupersededWindowGoesBackToTheProducer) {
  Batcher batcher(8, microseconds(0));
  std::vector<WindowRequest> first{with_scenes(1, 10, 2)};
  const core::Scene* buffer = first[0].scenes.data();
  batcher.push_all(first);
  std::vector<WindowRequest> newer{with_scenes(1, 20, 2)};
  EXPECT_EQ(batcher.push_all(newer), 1U);
  EXPECT_EQ(newer[0].source_time_ns, 10);
  EXPECT_EQ(newer[0].scenes.data(), buffer);
  std::vector<QueueEntry> batch;
  ASSERT_TRUE(batcher.pop_batch(batch));
  ASSERT_EQ(batch.size(), 1U);
  EXPECT_EQ(batch[0].request.source_time_ns, 20);
}

// After a backlog, the ring and the spare buffers shrink once a whole period has not needed them,
// and what is queued keeps its order.
TEST(Batcher, WhatABacklogLeftIsFreedAfterAPeriodThatDidNotNeedIt) {
  Batcher batcher(8, microseconds(0));
  std::vector<WindowRequest> bulk;
  for (std::int32_t ego = 1; ego <= 1000; ++ego) bulk.push_back(with_scenes(ego, 10, 2));
  batcher.push_all(bulk);
  EXPECT_EQ(batcher.ring_slots(), 1024U);
  std::vector<QueueEntry> batch;
  std::int32_t expected_ego = 1;
  while (batcher.size() > 10) {  // the ring's head now deep inside it
    ASSERT_TRUE(batcher.pop_batch(batch));
    for (const QueueEntry& e : batch) EXPECT_EQ(e.request.ego_id, expected_ego++);
  }
  EXPECT_EQ(batcher.spare_buffers(), 32U);  // four batches' worth kept
  batcher.release_idle();                   // this period had the backlog
  EXPECT_EQ(batcher.ring_slots(), 1024U);
  EXPECT_EQ(batcher.spare_buffers(), 32U);

  // A period that took 5 spares and queued 13 windows at most.
  std::vector<WindowRequest> five;
  for (std::int32_t ego = 2001; ego <= 2005; ++ego) five.push_back(request(ego, 10));
  batcher.push_all(five);
  EXPECT_EQ(batcher.spare_buffers(), 27U);
  batcher.release_idle();
  EXPECT_EQ(batcher.ring_slots(), 64U);    // at least the first length
  EXPECT_EQ(batcher.spare_buffers(), 0U);  // the 27 no push took (the 5 taken are queued)
  while (batcher.size() > 0) {
    ASSERT_TRUE(batcher.pop_batch(batch));
    for (const QueueEntry& e : batch) {
      EXPECT_EQ(e.request.ego_id, expected_ego);
      expected_ego = expected_ego == 1000 ? 2001 : expected_ego + 1;
    }
  }
  EXPECT_EQ(expected_ego, 2006);
}

}  // namespace
}  // namespace lanecast::service
