// lanecastd's metrics, each declared once: X(member, name, help). From that line come the series
// on /metrics, the member that holds it, and its field in MetricValues (Service::figures()). The
// counters the session manager and the workers keep are copied from SessionCounters and
// WorkerCounters, which have a member of the same name: adding one there and a line here is all.
#pragma once

#include <array>
#include <cstdint>

#include "service/inference/worker_pool.hpp"
#include "service/ops/metrics.hpp"
#include "service/session/session_manager.hpp"

namespace lanecast::service {

// clang-format off
#define LANECAST_SESSION_COUNTERS(X) \
  X(accepted, "lanecast_samples_accepted_total", "samples that passed validation") \
  X(decimated, "lanecast_samples_decimated_total", "samples faster than the frame rate (neighbour states only)") \
  X(windows, "lanecast_windows_total", "windows built by the session manager") \
  X(window_resets, "lanecast_window_resets_total", "ego windows restarted after a gap in its samples") \
  X(histories_grown, "lanecast_histories_grown_total", "vehicle histories enlarged to hold a backlog's states") \
  X(history_overflows, "lanecast_history_overflows_total", "states still needed, dropped from a history at its bound") \
  X(steps_timed_out, "lanecast_steps_timed_out_total", "time steps closed by the alignment wait") \
  X(newcomers_missed, "lanecast_steps_without_newcomers_total", "time steps closed by the newcomer wait without the state of a vehicle that had sent one") \
  X(role_disagreements, "lanecast_role_disagreements_total", "reported neighbour ids differing from computed roles") \
  X(evicted, "lanecast_vehicles_evicted_total", "vehicles removed (silent or disposed)")

#define LANECAST_WORKER_COUNTERS(X) \
  X(superseded, "lanecast_windows_superseded_total", "windows replaced by a newer one of the same ego before inference") \
  X(recomputed_fp32, "lanecast_windows_recomputed_fp32_total", "uncertain windows the BF16 or INT8 path computed again in FP32") \
  X(unbuildable, "lanecast_windows_unbuildable_total", "windows the current model could not be given") \
  X(no_model, "lanecast_windows_without_model_total", "windows that arrived before any model was loaded") \
  X(batches, "lanecast_batches_total", "batched forwards")

#define LANECAST_SERVICE_COUNTERS(X) \
  X(received, "lanecast_samples_received_total", "VehicleState samples taken") \
  X(geometry_rejected, "lanecast_geometry_rejected_total", "RoadGeometry samples with invalid markings") \
  X(published, "lanecast_intents_published_total", "intents written") \
  X(publish_errors, "lanecast_intent_write_errors_total", "failed intent writes") \
  X(unregistered, "lanecast_intent_instances_unregistered_total", "intent instances unregistered (egos gone)") \
  X(deadline_missed, "lanecast_intent_deadline_missed_total", "offered-deadline misses of the intent writer") \
  X(incompatible_readers, "lanecast_intent_incompatible_qos_total", "intent readers refused for incompatible QoS") \
  X(model_swaps, "lanecast_model_swaps_total", "models swapped in") \
  X(model_rejects, "lanecast_model_rejects_total", "model files rejected") \
  X(keyless_readers_seen, "lanecast_keyless_intent_readers_seen_total", "readers of the intent topic without a key seen (each logged once)") \
  X(duplicate_instances_seen, "lanecast_duplicate_instances_seen_total", "services seen publishing this instance name on these partitions, not as a primary/standby pair")

#define LANECAST_GAUGES(X) \
  X(vehicles, "lanecast_active_vehicles", "vehicles held") \
  X(egos, "lanecast_active_egos", "vehicles with a full window") \
  X(queue_depth, "lanecast_queue_depth", "windows waiting for a worker") \
  X(queue_backlog, "lanecast_queue_backlog_seconds", "the longest worker queue's estimated time to serve (entries times their recent CPU time, at the worker's share of a CPU; compared with service.supersede_backlog_ms)") \
  X(pending_steps, "lanecast_pending_steps", "time steps waiting for vehicles") \
  X(readers, "lanecast_intent_readers", "matched intent readers") \
  X(keyless_readers, "lanecast_keyless_intent_readers", "readers of the intent topic whose type has no key, on these partitions now: they cannot match (intents are keyed by ego_id)") \
  X(duplicate_instances, "lanecast_duplicate_instances", "services publishing this instance name on these partitions now, not as a primary/standby pair (clients get their intents too)") \
  X(overloaded, "lanecast_overloaded", "1 when windows were shed (superseded) in the last status period") \
  X(model_loaded, "lanecast_model_loaded_timestamp_seconds", "wall clock of the current model's load")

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
#define LANECAST_VALUE_OF_COUNTER(member, name, help) std::uint64_t member = 0;
#define LANECAST_VALUE_OF_GAUGE(member, name, help) double member = 0.0;
  LANECAST_ALL_COUNTERS(LANECAST_VALUE_OF_COUNTER)
  LANECAST_GAUGES(LANECAST_VALUE_OF_GAUGE)
#undef LANECAST_VALUE_OF_COUNTER
#undef LANECAST_VALUE_OF_GAUGE
  std::uint64_t rejected[kNumRejectReasons] = {};  // by RejectReason
};

struct ServiceMetrics {
  explicit ServiceMetrics(MetricsRegistry& r);
  // The session manager's and the workers' own counts (their thread's copy).
  void copy(const SessionCounters& counters);
  void copy(const WorkerCounters& counters);
  // Resident set and heap figures, read now; a read that fails keeps the last figure.
  void update_memory();
  MetricValues values() const;

  MetricsRegistry& registry;  // first: the members below register in it
#define LANECAST_COUNTER_MEMBER(member, name, help) Counter& member = registry.counter(name, help);
#define LANECAST_GAUGE_MEMBER(member, name, help) Gauge& member = registry.gauge(name, help);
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
