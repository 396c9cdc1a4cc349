#include "service/inference/batcher.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <utility>

namespace lanecast::service {
namespace {

// Spare buffers kept per queue: enough for the batches in flight; more would only hold memory.
constexpr std::size_t kSpareBatches = 4;
constexpr std::size_t kInitialRing = 64;
// How much a report's CPU time per entry weighs less than the next one's in the backlog estimate:
// the last ~8 count, so it follows a change of batch size or model within milliseconds.
constexpr double kCostDecay = 7.0 / 8.0;
// The worker's time over which its share of a CPU is measured: long against a preemption or a
// catch-up of the threads it shares a CPU with (tens of milliseconds), short against overload.
constexpr double kShareWindowNs = 1e9;

}  // namespace

Batcher::Batcher(std::size_t max_batch, std::chrono::microseconds max_delay, bool supersede,
                 std::chrono::microseconds supersede_backlog)
    : max_batch_(max_batch == 0 ? 1 : max_batch),
      max_delay_(max_delay),
      supersede_(supersede),
      supersede_backlog_(supersede_backlog),
      ring_(kInitialRing) {}

void Batcher::resize_ring(std::size_t slots) {
  std::vector<QueueEntry> resized(slots);
  for (std::size_t i = 0; i < size_; ++i) resized[i] = std::move(at(i));
  ring_ = std::move(resized);
  head_ = 0;
}

QueueEntry& Batcher::emplace_back() {
  if (size_ == ring_.size()) resize_ring(2 * ring_.size());  // full: twice as long
  ++size_;
  size_high_ = std::max(size_high_, size_);
  return at(size_ - 1);
}

void Batcher::pop_front() {
  head_ = (head_ + 1) & (ring_.size() - 1);
  --size_;
  ++head_seq_;
}

void Batcher::index(std::int32_t ego, std::uint64_t seq) {
  const EgoWindows windows{seq, seq, 1};
  if (spare_nodes_.empty()) {
    queued_.emplace(ego, windows);
    return;
  }
  EgoIndex::node_type node = std::move(spare_nodes_.back());
  spare_nodes_.pop_back();
  spare_nodes_low_ = std::min(spare_nodes_low_, spare_nodes_.size());
  node.key() = ego;
  node.mapped() = windows;
  queued_.insert(std::move(node));
}

void Batcher::unindex(EgoIndex::iterator it) { spare_nodes_.push_back(queued_.extract(it)); }

bool Batcher::push_locked(WindowRequest& request, std::chrono::steady_clock::time_point now) {
  const auto it = queued_.find(request.ego_id);
  const std::uint64_t seq = head_seq_ + size_;
  if (it != queued_.end()) {
    EgoWindows& windows = it->second;
    QueueEntry& newest = at(static_cast<std::size_t>(windows.newest - head_seq_));
    if (windows.waiting >= kMaxWaitingPerEgo || backlog_reached_locked()) {
      // The superseded window goes back to the producer with its buffer.
      std::swap(newest.request, request);
      return true;
    }
    windows.newest = seq;
    ++windows.waiting;
  } else if (supersede_) {
    index(request.ego_id, seq);
  }
  QueueEntry& entry = emplace_back();
  entry.kind = QueueEntry::Kind::kPredict;
  // The slot's last window was moved out by pop_batch (or it never held one): after the swap the
  // producer's request holds no buffer, and gets a spare one.
  std::swap(entry.request, request);
  entry.enqueued = now;
  if (request.scenes.capacity() == 0 && !spare_scenes_.empty()) {
    request.scenes = std::move(spare_scenes_.back());
    spare_scenes_.pop_back();
    spare_scenes_low_ = std::min(spare_scenes_low_, spare_scenes_.size());
  }
  return false;
}

bool Batcher::push(WindowRequest&& request) {
  return push_all(std::span<WindowRequest>(&request, 1)) == 1;
}

std::size_t Batcher::push_all(std::span<WindowRequest> requests, bool release) {
  if (requests.empty()) {
    if (release) this->release();
    return 0;
  }
  const auto now = std::chrono::steady_clock::now();
  const std::int64_t now_ns = steady_now_ns();
  for (WindowRequest& request : requests) request.queued_ns = now_ns;
  std::unique_lock lock(mutex_);
  // The worker waits for the first window (to start its max_delay) and for a full batch.
  const bool was_empty = size_ == 0;
  std::size_t superseded = 0;
  for (WindowRequest& request : requests) superseded += push_locked(request, now);
  const bool wake = release ? release_locked() : was_empty || size_ >= max_batch_;
  lock.unlock();
  if (wake) ready_.notify_one();
  return superseded;
}

void Batcher::push_unregister(std::int32_t ego_id, std::uint32_t segment_id) {
  std::unique_lock lock(mutex_);
  // A later window of this ego queues behind the unregister.
  if (const auto it = queued_.find(ego_id); it != queued_.end()) unindex(it);
  QueueEntry& entry = emplace_back();
  entry.kind = QueueEntry::Kind::kUnregister;
  entry.request = WindowRequest{};  // the slot's last window was moved out: no buffer is freed
  entry.request.ego_id = ego_id;
  entry.request.segment_id = segment_id;
  entry.enqueued = std::chrono::steady_clock::now();
  lock.unlock();
  ready_.notify_one();
}

double Batcher::backlog_ns_locked() const {
  if (recent_entries_ == 0.0) return 0.0;  // nothing measured yet
  const double wall_per_cpu = share_cpu_ns_ > 0.0 ? share_wall_ns_ / share_cpu_ns_ : 1.0;
  return static_cast<double>(size_) * recent_cpu_ns_ / recent_entries_ * wall_per_cpu;
}

bool Batcher::backlog_reached_locked() const {
  return supersede_backlog_.count() == 0 ||
         backlog_ns_locked() >= static_cast<double>(supersede_backlog_.count()) * 1e3;
}

bool Batcher::pop_batch(std::vector<QueueEntry>& out, WorkerCost work) {
  std::unique_lock lock(mutex_);
  if (work.entries > 0 && work.wall.count() > 0) {
    const auto wall = static_cast<double>(work.wall.count());
    // The clocks are read a moment apart, and the CPU time holds the worker's turns in this
    // function: CPU time past the wall time is not time its batches took.
    const double cpu =
        work.cpu.count() > 0 ? std::min(static_cast<double>(work.cpu.count()), wall) : wall;
    recent_cpu_ns_ = recent_cpu_ns_ * kCostDecay + cpu;
    recent_entries_ = recent_entries_ * kCostDecay + static_cast<double>(work.entries);
    const double keep = std::exp(-wall / kShareWindowNs);
    share_wall_ns_ = share_wall_ns_ * keep + wall;
    share_cpu_ns_ = share_cpu_ns_ * keep + cpu;
  }
  for (QueueEntry& done : out) {
    if (spare_scenes_.size() >= kSpareBatches * max_batch_) break;
    if (done.request.scenes.capacity() == 0) continue;
    // Kept as it is (the producer overwrites it): clearing it would only mean constructing its
    // Scenes again when it is refilled.
    spare_scenes_.push_back(std::move(done.request.scenes));
  }
  out.clear();
  ready_.wait(lock, [this] { return stopping_ || size_ > 0; });
  if (size_ == 0) return false;
  const auto released = [this] { return head_seq_ < released_until_; };
  if (!stopping_ && !released() && size_ < max_batch_) {
    const auto deadline = at(0).enqueued + max_delay_;
    ready_.wait_until(lock, deadline,
                      [&] { return stopping_ || released() || size_ >= max_batch_; });
  }
  while (size_ > 0 && out.size() < max_batch_) {
    QueueEntry& front = at(0);
    if (front.kind == QueueEntry::Kind::kPredict) {
      const auto it = queued_.find(front.request.ego_id);
      if (it != queued_.end() && head_seq_ >= it->second.first && --it->second.waiting == 0) {
        unindex(it);
      }
    }
    out.push_back(std::move(front));
    pop_front();
  }
  return true;
}

bool Batcher::release_locked() {
  const std::uint64_t until = head_seq_ + size_;
  if (size_ == 0 || released_until_ == until) return false;
  released_until_ = until;
  return true;
}

void Batcher::release() {
  std::unique_lock lock(mutex_);
  const bool wake = release_locked();
  lock.unlock();
  if (wake) ready_.notify_one();
}

void Batcher::stop() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  ready_.notify_all();
}

