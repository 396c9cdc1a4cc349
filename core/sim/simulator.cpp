#include "core/sim/simulator.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

namespace lanecast::core {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kMaxDecel = 8.0;  // |ax| stays within [-8, 3]
constexpr double kMaxAccel = 3.0;
constexpr double kAntiHopping_s = 4.0;     // no new lane change this soon after the last one ended
constexpr double kDecisionPeriod_s = 3.0;  // drivers look for a better lane every ~3 s
constexpr std::size_t kMaxPending = 30;
// Arrivals that follow the previous car closely: traffic comes in bunches separated by long gaps
// (highD's per-vehicle minimum time headway, median ~1.3 s, needs ~90% bunched arrivals here).
constexpr double kPlatoonShare = 0.9;

double clamp_normal(Rng& rng, double mean, double sd, double lo, double hi) {
  return std::clamp(rng.normal(mean, sd), lo, hi);
}
}  // namespace

Status SimulationConfig::validate() const {
  if (lanes_per_direction != 2 && lanes_per_direction != 3) {
    return Status::invalid_argument("lanes: expected 2 or 3 lanes per direction, got " +
                                    std::to_string(lanes_per_direction));
  }
  if (!(flow_veh_per_hour > 0.0) || flow_veh_per_hour > 8000.0) {
    return Status::invalid_argument(
        "flow: expected 0 < vehicles per hour and direction <= 8000, got " +
        std::to_string(flow_veh_per_hour));
  }
  if (!(truck_share >= 0.0 && truck_share <= 1.0)) {
    return Status::invalid_argument("truck share: expected a fraction in [0, 1], got " +
                                    std::to_string(truck_share));
  }
  if (speed_limit_mps != -1.0 && !(speed_limit_mps >= 10.0 && speed_limit_mps <= 70.0)) {
    return Status::invalid_argument("speed limit: expected 10..70 m/s or none, got " +
                                    std::to_string(speed_limit_mps));
  }
  if (!(window_length_m >= 50.0) || !(window_start_m >= 200.0) ||
      !(road_length_m >= window_start_m + window_length_m + 200.0) || road_length_m > 20000.0) {
    return Status::invalid_argument(
        "road: expected a window of >= 50 m starting >= 200 m after the entry and ending >= 200 m "
        "before the exit of a road of at most 20 km");
  }
  const LaneChangeMix& mix = lane_change_mix;
  if (!(mix.aborted_share >= 0.0 && mix.aborted_share <= 0.5) ||
      !(mix.fragmented_share >= 0.0 && mix.fragmented_share <= 1.0) ||
      !(mix.uncaused_abort_share >= 0.0 && mix.uncaused_abort_share <= 1.0)) {
    return Status::invalid_argument(
        "lane-change mix: expected an aborted share in [0, 0.5], a fragmented share in [0, 1] and "
        "an uncaused share of aborts in [0, 1]");
  }
  return Status::ok();
}

Simulator::Simulator(const SimulationConfig& config) : config_(config), rng_(config.seed) {
  assert(config.validate().is_ok());
  // Lane markings like highD's: lanes 3.75-4.1 m wide, a median of ~4.5 m.
  const int n = config.lanes_per_direction;
  double y = rng_.uniform(8.0, 9.0);
  upper_markings_.push_back(y);
  for (int k = 0; k < n; ++k) upper_markings_.push_back(y += rng_.uniform(3.75, 4.1));
  y += rng_.uniform(4.2, 4.8);
  lower_markings_.push_back(y);
  for (int k = 0; k < n; ++k) lower_markings_.push_back(y += rng_.uniform(3.75, 4.1));
  auto round2 = [](double v) { return std::round(v * 100.0) / 100.0; };
  for (double& m : upper_markings_) m = round2(m);
  for (double& m : lower_markings_) m = round2(m);
  lanes_ = LaneGeometry(upper_markings_, lower_markings_);

  // Direction 1: the upper carriageway, its right edge at the top (smallest y), moving towards -x.
  Direction& d1 = dirs_[0];
  d1.number = 1;
  d1.y_origin_m = upper_markings_.front();
  d1.y_sign = 1.0;
  for (double m : upper_markings_) d1.marking_d_m.push_back(m - d1.y_origin_m);
  for (int k = 0; k < n; ++k) d1.lane_ids.push_back(2 + k);
  // Direction 2: the lower carriageway, its right edge at the bottom, moving towards +x.
  Direction& d2 = dirs_[1];
  d2.number = 2;
  d2.y_origin_m = lower_markings_.back();
  d2.y_sign = -1.0;
  for (auto it = lower_markings_.rbegin(); it != lower_markings_.rend(); ++it) {
    d2.marking_d_m.push_back(d2.y_origin_m - *it);
  }
  const int first_lower = n + 3;
  for (int k = 0; k < n; ++k) d2.lane_ids.push_back(first_lower + (n - 1 - k));
  for (Direction& d : dirs_) {
    d.occupancy.resize(static_cast<std::size_t>(n));
    d.next_arrival_s = rng_.uniform(0.0, 2.0);
  }
}

