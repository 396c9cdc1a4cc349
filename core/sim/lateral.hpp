// How simulated drivers move across the road, calibrated to published measurements (the targets
// and their sources are in docs/simulation.md, "Lateral realism"):
//  - a lane change follows minimum-jerk segments over a log-normal duration that depends on the
//    vehicle class, the direction and the speed; about a quarter of them pause part way
//    (fragmented), and a share of those started turn back before the crossing (aborted: recorded
//    as lane keeping, since the laneId never changes);
//  - lane keeping is not a flat line: a preferred offset that depends on the lane, a slow random
//    wander (an Ornstein-Uhlenbeck target followed by a critically damped driver) and rare drifts
//    towards a marking, smooth enough that velocity and acceleration are its derivatives.
#pragma once

#include <array>
#include <cstdint>

#include "core/data/recording.hpp"
#include "core/random.hpp"

namespace lanecast::core {

// A lateral position and its first two time derivatives (units set by the user: metres, or a
// fraction of a lane-change width).
struct Lateral {
  double position = 0.0;
  double velocity = 0.0;
  double acceleration = 0.0;
};

// The lateral motion of one lane-change manoeuvre as a fraction of the distance between the old
// lane's centre and the target's: 0 at the start; a completed change ends at 1 and crosses the
// marking at 0.5; an aborted one turns back before 0.5 and ends at 0.
class LaneChangeProfile {
 public:
  enum class Kind : std::uint8_t { kComplete, kFragmented, kAborted };

  LaneChangeProfile() = default;
  static LaneChangeProfile complete(double duration_s);
  // Moves for `moving_s` in all, pausing at fraction `pause_at` (in (0, 1), away from 0.5) for
  // `pause_s`.
  static LaneChangeProfile fragmented(double moving_s, double pause_at, double pause_s);
  // Moves out to fraction `peak` over `out_s`, holds it for `hold_s`, and returns to 0 over
  // `back_s`: an aborted lane change (peak < 0.5), or an in-lane drift (in metres, peak 1).
  static LaneChangeProfile excursion(double out_s, double hold_s, double back_s, double peak);

  Kind kind() const { return kind_; }
  double duration_s() const { return duration_s_; }
  bool reaches_target() const { return kind_ != Kind::kAborted; }
  // The fraction and its derivatives (1/s, 1/s^2) at `t_s` since the start; constant outside the
  // manoeuvre.
  Lateral at(double t_s) const;

 private:
  struct Segment {
    double start_s = 0.0;
    double duration_s = 0.0;
    double from = 0.0;
    double to = 0.0;
  };
  Kind kind_ = Kind::kComplete;
  double duration_s_ = 0.0;
  std::array<Segment, 2> segments_{};
  int segments_used_ = 0;
};

// The shares of the manoeuvres a simulation draws.
struct LaneChangeMix {
  double aborted_share = 0.05;     // of started lane changes (no published rate: a parameter)
  double fragmented_share = 0.25;  // of completed ones (NGSIM: 25.4%)
  // Of aborted lane changes, the share with no cause in the traffic (no published figure: a
  // parameter). The others turn back from a target-lane gap that is closing: they are drawn in
  // proportion to how much harder the follower there would have to brake behind the ego.
  double uncaused_abort_share = 1.0;
};

// The chance that a lane change turns back when it would make the target lane's follower brake
// `rear_brake_mps2` harder than it does now (IDM; 0 without one). Its mean over the default
// simulation's lane changes is `mix.aborted_share`; at most 1.
double abort_probability(const LaneChangeMix& mix, double rear_brake_mps2);

// The total duration of a lane change, log-normal (highD: cars median 5.55 s, trucks 6.08 s),
// ~0.5 s shorter to the left than to the right, and shorter at higher speed.
double draw_lane_change_duration_s(VehicleClass vehicle_class, bool to_left, double speed_mps,
                                   Rng& rng);
// One manoeuvre: aborted at abort_probability, else its kind drawn from `mix`, its duration from
// draw_lane_change_duration_s.
LaneChangeProfile draw_lane_change(VehicleClass vehicle_class, bool to_left, double speed_mps,
                                   const LaneChangeMix& mix, double rear_brake_mps2, Rng& rng);

// A driver's in-lane wander parameters (drawn once per driver).
struct WanderParams {
  double sigma_m = 0.18;           // standard deviation of the random target offset
  double time_constant_s = 4.0;    // its correlation time
  double bandwidth_rad_s = 1.5;    // how fast the driver follows the target (critically damped)
  double drift_interval_s = 80.0;  // mean time between drifts towards a marking
  double preferred_style_m = 0.0;  // the driver's own bias, added to the lane's preferred offset
};
WanderParams draw_wander(VehicleClass vehicle_class, Rng& rng);

// The preferred offset from the lane centre, positive to the driver's left, of lane `lane` (0 =
// rightmost) of `lanes`: drivers keep left in the leftmost lane, slightly right in the rightmost.
double preferred_offset_m(VehicleClass vehicle_class, int lane, int lanes,
                          const WanderParams& params);

// The offset of a vehicle's centre from its lane's centre while it keeps its lane (positive to the
// driver's left), as a state advanced frame by frame.
class LaneKeeping {
 public:
  LaneKeeping() = default;
  // Starts at `preferred_m` plus a stationary draw of the random part.
  LaneKeeping(const WanderParams& params, double preferred_m, Rng& rng);

  // Advances by `dt_s`. The centre never goes further than `limit_m` from the lane centre
  // (the target saturates smoothly); drifts start only when `may_drift` (not while changing lane).
  void step(double dt_s, double preferred_m, double limit_m, bool may_drift, Rng& rng);
  const Lateral& state() const { return state_; }
  bool drifting() const { return drift_.active; }

 private:
  struct Drift {
    bool active = false;
    double elapsed_s = 0.0;
    LaneChangeProfile shape;   // out, hold and back, of peak 1
    double amplitude_m = 0.0;  // signed: positive to the left
  };
  WanderParams params_;
  double noise_m_ = 0.0;  // the Ornstein-Uhlenbeck part of the target
  double smoothed_target_m_ = 0.0;
  Drift drift_;
  Lateral state_;
};

}  // namespace lanecast::core
