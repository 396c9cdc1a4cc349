// The load generator: drives core's traffic simulator live for a fleet of vehicles over several
// road segments, publishes their states every frame, subscribes to the intents, and measures what
// comes back: predictions, losses (an ego window with no intent within the deadline), order,
// latency from each state's write to its intent's receipt, and the service's own status.
//
// Each segment is a simulated 2 x 3-lane road of `segment_length_m`; every vehicle on it is
// published (not only a drone's window), new vehicles first in each frame, and unregistered when
// it leaves the road, so the fleet churns as real traffic does. Source times advance 40 ms per
// frame (the models' rate) while frames are published at `rate_hz` on the wall clock; segments
// publish at phases spread evenly over the frame period, as independent sources would.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "clients/id_flood.hpp"
#include "core/status.hpp"

namespace lanecast::clients {

struct LoadgenOptions {
  int vehicles = 2000;  // target fleet size (segments are added until it is reached)
  double rate_hz = 25.0;
  double duration_s = 30.0;
  double warmup_s = 3.0;                     // excluded from the figures (discovery, first windows)
  double ramp_s = 0.0;                       // segments start one after another over this time
  int partitions = 1;                        // segments spread over this many partitions
  std::string partition_prefix = "segment";  // partition names: prefix-0, prefix-1, ...; with
                                             // partitions == 1 and an empty prefix: default
  int domain_id = -1;
  int window_frames = 5;       // frames an ego needs before its first intent
  double deadline_ms = 200.0;  // an intent later than this after its state counts as lost
  double segment_length_m = 2000.0;
  double flow_veh_per_hour = 3000.0;  // per direction
  std::uint64_t seed = 1;
  double wait_for_service_s = 10.0;
  // > 0: every vehicle takes a new id every this many seconds (staggered per vehicle), as if it
  // left and another entered: the churn of distinct ids a soak test needs. 0: ids for life.
  double reidentify_s = 0.0;
  // After a wake-up for intents the receiver waits this long before taking them, so a packet's
  // intents are taken together (as lanecastd's dds.take_coalesce_us). The figures include it.
  int take_coalesce_us = 50;
  // New ids that send one state each and fall silent, into the first segment (clients/id_flood):
  // the fleet's figures then tell what such a source costs the vehicles the service knows.
  IdFloodOptions flood;
};

struct LoadgenSecond {
  double t_s = 0.0;
  double sent_per_s = 0.0;
  double intents_per_s = 0.0;
  double p50_ms = 0.0;
  double p99_ms = 0.0;
  // The p99 lanecastd reported (ServiceStatus) for receipt -> intent write over its last status
  // period, the highest of its reports received in this second; 0 when none came. A report
  // covers the period before it, so this lags p99_ms by up to a period (1 s by default). Against
  // p99_ms it tells how much of a slow second was spent inside the service.
  double service_p99_ms = 0.0;
  // The p99 of each intent's latency (p99_ms's) less the receipt-to-write time lanecastd put in
  // it: the two DDS hops (the state to lanecastd, the intent back) and the waits to take them.
  double transit_p99_ms = 0.0;
  // How far the publisher fell behind its schedule at worst in this second (0 when it was on
  // time). A slow second with a late publisher too is the machine's, not the service's: the
  // load source and the service stalled together.
  double publish_lag_ms = 0.0;
  int vehicles = 0;
};

// The implicit noexcept move reaches nlohmann::json's invariant check, which clang-tidy cannot
// prove free of exceptions; it throws nothing.
// NOLINTNEXTLINE(bugprone-exception-escape)
struct LoadgenReport {
  int segments = 0;
  double mean_vehicles = 0.0;
  std::uint64_t distinct_vehicles = 0;
  std::uint64_t sent = 0;       // states written in the measured period
  std::uint64_t expected = 0;   // ego windows that should have an intent
  std::uint64_t predicted = 0;  // intents received in time for them
  std::uint64_t late = 0;       // received after the deadline
  std::uint64_t lost = 0;       // expected - predicted
  std::uint64_t out_of_order = 0;
  std::uint64_t duplicates = 0;
  std::uint64_t flood_sent = 0;  // states of the flood's new ids
  double seconds = 0.0;
  // The wall clock (Unix seconds) at the timeline's second 0, to place events logged elsewhere
  // (a model swap, a pause) on it.
  double start_unix_s = 0.0;
  double achieved_rate = 0.0;  // intents per second
  double p50_ms = 0.0, p90_ms = 0.0, p99_ms = 0.0, p999_ms = 0.0, max_ms = 0.0;
  double publish_lag_max_ms = 0.0;            // how far the publisher fell behind its schedule
  std::uint64_t service_deadline_missed = 0;  // the service's counters, over the measured period
  std::uint64_t service_superseded = 0;
  nlohmann::json service_status;  // the last ServiceStatus seen
  std::vector<LoadgenSecond> timeline;
  nlohmann::json to_json() const;
};

core::Result<LoadgenReport> run_loadgen(
    const LoadgenOptions& options, const std::function<void(const LoadgenSecond&)>& on_second = {});

}  // namespace lanecast::clients