Simulator::Driver Simulator::draw_driver(VehicleClass vehicle_class) {
  Driver d;
  d.vehicle_class = vehicle_class;
  const bool truck = vehicle_class == VehicleClass::kTruck;
  const double limit = config_.speed_limit_mps;
  if (truck) {
    d.idm.desired_speed_mps = clamp_normal(rng_, 24.5, 1.5, 20.0, 27.5);
    if (limit > 0) d.idm.desired_speed_mps = std::min(d.idm.desired_speed_mps, limit);
    d.idm.time_headway_s = rng_.uniform(1.0, 1.8);
    d.idm.max_accel_mps2 = rng_.uniform(0.4, 0.8);
    d.idm.comfort_decel_mps2 = 1.5;
    d.mobil.politeness = rng_.uniform(0.3, 0.6);
    d.mobil.threshold_mps2 = rng_.uniform(0.12, 0.3);
    d.mobil.right_bias_mps2 = rng_.uniform(0.1, 0.25);
  } else {
    d.idm.desired_speed_mps = limit > 0
                                  ? clamp_normal(rng_, limit + 2.0, 3.0, 0.8 * limit, limit + 12.0)
                                  : clamp_normal(rng_, 38.0, 5.0, 26.0, 56.0);
    // Desired time gaps: median 0.7 s, 10% below ~0.42 s (close following is common on German
    // highways).
    d.idm.time_headway_s = std::clamp(0.7 * std::exp(0.4 * rng_.normal()), 0.3, 2.0);
    d.idm.max_accel_mps2 = rng_.uniform(1.0, 1.8);
    d.idm.comfort_decel_mps2 = rng_.uniform(1.5, 2.5);
    d.mobil.politeness = rng_.uniform(0.1, 0.5);
    d.mobil.threshold_mps2 = rng_.uniform(0.5, 1.0);
    d.mobil.right_bias_mps2 = rng_.uniform(0.1, 0.2);
  }
  d.idm.min_gap_m = 2.0;
  d.wander = draw_wander(vehicle_class, rng_);
  return d;
}

double Simulator::lane_centre_d(const Direction& d, int lane) const {
  const auto k = static_cast<std::size_t>(lane);
  return (d.marking_d_m[k] + d.marking_d_m[k + 1]) / 2.0;
}

void Simulator::build_occupancy(Direction& d) {
  for (auto& lane : d.occupancy) lane.clear();
  for (std::size_t i = 0; i < d.agents.size(); ++i) {
    const Agent& a = d.agents[i];
    d.occupancy[static_cast<std::size_t>(a.lane)].push_back(i);
    if (a.target_lane != a.lane) d.occupancy[static_cast<std::size_t>(a.target_lane)].push_back(i);
  }
  for (auto& lane : d.occupancy) {
    std::sort(lane.begin(), lane.end(),
              [&](std::size_t x, std::size_t y) { return d.agents[x].v.s_m < d.agents[y].v.s_m; });
  }
}

