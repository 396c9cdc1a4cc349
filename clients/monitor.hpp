// The monitor: subscribes to intents (and the service's status), shows a live summary, and, given
// the recording being replayed, scores the intents against its real lane changes, per model (so a
// hot swap shows each model's figures).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "clients/live_score.hpp"
#include "core/data/recording.hpp"
#include "core/status.hpp"

namespace lanecast::clients {

struct MonitorOptions {
  int domain_id = -1;
  std::vector<std::string> partitions;
  double requested_deadline_ms = 0.0;  // > 0: the reader requests this deadline
  bool exclusive = false;              // EXCLUSIVE ownership (services run as primary/standby)
  double duration_s = 0.0;             // 0: until idle
  double idle_exit_s = 0.0;            // > 0: stop this long after the last intent (once some came)
  double wait_s = 30.0;                // for the first intent (with idle_exit_s)
  std::string log_path;                // JSON lines, one per intent
  const core::Recording* recording = nullptr;  // to score against
  LiveScoreOptions score;
  const std::atomic<bool>* stop = nullptr;
};

struct MonitorSecond {
  double t_s = 0.0;
  std::uint64_t intents = 0;
  std::size_t egos = 0;
  double p50_ms = 0.0;
  double p99_ms = 0.0;
  std::string model;
};

struct MonitorReport {
  std::uint64_t intents = 0;
  std::size_t egos = 0;
  double seconds = 0.0;  // from the first intent to the last
  double rate = 0.0;
  double p50_ms = 0.0, p99_ms = 0.0, max_ms = 0.0;    // state write -> intent receipt
  double service_p50_ms = 0.0, service_p99_ms = 0.0;  // receipt -> write inside the service
  std::uint64_t deadline_missed = 0;  // requested-deadline misses seen by this client
  std::uint64_t out_of_order = 0;
  std::vector<std::pair<std::string, std::uint64_t>> models;  // in order of first appearance
  std::map<std::string, nlohmann::json> scores;               // per model, when scoring
  nlohmann::json service_status;
  nlohmann::json to_json() const;
};

core::Result<MonitorReport> run_monitor(
    const MonitorOptions& options, const std::function<void(const MonitorSecond&)>& on_second = {},
    const std::function<void(const std::string&)>& on_event = {});

}  // namespace lanecast::clients
