#include "core/sim/simulator.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstddef>
#include <limits>
#include <map>
#include <vector>

#include "core/data/highd_io.hpp"
#include "core/sim/recorder.hpp"
#include "core/sim/traffic_model.hpp"

namespace lanecast::core {
namespace {

TEST(TrafficModel, IdmPlusFollowsAtTheDesiredTimeGap) {
  IdmParams p;
  p.desired_speed_mps = 36.0;
  p.time_headway_s = 1.0;
  // Free road: accelerate below the desired speed, not above it.
  EXPECT_NEAR(idm_acceleration(p, 0.0, std::numeric_limits<double>::infinity(), 0.0),
              p.max_accel_mps2, 1e-12);
  EXPECT_NEAR(idm_acceleration(p, 36.0, std::numeric_limits<double>::infinity(), 0.0), 0.0, 1e-12);
  // Behind a leader at 33 m/s, the equilibrium gap is s0 + v T (IDM+), not several times more.
  const double equilibrium = p.min_gap_m + 33.0 * p.time_headway_s;
  EXPECT_NEAR(idm_acceleration(p, 33.0, equilibrium, 33.0), 0.0, 1e-12);
  EXPECT_LT(idm_acceleration(p, 33.0, equilibrium * 0.8, 33.0), 0.0);
  EXPECT_GT(idm_acceleration(p, 33.0, equilibrium * 1.2, 33.0), 0.0);
  // Closing in fast brakes hard.
  EXPECT_LT(idm_acceleration(p, 36.0, 30.0, 20.0), -3.0);
}

TEST(TrafficModel, MobilKeepsRight) {
  MobilParams p;
  p.threshold_mps2 = 0.2;
  p.right_bias_mps2 = 0.3;
  p.politeness = 0.5;
  EXPECT_FALSE(mobil_wants_change(p, /*to_left=*/true, 0.4, 0.0));  // needs 0.5 to go left
  EXPECT_TRUE(mobil_wants_change(p, true, 0.6, 0.0));
  EXPECT_TRUE(
      mobil_wants_change(p, /*to_left=*/false, 0.0, 0.0));  // back right when it costs nothing
  EXPECT_FALSE(mobil_wants_change(p, false, -0.2, 0.0));
  EXPECT_FALSE(mobil_wants_change(p, true, 0.6, -0.4));  // not at the others' expense
}

TEST(TrafficModel, MinimumJerkProfile) {
  EXPECT_DOUBLE_EQ(min_jerk(0.0), 0.0);
  EXPECT_DOUBLE_EQ(min_jerk(0.5), 0.5);
  EXPECT_DOUBLE_EQ(min_jerk(1.0), 1.0);
  EXPECT_DOUBLE_EQ(min_jerk_velocity(0.5), 1.875);  // peak lateral speed 15 W / (8 T)
  const double h = 1e-6;
  for (double tau : {0.1, 0.3, 0.7}) {
    EXPECT_NEAR((min_jerk(tau + h) - min_jerk(tau - h)) / (2 * h), min_jerk_velocity(tau), 1e-6);
    EXPECT_NEAR((min_jerk_velocity(tau + h) - min_jerk_velocity(tau - h)) / (2 * h),
                min_jerk_acceleration(tau), 1e-5);
  }
}

TEST(SimulationConfig, RejectsImpossibleParameters) {
  SimulationConfig c;
  EXPECT_TRUE(c.validate().is_ok());
  c.lanes_per_direction = 0;
  EXPECT_EQ(c.validate().message(), "lanes: expected 2 or 3 lanes per direction, got 0");
  c = {};
  c.flow_veh_per_hour = -5;
  EXPECT_FALSE(c.validate().is_ok());
  c = {};
  c.truck_share = 1.5;
  EXPECT_FALSE(c.validate().is_ok());
  c = {};
  c.road_length_m = 900;
  EXPECT_FALSE(c.validate().is_ok());
  c = {};
  c.lane_change_mix.aborted_share = 0.6;
  EXPECT_FALSE(c.validate().is_ok());
  c = {};
  c.lane_change_mix.fragmented_share = -0.1;
  EXPECT_FALSE(c.validate().is_ok());
  RecordingPlan plan;
  plan.minutes = 0;
  EXPECT_FALSE(simulate_recording(plan));
}

TEST(Simulator, StepsMoveVehiclesConsistentlyWithTheirVelocities) {
  SimulationConfig c;
  c.seed = 3;
  Simulator sim(c);
  for (int i = 0; i < 25 * 120; ++i) sim.step();
  ASSERT_GT(sim.vehicles().size(), 40U);
  std::map<std::uint64_t, SimVehicle> before;
  for (const SimVehicle& v : sim.vehicles()) before[v.id] = v;
  sim.step();
  int checked = 0;
  for (const SimVehicle& v : sim.vehicles()) {
    const auto it = before.find(v.id);
    if (it == before.end()) continue;
    const double dt = Simulator::kDt;
    EXPECT_NEAR(v.x_m - it->second.x_m, dt * (v.vx_mps + it->second.vx_mps) / 2.0, 1e-6);
    EXPECT_NEAR(v.y_m - it->second.y_m, dt * (v.vy_mps + it->second.vy_mps) / 2.0, 2e-3);
    EXPECT_EQ(v.lane_id, sim.lanes().lane_at(v.y_m));
    EXPECT_EQ(v.direction == 1, v.vx_mps < 0.0);
    ++checked;
  }
  EXPECT_GT(checked, 40);
  EXPECT_GT(sim.lane_changes_started(), 0U);
}

// Each vehicle's lane changes over 20 minutes: aborted ones never flip its lane id, completed ones
// flip it exactly once (no flicker at the marking).
TEST(Simulator, AbortedChangesKeepTheLaneAndCompletedOnesCrossOnce) {
  SimulationConfig c;
  c.seed = 9;
  c.lane_change_mix.aborted_share = 0.3;
  Simulator sim(c);
  std::map<std::uint64_t, std::pair<int, bool>> last;  // lane id, changing
  std::map<std::uint64_t, int> flips_in_manoeuvre;
  int flips = 0;
  for (int i = 0; i < 25 * 60 * 20; ++i) {
    sim.step();
    for (const SimVehicle& v : sim.vehicles()) {
      auto [it, inserted] = last.try_emplace(v.id, v.lane_id, v.changing_lane);
      if (!inserted && it->second.first != v.lane_id) {
        ++flips;
        EXPECT_TRUE(v.changing_lane || it->second.second) << "vehicle " << v.id;
        EXPECT_EQ(++flips_in_manoeuvre[v.id], 1) << "vehicle " << v.id << " flickered";
      }
      if (!v.changing_lane) flips_in_manoeuvre.erase(v.id);
      it->second = {v.lane_id, v.changing_lane};
    }
  }
  const std::uint64_t completed = sim.lane_changes_started() - sim.lane_changes_aborted();
  EXPECT_GT(sim.lane_changes_aborted(), 50U);
  EXPECT_NEAR(static_cast<double>(sim.lane_changes_aborted()) /
                  static_cast<double>(sim.lane_changes_started()),
              0.3, 0.05);
  // Every completed change crosses once (those still under way at the end may not have yet).
  EXPECT_LE(static_cast<std::uint64_t>(flips), completed);
  EXPECT_GE(static_cast<std::uint64_t>(flips) + 60, completed);
}

// The gap in metres to the nearest vehicle behind on the side `ego` moves to (two lanes across at
// most), at the frame each manoeuvre starts; infinity when there is none.
// How fast the nearest vehicle behind on the side `ego` moves to (within 150 m along the road, two
// lanes across at most) closes on it, in m/s; minus infinity when there is none.
double rear_closing_speed(const std::vector<SimVehicle>& vehicles, const SimVehicle& ego) {
  // The driver's left is +y on the upper carriageway (direction 1), -y on the lower.
  const double left_y = ego.direction == 1 ? 1.0 : -1.0;
  const double side = ego.changing_to_left ? left_y : -left_y;
  double gap = 150.0;
  double closing = -std::numeric_limits<double>::infinity();
  for (const SimVehicle& v : vehicles) {
    const double across = (v.y_m - ego.y_m) * side;
    if (v.direction == ego.direction && v.s_m < ego.s_m && ego.s_m - v.s_m < gap && across > 2.0 &&
        across < 9.0) {
      gap = ego.s_m - v.s_m;
      closing = v.speed_mps - ego.speed_mps;
    }
  }
  return closing;
}

// The median over the aborted manoeuvres of 30 simulated minutes of rear_closing_speed at their
// start.
double median_rear_closing_of_aborts(double uncaused_share) {
  SimulationConfig c;
  c.seed = 9;
  c.lane_change_mix.aborted_share = 0.3;
  c.lane_change_mix.uncaused_abort_share = uncaused_share;
  Simulator sim(c);
  std::map<std::uint64_t, std::pair<int, double>> start;  // lane id, rear closing speed
  std::vector<double> closing;
  for (int i = 0; i < 25 * 60 * 30; ++i) {
    sim.step();
    for (const SimVehicle& v : sim.vehicles()) {
      const auto it = start.find(v.id);
      if (v.changing_lane && it == start.end()) {
        start[v.id] = {v.lane_id, rear_closing_speed(sim.vehicles(), v)};
      } else if (!v.changing_lane && it != start.end()) {
        if (v.lane_id == it->second.first) closing.push_back(it->second.second);
        start.erase(it);
      }
    }
  }
  EXPECT_GT(closing.size(), 80U);
  if (closing.empty()) return 0.0;
  const auto middle = closing.begin() + static_cast<std::ptrdiff_t>(closing.size() / 2);
  std::nth_element(closing.begin(), middle, closing.end());
  return *middle;
}

// A caused abort turns back from a gap the target lane's follower would have to brake for, most
// often one coming up on the ego; uncaused ones start wherever lane changes do, most into a lane
// whose traffic is slower than the ego.
TEST(Simulator, CausedAbortsStartWithTheTargetLanesFollowerComingUp) {
  const double caused = median_rear_closing_of_aborts(0.0);
  const double uncaused = median_rear_closing_of_aborts(1.0);
  EXPECT_GT(caused, uncaused + 4.0)
      << "median closing speeds, m/s: caused " << caused << ", uncaused " << uncaused;
}

}  // namespace
}  // namespace lanecast::core