const Simulator::Agent* Simulator::leader_in(const Direction& d, int lane, double s,
                                             std::size_t self) const {
  const auto& occ = d.occupancy[static_cast<std::size_t>(lane)];
  auto it = std::upper_bound(occ.begin(), occ.end(), s, [&](double value, std::size_t i) {
    return value < d.agents[i].v.s_m;
  });
  for (; it != occ.end(); ++it) {
    if (*it != self) return &d.agents[*it];
  }
  return nullptr;
}

const Simulator::Agent* Simulator::follower_in(const Direction& d, int lane, double s,
                                               std::size_t self) const {
  const auto& occ = d.occupancy[static_cast<std::size_t>(lane)];
  auto it = std::lower_bound(occ.begin(), occ.end(), s, [&](std::size_t i, double value) {
    return d.agents[i].v.s_m < value;
  });
  while (it != occ.begin()) {
    --it;
    if (*it != self) return &d.agents[*it];
  }
  return nullptr;
}

namespace {
double gap_between(const SimVehicle& follower, const SimVehicle& leader) {
  return (leader.s_m - leader.length_m / 2.0) - (follower.s_m + follower.length_m / 2.0);
}
}  // namespace

double Simulator::acceleration_in_lane(const Direction& d, const Agent& a, std::size_t self,
                                       int lane) const {
  const Agent* leader = leader_in(d, lane, a.v.s_m, self);
  if (leader == nullptr) return idm_acceleration(a.driver.idm, a.v.speed_mps, kInf, 0.0);
  return idm_acceleration(a.driver.idm, a.v.speed_mps, gap_between(a.v, leader->v),
                          leader->v.speed_mps);
}

double Simulator::acceleration(const Direction& d, const Agent& a, std::size_t self) const {
  double acc = acceleration_in_lane(d, a, self, a.lane);
  if (a.target_lane != a.lane) acc = std::min(acc, acceleration_in_lane(d, a, self, a.target_lane));
  // Keep-right rule: above the critical speed nobody passes a slower vehicle on its right.
  const int left = std::max(a.lane, a.target_lane) + 1;
  const auto n = static_cast<int>(d.occupancy.size());
  if (left < n && a.v.speed_mps > a.driver.mobil.no_right_overtaking_above_mps) {
    const Agent* l = leader_in(d, left, a.v.s_m, self);
    // Drivers ease off gently (never harder than their comfortable deceleration) to stay behind.
    if (l != nullptr && l->v.speed_mps < a.v.speed_mps && gap_between(a.v, l->v) > 0.0 &&
        gap_between(a.v, l->v) < 60.0) {
      const double keep_behind = idm_acceleration(a.driver.idm, a.v.speed_mps,
                                                  gap_between(a.v, l->v) + 20.0, l->v.speed_mps);
      acc = std::min(acc, std::max(keep_behind, -a.driver.idm.comfort_decel_mps2));
    }
  }
  return std::clamp(acc, -kMaxDecel, std::min(kMaxAccel, a.driver.idm.max_accel_mps2));
}

