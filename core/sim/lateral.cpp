#include "core/sim/lateral.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>

#include "core/sim/traffic_model.hpp"

namespace lanecast::core {

namespace {

// Log-normal lane-change durations (start to end of the lateral motion): highD's medians by class
// (Li, Li, Ni 2022), spreads from their p10 and p90, left changes ~0.5 s shorter than right ones
// (UMTRI IVBSS: 5.6 against 6.1 s) and shorter at higher speed (Wang, Li, Li 2014).
constexpr double kCarMedian_s = 5.1;
constexpr double kTruckMedian_s = 5.6;
constexpr double kCarLogSd = 0.15;
constexpr double kTruckLogSd = 0.16;
constexpr double kDirectionLog = 0.07;
constexpr double kSpeedLogPerMps = 0.01;  // 10% shorter per 10 m/s
constexpr double kReferenceSpeed_mps = 32.0;
constexpr double kShortest_s = 3.7;  // a peak lateral speed of at most ~2.1 m/s
constexpr double kLongest_s = 12.0;  // the published tail reaches ~12 s
// A fragmented change moves as long as a complete one of the same draw, and pauses besides.
constexpr double kFragmentedMoving = 1.0;

// The mean over the default simulation's started lane changes of the extra braking they ask of the
// target lane's follower (0 without one): 16 recordings, 8,388 lane changes started.
constexpr double kMeanRearBrake_mps2 = 0.296;

// In-lane drifts stay slower than the start of a lane change: their peak lateral speed is at most
// this (what the measurement in core/data/lateral_statistics.hpp counts as a drift).
constexpr double kDriftPeakSpeed_mps = 0.35;
// The lag of the smoothing of the lane-keeping target (a first-order filter).
constexpr double kTargetLag_s = 0.8;

}  // namespace

LaneChangeProfile LaneChangeProfile::complete(double duration_s) {
  assert(duration_s > 0.0);
  LaneChangeProfile p;
  p.kind_ = Kind::kComplete;
  p.duration_s_ = duration_s;
  p.segments_[0] = {0.0, duration_s, 0.0, 1.0};
  p.segments_used_ = 1;
  return p;
}

LaneChangeProfile LaneChangeProfile::fragmented(double moving_s, double pause_at, double pause_s) {
  assert(moving_s > 0.0 && pause_at > 0.0 && pause_at < 1.0 && pause_s >= 0.0);
  LaneChangeProfile p;
  p.kind_ = Kind::kFragmented;
  p.duration_s_ = moving_s + pause_s;
  // Each fragment's time grows with the square root of its distance: the short one is not a
  // jerk, and both keep lateral accelerations alike.
  const double first =
      moving_s * std::sqrt(pause_at) / (std::sqrt(pause_at) + std::sqrt(1.0 - pause_at));
  p.segments_[0] = {0.0, first, 0.0, pause_at};
  p.segments_[1] = {first + pause_s, moving_s - first, pause_at, 1.0};
  p.segments_used_ = 2;
  return p;
}

LaneChangeProfile LaneChangeProfile::excursion(double out_s, double hold_s, double back_s,
                                               double peak) {
  assert(out_s > 0.0 && hold_s >= 0.0 && back_s > 0.0);
  LaneChangeProfile p;
  p.kind_ = Kind::kAborted;
  p.duration_s_ = out_s + hold_s + back_s;
  p.segments_[0] = {0.0, out_s, 0.0, peak};
  p.segments_[1] = {out_s + hold_s, back_s, peak, 0.0};
  p.segments_used_ = 2;
  return p;
}

Lateral LaneChangeProfile::at(double t_s) const {
  // Before a segment starts, the position is its start; after it ends, its end.
  Lateral out{segments_[0].from, 0.0, 0.0};
  for (int i = 0; i < segments_used_; ++i) {
    const Segment& s = segments_[static_cast<std::size_t>(i)];
    if (t_s < s.start_s) break;
    const double width = s.to - s.from;
    const double tau = (t_s - s.start_s) / s.duration_s;
    out.position = s.from + width * min_jerk(tau);
    out.velocity = width * min_jerk_velocity(tau) / s.duration_s;
    out.acceleration = width * min_jerk_acceleration(tau) / (s.duration_s * s.duration_s);
  }
  return out;
}

double draw_lane_change_duration_s(VehicleClass vehicle_class, bool to_left, double speed_mps,
                                   Rng& rng) {
  const bool truck = vehicle_class == VehicleClass::kTruck;
  const double log_median = std::log(truck ? kTruckMedian_s : kCarMedian_s) +
                            (to_left ? -kDirectionLog : kDirectionLog) -
                            kSpeedLogPerMps * (speed_mps - kReferenceSpeed_mps);
  const double log_sd = truck ? kTruckLogSd : kCarLogSd;
  return std::clamp(std::exp(log_median + log_sd * rng.normal()), kShortest_s, kLongest_s);
}

double abort_probability(const LaneChangeMix& mix, double rear_brake_mps2) {
  const double uncaused = mix.uncaused_abort_share;
  const double weight =
      uncaused + (1.0 - uncaused) * std::max(0.0, rear_brake_mps2) / kMeanRearBrake_mps2;
  return std::min(1.0, mix.aborted_share * weight);
}

LaneChangeProfile draw_lane_change(VehicleClass vehicle_class, bool to_left, double speed_mps,
                                   const LaneChangeMix& mix, double rear_brake_mps2, Rng& rng) {
  const double duration = draw_lane_change_duration_s(vehicle_class, to_left, speed_mps, rng);
  if (rng.uniform() < abort_probability(mix, rear_brake_mps2)) {
    // The start of a lane change (up to 30% of the way), then back: the centre stays in its
    // lane, away from the marking. Its time grows with the square root of the distance, as a
    // fragment's does.
    const double peak = rng.uniform(0.12, 0.3);
    const double out = duration * std::sqrt(peak);
    return LaneChangeProfile::excursion(out, rng.uniform(0.0, 0.6), out * rng.uniform(0.8, 1.3),
                                        peak);
  }
  if (rng.uniform() < mix.fragmented_share) {
    // Most hesitate before entering the new lane (waiting for a gap), some after it. The pause
    // stays away from the marking, so the box centre crosses it once; the hesitation makes the
    // manoeuvre longer than a complete one.
    const double pause_at = rng.uniform() < 0.7 ? rng.uniform(0.2, 0.3) : rng.uniform(0.7, 0.8);
    return LaneChangeProfile::fragmented(std::clamp(duration * kFragmentedMoving, 4.5, kLongest_s),
                                         pause_at, rng.uniform(0.5, 1.2));
  }
  return LaneChangeProfile::complete(duration);
}

WanderParams draw_wander(VehicleClass vehicle_class, Rng& rng) {
  WanderParams p;
  if (vehicle_class == VehicleClass::kTruck) {
    p.sigma_m = rng.uniform(0.12, 0.22);
    p.time_constant_s = rng.uniform(2.0, 5.0);
    p.bandwidth_rad_s = rng.uniform(0.8, 1.5);
    p.drift_interval_s = rng.uniform(120.0, 300.0);
    p.preferred_style_m = std::clamp(rng.normal(0.0, 0.05), -0.15, 0.15);
  } else {
    p.sigma_m = rng.uniform(0.3, 0.4);
    p.time_constant_s = rng.uniform(2.0, 4.0);
    p.bandwidth_rad_s = rng.uniform(0.9, 1.4);
    p.drift_interval_s = rng.uniform(90.0, 240.0);
    p.preferred_style_m = std::clamp(rng.normal(0.0, 0.06), -0.15, 0.15);
  }
  return p;
}

double preferred_offset_m(VehicleClass vehicle_class, int lane, int lanes,
                          const WanderParams& params) {
  double lane_offset = 0.0;
  if (vehicle_class == VehicleClass::kTruck) {
    lane_offset = lane == 0 ? 0.0 : 0.05;
  } else if (lane == lanes - 1) {
    lane_offset = 0.15;  // the fast lane: away from the slower traffic on the right
  } else if (lane == 0) {
    lane_offset = -0.08;
  } else {
    lane_offset = 0.03;
  }
  return lane_offset + params.preferred_style_m;
}

LaneKeeping::LaneKeeping(const WanderParams& params, double preferred_m, Rng& rng)
    : params_(params), noise_m_(params.sigma_m * rng.normal()) {
  state_.position = smoothed_target_m_ = preferred_m + noise_m_;
}

void LaneKeeping::step(double dt_s, double preferred_m, double limit_m, bool may_drift, Rng& rng) {
  // The random target: an Ornstein-Uhlenbeck process, advanced exactly.
  const double decay = std::exp(-dt_s / params_.time_constant_s);
  noise_m_ = noise_m_ * decay + params_.sigma_m * std::sqrt(1.0 - decay * decay) * rng.normal();

  if (drift_.active) {
    drift_.elapsed_s += dt_s;
    drift_.active = drift_.elapsed_s < drift_.shape.duration_s();
  } else if (may_drift && rng.uniform() < dt_s / params_.drift_interval_s) {
    // A drift towards a marking, slow enough not to look like the start of a lane change.
    const double amplitude = rng.uniform(0.2, 0.5);
    const double out = std::max(rng.uniform(2.5, 5.0), 1.875 * amplitude / kDriftPeakSpeed_mps);
    drift_.active = true;
    drift_.elapsed_s = 0.0;
    drift_.amplitude_m = rng.uniform() < 0.5 ? amplitude : -amplitude;
    drift_.shape =
        LaneChangeProfile::excursion(out, rng.uniform(0.5, 3.0), out * rng.uniform(0.8, 1.4), 1.0);
  }
  const double drift =
      drift_.active ? drift_.amplitude_m * drift_.shape.at(drift_.elapsed_s).position : 0.0;
  // The target saturates smoothly at the limit and is smoothed once more, so the driver's lateral
  // acceleration is continuous; a critically damped follower never overshoots a bounded target,
  // so the centre stays within the limit too.
  const double target = limit_m * std::tanh((preferred_m + noise_m_ + drift) / limit_m);
  smoothed_target_m_ += (target - smoothed_target_m_) * std::min(1.0, dt_s / kTargetLag_s);
  const double w = params_.bandwidth_rad_s;
  const double acceleration =
      w * w * (smoothed_target_m_ - state_.position) - 2.0 * w * state_.velocity;
  state_.velocity += acceleration * dt_s;
  state_.position += state_.velocity * dt_s;
  state_.acceleration = acceleration;
}

}  // namespace lanecast::core
