#include "service/ingestion/ingestion.hpp"

#include <chrono>
#include <thread>

#include "wire/conversions.hpp"

namespace lanecast::service {

Ingestion::Ingestion(const ServiceConfig& config, IngestionReaders readers, WorkerPool& pool,
                     ServiceMetrics& metrics)
    : config_(config),
      readers_(readers),
      pool_(pool),
      metrics_(metrics),
      session_(config.session_options()),
      max_take_(static_cast<std::size_t>(config.dds.max_samples_per_take)),
      samples_(max_take_, nullptr),
      infos_(max_take_),
      reject_logs_(
          kNumRejectReasons,
          RateLimitedLog(std::chrono::nanoseconds(to_ns(config.log.reject_log_period_ms)))) {}

// Frames and stride in 24 bits each (a spec allows 1000 and 25), the padding in bit 48.
std::uint64_t Ingestion::pack_window(WindowShape w) {
  return (static_cast<std::uint64_t>(w.frames) & 0xFFFFFFU) |
         ((static_cast<std::uint64_t>(w.stride) & 0xFFFFFFU) << 24U) |
         (std::uint64_t{w.pad_history ? 1U : 0U} << 48U);
}

WindowShape Ingestion::unpack_window(std::uint64_t packed) {
  return {static_cast<int>(packed & 0xFFFFFFU), static_cast<int>((packed >> 24U) & 0xFFFFFFU),
          ((packed >> 48U) & 1U) != 0};
}

void Ingestion::run(const std::atomic<bool>& stopping, std::atomic<std::int64_t>& heartbeat_ns,
                    const std::atomic<std::uint64_t>& window) {
  session_.set_window(unpack_window(window.load()));
  const dds_duration_t period = to_ns(config_.service.housekeeping_period_ms);
  const auto coalesce =
      std::chrono::duration_cast<std::chrono::microseconds>(config_.dds.take_coalesce_us);
  std::vector<dds_attach_t> triggered(5);
  last_eviction_ns_ = last_release_ns_ = steady_now_ns();
  while (!stopping.load(std::memory_order_relaxed)) {
    const dds_return_t woke =
        dds_waitset_wait(readers_.waitset, triggered.data(), triggered.size(), period);
    if (stopping.load(std::memory_order_relaxed)) break;
    // Let the receive thread finish delivering the packet before the take (dds.take_coalesce_us).
    if (woke > 0 && coalesce.count() > 0) std::this_thread::sleep_for(coalesce);
    heartbeat_ns.store(steady_now_ns(), std::memory_order_relaxed);
    session_.set_window(unpack_window(window.load(std::memory_order_relaxed)));
    take_geometry<lanecast_RoadGeometry>(readers_.geometry);
    if (readers_.ros2_geometry != 0) {
      take_geometry<lanecast_msgs_msg_dds__RoadGeometry_>(readers_.ros2_geometry);
    }
    const bool keyed_drained = take_states();
    const bool ros2_drained = readers_.ros2_states == 0 || take_ros2_states();
    if (keyed_drained) {  // the keyed reader's instances (the ROS 2 reader has none)
      instances_.reader_drained(leaving_);
      mark_leaving();
    }
    reader_drained_ = keyed_drained && ros2_drained;  // eviction waits for both
    housekeeping(steady_now_ns());
  }
  finish();
}

template <typename Sample>
void Ingestion::take_geometry(dds_entity_t reader) {
  for (;;) {
    samples_[0] = nullptr;
    const int n = dds_take(reader, samples_.data(), infos_.data(), max_take_,
                           static_cast<uint32_t>(max_take_));
    if (n <= 0) return;
    for (std::size_t i = 0; i < static_cast<std::size_t>(n); ++i) {
      if (!infos_[i].valid_data) continue;
      const auto geometry =
          wire::mirror<lanecast_RoadGeometry>(*static_cast<const Sample*>(samples_[i]));
      core::Result<core::LaneGeometry> lanes = wire::geometry_from_wire(geometry);
      if (!lanes) {
        metrics_.geometry_rejected.add();
        log(spdlog::level::warn, "RoadGeometry of segment {} rejected: {}", geometry.segment_id,
            lanes.status().message());
        continue;
      }
      log(spdlog::level::info, "geometry of segment {}: {} + {} lanes", geometry.segment_id,
          lanes.value().lanes_per_direction(1), lanes.value().lanes_per_direction(2));
      session_.set_geometry(geometry.segment_id, std::move(lanes.value()));
    }
    dds_return_loan(reader, samples_.data(), n);
  }
}

template <typename Ingest>
bool Ingestion::take_in_batches(dds_entity_t reader, Ingest ingest_take) {
  for (int take = 0; take < kMaxTakesPerWake; ++take) {
    samples_[0] = nullptr;
    const int n = dds_take(reader, samples_.data(), infos_.data(), max_take_,
                           static_cast<uint32_t>(max_take_));
    if (n <= 0) return true;
    const std::int64_t now = steady_now_ns();
    ingest_take(n, now);
    dds_return_loan(reader, samples_.data(), n);
    const bool drained = static_cast<std::size_t>(n) < max_take_;
    session_.advance(now, [this](WindowRequest&& r) { windows_.push_back(std::move(r)); });
    submit_windows(drained);
    if (drained) return true;
  }
  return false;
}

bool Ingestion::take_states() {
  return take_in_batches(readers_.states, [this](int n, std::int64_t now) {
    instances_.begin_take(infos_[0].instance_handle, leaving_);
    mark_leaving();
    for (std::size_t i = 0; i < static_cast<std::size_t>(n); ++i) ingest(i, n, now);
  });
}

void Ingestion::ingest(std::size_t i, int n, std::int64_t now) {
  const dds_sample_info_t& info = infos_[i];
  if (!info.valid_data) {
    instances_.on_invalid(info, leaving_);
    mark_leaving();
    return;
  }
  const auto* state = static_cast<const lanecast_VehicleState*>(samples_[i]);
  ++received_;
  instances_.on_valid(info, state->vehicle_id);
  const RejectReason reason =
      session_.ingest(wire::sample_from_wire(*state, now, info.source_timestamp), now);
  const auto taken = static_cast<std::size_t>(n);
  const bool held = reason == RejectReason::kNone || session_.holds(state->vehicle_id);
  const bool more_follow = i + 1 < taken && infos_[i + 1].instance_handle == info.instance_handle;
  const bool ends_full_take = i + 1 == taken && taken == max_take_;
  instances_.after_ingest(info, state->vehicle_id, held, more_follow, ends_full_take, leaving_);
  mark_leaving();
  if (reason != RejectReason::kNone) log_reject(*state, reason);
}

bool Ingestion::take_ros2_states() {
  return take_in_batches(readers_.ros2_states, [this](int n, std::int64_t now) {
    for (std::size_t i = 0; i < static_cast<std::size_t>(n); ++i) {
      if (!infos_[i].valid_data) continue;
      const auto state = wire::mirror<lanecast_VehicleState>(
          *static_cast<const lanecast_msgs_msg_dds__VehicleState_*>(samples_[i]));
      ++received_;
      const RejectReason reason =
          session_.ingest(wire::sample_from_wire(state, now, infos_[i].source_timestamp), now);
      if (reason != RejectReason::kNone) log_reject(state, reason);
    }
  });
}

void Ingestion::log_reject(const lanecast_VehicleState& state, RejectReason reason) {
  std::uint64_t suppressed = 0;
  if (!reject_logs_[static_cast<std::size_t>(reason)].allow(std::chrono::steady_clock::now(),
                                                            suppressed)) {
    return;
  }
  log(spdlog::level::warn,
      "dropped VehicleState of vehicle {} (segment {}, source time {} ns): {}{}", state.vehicle_id,
      state.segment_id, state.source_time_ns, reject_reason_name(reason),
      suppressed > 0 ? fmt::format(" ({} more since the last line)", suppressed) : "");
}

// Hands the step's windows to the workers; their buffers come back for the next windows.
// `drained`: the input is drained for now, so no window waits for a fuller batch.
void Ingestion::submit_windows(bool drained) {
  pool_.submit_all(windows_, drained);
  for (WindowRequest& spent : windows_) session_.recycle(std::move(spent.scenes));
  windows_.clear();
}

void Ingestion::mark_leaving() {
  for (std::int32_t id : leaving_) session_.mark_leaving(id);
  leaving_.clear();
}

void Ingestion::housekeeping(std::int64_t now) {
  session_.advance(now, [this](WindowRequest&& r) { windows_.push_back(std::move(r)); });
  submit_windows(true);
  gone_.clear();
  session_.take_departed(gone_);
  for (std::int32_t id : gone_) pool_.submit_unregister(id, 0);
  pool_.release();  // the unregisters too
  if (now - last_eviction_ns_ > kEvictionPeriodNs) {
    last_eviction_ns_ = now;
    gone_.clear();
    session_.evict_silent(now, gone_, reader_drained_);
    for (std::int32_t id : gone_) pool_.submit_unregister(id, 0);
    instances_.prune(session_.num_vehicles(),
                     [this](std::int32_t id) { return session_.holds(id); });
    metrics_.egos.set(static_cast<double>(session_.num_active_egos()));
  }
  // What a backlog's peak left in the buffer pools goes back to the heap, which the status
  // thread's trim of the same period hands back to the system.
  const std::int64_t release_period_ns = to_ns(config_.service.heap_trim_period_s);
  if (release_period_ns > 0 && now - last_release_ns_ >= release_period_ns) {
    last_release_ns_ = now;
    session_.release_idle_spares();
    pool_.release_idle();
    windows_.shrink_to_fit();  // empty here
  }
  metrics_.received.set(received_);
  metrics_.copy(session_.counters());
  metrics_.vehicles.set(static_cast<double>(session_.num_vehicles()));
  metrics_.pending_steps.set(static_cast<double>(session_.num_pending_steps()));
}

// Intake has stopped: what is pending is closed, so its windows are predicted too.
void Ingestion::finish() {
  session_.flush([this](WindowRequest&& r) { windows_.push_back(std::move(r)); });
  submit_windows(true);
  gone_.clear();
  session_.take_departed(gone_);
  for (std::int32_t id : gone_) pool_.submit_unregister(id, 0);
  metrics_.windows.set(session_.counters().windows);
}

}  // namespace lanecast::service