void Simulator::decide_lane_change(Direction& d, std::size_t index, double now) {
  Agent& a = d.agents[index];
  const auto n = static_cast<int>(d.occupancy.size());
  const SimVehicle& me = a.v;
  const double a_now = acceleration_in_lane(d, a, index, a.lane);
  // The follower in the current lane now, and after the ego leaves.
  const Agent* old_follower = follower_in(d, a.lane, me.s_m, index);
  double old_follower_gain = 0.0;
  if (old_follower != nullptr) {
    const Agent* my_leader = leader_in(d, a.lane, me.s_m, index);
    const double before = idm_acceleration(old_follower->driver.idm, old_follower->v.speed_mps,
                                           gap_between(old_follower->v, me), me.speed_mps);
    const double after =
        my_leader == nullptr
            ? idm_acceleration(old_follower->driver.idm, old_follower->v.speed_mps, kInf, 0.0)
            : idm_acceleration(old_follower->driver.idm, old_follower->v.speed_mps,
                               gap_between(old_follower->v, my_leader->v), my_leader->v.speed_mps);
    old_follower_gain = after - before;
  }
  int best = -1;
  double best_incentive = -kInf;
  double best_rear_brake = 0.0;  // how much harder the target lane's follower would brake
  for (const int target : {a.lane + 1, a.lane - 1}) {
    if (target < 0 || target >= n) continue;
    // Trucks keep out of the leftmost lane of a three-lane carriageway (German traffic rules).
    if (a.driver.vehicle_class == VehicleClass::kTruck && n >= 3 && target == n - 1) continue;
    const bool to_left = target > a.lane;
    const Agent* leader = leader_in(d, target, me.s_m, index);
    const Agent* follower = follower_in(d, target, me.s_m, index);
    // Physical room: never into an occupied stretch of the target lane.
    const double front_gap = leader ? gap_between(me, leader->v) : kInf;
    const double back_gap = follower ? gap_between(follower->v, me) : kInf;
    if (front_gap < a.driver.idm.min_gap_m + 1.0 || back_gap < 3.0 + 0.3 * me.speed_mps) continue;
    const double a_after =
        leader ? idm_acceleration(a.driver.idm, me.speed_mps, front_gap, leader->v.speed_mps)
               : idm_acceleration(a.driver.idm, me.speed_mps, kInf, 0.0);
    double new_follower_gain = 0.0;
    double rear_brake = 0.0;
    if (follower != nullptr) {
      const double after =
          idm_acceleration(follower->driver.idm, follower->v.speed_mps, back_gap, me.speed_mps);
      if (after < -a.driver.mobil.safe_decel_mps2) continue;  // safety criterion
      const double before =
          leader ? idm_acceleration(follower->driver.idm, follower->v.speed_mps,
                                    gap_between(follower->v, leader->v), leader->v.speed_mps)
                 : idm_acceleration(follower->driver.idm, follower->v.speed_mps, kInf, 0.0);
      new_follower_gain = after - before;
      rear_brake = std::max(0.0, -new_follower_gain);
    }
    if (a_after < -a.driver.mobil.safe_decel_mps2) continue;
    const double ego_gain = a_after - a_now;
    if (!mobil_wants_change(a.driver.mobil, to_left, ego_gain,
                            new_follower_gain + old_follower_gain)) {
      continue;
    }
    const double incentive =
        ego_gain + a.driver.mobil.politeness * (new_follower_gain + old_follower_gain) +
        (to_left ? -a.driver.mobil.right_bias_mps2 : a.driver.mobil.right_bias_mps2);
    if (incentive > best_incentive) {
      best_incentive = incentive;
      best = target;
      best_rear_brake = rear_brake;
    }
  }
  if (best < 0) return;
  a.target_lane = best;
  a.change_start_s = now;
  a.change = draw_lane_change(a.driver.vehicle_class, best > a.lane, me.speed_mps,
                              config_.lane_change_mix, best_rear_brake, rng_);
  ++lane_changes_;
  if (!a.change.reaches_target()) ++lane_changes_aborted_;
}

