// lanecastd's metrics, each declared once: X(member, name, help, status field). From that line
// come the series on /metrics, the member that holds it, its field in MetricValues
// (Service::figures()) and the ServiceStatus field it is published in (`none`: not published
// there; a field of ServiceStatus is part of the wire contract, idl/lanecast.idl). The counters the
// session manager and the workers keep are copied from SessionCounters and WorkerCounters, which
// have a member of the same name: adding one there and a line here is all.
#pragma once

#include <array>
#include <cstdint>

#include "lanecast.h"
#include "service/inference/worker_pool.hpp"
#include "service/ops/metrics.hpp"
#include "service/session/session_manager.hpp"

namespace lanecast::service {

// clang-format off
#define LANECAST_SESSION_COUNTERS(X) \
  X(accepted, "lanecast_samples_accepted_total", "samples that passed validation", samples_accepted) \
  X(decimated, "lanecast_samples_decimated_total", "samples faster than the frame rate (neighbour states only)", none) \
  X(windows, "lanecast_windows_total", "windows built by the session manager", none) \
  X(window_resets, "lanecast_window_resets_total", "ego windows restarted after a gap in its samples", none) \
  X(frames_bridged, "lanecast_frames_bridged_total", "ego frames whose state did not come, filled in its window from its previous state extrapolated", none) \
  X(states_too_late, "lanecast_states_too_late_total", "states that came after their ego's window had moved past their time (no window)", none) \
  X(histories_grown, "lanecast_histories_grown_total", "vehicle histories enlarged to hold a backlog's states", none) \
  X(history_overflows, "lanecast_history_overflows_total", "states still needed, dropped from a history at its bound", none) \
  X(steps_timed_out, "lanecast_steps_timed_out_total", "time steps closed by the alignment wait", none) \
  X(newcomers_missed, "lanecast_steps_without_newcomers_total", "time steps closed by the newcomer wait without the state of a vehicle that had sent one", none) \
  X(role_disagreements, "lanecast_role_disagreements_total", "reported neighbour ids differing from computed roles", role_disagreements) \
  X(evicted, "lanecast_vehicles_evicted_total", "vehicles removed (silent or disposed)", evicted)

#define LANECAST_WORKER_COUNTERS(X) \
  X(superseded, "lanecast_windows_superseded_total", "windows replaced by a newer one of the same ego before inference", superseded) \
  X(recomputed_fp32, "lanecast_windows_recomputed_fp32_total", "uncertain windows the BF16 or INT8 path computed again in FP32", none) \
  X(unbuildable, "lanecast_windows_unbuildable_total", "windows the current model could not be given", none) \
  X(no_model, "lanecast_windows_without_model_total", "windows that arrived before any model was loaded", none) \
  X(batches, "lanecast_batches_total", "batched forwards", none)

#define LANECAST_SERVICE_COUNTERS(X) \
  X(received, "lanecast_samples_received_total", "VehicleState samples taken", samples_received) \
  X(geometry_rejected, "lanecast_geometry_rejected_total", "RoadGeometry samples with invalid markings", none) \
  X(published, "lanecast_intents_published_total", "intents written", intents_published) \
  X(publish_errors, "lanecast_intent_write_errors_total", "failed intent writes", none) \
  X(ros2_publish_errors, "lanecast_ros2_intent_write_errors_total", "failed intent writes on the ROS 2 topic (dds.ros2_names)", none) \
  X(unregistered, "lanecast_intent_instances_unregistered_total", "intent instances unregistered (egos gone)", none) \
  X(deadline_missed, "lanecast_intent_deadline_missed_total", "offered-deadline misses of the intent writer", deadline_missed) \
  X(incompatible_readers, "lanecast_intent_incompatible_qos_total", "intent readers refused for incompatible QoS", incompatible_intent_readers) \
  X(model_swaps, "lanecast_model_swaps_total", "models swapped in", model_swaps) \
  X(model_rejects, "lanecast_model_rejects_total", "model files rejected", model_rejects) \
  X(keyless_readers_seen, "lanecast_keyless_intent_readers_seen_total", "readers of the intent topic without a key seen (each logged once)", none) \
  X(duplicate_instances_seen, "lanecast_duplicate_instances_seen_total", "services seen publishing this instance name on these partitions, not as a primary/standby pair", none)

#define LANECAST_GAUGES(X) \
  X(vehicles, "lanecast_active_vehicles", "vehicles held", active_vehicles) \
  X(egos, "lanecast_active_egos", "vehicles with a full window", active_egos) \
  X(queue_depth, "lanecast_queue_depth", "windows waiting for a worker", queue_depth) \
  X(queue_backlog, "lanecast_queue_backlog_seconds", "the longest worker queue's estimated time to serve (entries times their recent CPU time, at the worker's share of a CPU; compared with service.supersede_backlog_ms)", none) \
  X(pending_steps, "lanecast_pending_steps", "time steps waiting for vehicles", none) \
  X(readers, "lanecast_intent_readers", "matched intent readers", intent_readers) \
  X(ros2_readers, "lanecast_ros2_intent_readers", "matched readers of the ROS 2 intent topic (dds.ros2_names)", none) \
  X(keyless_readers, "lanecast_keyless_intent_readers", "readers of the intent topic whose type has no key, on these partitions now: they cannot match (intents are keyed by ego_id)", keyless_intent_readers) \
  X(duplicate_instances, "lanecast_duplicate_instances", "services publishing this instance name on these partitions now, not as a primary/standby pair (clients get their intents too)", duplicate_instances) \
  X(overloaded, "lanecast_overloaded", "1 when windows were shed (superseded) in the last status period", none) \
  X(model_loaded, "lanecast_model_loaded_timestamp_seconds", "wall clock of the current model's load", none)

#define LANECAST_HISTOGRAMS(X) \
  X(latency, "lanecast_receive_to_publish_seconds", "receipt of an ego's state to the write of its intent") \
  X(end_to_end, "lanecast_state_write_to_publish_seconds", "DDS source timestamp of the ego's state to the write of its intent (writer clock; meaningful with synchronised clocks)") \
  X(step_wait, "lanecast_step_wait_seconds", "receipt of an ego's state to its window joining a worker's queue (the wait for the segment's other vehicles, and the window's assembly)") \
  X(queue_wait, "lanecast_queue_wait_seconds", "a window's wait in its worker's queue until its batch is taken") \
  X(batch_inference, "lanecast_batch_inference_seconds", "a batch's feature encoding and forward, per batch") \
  X(batch_publish, "lanecast_batch_publish_seconds", "the end of a batch's forward to its intents written and flushed, per batch")
// clang-format on

#define LANECAST_ALL_COUNTERS(X) \
  LANECAST_SESSION_COUNTERS(X)   \
  LANECAST_WORKER_COUNTERS(X)    \
  LANECAST_SERVICE_COUNTERS(X)

// Every counter's and gauge's value at one moment.
struct MetricValues {
#define LANECAST_VALUE_OF_COUNTER(member, name, help, status) std::uint64_t member = 0;
#define LANECAST_VALUE_OF_GAUGE(member, name, help, status) double member = 0.0;
  LANECAST_ALL_COUNTERS(LANECAST_VALUE_OF_COUNTER)
  LANECAST_GAUGES(LANECAST_VALUE_OF_GAUGE)
#undef LANECAST_VALUE_OF_COUNTER
#undef LANECAST_VALUE_OF_GAUGE
  std::uint64_t rejected[kNumRejectReasons] = {};  // by RejectReason
};

// A ServiceStatus with a place (`none`) for the figures it does not carry.
struct StatusFields : lanecast_ServiceStatus {
  double none = 0.0;
};

struct ServiceMetrics {
  explicit ServiceMetrics(MetricsRegistry& r);
  // The session manager's and the workers' own counts (their thread's copy).
  void copy(const SessionCounters& counters);
  void copy(const WorkerCounters& counters);
  // Resident set and heap figures, read now; a read that fails keeps the last figure.
  void update_memory();
  MetricValues values() const;
  // Every figure the status carries, into its field.
  void copy_to(StatusFields& status) const;

  MetricsRegistry& registry;  // first: the members below register in it
#define LANECAST_COUNTER_MEMBER(member, name, help, status) \
  Counter& member = registry.counter(name, help);
#define LANECAST_GAUGE_MEMBER(member, name, help, status) \
  Gauge& member = registry.gauge(name, help);
#define LANECAST_HISTOGRAM_MEMBER(member, name, help) \
  Histogram& member = registry.histogram(name, help);
  LANECAST_ALL_COUNTERS(LANECAST_COUNTER_MEMBER)
  LANECAST_GAUGES(LANECAST_GAUGE_MEMBER)
  LANECAST_HISTOGRAMS(LANECAST_HISTOGRAM_MEMBER)
#undef LANECAST_COUNTER_MEMBER
#undef LANECAST_GAUGE_MEMBER
#undef LANECAST_HISTOGRAM_MEMBER
  std::array<Counter*, kNumRejectReasons> rejected{};  // [0] (none) unused
  // Registered only where the platform gives them, so that a missing figure never shows as 0.
  Gauge* resident = nullptr;
  Gauge* heap_in_use = nullptr;
  Gauge* heap_free = nullptr;
  Gauge* heap_mmapped = nullptr;
};

}  // namespace lanecast::service