void Batcher::release_idle() {
  std::lock_guard lock(mutex_);
  spare_scenes_.resize(spare_scenes_.size() - std::min(spare_scenes_low_, spare_scenes_.size()));
  spare_nodes_.resize(spare_nodes_.size() - std::min(spare_nodes_low_, spare_nodes_.size()));
  spare_scenes_low_ = spare_scenes_.size();
  spare_nodes_low_ = spare_nodes_.size();
  // Twice the longest queue seen, so that a load like the last period's does not grow it again.
  const std::size_t slots = std::max(kInitialRing, std::bit_ceil(2 * size_high_));
  if (slots < ring_.size()) resize_ring(slots);
  size_high_ = size_;
}

std::size_t Batcher::ring_slots() const {
  std::lock_guard lock(mutex_);
  return ring_.size();
}

std::size_t Batcher::spare_buffers() const {
  std::lock_guard lock(mutex_);
  return spare_scenes_.size();
}

std::size_t Batcher::size() const {
  std::lock_guard lock(mutex_);
  return size_;
}

std::chrono::nanoseconds Batcher::backlog() const {
  std::lock_guard lock(mutex_);
  return std::chrono::nanoseconds(static_cast<std::int64_t>(backlog_ns_locked()));
}

}  // namespace lanecast::service