void Simulator::arrive(Direction& d) {
  const double now = time_s();
  // New arrivals: most follow the previous one closely in its lane (platoons, as on real highways),
  // the rest arrive at random (exponential gaps), with the mean gap set by the configured flow.
  while (now >= d.next_arrival_s) {
    const VehicleClass c =
        rng_.uniform() < config_.truck_share ? VehicleClass::kTruck : VehicleClass::kCar;
    const double mean_gap = 3600.0 / config_.flow_veh_per_hour;
    const bool platoon = rng_.uniform() < kPlatoonShare;
    if (d.pending.size() < kMaxPending) {
      d.pending.emplace_back(draw_driver(c), platoon);
    } else {
      ++arrivals_dropped_;
    }
    const double platoon_gap = rng_.uniform(0.4, 1.2) * std::min(1.0, mean_gap);
    // The mixture's mean gap is the configured one.
    const double random_mean =
        std::max(0.2, (mean_gap - kPlatoonShare * platoon_gap) / (1.0 - kPlatoonShare));
    const double gap = platoon ? platoon_gap : -random_mean * std::log(1.0 - rng_.uniform());
    d.next_arrival_s += std::max(0.2, gap);
  }
  if (d.pending.empty()) return;
  // Place the oldest pending arrival into a lane with room at the entry.
  const auto n = static_cast<int>(d.occupancy.size());
  const auto& [driver, platoon] = d.pending.front();
  const bool truck = driver.vehicle_class == VehicleClass::kTruck;
  const double length = truck ? rng_.uniform(11.0, 18.0) : rng_.uniform(4.2, 5.2);
  std::vector<int> order;
  int first = 0;
  if (truck) {
    first = 0;
  } else if (platoon) {
    first = d.last_entry_lane;
  } else {
    // Cars mostly use the inner lanes; the right lane is the trucks' (highD's lane usage).
    const double u = rng_.uniform();
    first = n == 2 ? (u < 0.2 ? 0 : 1) : (u < 0.1 ? 0 : u < 0.5 ? 1 : 2);
  }
  order.push_back(first);
  // Trucks enter the right lane only (they wait for room); cars take any lane with room.
  for (int k = 0; k < n && !truck; ++k) {
    if (k != first) order.push_back(k);
  }
  for (int lane : order) {
    const auto& occ = d.occupancy[static_cast<std::size_t>(lane)];
    double speed = driver.idm.desired_speed_mps;
    double room = kInf;
    if (!occ.empty()) {
      const SimVehicle& last = d.agents[occ.front()].v;  // the vehicle nearest the entry
      room = last.s_m - last.length_m / 2.0 - length;
      speed = std::min(speed, last.speed_mps + 1.0);
    }
    if (room < driver.idm.min_gap_m + speed * driver.idm.time_headway_s * 0.9) continue;
    Agent a;
    a.driver = driver;
    a.v.id = next_id_++;
    a.v.direction = d.number;
    a.v.vehicle_class = driver.vehicle_class;
    a.v.length_m = length;
    a.v.width_m = truck ? rng_.uniform(2.4, 2.6) : rng_.uniform(1.75, 2.0);
    a.v.s_m = length / 2.0;
    a.v.speed_mps = speed;
    a.lane = a.target_lane = lane;
    a.keeping = LaneKeeping(driver.wander,
                            preferred_offset_m(driver.vehicle_class, lane, n, driver.wander), rng_);
    a.entry_time_s = now;
    a.next_decision_s = now + rng_.uniform(0.0, kDecisionPeriod_s);
    update_public(d, a);
    d.agents.push_back(a);
    if (!truck) d.last_entry_lane = lane;  // platoons of cars, not cars stuck behind trucks
    d.pending.erase(d.pending.begin());
    build_occupancy(d);
    return;
  }
}

void Simulator::step_lane_keeping(const Direction& d, Agent& a) {
  const auto n = static_cast<int>(d.occupancy.size());
  const auto k = static_cast<std::size_t>(a.lane);
  // The centre keeps clear of the markings by lane keeping alone: only a lane change crosses one.
  const double limit = (d.marking_d_m[k + 1] - d.marking_d_m[k]) / 2.0 - 0.35;
  const VehicleClass c = a.driver.vehicle_class;
  double preferred = preferred_offset_m(c, a.lane, n, a.driver.wander);
  if (a.target_lane != a.lane) {
    // Across a lane change the preferred offset moves with the manoeuvre, so the whole motion is
    // one smooth step (the follower would otherwise lag behind it once in the new lane).
    const double share = a.change.at(time_s() - a.change_start_s).position;
    preferred += share * (preferred_offset_m(c, a.target_lane, n, a.driver.wander) - preferred);
  }
  a.keeping.step(kDt, preferred, limit, a.target_lane == a.lane, rng_);
}

