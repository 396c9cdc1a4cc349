// The live world: every vehicle the service hears of, per road segment, with a bounded history;
// the neighbour roles of every ego computed with core's role function on states time-aligned to
// the ego's own source time; and, per ego, the window of Scenes the model reads.
//
// Time alignment. Each accepted sample opens a "step" at its source time in its segment. A step
// closes when every live vehicle of the segment has reported at or after that time (sources that
// publish whole frames, like highD replays, close it with the frame's last sample) or when it has
// waited `alignment_wait` on the service's clock. At closing, each vehicle's state at the step
// time is its sample at exactly that time, else its latest earlier one extrapolated with constant
// acceleration if no older than `staleness`, else the vehicle is absent. Roles are computed on
// these states, so a replayed recording yields exactly the offline pipeline's windows. An ego
// whose next frame was due at a step it has no state for (lost or late) gets that extrapolated
// state as the frame of its window, without a window of its own: one lost state does not restart
// a window of many frames. (The first
// step of a segment closes only once a later sample arrives or the wait is over: before that, the
// service cannot know which vehicles the segment has.)
//
// Owned by the ingestion thread: not thread-safe. No clock inside: callers pass `now_ns`.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <unordered_map>
#include <vector>

#include "core/roles/lanes.hpp"
#include "service/session/admission.hpp"
#include "service/session/reject_reason.hpp"
#include "service/session/ring.hpp"
#include "service/session/validation.hpp"
#include "service/session/window.hpp"

namespace lanecast::service {

struct SessionOptions {
  double frame_period_s = 0.04;  // the models' frame rate (highD: 25 Hz)
  WindowShape window;            // what the served model reads (set from its spec)
  int max_window_frames = kDefaultMaxWindowFrames;  // upper bound for the window's span
  double staleness_s = 0.2;        // oldest state that may be extrapolated to a step's time
  double alignment_wait_s = 0.02;  // longest a step waits for late vehicles
  // ... and for a newcomer (one sample so far) once every other vehicle has reported: a source
  // writes a frame's states together, and a new id that sent one state and fell silent must not
  // hold every step for the whole alignment wait.
  double newcomer_wait_s = 0.002;
  double vehicle_timeout_s = 2.0;      // silence after which a vehicle is evicted
  std::size_t max_vehicles = 20000;    // over all segments; new vehicles beyond it are rejected
  double new_vehicles_per_s = 1000.0;  // the budget of new ids (AdmissionBudget); 0: none
  double new_vehicle_burst = 2000.0;
  int predict_every = 1;  // a window every k-th frame of an ego
  int shard_count = 1;    // egos are predicted only where id mod shard_count ==
  int shard_index = 0;    //   shard_index (all vehicles are still neighbours)
  ValidationLimits limits;
};

struct SessionCounters {
  std::uint64_t accepted = 0;
  std::uint64_t rejected[kNumRejectReasons] = {};
  std::uint64_t decimated = 0;      // samples faster than the frame period (history only)
  std::uint64_t window_resets = 0;  // an ego's window restarted after a gap in its samples
  // An ego frame whose state did not come in time for its step, filled in its window from its
  // previous state extrapolated (no window is made for it).
  std::uint64_t frames_bridged = 0;
  // States that came after their ego's window had moved past their time: kept as neighbour
  // states, no window made.
  std::uint64_t states_too_late = 0;
  std::uint64_t role_disagreements = 0;  // reported neighbour ids that differ from computed ones
  std::uint64_t steps_closed = 0;
  std::uint64_t steps_timed_out = 0;   // closed by alignment_wait rather than by completeness
  std::uint64_t newcomers_missed = 0;  // closed by newcomer_wait without a newcomer's state
  std::uint64_t windows = 0;           // requests emitted
  std::uint64_t evicted = 0;
  std::uint64_t histories_grown = 0;  // a vehicle's history enlarged to hold a backlog's states
  // States an open step still needed, dropped from a vehicle's history at its bound (a backlog
  // of more than kMaxHistoryLength states of one vehicle): its windows of those steps are lost.
  std::uint64_t history_overflows = 0;
};

// A hash map that once held many more entries than now gives the memory of its buckets back
// (an unordered_map keeps them until rehashed): after a flood of ids, say.
template <typename Map>
void shrink_if_sparse(Map& map) {
  if (map.bucket_count() > 64 && map.bucket_count() > 8 * map.size()) map.rehash(0);
}

class SessionManager {
 public:
  explicit SessionManager(SessionOptions options);

