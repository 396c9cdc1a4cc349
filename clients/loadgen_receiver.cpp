#include "clients/loadgen_receiver.hpp"

#include <pthread.h>

#include <algorithm>

#include "wire/conversions.hpp"

namespace lanecast::clients {

namespace {
constexpr int kMaxTake = 512;
}  // namespace

LoadgenReceiver::LoadgenReceiver(dds_entity_t intent_reader, dds_entity_t status_reader,
                                 dds_entity_t participant, const LoadgenOptions& options)
    : intents_(intent_reader),
      statuses_(status_reader),
      deadline_ns_(static_cast<std::int64_t>(options.deadline_ms * 1e6)),
      coalesce_(options.take_coalesce_us) {
  waitset_ = wire::Entity(dds_create_waitset(participant), "create waitset");
  guard_ = wire::Entity(dds_create_guardcondition(participant), "create guard");
  wire::check(dds_waitset_attach(waitset_.get(), guard_.get(), 0), "attach guard");
  wire::check(dds_set_status_mask(intents_, DDS_DATA_AVAILABLE_STATUS), "status mask");
  wire::check(dds_waitset_attach(waitset_.get(), intents_, 1), "attach intents");
  thread_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "lg-receive");  // as top -H and perf show it
    run();
  });
}

void LoadgenReceiver::stop() {
  if (!thread_.joinable()) return;
  stop_.store(true);
  dds_set_guardcondition(guard_.get(), true);
  thread_.join();
}

void LoadgenReceiver::measure(std::int64_t first, std::int64_t last, Clock::time_point start) {
  std::lock_guard lock(mutex_);
  start_ = start;
  first_frame_.store(first);
  last_frame_.store(last);
}

LoadgenReceiver::Second LoadgenReceiver::second(int s) const {
  std::lock_guard lock(mutex_);
  const auto it = seconds_.find(s);
  Second r = it == seconds_.end() ? Second{} : it->second;
  if (s == open_second_) summarise_open_second(r);
  return r;
}

std::vector<int> LoadgenReceiver::seconds_received() const {
  std::lock_guard lock(mutex_);
  std::vector<int> out;
  for (const auto& entry : seconds_) out.push_back(entry.first);
  return out;
}

LoadgenReceiver::Totals LoadgenReceiver::totals() const {
  std::lock_guard lock(mutex_);
  return totals_;
}

LatencyHistogram LoadgenReceiver::latency() const {
  std::lock_guard lock(mutex_);
  return latency_;
}

void LoadgenReceiver::run() {
  std::vector<void*> samples(kMaxTake, nullptr);
  std::vector<dds_sample_info_t> infos(kMaxTake);
  while (!stop_.load()) {
    const dds_return_t woke = dds_waitset_wait(waitset_.get(), nullptr, 0, DDS_MSECS(100));
    if (woke > 0 && coalesce_.count() > 0) std::this_thread::sleep_for(coalesce_);
    take_intents(samples, infos);
    take_statuses(samples, infos);
    taken_.notify_all();
  }
}

int LoadgenReceiver::second_now() const {  // mutex_ held
  return static_cast<int>(std::chrono::duration<double>(Clock::now() - start_).count());
}

void LoadgenReceiver::take_intents(std::vector<void*>& samples,
                                   std::vector<dds_sample_info_t>& infos) {
  for (;;) {
    samples[0] = nullptr;
    const int n = dds_take(intents_, samples.data(), infos.data(), kMaxTake, kMaxTake);
    if (n <= 0) return;
    const std::int64_t now = dds_time();
    std::lock_guard lock(mutex_);
    const int second = second_now();
    for (std::size_t i = 0; i < static_cast<std::size_t>(n); ++i) {
      const bool gone = infos[i].instance_state != DDS_IST_ALIVE;
      if (!infos[i].valid_data) {
        if (gone) egos_.erase(infos[i].instance_handle);
        continue;
      }
      const auto* intent = static_cast<const lanecast_LaneChangeIntent*>(samples[i]);
      // Its last intent, with the unregistration folded in: checked, then forgotten.
      const auto seen = egos_.try_emplace(infos[i].instance_handle).first;
      const std::int64_t last_frame = seen->second.last_frame;
      if (gone) {
        egos_.erase(seen);
      } else {
        seen->second.last_frame = std::max(last_frame, intent->frame);
      }
      if (intent->frame == last_frame) {
        ++totals_.duplicates;
        continue;
      }
      if (intent->frame < last_frame) ++totals_.out_of_order;
      if (intent->frame < first_frame_.load() || intent->frame > last_frame_.load()) continue;
      const std::int64_t latency = now - intent->state_written_ns;
      if (latency > deadline_ns_) {
        ++totals_.late;
        continue;
      }
      ++totals_.predicted;
      latency_.record_ns(latency);
      record(second, latency, latency - intent->service_time_ns);
    }
    dds_return_loan(intents_, samples.data(), n);
  }
}

void LoadgenReceiver::take_statuses(std::vector<void*>& samples,
                                    std::vector<dds_sample_info_t>& infos) {
  samples[0] = nullptr;
  const int n = dds_take(statuses_, samples.data(), infos.data(), kMaxTake, kMaxTake);
  if (n <= 0) return;
  std::lock_guard lock(mutex_);
  const int second = second_now();
  for (std::size_t i = 0; i < static_cast<std::size_t>(n); ++i) {
    if (!infos[i].valid_data) continue;
    const auto* s = static_cast<const lanecast_ServiceStatus*>(samples[i]);
    double& p99 = seconds_[second].service_p99_ms;
    p99 = std::max(p99, s->latency_p99_ms);
    ++totals_.statuses;
    totals_.last_status = wire::status_to_json(*s);
    totals_.status_deadline_missed = s->deadline_missed;
    totals_.status_superseded = s->superseded;
  }
  dds_return_loan(statuses_, samples.data(), n);
}

// mutex_ held. Receipt seconds only move on.
void LoadgenReceiver::record(int second, std::int64_t latency_ns, std::int64_t transit_ns) {
  if (second > open_second_) {
    if (open_second_ >= 0) summarise_open_second(seconds_[open_second_]);
    open_latency_.clear();
    open_transit_.clear();
    open_second_ = second;
  }
  open_latency_.record_ns(latency_ns);
  open_transit_.record_ns(transit_ns);
  ++seconds_[open_second_].intents;
}

void LoadgenReceiver::summarise_open_second(Second& r) const {
  r.p50_ms = open_latency_.quantile_ms(0.5);
  r.p99_ms = open_latency_.quantile_ms(0.99);
  r.transit_p99_ms = open_transit_.quantile_ms(0.99);
}

}  // namespace lanecast::clients