void Simulator::update_public(const Direction& d, Agent& a) const {
  SimVehicle& v = a.v;
  // Lateral position from the right edge (towards the driver's left): the lane centre, the lane
  // change's profile and the in-lane offset; velocity and acceleration are their derivatives.
  const Lateral& keep = a.keeping.state();
  double lat = lane_centre_d(d, a.lane) + keep.position;
  double lat_v = keep.velocity;
  double lat_a = keep.acceleration;
  if (a.target_lane != a.lane) {
    const double width = lane_centre_d(d, a.target_lane) - lane_centre_d(d, a.lane);
    const Lateral c = a.change.at(time_s() - a.change_start_s);
    lat += width * c.position;
    lat_v += width * c.velocity;
    lat_a += width * c.acceleration;
  }
  const double sx = d.number == 1 ? -1.0 : 1.0;
  v.x_m = d.number == 1 ? config_.window_start_m + config_.window_length_m - v.s_m
                        : v.s_m - config_.window_start_m;
  v.vx_mps = sx * v.speed_mps;
  v.ax_mps2 = sx * v.accel_mps2;
  v.y_m = d.y_origin_m + d.y_sign * lat;
  v.vy_mps = d.y_sign * lat_v;
  v.ay_mps2 = d.y_sign * lat_a;
  v.lane_id = lanes_.lane_at(v.y_m);
  v.changing_lane = a.target_lane != a.lane;
  v.changing_to_left = a.target_lane > a.lane;  // lane indexes count from the right
}

void Simulator::step() {
  const double now = time_s();
  for (Direction& d : dirs_) {
    build_occupancy(d);
    // Decisions and accelerations from the current state (synchronous update).
    for (std::size_t i = 0; i < d.agents.size(); ++i) {
      Agent& a = d.agents[i];
      if (a.target_lane == a.lane && now >= a.next_decision_s) {
        a.next_decision_s = now + rng_.uniform(0.5, 1.5) * kDecisionPeriod_s;
        // A driver drifting in the lane is not looking for another one.
        if (now - a.last_change_end_s >= kAntiHopping_s && now - a.entry_time_s > 2.0 &&
            !a.keeping.drifting()) {
          decide_lane_change(d, i, now);
          if (a.target_lane != a.lane) build_occupancy(d);
        }
      }
    }
    std::vector<double> acc(d.agents.size());
    for (std::size_t i = 0; i < d.agents.size(); ++i) acc[i] = acceleration(d, d.agents[i], i);
    // Ballistic integration; a vehicle never reverses.
    for (std::size_t i = 0; i < d.agents.size(); ++i) {
      SimVehicle& v = d.agents[i].v;
      double a = acc[i];
      if (v.speed_mps + a * kDt < 0.0) a = -v.speed_mps / kDt;
      v.s_m += v.speed_mps * kDt + 0.5 * a * kDt * kDt;
      v.speed_mps += a * kDt;
      v.accel_mps2 = a;
    }
  }
  ++steps_;
  const double t = time_s();
  for (Direction& d : dirs_) {
    for (Agent& a : d.agents) {
      if (a.target_lane != a.lane && t >= a.change_start_s + a.change.duration_s()) {
        if (a.change.reaches_target()) {
          a.lane = a.target_lane;
        } else {
          a.target_lane = a.lane;  // aborted: back in the old lane
        }
        a.last_change_end_s = t;
      }
    }
    // Vehicles past the exit leave the road.
    d.agents.erase(std::remove_if(d.agents.begin(), d.agents.end(),
                                  [&](const Agent& a) {
                                    return a.v.s_m - a.v.length_m / 2.0 > config_.road_length_m;
                                  }),
                   d.agents.end());
    build_occupancy(d);
    arrive(d);
    for (Agent& a : d.agents) {
      step_lane_keeping(d, a);
      update_public(d, a);
    }
  }
  public_.clear();
  for (const Direction& d : dirs_) {
    for (const Agent& a : d.agents) public_.push_back(a.v);
  }
  std::sort(public_.begin(), public_.end(),
            [](const SimVehicle& x, const SimVehicle& y) { return x.id < y.id; });
}

}  // namespace lanecast::core
