// The microscopic traffic models the simulator drives with, as plain functions:
//  - IDM+ (the Intelligent Driver Model of Treiber, Hennecke, Helbing 2000, in the variant of
//    Schakel et al. 2010) for acceleration;
//  - MOBIL (Kesting, Treiber, Helbing 2007) for lane-change decisions, European keep-right variant;
//  - the minimum-jerk lateral profile of a lane change.
#pragma once

#include <algorithm>
#include <cmath>

namespace lanecast::core {

struct IdmParams {
  double desired_speed_mps = 33.0;  // v0
  double time_headway_s = 1.2;      // T
  double min_gap_m = 2.0;           // s0
  double max_accel_mps2 = 1.4;      // a
  double comfort_decel_mps2 = 2.0;  // b
};

// Acceleration of a vehicle at `speed` behind a leader `gap_m` ahead (bumper to bumper) driving at
// `leader_speed`; with no leader, pass gap_m = +infinity. This is IDM+ (Schakel, Knoop, van Arem
// 2010): a * min(1 - (v/v0)^4, 1 - (s*/s)^2) instead of IDM's sum. Plain IDM keeps a follower whose
// leader drives near the follower's own desired speed several times s0 + vT behind it; with IDM+
// the equilibrium gap is s0 + vT, so drivers follow at their time gap as they do on real highways.
inline double idm_acceleration(const IdmParams& p, double speed, double gap_m,
                               double leader_speed) {
  const double free = 1.0 - std::pow(speed / p.desired_speed_mps, 4.0);
  if (!std::isfinite(gap_m)) return p.max_accel_mps2 * free;
  const double dv = speed - leader_speed;
  const double s_star =
      p.min_gap_m +
      std::max(0.0, speed * p.time_headway_s +
                        speed * dv / (2.0 * std::sqrt(p.max_accel_mps2 * p.comfort_decel_mps2)));
  const double s = std::max(gap_m, 0.1);
  return p.max_accel_mps2 * std::min(free, 1.0 - (s_star / s) * (s_star / s));
}

struct MobilParams {
  double politeness = 0.3;        // p
  double threshold_mps2 = 0.15;   // changing threshold
  double right_bias_mps2 = 0.25;  // European keep-right bias
  double safe_decel_mps2 = 4.0;   // b_safe: the new follower may brake at most this hard
  double no_right_overtaking_above_mps = 22.0;  // keep-right rule: no passing on the right
};

// The MOBIL incentive of a change, with the keep-right asymmetry: a change to the left must beat
// threshold + bias, a change to the right only threshold - bias.
// ego_gain = a_ego_after - a_ego_now; others_gain = (a_new_follower_after - now) +
// (a_old_follower_after - now).
inline bool mobil_wants_change(const MobilParams& p, bool to_left, double ego_gain,
                               double others_gain) {
  const double incentive = ego_gain + p.politeness * others_gain;
  return to_left ? incentive > p.threshold_mps2 + p.right_bias_mps2
                 : incentive > p.threshold_mps2 - p.right_bias_mps2;
}

// Minimum-jerk profile from 0 to 1 over tau in [0, 1], and its first two derivatives in tau.
inline double min_jerk(double tau) {
  tau = std::clamp(tau, 0.0, 1.0);
  return tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
}
inline double min_jerk_velocity(double tau) {
  if (tau <= 0.0 || tau >= 1.0) return 0.0;
  return 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau);
}
inline double min_jerk_acceleration(double tau) {
  if (tau <= 0.0 || tau >= 1.0) return 0.0;
  return 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau);
}

}  // namespace lanecast::core
