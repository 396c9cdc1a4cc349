#include "core/sim/lateral.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace lanecast::core {
namespace {

// The profile's velocity and acceleration are its derivatives (central differences).
void expect_derivatives(const LaneChangeProfile& p) {
  const double h = 1e-4;
  for (double t = 0.05; t < p.duration_s() - 0.05; t += 0.05) {
    const Lateral a = p.at(t);
    EXPECT_NEAR(a.velocity, (p.at(t + h).position - p.at(t - h).position) / (2 * h), 1e-5) << t;
    EXPECT_NEAR(a.acceleration, (p.at(t + h).velocity - p.at(t - h).velocity) / (2 * h), 1e-3) << t;
  }
}

TEST(LaneChangeProfile, ACompleteChangeCrossesHalfWayAtItsMiddle) {
  const LaneChangeProfile p = LaneChangeProfile::complete(5.0);
  EXPECT_EQ(p.kind(), LaneChangeProfile::Kind::kComplete);
  EXPECT_TRUE(p.reaches_target());
  EXPECT_DOUBLE_EQ(p.at(-1.0).position, 0.0);
  EXPECT_DOUBLE_EQ(p.at(2.5).position, 0.5);
  EXPECT_DOUBLE_EQ(p.at(6.0).position, 1.0);
  EXPECT_NEAR(p.at(2.5).velocity, 1.875 / 5.0, 1e-12);  // minimum jerk's peak, 15/8 per duration
  EXPECT_DOUBLE_EQ(p.at(6.0).velocity, 0.0);
  expect_derivatives(p);
}

TEST(LaneChangeProfile, AFragmentedChangePausesAwayFromTheMarking) {
  const LaneChangeProfile p = LaneChangeProfile::fragmented(5.0, 0.25, 1.0);
  EXPECT_EQ(p.kind(), LaneChangeProfile::Kind::kFragmented);
  EXPECT_DOUBLE_EQ(p.duration_s(), 6.0);
  // The first fragment takes sqrt(0.25) / (sqrt(0.25) + sqrt(0.75)) of the moving time.
  const double first = 5.0 * 0.5 / (0.5 + std::sqrt(0.75));
  EXPECT_NEAR(p.at(first).position, 0.25, 1e-12);
  EXPECT_NEAR(p.at(first + 0.5).position, 0.25, 1e-12);  // paused
  EXPECT_DOUBLE_EQ(p.at(first + 0.5).velocity, 0.0);
  EXPECT_DOUBLE_EQ(p.at(6.0).position, 1.0);
  expect_derivatives(p);
}

TEST(LaneChangeProfile, AnAbortedChangeTurnsBackBeforeTheMarking) {
  const LaneChangeProfile p = LaneChangeProfile::excursion(2.0, 0.5, 2.5, 0.3);
  EXPECT_EQ(p.kind(), LaneChangeProfile::Kind::kAborted);
  EXPECT_FALSE(p.reaches_target());
  EXPECT_DOUBLE_EQ(p.duration_s(), 5.0);
  double highest = 0.0;
  for (double t = 0.0; t <= 5.0; t += 0.01) highest = std::max(highest, p.at(t).position);
  EXPECT_NEAR(highest, 0.3, 1e-9);
  EXPECT_DOUBLE_EQ(p.at(5.0).position, 0.0);
  expect_derivatives(p);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

TEST(LaneChangeDuration, LogNormalByClassDirectionAndSpeed) {
  Rng rng(3);
  auto draw = [&](VehicleClass c, bool left, double speed) {
    std::vector<double> d;
    for (int i = 0; i < 4000; ++i) d.push_back(draw_lane_change_duration_s(c, left, speed, rng));
    return d;
  };
  const double car_left = median(draw(VehicleClass::kCar, true, 32.0));
  const double car_right = median(draw(VehicleClass::kCar, false, 32.0));
  const double truck = median(draw(VehicleClass::kTruck, false, 32.0));
  EXPECT_NEAR(car_left, 5.1 * std::exp(-0.07), 0.1);
  EXPECT_NEAR(car_right, 5.1 * std::exp(0.07), 0.1);
  EXPECT_GT(truck, car_right);
  EXPECT_LT(median(draw(VehicleClass::kCar, false, 42.0)), car_right);  // faster, shorter
  for (double d : draw(VehicleClass::kCar, true, 60.0)) {
    ASSERT_GE(d, 3.7);
    ASSERT_LE(d, 12.0);
  }
}

TEST(LaneChangeMix, DrawsEachKindAtItsShare) {
  Rng rng(5);
  const LaneChangeMix mix{0.1, 0.3};
  int aborted = 0;
  int fragmented = 0;
  constexpr int kDraws = 20000;
  for (int i = 0; i < kDraws; ++i) {
    const LaneChangeProfile p = draw_lane_change(VehicleClass::kCar, true, 30.0, mix, 0.0, rng);
    aborted += p.kind() == LaneChangeProfile::Kind::kAborted ? 1 : 0;
    fragmented += p.kind() == LaneChangeProfile::Kind::kFragmented ? 1 : 0;
  }
  EXPECT_NEAR(aborted / static_cast<double>(kDraws), 0.1, 0.01);
  EXPECT_NEAR(fragmented / static_cast<double>(kDraws - aborted), 0.3, 0.015);
  EXPECT_EQ(draw_lane_change(VehicleClass::kCar, true, 30.0, {0.0, 0.0}, 2.0, rng).kind(),
            LaneChangeProfile::Kind::kComplete);
}

TEST(LaneChangeMix, CausedAbortsFollowTheBrakingTheTargetLanesFollowerWouldNeed) {
  LaneChangeMix mix{0.05, 0.25, 1.0};
  // Every abort uncaused: the same chance whatever the target lane holds.
  EXPECT_DOUBLE_EQ(abort_probability(mix, 0.0), 0.05);
  EXPECT_DOUBLE_EQ(abort_probability(mix, 3.0), 0.05);
  // Every abort caused: none into a gap nobody has to brake for, more the harder the braking.
  mix.uncaused_abort_share = 0.0;
  EXPECT_DOUBLE_EQ(abort_probability(mix, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(abort_probability(mix, -1.0), 0.0);
  EXPECT_NEAR(abort_probability(mix, 1.0), 2.0 * abort_probability(mix, 0.5), 1e-12);
  EXPECT_DOUBLE_EQ(abort_probability(mix, 100.0), 1.0);
  // A share in between: the uncaused part is the same for every lane change.
  mix.uncaused_abort_share = 0.2;
  EXPECT_DOUBLE_EQ(abort_probability(mix, 0.0), 0.01);
  EXPECT_GT(abort_probability(mix, 1.0), 0.1);
}

TEST(LaneKeeping, WandersAroundItsPreferredOffsetWithinTheLimit) {
  Rng rng(11);
  WanderParams params = draw_wander(VehicleClass::kCar, rng);
  params.drift_interval_s = 1e9;  // no drift: the stationary wander alone
  LaneKeeping keeping(params, 0.15, rng);
  double sum = 0.0;
  double squares = 0.0;
  constexpr int kSteps = 25 * 3600;  // an hour
  for (int i = 0; i < kSteps; ++i) {
    keeping.step(0.04, 0.15, 0.6, true, rng);
    const double x = keeping.state().position;
    ASSERT_LE(std::abs(x), 0.6);
    sum += x;
    squares += x * x;
  }
  const double mean = sum / kSteps;
  const double sd = std::sqrt(squares / kSteps - mean * mean);
  EXPECT_NEAR(mean, 0.15, 0.05);
  EXPECT_GT(sd, 0.1);  // correlated wander, not a flat line
  EXPECT_LT(sd, params.sigma_m);
}

TEST(LaneKeeping, DriftsOnlyWhenAllowedAndComesBack) {
  Rng rng(13);
  WanderParams params = draw_wander(VehicleClass::kCar, rng);
  params.drift_interval_s = 20.0;
  LaneKeeping keeping(params, 0.0, rng);
  for (int i = 0; i < 25 * 600; ++i) {
    keeping.step(0.04, 0.0, 1.5, false, rng);
    ASSERT_FALSE(keeping.drifting());
  }
  int drifting_steps = 0;
  for (int i = 0; i < 25 * 600; ++i) {
    keeping.step(0.04, 0.0, 1.5, true, rng);
    drifting_steps += keeping.drifting() ? 1 : 0;
  }
  EXPECT_GT(drifting_steps, 25 * 60);  // drifts of ~10 s every ~20 s, for ten minutes
  EXPECT_LT(drifting_steps, 25 * 500);
}

}  // namespace
}  // namespace lanecast::core
