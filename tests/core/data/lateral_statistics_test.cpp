#include "core/data/lateral_statistics.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "core/random.hpp"
#include "core/roles/lanes.hpp"
#include "core/sim/lateral.hpp"

namespace lanecast::core {
namespace {

// A 2+2 recording holding one car in direction 2 (towards +x, its left is -y) whose centre moves
// by `profile` from lane 6 (the right lane) towards lane 5, starting at `start_s`, with an in-lane
// offset from `wander` (none when null); `frames` long, the car in view from `first` to `last`.
Recording one_car(const LaneChangeProfile& profile, double start_s, int frames,
                  const WanderParams* wander, std::uint64_t seed, int first = 1, int last = 0) {
  Recording r;
  r.meta.id = 1;
  r.meta.frame_rate = 25;
  r.meta.upper_lane_markings_m = {8.0, 11.9, 15.8};
  r.meta.lower_lane_markings_m = {20.5, 24.4, 28.3};
  const LaneGeometry lanes(r.meta);
  const double from_y = lanes.lane_centre_y_m(6);
  const double width = lanes.lane_centre_y_m(5) - from_y;  // negative: towards -y
  Rng rng(seed);
  LaneKeeping keeping;
  if (wander != nullptr) keeping = LaneKeeping(*wander, 0.0, rng);
  last = last > 0 ? last : frames;
  TrackMeta t;
  t.id = 1;
  t.width_m = 4.5;
  t.height_m = 1.9;
  t.initial_frame = first;
  t.final_frame = last;
  t.num_frames = last - first + 1;
  t.driving_direction = 2;
  for (int f = 1; f <= last; ++f) {
    const double time = (f - 1) / 25.0;
    if (wander != nullptr) keeping.step(0.04, 0.0, 1.5, false, rng);
    const Lateral p = profile.at(time - start_s);
    // The wander is to the driver's left, which is -y in direction 2.
    const double y = from_y + width * p.position - keeping.state().position;
    const double vy = width * p.velocity - keeping.state().velocity;
    if (f < first) continue;
    TrackRow row;
    row.frame = f;
    row.id = 1;
    row.width_m = 4.5;
    row.height_m = 1.9;
    row.x_m = 30.0 * time;
    row.y_m = std::round((y - 0.95) * 100.0) / 100.0;
    row.x_velocity_mps = 30.0;
    row.y_velocity_mps = std::round(vy * 100.0) / 100.0;
    row.lane_id = lanes.lane_at(row.centre_y_m());
    r.rows.push_back(row);
  }
  r.tracks.push_back(t);
  r.build_indexes();
  return r;
}

int crossing_of(const Recording& r) {
  for (std::size_t i = 1; i < r.rows.size(); ++i) {
    if (r.rows[i].lane_id != r.rows[i - 1].lane_id) return r.rows[i].frame;
  }
  return 0;
}

TEST(LaneChangeMotion, AMinimumJerkChangeMeasuresItsDuration) {
  for (const double duration : {3.5, 5.5, 9.0}) {
    const Recording r = one_car(LaneChangeProfile::complete(duration), 10.0, 600, nullptr, 1);
    const LaneChangeMotion m = measure_lane_change(r, 1, crossing_of(r));
    EXPECT_NEAR(m.duration_s, duration, 0.1) << duration;
    EXPECT_FALSE(m.censored);
    EXPECT_FALSE(m.fragmented);
    EXPECT_TRUE(m.to_left);  // lane 6 to lane 5 in direction 2
    EXPECT_NEAR(m.peak_speed_mps, 1.875 * 3.9 / duration, 0.02);
    // A symmetric step crosses the marking half way.
    EXPECT_TRUE(m.onset_in_view);
    EXPECT_NEAR(m.onset_to_crossing_s, duration / 2.0, 0.06) << duration;
  }
}

TEST(LaneChangeMotion, LaneKeepingWanderAroundAChangeBarelyMovesTheFit) {
  Rng draws(7);
  std::vector<double> errors;
  for (int i = 0; i < 200; ++i) {
    const double duration = draws.uniform(4.0, 8.0);
    const WanderParams wander = draw_wander(VehicleClass::kCar, draws);
    const Recording r = one_car(LaneChangeProfile::complete(duration), 10.0, 600, &wander,
                                static_cast<std::uint64_t>(100 + i));
    const int crossing = crossing_of(r);
    ASSERT_GT(crossing, 0);
    errors.push_back(measure_lane_change(r, 1, crossing).duration_s - duration);
  }
  std::sort(errors.begin(), errors.end());
  const double p10 = errors[errors.size() / 10];
  const double p90 = errors[errors.size() * 9 / 10];
  EXPECT_LT(std::abs(errors[errors.size() / 2]), 0.15) << p10 << " " << p90;  // the median error
  // The wander near the step's ends moves a single fit by about a second either way (p10 -0.9 s,
  // p90 +1.2 s here): the measured spread of durations is wider than the drawn one.
  EXPECT_LT(p90 - p10, 2.5) << p10 << " " << p90;
}

TEST(LaneChangeMotion, APauseMakesItFragmentedAndAClippedChangeIsCensored) {
  const LaneChangeProfile fragmented = LaneChangeProfile::fragmented(6.0, 0.25, 1.2);
  const Recording paused = one_car(fragmented, 10.0, 600, nullptr, 1);
  const LaneChangeMotion p = measure_lane_change(paused, 1, crossing_of(paused));
  EXPECT_TRUE(p.fragmented);
  EXPECT_FALSE(p.censored);
  EXPECT_NEAR(p.duration_s, 7.2, 0.8);
  // Paused a quarter of the way: the crossing comes after the first fragment, the pause and a
  // third of the second fragment's distance.
  double crossing_s = 0.0;
  while (fragmented.at(crossing_s).position < 0.5) crossing_s += 0.001;
  EXPECT_NEAR(p.onset_to_crossing_s, crossing_s, 0.1);

  // In view from 1 s before the crossing: the motion started before the track.
  const Recording clipped =
      one_car(LaneChangeProfile::complete(6.0), 10.0, 600, nullptr, 1, 13 * 25 - 25);
  const LaneChangeMotion c = measure_lane_change(clipped, 1, crossing_of(clipped));
  EXPECT_TRUE(c.censored);
  EXPECT_FALSE(c.onset_in_view);
  EXPECT_LT(c.duration_s, 6.0);
  EXPECT_GT(c.duration_s, 3.0);
}

TEST(LaneChangeMotion, AnAbortedChangeIsFoundWhereItHappens) {
  // Out 30% of the way over 2.2 s, back over 2.4 s, starting at 10 s (frame 251): no crossing.
  const Recording r =
      one_car(LaneChangeProfile::excursion(2.2, 0.2, 2.4, 0.3), 10.0, 600, nullptr, 1);
  ASSERT_EQ(crossing_of(r), 0);
  const std::vector<FrameSpan> found = aborted_like_motions(r, 1);
  ASSERT_EQ(found.size(), 1U);
  EXPECT_GT(found[0].first, 251);
  EXPECT_LT(found[0].last, 251 + 25 * 5);
  const Recording still = one_car(LaneChangeProfile::complete(6.0), 1000.0, 600, nullptr, 1);
  EXPECT_TRUE(aborted_like_motions(still, 1).empty());
}

TEST(DurationSummary, KaplanMeierOnHandComputedData) {
  // Events at 1, 2, 4; censored at 3 and 5: S(1) = 4/5, S(2) = 3/5, S(4) = 3/5 * 1/2 = 0.3.
  const DurationSummary s =
      summarise_durations({{1.0, false}, {2.0, false}, {3.0, true}, {4.0, false}, {5.0, true}});
  EXPECT_EQ(s.count, 5U);
  EXPECT_EQ(s.censored, 2U);
  EXPECT_DOUBLE_EQ(s.p10_s, 1.0);
  EXPECT_DOUBLE_EQ(s.p50_s, 4.0);
  EXPECT_TRUE(std::isnan(s.p90_s));  // the survival never falls to 0.1
  // Area under S up to 5: 1 + 0.8 + 0.6 + 0.6 + 0.3.
  EXPECT_NEAR(s.mean_s, 3.3, 1e-12);
  EXPECT_TRUE(std::isnan(summarise_durations({}).p50_s));
}

}  // namespace
}  // namespace lanecast::core
