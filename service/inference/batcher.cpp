#include "service/inference/batcher.hpp"

namespace lanecast::service {
namespace {

// Spare buffers kept per queue: enough for the batches in flight; more would only hold memory.
constexpr std::size_t kSpareBatches = 4;

}  // namespace

Batcher::Batcher(std::size_t max_batch, std::chrono::microseconds max_delay, bool supersede)
    : max_batch_(max_batch == 0 ? 1 : max_batch), max_delay_(max_delay), supersede_(supersede) {}

bool Batcher::push_locked(WindowRequest& request, std::chrono::steady_clock::time_point now) {
  const auto it = queued_.find(request.ego_id);
  if (it != queued_.end()) {
    // The superseded window goes back to the producer with its buffer.
    std::swap(queue_[static_cast<std::size_t>(it->second - head_seq_)].request, request);
    return true;
  }
  const std::int32_t ego = request.ego_id;
  if (supersede_) queued_.emplace(ego, head_seq_ + queue_.size());
  queue_.push_back({QueueEntry::Kind::kPredict, std::move(request), now});
  if (!spare_scenes_.empty()) {  // the moved-from request gets a spare buffer
    request.scenes = std::move(spare_scenes_.back());
    spare_scenes_.pop_back();
  }
  return false;
}

bool Batcher::push(WindowRequest&& request) {
  return push_all(std::span<WindowRequest>(&request, 1)) == 1;
}

std::size_t Batcher::push_all(std::span<WindowRequest> requests) {
  if (requests.empty()) return 0;
  const auto now = std::chrono::steady_clock::now();
  const std::int64_t now_ns = steady_now_ns();
  for (WindowRequest& request : requests) request.queued_ns = now_ns;
  std::unique_lock lock(mutex_);
  // The worker waits for the first window (to start its max_delay) and for a full batch.
  const bool was_empty = queue_.empty();
  std::size_t superseded = 0;
  for (WindowRequest& request : requests) superseded += push_locked(request, now);
  const bool wake = was_empty || queue_.size() >= max_batch_;
  lock.unlock();
  if (wake) ready_.notify_one();
  return superseded;
}

void Batcher::push_unregister(std::int32_t ego_id, std::uint32_t segment_id) {
  std::unique_lock lock(mutex_);
  queued_.erase(ego_id);  // a later window of this ego queues behind the unregister
  QueueEntry entry;
  entry.kind = QueueEntry::Kind::kUnregister;
  entry.request.ego_id = ego_id;
  entry.request.segment_id = segment_id;
  entry.enqueued = std::chrono::steady_clock::now();
  queue_.push_back(std::move(entry));
  lock.unlock();
  ready_.notify_one();
}

bool Batcher::pop_batch(std::vector<QueueEntry>& out) {
  std::unique_lock lock(mutex_);
  for (QueueEntry& done : out) {
    if (spare_scenes_.size() >= kSpareBatches * max_batch_) break;
    if (done.request.scenes.capacity() == 0) continue;
    // Kept as it is (the producer overwrites it): clearing it would only mean constructing its
    // Scenes again when it is refilled.
    spare_scenes_.push_back(std::move(done.request.scenes));
  }
  out.clear();
  ready_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
  if (queue_.empty()) return false;
  const auto released = [this] { return head_seq_ < released_until_; };
  if (!stopping_ && !released() && queue_.size() < max_batch_) {
    const auto deadline = queue_.front().enqueued + max_delay_;
    ready_.wait_until(lock, deadline,
                      [&] { return stopping_ || released() || queue_.size() >= max_batch_; });
  }
  while (!queue_.empty() && out.size() < max_batch_) {
    QueueEntry& front = queue_.front();
    if (front.kind == QueueEntry::Kind::kPredict) {
      const auto it = queued_.find(front.request.ego_id);
      if (it != queued_.end() && it->second == head_seq_) queued_.erase(it);
    }
    out.push_back(std::move(front));
    queue_.pop_front();
    ++head_seq_;
  }
  return true;
}

void Batcher::release() {
  {
    std::lock_guard lock(mutex_);
    if (queue_.empty()) return;
    released_until_ = head_seq_ + queue_.size();
  }
  ready_.notify_one();
}

void Batcher::stop() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  ready_.notify_all();
}

std::size_t Batcher::size() const {
  std::lock_guard lock(mutex_);
  return queue_.size();
}

}  // namespace lanecast::service
