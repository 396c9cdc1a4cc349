// One worker's queue, with dynamic batching (as Triton does it): a worker takes up to max_batch
// requests, waiting at most max_delay after the oldest one arrived for the batch to fill. The
// producer calls release() when it has nothing more to add for now (its input is drained): the
// worker then takes what is queued at once, so a light load is not held back by max_delay and a
// heavy one still forms large batches.
//
// A newer window of an ego supersedes its newest queued one in place while the queue holds at
// least `supersede_backlog` of work (0: always, so at most one window per ego waits; lanecastd's
// default is 100 ms). An ego keeps its place, the oldest pending window of an ego is what gets
// dropped under load, and no ego is starved. With less queued, the newer window queues behind
// it: a burst of an ego's windows after a short pause (its late frames arrive back to back) is
// then served rather than shed, and sustained overload, where the backlog stays long, sheds.
// The backlog is estimated from what the worker reports of its work: the entries queued, times
// the CPU time an entry took in its last ~8 reports (~1 ms of work each), times the wall time per
// CPU time of its last ~second of work (the share of a CPU it gets). A few batches slowed by other
// threads or preemption then barely move it, and a worker that gets only part of a CPU for long is
// estimated slower. At most kMaxWaitingPerEgo windows of an ego wait, however short the backlog, so
// the queue stays bounded by a small multiple of the number of egos. An "unregister" entry closes
// an ego's stream after its last window. Every ego maps to one worker, so intents of an ego are
// published in order.
//
// Window buffers circulate instead of being allocated per window: pop_batch() keeps the scenes
// buffers of the batch it is handed back (bounded), and each push gives one to the request it
// moved from, for the producer to fill again.
//
// In steady state nothing is allocated per window: the queue is a ring that grows to the largest
// backlog seen, and the ego index reuses its nodes.
//
// Thread-safe: the ingestion thread pushes, one worker pops.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <span>
#include <unordered_map>
#include <vector>

#include "service/session/window.hpp"

namespace lanecast::service {

// What the worker spent on its batches since it last reported: their wall time, its own CPU time
// in that (0: not measured, taken as the wall time), and the entries they held.
struct WorkerCost {
  std::chrono::nanoseconds wall{0};
  std::chrono::nanoseconds cpu{0};
  std::size_t entries = 0;
};

struct QueueEntry {
  enum class Kind : std::uint8_t { kPredict, kUnregister };
  Kind kind = Kind::kPredict;
  WindowRequest request;  // for kUnregister only ego_id and segment_id are set
  std::chrono::steady_clock::time_point enqueued;
};

class Batcher {
 public:
  static constexpr std::uint32_t kMaxWaitingPerEgo = 4;

  // supersede false: every window queues (no loss, but the queue grows without bound under
  // overload; for exact replays and tests). supersede_backlog 0: a newer window always
  // supersedes.
  Batcher(std::size_t max_batch, std::chrono::microseconds max_delay, bool supersede = true,
          std::chrono::microseconds supersede_backlog = std::chrono::microseconds(0));

  // Queues a window; returns true when it superseded a queued window of the same ego.
  bool push(WindowRequest&& request);
  // Queues several windows under one lock, waking the worker at most once (a step's windows
  // arrive together); returns how many superseded a queued window. Each of `requests` is left
  // holding a spare scenes buffer (or the superseded window's, or none) for the producer to
  // fill again; its contents are stale. With `release`, as push_all() then release(), with one
  // wake instead of two: the producer has nothing more to add for now.
  std::size_t push_all(std::span<WindowRequest> requests, bool release = false);
  // Queues the end of an ego's stream (after any window of it already queued).
  void push_unregister(std::int32_t ego_id, std::uint32_t segment_id);
  // Blocks until a batch is ready (or stop() was called and the queue is empty: returns false).
  // After stop(), returns whatever remains without waiting. What `out` held (the previous batch)
  // is recycled. `work` is what the worker did since its last report (none: nothing to report),
  // from which the queue's backlog is estimated.
  bool pop_batch(std::vector<QueueEntry>& out, WorkerCost work = {});
  // Ends the wait for a fuller batch: everything queued now is taken without delay, over as many
  // batches as it needs; what is pushed later waits for a batch as usual.
  void release();
  void stop();
  // Frees what the queue kept for a peak it no longer sees: the spare buffers and index nodes
  // that no push needed since the last call, and ring slots beyond twice the longest queue since
  // then. Called every heap trim period, so a backlog's memory goes back within two.
  void release_idle();