  // Validates and stores one sample. Returns why it was dropped, or kNone.
  RejectReason ingest(const VehicleSample& sample, std::int64_t now_ns);
  // The vehicle has left (its writer unregistered or disposed it): it is removed once every step
  // up to its last sample has closed, so its last states still count. The departed egos that
  // had a window are collected for take_departed().
  void mark_leaving(std::int32_t vehicle_id);
  // Appends the ids of departed egos that had a window, and forgets them.
  void take_departed(std::vector<std::int32_t>& out);
  // Lane markings of a segment: validation and lane offsets use them from now on.
  void set_geometry(std::uint32_t segment_id, core::LaneGeometry lanes);
  // Changes the window (a model with another spec); its span clamped to max_window_frames.
  void set_window(WindowShape window);
  // Takes back a window's scenes buffer (one the workers are done with) for a later window, so
  // windows are not allocated one by one. Keeps a bounded number.
  void recycle(std::vector<core::Scene>&& scenes);
  // Frees the recycled buffers that no window has needed since the last call: what a backlog's
  // peak left behind. Called every heap trim period, so a burst's memory goes back within two.
  void release_idle_spares();
  std::size_t num_spare_windows() const { return spare_scenes_.size(); }

  // Closes every step that is complete or has waited long enough, in time order per segment,
  // and hands each resulting window to `sink`.
  void advance(std::int64_t now_ns, const std::function<void(WindowRequest&&)>& sink);
  // Closes every pending step regardless of completeness (shutdown).
  void flush(const std::function<void(WindowRequest&&)>& sink);
  // Evicts vehicles silent for longer than vehicle_timeout, and newcomers (one state) that no
  // step can use any more (outlived); appends the ids of evicted egos that had a window (whose
  // intent instances exist) to `evicted_egos`. `input_drained`: every state received so far has
  // been ingested. In a backlog a newcomer's next states may still wait in the reader behind
  // other vehicles' (a take returns an instance's states together), while those moved the
  // segment's time on: newcomers are then left to the timeout.
  void evict_silent(std::int64_t now_ns, std::vector<std::int32_t>& evicted_egos,
                    bool input_drained = true);

  const SessionCounters& counters() const { return counters_; }
  std::size_t num_vehicles() const { return vehicle_segment_.size(); }
  bool holds(std::int32_t vehicle_id) const { return vehicle_segment_.contains(vehicle_id); }
  std::size_t num_pending_steps() const;
  // Vehicles whose window is full.
  std::size_t num_active_egos() const;
  const SessionOptions& options() const { return options_; }

 private:
  struct Timed {
    std::int64_t time_ns = 0;
    core::Kinematics kinematics;
    int lane_id = 0;
    core::NeighbourIds reported{};
    // Carried, as the lane id is, not dead-reckoned; since when the vehicle's samples have had it
    // (source time).
    core::Indicator indicator = core::Indicator::kUnknown;
    std::int64_t indicator_since_ns = 0;
    std::int64_t frame = -1;
    std::int64_t receive_ns = 0;
    std::int64_t written_ns = 0;
  };
  struct Vehicle {
    int driving_direction = 2;
    double length_m = 0.0;
    Ring<Timed> history;  // newest last
    std::int64_t last_receive_ns = 0;
    std::int64_t last_step_ns = -1;  // source time of its last step (decimation)
    Ring<core::Scene> scenes;        // the window's history, newest last (capacity its span)
    std::int64_t last_scene_ns = -1;
    std::int64_t frames_seen = 0;
    bool had_window = false;
    bool leaving = false;
    std::ptrdiff_t aligned_slot = -1;  // its state in close_step's aligned_ (-1: absent)
  };
  struct Step {
    std::int64_t opened_ns = 0;      // service clock when its first sample arrived
    std::int64_t rest_in_ns = -1;    // ... when only newcomers were missing (-1: not yet)
    std::vector<std::int32_t> egos;  // vehicles with a sample at exactly this time
  };
  using VehicleMap = std::unordered_map<std::int32_t, Vehicle>;
  struct Segment {
    VehicleMap vehicles;
    std::map<std::int64_t, Step> steps;  // by source time
    std::optional<core::LaneGeometry> lanes;
    std::vector<std::int32_t> leaving;
    std::int64_t latest_ns = 0;  // newest source time seen in the segment
    bool closed_any = false;     // until a step closed, the set of vehicles is not known
  };
  void remove_departed(Segment& segment);
  // Forgets the vehicle at `it` (counted as evicted) and returns the next one; its id is appended
  // to `egos` when it had a window.
  VehicleMap::iterator erase_vehicle(Segment& segment, VehicleMap::iterator it,
                                     std::vector<std::int32_t>& egos);

