#include "service/session/session_manager.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

#include "core/features/features.hpp"

namespace lanecast::service {
namespace {

constexpr std::size_t kHistoryLength = 16;      // samples per vehicle kept for alignment
constexpr std::size_t kMaxHistoryLength = 256;  // ... and at most, while a backlog is taken
constexpr std::size_t kMaxSpareWindows = 1024;  // recycled scenes buffers kept (2.5 KB each
                                                //   for 5-frame windows)

std::int64_t to_ns(double seconds) {
  return static_cast<std::int64_t>(std::llround(seconds * 1e9));
}

}  // namespace

SessionManager::SessionManager(SessionOptions options)
    : options_(std::move(options)),
      staleness_ns_(to_ns(options_.staleness_s)),
      alignment_wait_ns_(to_ns(options_.alignment_wait_s)),
      newcomer_wait_ns_(to_ns(options_.newcomer_wait_s)),
      admission_(options_.new_vehicles_per_s, options_.new_vehicle_burst),
      timeout_ns_(to_ns(options_.vehicle_timeout_s)),
      frame_period_ns_(to_ns(options_.frame_period_s)) {
  set_window(options_.window);
  options_.predict_every = std::max(options_.predict_every, 1);
  options_.shard_count = std::max(options_.shard_count, 1);
}

bool SessionManager::in_shard(std::int32_t id) const {
  return id % options_.shard_count == options_.shard_index;
}

void SessionManager::set_geometry(std::uint32_t segment_id, core::LaneGeometry lanes) {
  segments_[segment_id].lanes = std::move(lanes);
}

void SessionManager::set_window(WindowShape window) {
  window.stride = std::clamp(window.stride, 1, options_.max_window_frames);
  window.frames =
      std::clamp(window.frames, 1, (options_.max_window_frames - 1) / window.stride + 1);
  options_.window = window;
}

void SessionManager::recycle(std::vector<core::Scene>&& scenes) {
  if (scenes.capacity() == 0 || spare_scenes_.size() >= kMaxSpareWindows) return;
  spare_scenes_.push_back(std::move(scenes));
}

void SessionManager::release_idle_spares() {
  const std::size_t idle = std::min(spare_low_water_, spare_scenes_.size());
  spare_scenes_.resize(spare_scenes_.size() - idle);
  spare_low_water_ = spare_scenes_.size();
}

// (Defined inline, before ingest: each has one caller on the hot path.)
inline void SessionManager::record_state(Segment& segment, Vehicle& vehicle,
                                         const VehicleSample& sample, std::int64_t now_ns) {
  segment.latest_ns = std::max(segment.latest_ns, sample.source_time_ns);
  vehicle.driving_direction = sample.driving_direction;
  vehicle.length_m = sample.length_m;
  vehicle.last_receive_ns = now_ns;
  // A DDS take returns its samples instance by instance: after a stall, one vehicle's backlog can
  // come in before the other vehicles' states of the same times, and outrun its history while
  // the steps that need its older states wait for the others. The history then grows (bounded)
  // rather than drop a state an open step still needs: the newest one at or before the oldest
  // open step's time. close_step() shrinks it back once no other step is open. (The service's
  // reader queues at most 128 states of a vehicle, so a backlog runs no further ahead.)
  // (A full history holds at least kHistoryLength states, so history[1] exists.) At its bound
  // the oldest state goes all the same, counted.
  if (vehicle.history.full() && !segment.steps.empty() &&
      vehicle.history[1].time_ns > segment.steps.begin()->first) {
    if (vehicle.history.capacity() < kMaxHistoryLength) {
      vehicle.history.set_capacity(std::min(2 * vehicle.history.capacity(), kMaxHistoryLength));
      ++counters_.histories_grown;
    } else {
      ++counters_.history_overflows;
    }
  }
  Timed timed;
  timed.time_ns = sample.source_time_ns;
  timed.kinematics = {sample.x_m,    sample.y_m,     sample.vx_mps,
                      sample.vy_mps, sample.ax_mps2, sample.ay_mps2};
  timed.lane_id = sample.lane_id;
  timed.reported = sample.reported_neighbours;
  timed.indicator = static_cast<core::Indicator>(sample.indicator);
  const bool same_indicator =
      !vehicle.history.empty() && vehicle.history.back().indicator == timed.indicator;
  timed.indicator_since_ns =
      same_indicator ? vehicle.history.back().indicator_since_ns : sample.source_time_ns;
  timed.frame = sample.frame;
  timed.receive_ns = sample.receive_ns;
  timed.written_ns = sample.written_ns;
  vehicle.history.push_back(timed);
  ++counters_.accepted;
}

inline void SessionManager::join_step(Segment& segment, Vehicle& vehicle,
                                      const VehicleSample& sample, std::int64_t now_ns) {
  if (!in_shard(sample.vehicle_id)) return;
  if (vehicle.last_step_ns >= 0 &&
      sample.source_time_ns - vehicle.last_step_ns < frame_period_ns_ / 2) {
    ++counters_.decimated;  // faster than the models' frame rate: a neighbour state only
    return;
  }
  vehicle.last_step_ns = sample.source_time_ns;
  auto [step, inserted] = segment.steps.try_emplace(sample.source_time_ns);
  if (inserted) step->second.opened_ns = now_ns;
  step->second.egos.push_back(sample.vehicle_id);
}

RejectReason SessionManager::ingest(const VehicleSample& sample, std::int64_t now_ns) {
  const auto reject = [this](RejectReason reason) {
    ++counters_.rejected[static_cast<int>(reason)];
    return reason;
  };
  auto segment_it = segments_.find(sample.segment_id);
  const core::LaneGeometry* lanes = nullptr;
  if (segment_it != segments_.end() && segment_it->second.lanes) {
    lanes = &*segment_it->second.lanes;
  }
  if (const RejectReason reason = validate_sample(sample, options_.limits, lanes);
      reason != RejectReason::kNone) {
    return reject(reason);
  }

  auto known = vehicle_segment_.find(sample.vehicle_id);
  if (known != vehicle_segment_.end() && known->second != sample.segment_id) {
    // Moved to another segment: it starts afresh there.
    segments_[known->second].vehicles.erase(sample.vehicle_id);
    vehicle_segment_.erase(known);
    known = vehicle_segment_.end();
  }
  if (known == vehicle_segment_.end() && vehicle_segment_.size() >= options_.max_vehicles) {
    return reject(RejectReason::kCapacity);
  }
  if (known == vehicle_segment_.end() && !admission_.admit(now_ns)) {
    return reject(RejectReason::kAdmission);
  }
  if (segment_it == segments_.end()) segment_it = segments_.try_emplace(sample.segment_id).first;
  Segment& segment = segment_it->second;
  auto [vehicle_it, created] = segment.vehicles.try_emplace(sample.vehicle_id);
  Vehicle& vehicle = vehicle_it->second;
  if (created) vehicle.history = Ring<Timed>(kHistoryLength);
  if (!vehicle.history.empty()) {
    const std::int64_t last = vehicle.history.back().time_ns;
    if (sample.source_time_ns < last) return reject(RejectReason::kTimeBackwards);
    if (sample.source_time_ns == last) return reject(RejectReason::kTimeDuplicate);
  }
  if (known == vehicle_segment_.end())
    vehicle_segment_.emplace(sample.vehicle_id, sample.segment_id);

  record_state(segment, vehicle, sample, now_ns);
  join_step(segment, vehicle, sample, now_ns);
  return RejectReason::kNone;
}

SessionManager::VehicleMap::iterator SessionManager::erase_vehicle(
    Segment& segment, VehicleMap::iterator it, std::vector<std::int32_t>& egos) {
  if (it->second.had_window) egos.push_back(it->first);
  vehicle_segment_.erase(it->first);
  ++counters_.evicted;
  return segment.vehicles.erase(it);
}

void SessionManager::mark_leaving(std::int32_t vehicle_id) {
  const auto known = vehicle_segment_.find(vehicle_id);
  if (known == vehicle_segment_.end()) return;
  Segment& segment = segments_[known->second];
  const auto it = segment.vehicles.find(vehicle_id);
  if (it == segment.vehicles.end() || it->second.leaving) return;
  it->second.leaving = true;
  segment.leaving.push_back(vehicle_id);
}

void SessionManager::take_departed(std::vector<std::int32_t>& out) {
  out.insert(out.end(), departed_.begin(), departed_.end());
  departed_.clear();
}

void SessionManager::remove_departed(Segment& segment) {
  const std::int64_t first_pending = segment.steps.empty()
                                         ? std::numeric_limits<std::int64_t>::max()
                                         : segment.steps.begin()->first;
  for (std::size_t i = 0; i < segment.leaving.size();) {
    const std::int32_t id = segment.leaving[i];
    const auto it = segment.vehicles.find(id);
    const bool gone = it == segment.vehicles.end();
    if (!gone && !it->second.history.empty() &&
        it->second.history.back().time_ns >= first_pending) {
      ++i;  // a step that may use its last state is still open
      continue;
    }
    if (!gone) {
      erase_vehicle(segment, it, departed_);
    }
    segment.leaving[i] = segment.leaving.back();
    segment.leaving.pop_back();
  }
}

void SessionManager::evict_silent(std::int64_t now_ns, std::vector<std::int32_t>& evicted_egos,
                                  bool input_drained) {
  const std::uint64_t evicted_before = counters_.evicted;
  for (auto& [segment_id, segment] : segments_) {
    for (auto it = segment.vehicles.begin(); it != segment.vehicles.end();) {
      if (now_ns - it->second.last_receive_ns > timeout_ns_ ||
          (input_drained && outlived(segment, it->second))) {
        it = erase_vehicle(segment, it, evicted_egos);
      } else {
        ++it;
      }
    }
    if (counters_.evicted != evicted_before) shrink_if_sparse(segment.vehicles);
  }
  if (counters_.evicted != evicted_before) shrink_if_sparse(vehicle_segment_);
}

bool SessionManager::outlived(const Segment& segment, const Vehicle& vehicle) const {
  if (vehicle.history.size() != 1 || vehicle.had_window) return false;
  // In the segment's source time: past staleness its state counts in no later step, a frame
  // more and its next state would have come, and no open step is old enough to take it.
  const std::int64_t usable_until = vehicle.history.back().time_ns + staleness_ns_;
  const bool step_may_use = !segment.steps.empty() && segment.steps.begin()->first <= usable_until;
  return segment.latest_ns > usable_until + frame_period_ns_ && !step_may_use;
}

std::size_t SessionManager::num_pending_steps() const {
  std::size_t n = 0;
  for (const auto& [id, segment] : segments_) n += segment.steps.size();
  return n;
}

std::size_t SessionManager::num_active_egos() const {
  std::size_t n = 0;
  for (const auto& [id, segment] : segments_) {
    for (const auto& [vid, vehicle] : segment.vehicles) {
      if (static_cast<int>(vehicle.scenes.size()) >= options_.window.needed()) ++n;
    }
  }
  return n;
}

SessionManager::StepState SessionManager::step_state(const Segment& segment,
                                                     std::int64_t time_ns) const {
  bool newcomers_missing = false;
  for (const auto& [id, vehicle] : segment.vehicles) {
    if (vehicle.history.empty() || vehicle.leaving) continue;  // a leaving one reports no more
    const std::int64_t latest = vehicle.history.back().time_ns;
    // A vehicle that has not reported up to the step's time blocks it, unless its latest state
    // is too old to count at that time anyway.
    if (latest < time_ns && latest >= time_ns - staleness_ns_) {
      if (vehicle.history.size() > 1) return StepState::kWaiting;
      newcomers_missing = true;
    }
  }
  return newcomers_missing ? StepState::kNewcomersMissing : StepState::kComplete;
}

std::optional<SessionManager::Timed> SessionManager::state_at(const Vehicle& vehicle,
                                                              std::int64_t time_ns) const {
  for (std::size_t i = vehicle.history.size(); i-- > 0;) {
    const Timed& sample = vehicle.history[i];
    if (sample.time_ns > time_ns) continue;
    if (sample.time_ns == time_ns) return sample;
    if (time_ns - sample.time_ns > staleness_ns_) return std::nullopt;
    Timed t = sample;
    const double dt = static_cast<double>(time_ns - sample.time_ns) * 1e-9;
    core::Kinematics& k = t.kinematics;
    k.x_m += k.vx_mps * dt + 0.5 * k.ax_mps2 * dt * dt;
    k.y_m += k.vy_mps * dt + 0.5 * k.ay_mps2 * dt * dt;
    k.vx_mps += k.ax_mps2 * dt;
    k.vy_mps += k.ay_mps2 * dt;
    t.time_ns = time_ns;
    return t;
  }
  return std::nullopt;
}

void SessionManager::advance(std::int64_t now_ns,
                             const std::function<void(WindowRequest&&)>& sink) {
  for (auto& [segment_id, segment] : segments_) {
    while (!segment.steps.empty()) {
      const auto first = segment.steps.begin();
      Step& step = first->second;
      // Until a step has closed or a later sample came, the segment's vehicles are not known.
      const StepState state = segment.closed_any || segment.latest_ns > first->first
                                  ? step_state(segment, first->first)
                                  : StepState::kWaiting;
      bool close = state == StepState::kComplete;
      if (state == StepState::kNewcomersMissing) {
        if (step.rest_in_ns < 0) step.rest_in_ns = now_ns;
        close = now_ns - step.rest_in_ns >= newcomer_wait_ns_;
        if (close) ++counters_.newcomers_missed;
      }
      if (!close && now_ns - step.opened_ns < alignment_wait_ns_) break;
      if (!close) ++counters_.steps_timed_out;
      close_step(segment_id, segment, first->first, step, sink);
      segment.closed_any = true;
      segment.steps.erase(first);
    }
    if (!segment.leaving.empty()) remove_departed(segment);
  }
}

void SessionManager::flush(const std::function<void(WindowRequest&&)>& sink) {
  for (auto& [segment_id, segment] : segments_) {
    for (const auto& [time_ns, step] : segment.steps) {
      close_step(segment_id, segment, time_ns, step, sink);
    }
    segment.steps.clear();
    if (!segment.leaving.empty()) remove_departed(segment);
  }
}

// (The parts are defined inline: each has one caller on the hot path.)
inline void SessionManager::align_vehicles(Segment& segment, std::int64_t time_ns) {
  role_vehicles_.clear();
  aligned_.clear();
  const bool last_open_step = segment.steps.size() <= 1;
  for (auto& [id, vehicle] : segment.vehicles) {
    vehicle.aligned_slot = -1;
    // A vehicle that has left is absent after its last state (never extrapolated past it).
    std::optional<Timed> state;
    if (!vehicle.leaving || vehicle.history.back().time_ns >= time_ns) {
      state = state_at(vehicle, time_ns);
    }
    // Back to the usual length once no other step is open, after this step's state is taken
    // (the newest states are kept).
    if (last_open_step && vehicle.history.capacity() > kHistoryLength) {
      vehicle.history.set_capacity(kHistoryLength);
    }
    if (!state) continue;
    vehicle.aligned_slot = static_cast<std::ptrdiff_t>(aligned_.size());
    role_vehicles_.push_back(
        {id, state->kinematics.x_m, vehicle.length_m, state->lane_id, vehicle.driving_direction});
    aligned_.push_back(*state);
  }
}

inline void SessionManager::compute_step_roles(const Segment& segment, const Step& step) {
  roles_.resize(role_vehicles_.size());
  // A step few vehicles reported at (a new vehicle's own time) needs the roles of those few
  // only: one pass over the others per ego, rather than sorting the segment.
  ego_slots_.clear();
  for (const std::int32_t ego_id : step.egos) {
    const auto it = segment.vehicles.find(ego_id);
    if (it != segment.vehicles.end() && it->second.aligned_slot >= 0) {
      ego_slots_.push_back(static_cast<std::size_t>(it->second.aligned_slot));
    }
  }
  if (ego_slots_.size() * 8 < role_vehicles_.size()) {
    core::compute_role_slots_of(role_vehicles_, ego_slots_, roles_);
  } else {
    core::compute_role_slots(role_vehicles_, roles_);
  }
}

inline bool SessionManager::append_scene(const Segment& segment, Vehicle& vehicle, std::size_t slot,
                                         std::int64_t time_ns) {
  const Timed& ego = aligned_[slot];
  const core::NeighbourSlots& neighbours = roles_[slot];
  if (time_ns < vehicle.last_scene_ns) {
    ++counters_.states_too_late;
    return false;
  }
  // The state of a frame that was bridged, come late: it takes the bridged scene's place.
  const bool replaces = time_ns == vehicle.last_scene_ns;
  if (vehicle.last_scene_ns >= 0 && time_ns - vehicle.last_scene_ns > frame_period_ns_ * 3 / 2) {
    vehicle.scenes.clear();  // a gap: the window restarts
    ++counters_.window_resets;
  }
  vehicle.last_scene_ns = time_ns;
  const auto span = static_cast<std::size_t>(options_.window.span());
  if (vehicle.scenes.capacity() != span) vehicle.scenes.set_capacity(span);
  // Built in place.
  core::Scene& scene = replaces ? (vehicle.scenes.back() = {}) : vehicle.scenes.emplace_back();
  scene.ego = ego.kinematics;
  scene.driving_direction = vehicle.driving_direction;
  scene.indicator = ego.indicator;
  // Divided, not multiplied by 1e-9: the same double as the offline frames / frame rate.
  scene.indicator_on_s = static_cast<double>(time_ns - ego.indicator_since_ns) / 1e9;
  if (segment.lanes) {
    scene.lane_offset_m = core::lane_offset_left_m(*segment.lanes, ego.lane_id, ego.kinematics.y_m,
                                                   vehicle.driving_direction);
    std::tie(scene.lanes_left, scene.lanes_right) =
        core::lanes_beside(*segment.lanes, ego.lane_id, vehicle.driving_direction);
  }
  bool disagrees = false;
  for (std::size_t r = 0; r < neighbours.size(); ++r) {
    const std::int32_t n = neighbours[r];
    const int id = n == core::kNoSlot ? 0 : role_vehicles_[static_cast<std::size_t>(n)].id;
    if (ego.reported[r] != 0 && ego.reported[r] != id) disagrees = true;
    if (n != core::kNoSlot) scene.neighbours[r] = aligned_[static_cast<std::size_t>(n)].kinematics;
  }
  if (disagrees) ++counters_.role_disagreements;
  if (!replaces) ++vehicle.frames_seen;
  return vehicle.scenes.size() >= static_cast<std::size_t>(options_.window.needed()) &&
         vehicle.frames_seen % options_.predict_every == 0;
}

inline void SessionManager::emit_window(std::uint32_t segment_id, const Segment& segment,
                                        Vehicle& vehicle, std::int32_t ego_id, const Timed& ego,
                                        std::int64_t time_ns,
                                        const std::function<void(WindowRequest&&)>& sink) {
  WindowRequest request;
  request.ego_id = ego_id;
  request.segment_id = segment_id;
  request.source_time_ns = time_ns;
  request.frame = ego.frame;
  request.receive_ns = ego.receive_ns;
  request.written_ns = ego.written_ns;
  request.has_lane_geometry = segment.lanes.has_value();
  request.stride = options_.window.stride;
  if (!spare_scenes_.empty()) {
    request.scenes = std::move(spare_scenes_.back());
    spare_scenes_.pop_back();
    spare_low_water_ = std::min(spare_low_water_, spare_scenes_.size());
  }
  const auto frames = static_cast<std::size_t>(options_.window.frames);
  const auto stride = static_cast<std::size_t>(options_.window.stride);
  request.padded = vehicle.scenes.size() < static_cast<std::size_t>(options_.window.span());
  if (request.padded) {
    vehicle.scenes.copy_every_padded_to(request.scenes, frames, stride);
  } else {
    vehicle.scenes.copy_every_to(request.scenes, frames, stride);
  }
  vehicle.had_window = true;
  ++counters_.windows;
  sink(std::move(request));
}

void SessionManager::close_step(std::uint32_t segment_id, Segment& segment, std::int64_t time_ns,
                                const Step& step,
                                const std::function<void(WindowRequest&&)>& sink) {
  ++counters_.steps_closed;
  align_vehicles(segment, time_ns);
  compute_step_roles(segment, step);
  for (const std::int32_t ego_id : step.egos) {
    const auto it = segment.vehicles.find(ego_id);
    if (it == segment.vehicles.end() || it->second.aligned_slot < 0) continue;
    Vehicle& vehicle = it->second;
    const auto slot = static_cast<std::size_t>(vehicle.aligned_slot);
    if (append_scene(segment, vehicle, slot, time_ns)) {
      emit_window(segment_id, segment, vehicle, ego_id, aligned_[slot], time_ns, sink);
    }
  }
  bridge_missed_frames(segment, time_ns);
}

// An ego whose next frame was due at this step (a frame period after its last scene) but whose
// state has not come, lost or late, while the step's other vehicles reported: its window gets the
// scene of its state extrapolated to the step's time, as a neighbour's is. One lost state then
// does not restart a window that spans many frames (the default model's spans 41); a silence
// longer than `staleness` still does, since the vehicle is absent then. No window is made for
// the bridged frame: the ego sent no state to answer.
inline void SessionManager::bridge_missed_frames(Segment& segment, std::int64_t time_ns) {
  ego_slots_.clear();
  bridged_.clear();
  for (auto& [id, vehicle] : segment.vehicles) {
    if (vehicle.aligned_slot < 0 || vehicle.last_scene_ns < 0) continue;
    const std::int64_t off_grid = time_ns - vehicle.last_scene_ns - frame_period_ns_;
    if (off_grid < -frame_period_ns_ / 4 || off_grid > frame_period_ns_ / 4) continue;
    ego_slots_.push_back(static_cast<std::size_t>(vehicle.aligned_slot));
    bridged_.push_back(&vehicle);
  }
  if (bridged_.empty()) return;
  core::compute_role_slots_of(role_vehicles_, ego_slots_, roles_);
  for (std::size_t i = 0; i < bridged_.size(); ++i) {
    append_scene(segment, *bridged_[i], ego_slots_[i], time_ns);
    ++counters_.frames_bridged;
  }
}

}  // namespace lanecast::service
