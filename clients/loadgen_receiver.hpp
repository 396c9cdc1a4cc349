// The load generator's receiving side: takes lanecastd's intents and ServiceStatus samples on a
// thread of its own and counts, per second of receipt, the intents that came within the deadline
// (the latency from the state's write to the intent's receipt). Every read is a snapshot taken
// under its lock.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <limits>
#include <map>
#include <mutex>
#include <thread>
#include <unordered_map>
#include <vector>

#include <nlohmann/json.hpp>

#include "clients/latency_histogram.hpp"
#include "clients/loadgen.hpp"
#include "wire/dds.hpp"

namespace lanecast::clients {

class LoadgenReceiver {
 public:
  using Clock = std::chrono::steady_clock;

  LoadgenReceiver(dds_entity_t intent_reader, dds_entity_t status_reader, dds_entity_t participant,
                  const LoadgenOptions& options);
  ~LoadgenReceiver() { stop(); }
  LoadgenReceiver(const LoadgenReceiver&) = delete;
  LoadgenReceiver& operator=(const LoadgenReceiver&) = delete;
  void stop();

  // Intents for frames first..last count; seconds are counted from `start`.
  void measure(std::int64_t first, std::int64_t last, Clock::time_point start);

  // One second of receipts (by the time they came).
  struct Second {
    std::uint64_t intents = 0;
    double p50_ms = 0.0;
    double p99_ms = 0.0;
    double transit_p99_ms = 0.0;
    double service_p99_ms = 0.0;  // the highest p99 a ServiceStatus reported
  };
  Second second(int s) const;  // as far as it has come in
  std::vector<int> seconds_received() const;

  struct Totals {
    std::uint64_t predicted = 0;  // in time
    std::uint64_t late = 0;
    std::uint64_t out_of_order = 0;
    std::uint64_t duplicates = 0;
    std::uint64_t statuses = 0;  // ServiceStatus samples taken
    std::uint64_t status_deadline_missed = 0;
    std::uint64_t status_superseded = 0;
    nlohmann::json last_status;
  };
  Totals totals() const;
  LatencyHistogram latency() const;  // of the intents in time
  // Waits until `done(totals())` holds or `timeout` passed (woken at each take); true if it holds.
  template <typename Done>
  bool wait_until(Done done, std::chrono::duration<double> timeout) const;

 private:
  void run();
  void take_intents(std::vector<void*>& samples, std::vector<dds_sample_info_t>& infos);
  void take_statuses(std::vector<void*>& samples, std::vector<dds_sample_info_t>& infos);
  void record(int second, std::int64_t latency_ns, std::int64_t transit_ns);
  void summarise_open_second(Second& r) const;
  int second_now() const;

  // By intent instance (one per ego), dropped when lanecastd unregisters it: over a long run of
  // churning ids the map holds the live egos, not every id ever seen.
  struct EgoSeen {
    std::int64_t last_frame = -1;
  };

  mutable std::mutex mutex_;
  mutable std::condition_variable taken_;
  Totals totals_;
  LatencyHistogram latency_;
  std::map<int, Second> seconds_;  // by second since the start
  // The open second's histograms, summarised into its figures when the next begins and reused:
  // an hour's run holds a few numbers a second rather than two histograms (~100 KB each).
  LatencyHistogram open_latency_;
  LatencyHistogram open_transit_;
  int open_second_ = -1;
  Clock::time_point start_ = Clock::now();
  std::unordered_map<dds_instance_handle_t, EgoSeen> egos_;  // the receiving thread's

  dds_entity_t intents_;
  dds_entity_t statuses_;
  std::int64_t deadline_ns_;
  std::chrono::microseconds coalesce_;
  wire::Entity waitset_;
  wire::Entity guard_;
  std::atomic<bool> stop_{false};
  std::atomic<std::int64_t> first_frame_{std::numeric_limits<std::int64_t>::max()};
  std::atomic<std::int64_t> last_frame_{std::numeric_limits<std::int64_t>::max()};
  std::thread thread_;
};

template <typename Done>
bool LoadgenReceiver::wait_until(Done done, std::chrono::duration<double> timeout) const {
  std::unique_lock lock(mutex_);
  return taken_.wait_for(lock, timeout, [&] { return done(totals_); });
}

}  // namespace lanecast::clients