  // A newcomer whose one state is older, in the segment's source time, than any step can take
  // (staleness and a frame), with no open step old enough: a new id that sent one state and fell
  // silent, forgotten long before the vehicle timeout (a flood of them is not held for it).
  bool outlived(const Segment& segment, const Vehicle& vehicle) const;
  enum class StepState : std::uint8_t { kWaiting, kNewcomersMissing, kComplete };
  StepState step_state(const Segment& segment, std::int64_t time_ns) const;
  // ingest's parts, once a sample is admitted: its state kept in the vehicle's history, and the
  // vehicle's entry in the step of its time (unless decimated or in another shard).
  void record_state(Segment& segment, Vehicle& vehicle, const VehicleSample& sample,
                    std::int64_t now_ns);
  void join_step(Segment& segment, Vehicle& vehicle, const VehicleSample& sample,
                 std::int64_t now_ns);
  void close_step(std::uint32_t segment_id, Segment& segment, std::int64_t time_ns,
                  const Step& step, const std::function<void(WindowRequest&&)>& sink);
  // close_step's parts: every vehicle's state at the step's time (aligned_, role_vehicles_),
  // the roles of the step's egos (roles_), an ego's scene appended to its window (false when its
  // window is not due), and its window handed on.
  void align_vehicles(Segment& segment, std::int64_t time_ns);
  void compute_step_roles(const Segment& segment, const Step& step);
  // The egos whose frame was due at the step but whose state has not come: see close_step.
  void bridge_missed_frames(Segment& segment, std::int64_t time_ns);
  bool append_scene(const Segment& segment, Vehicle& vehicle, std::size_t slot,
                    std::int64_t time_ns);
  void emit_window(std::uint32_t segment_id, const Segment& segment, Vehicle& vehicle,
                   std::int32_t ego_id, const Timed& ego, std::int64_t time_ns,
                   const std::function<void(WindowRequest&&)>& sink);
  // The vehicle's state at `time_ns`, or nothing when it is absent then.
  std::optional<Timed> state_at(const Vehicle& vehicle, std::int64_t time_ns) const;
  bool in_shard(std::int32_t id) const;

  SessionOptions options_;
  std::int64_t staleness_ns_;
  std::int64_t alignment_wait_ns_;
  std::int64_t newcomer_wait_ns_;
  AdmissionBudget admission_;
  std::int64_t timeout_ns_;
  std::int64_t frame_period_ns_;
  std::map<std::uint32_t, Segment> segments_;
  std::unordered_map<std::int32_t, std::uint32_t> vehicle_segment_;
  SessionCounters counters_;
  std::vector<std::int32_t> departed_;
  // Scratch of close_step, kept to avoid allocation per step.
  std::vector<core::RoleVehicle> role_vehicles_;
  std::vector<core::NeighbourSlots> roles_;  // slots in role_vehicles_ and aligned_
  std::vector<std::size_t> ego_slots_;       // the step's egos' slots
  std::vector<Vehicle*> bridged_;            // bridge_missed_frames' egos, at ego_slots_
  std::vector<Timed> aligned_;
  std::vector<std::vector<core::Scene>> spare_scenes_;  // see recycle()
  std::size_t spare_low_water_ = 0;  // the fewest spares held since release_idle_spares()
};

}  // namespace lanecast::service