  std::size_t size() const;
  // The time the worker would take to serve what is queued, at the CPU time per entry of its
  // recent work and its recent share of a CPU (0 before its first report): what
  // supersede_backlog is compared with.
  std::chrono::nanoseconds backlog() const;
  // What the queue holds for reuse (release_idle() frees the idle part).
  std::size_t ring_slots() const;
  std::size_t spare_buffers() const;

 private:
  // An ego's queued windows since its last unregister (by sequence number).
  struct EgoWindows {
    std::uint64_t first = 0;   // the oldest (an earlier one belongs to before an unregister)
    std::uint64_t newest = 0;  // the one a newer window may supersede
    std::uint32_t waiting = 0;
  };
  using EgoIndex = std::unordered_map<std::int32_t, EgoWindows>;

  // Queues one window with mutex_ held; true when it superseded a queued one.
  bool push_locked(WindowRequest& request, std::chrono::steady_clock::time_point now);
  // The ring, with mutex_ held: the i-th entry from the front, and a new entry at the back.
  QueueEntry& at(std::size_t i) { return ring_[(head_ + i) & (ring_.size() - 1)]; }
  QueueEntry& emplace_back();
  // A ring `slots` long (>= size_, a power of two) with the queued entries in order from index 0.
  void resize_ring(std::size_t slots);
  void pop_front();
  // The ego index, with mutex_ held, through a pool of its nodes.
  void index(std::int32_t ego, std::uint64_t seq);  // the ego's first queued window
  void unindex(EgoIndex::iterator it);
  // Everything queued now is taken without delay, with mutex_ held; false when it was already.
  bool release_locked();
  // backlog() and whether it reaches supersede_backlog_, with mutex_ held.
  double backlog_ns_locked() const;
  bool backlog_reached_locked() const;

  std::size_t max_batch_;
  std::chrono::microseconds max_delay_;
  bool supersede_;
  std::chrono::microseconds supersede_backlog_;
  mutable std::mutex mutex_;
  std::condition_variable ready_;
  std::vector<QueueEntry> ring_;  // a power of two long; entries head_ .. head_ + size_ - 1 queued
  std::size_t head_ = 0;
  std::size_t size_ = 0;
  std::uint64_t head_seq_ = 0;  // sequence number of the front entry
  EgoIndex queued_;
  std::vector<EgoIndex::node_type> spare_nodes_;
  bool stopping_ = false;
  std::uint64_t released_until_ = 0;  // entries with a smaller seq were queued before a release()
  std::vector<std::vector<core::Scene>> spare_scenes_;  // buffers of taken batches, for reuse
  // The worker's CPU time in its recent reports and their entries, each report weighing 7/8 of
  // the one after it: their ratio is the CPU time an entry costs now.
  double recent_cpu_ns_ = 0.0;
  double recent_entries_ = 0.0;
  // Its wall and CPU time over its last ~second of work (kShareWindowNs): their ratio is how much
  // longer than its CPU time its work takes on the CPU it shares.
  double share_wall_ns_ = 0.0;
  double share_cpu_ns_ = 0.0;
  // Since the last release_idle(): the fewest spares held and the longest queue.
  std::size_t spare_scenes_low_ = 0;
  std::size_t spare_nodes_low_ = 0;
  std::size_t size_high_ = 0;
};

}  // namespace lanecast::service
