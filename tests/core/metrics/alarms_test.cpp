#include "core/metrics/alarms.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/support/recording_builder.hpp"

namespace lanecast::core {
namespace {

// Vehicle 1 in view over frames 1..1000, crossing into lane 6 at frame 500; vehicle 2 keeps its
// lane over frames 1..1000. 25 frames/s: 5 s = 125 frames.
Recording two_vehicles() {
  testing::VehiclePlan changer;
  changer.first_frame = 1;
  changer.last_frame = 1000;
  changer.lane = 5;
  changer.speed_mps = 20.0;
  changer.change_frame = 500;
  changer.to_lane = 6;
  testing::VehiclePlan keeper = changer;
  keeper.change_frame = 0;
  keeper.lane = 2;
  keeper.direction = 1;
  keeper.start_x_m = 400.0;
  return testing::build_recording({changer, keeper});
}

AlarmTrack served(int id, int first, int last, std::vector<FrameRun> alarms) {
  return {id, {{first, last}}, std::move(alarms), {}, {}};
}

TEST(Alarms, AnEarlyEpisodeDetectsTheChangeWithItsLeadTime) {
  const Recording r = two_vehicles();
  // Alarm from 2 s before the crossing until after it.
  const AlarmTrack tracks[] = {served(1, 5, 1000, {{450, 520}}), served(2, 5, 1000, {})};
  const AlarmReport report = judge_alarms(r, tracks);
  ASSERT_EQ(report.lane_changes.size(), 1U);
  EXPECT_TRUE(report.lane_changes[0].detected);
  EXPECT_DOUBLE_EQ(report.lane_changes[0].lead_s, 2.0);
  EXPECT_DOUBLE_EQ(report.recall(), 1.0);
  EXPECT_DOUBLE_EQ(report.median_lead_s(), 2.0);
  EXPECT_EQ(report.episodes, 1);
  EXPECT_EQ(report.false_alarms, 0);
  // Exposure: served frames minus the last 5 s, both vehicles.
  EXPECT_NEAR(report.exposure_hours, 2.0 * (996 - 125) / 25.0 / 3600.0, 1e-12);
}

TEST(Alarms, LeadsAreCappedAndAnAlarmAtTheCrossingDoesNotDetect) {
  const Recording r = two_vehicles();
  const AlarmTrack early[] = {served(1, 5, 1000, {{200, 499}})};  // 12 s before
  EXPECT_DOUBLE_EQ(judge_alarms(r, early).lane_changes[0].lead_s, 5.0);
  const AlarmTrack late[] = {served(1, 5, 1000, {{500, 540}})};  // from the crossing on
  const AlarmReport report = judge_alarms(r, late);
  EXPECT_FALSE(report.lane_changes[0].detected);
  EXPECT_EQ(report.false_alarms, 0);  // within 1 s after the crossing: not a false alarm either
  EXPECT_TRUE(std::isnan(report.median_lead_s()));
}

TEST(Alarms, RecallWithALeadCountsOnlyTheChangesWarnedThatFarAhead) {
  const Recording r = two_vehicles();
  // 2 s ahead (frame 450), then 0.4 s ahead (frame 490).
  for (const auto& [start, lead] : {std::pair{450, 2.0}, std::pair{490, 0.4}}) {
    const AlarmTrack tracks[] = {served(1, 5, 1000, {{start, 520}})};
    const AlarmReport report = judge_alarms(r, tracks);
    EXPECT_DOUBLE_EQ(report.recall_with_lead(0.0), report.recall());
    EXPECT_DOUBLE_EQ(report.recall_with_lead(1.0), lead >= 1.0 ? 1.0 : 0.0) << start;
    EXPECT_DOUBLE_EQ(report.recall_with_lead(lead), 1.0) << start;
    EXPECT_DOUBLE_EQ(report.recall_with_lead(lead + 0.04), 0.0) << start;
  }
  EXPECT_TRUE(std::isnan(AlarmReport{}.recall_with_lead(1.0)));
}

TEST(Alarms, FalseAlarmsAreEpisodesAwayFromEveryCrossingOfTheVehicle) {
  const Recording r = two_vehicles();
  const AlarmTrack tracks[] = {
      // Two runs 0.4 s apart are one episode; one 30 frames after the crossing + 1 s is false.
      served(1, 5, 1000, {{100, 110}, {121, 130}, {556, 560}}),
      // The keeper: every episode is false, but the last one starts in its last 5 s: not judged.
      served(2, 5, 1000, {{300, 310}, {600, 601}, {900, 950}})};
  const AlarmReport report = judge_alarms(r, tracks);
  EXPECT_EQ(report.episodes, 4);
  EXPECT_EQ(report.unjudged_episodes, 1);
  EXPECT_EQ(report.false_alarms, 4);
  ASSERT_EQ(report.vehicles.size(), 2U);
  EXPECT_EQ(report.vehicles[0].false_alarms, 2);
  EXPECT_EQ(report.vehicles[1].false_alarms, 2);
  EXPECT_NEAR(report.false_alarms_per_hour(), 4.0 / report.exposure_hours, 1e-9);
  EXPECT_FALSE(report.lane_changes[0].detected);  // 100-130 ends long before crossing - 5 s
  ASSERT_EQ(report.false_alarm_episodes.size(), 4U);
  EXPECT_EQ(report.false_alarm_episodes[0].vehicle_id, 1);
  EXPECT_EQ(report.false_alarm_episodes[0].frames.first, 100);
  EXPECT_EQ(report.false_alarm_episodes[0].frames.last, 130);
  // Under a false alarm: 31 + 5 frames of the changer, 11 + 2 of the keeper.
  const double fps = r.meta.frame_rate;
  EXPECT_NEAR(report.false_alarm_hours, 49.0 / fps / 3600.0, 1e-12);
  EXPECT_NEAR(report.false_alarm_time_share(), report.false_alarm_hours / report.exposure_hours,
              1e-12);
}

TEST(Alarms, ALaneChangeNotServedForTheWhole5sIsNotCounted) {
  const Recording r = two_vehicles();
  const AlarmTrack tracks[] = {served(1, 400, 1000, {{450, 520}})};  // served from 4 s before
  EXPECT_TRUE(judge_alarms(r, tracks).lane_changes.empty());
}

TEST(Alarms, TheLiveTrackerAndTheOfflineTrackAgree) {
  const Recording r = two_vehicles();
  const DecisionRule rule{0.6, 0.3, 2, 3};
  std::vector<float> p(996, 0.1F);
  for (int f = 440; f < 530; ++f) p[static_cast<std::size_t>(f - 5)] = 0.9F;
  const AlarmTrack offline = alarm_track(1, 5, p, rule);
  AlarmTracker live;
  DecisionState state;
  for (std::size_t i = 0; i < p.size(); ++i) {
    live.add(1, 5 + static_cast<int>(i), state.update(rule, static_cast<double>(p[i])));
  }
  live.add(1, 700, true);  // an old frame again: ignored
  EXPECT_EQ(live.ignored(), 1U);
  const std::vector<AlarmTrack> tracks = live.tracks();
  ASSERT_EQ(tracks.size(), 1U);
  ASSERT_EQ(offline.alarms.size(), 1U);
  EXPECT_EQ(offline.alarms[0].first, 441);  // two of the last three frames at 0.9 from 441
  EXPECT_EQ(offline.alarms[0].last, 529);
  ASSERT_EQ(tracks[0].alarms.size(), 1U);
  EXPECT_EQ(tracks[0].alarms[0].first, offline.alarms[0].first);
  EXPECT_EQ(tracks[0].alarms[0].last, offline.alarms[0].last);
  EXPECT_EQ(judge_alarms(r, tracks).lane_changes[0].lead_s,
            judge_alarms(r, std::span(&offline, 1)).lane_changes[0].lead_s);
}

TEST(Alarms, SideOfFavoursTheLikelierSideAndKnowsNoneWithoutDirection) {
  EXPECT_EQ(side_of(0.3, 0.2), Side::kLeft);
  EXPECT_EQ(side_of(0.1, 0.5), Side::kRight);
  EXPECT_EQ(side_of(-1.0, -1.0), Side::kUnknown);  // the intent of a model without direction
  EXPECT_EQ(side_of(std::nan(""), 0.5), Side::kUnknown);
}

TEST(Alarms, AWarningNamesTheSideFavouredAtTheFirstFrameOfItsEpisode) {
  const Recording r = two_vehicles();  // vehicle 1 goes from lane 5 to lane 6: to its right
  const DecisionRule rule{0.6, 0.3, 1, 1};
  std::vector<float> p(996, 0.1F);
  for (int f = 440; f < 530; ++f) p[static_cast<std::size_t>(f - 5)] = 0.9F;
  std::vector<Side> sides(p.size(), Side::kLeft);  // later frames of the episode do not count
  sides[440 - 5] = Side::kRight;
  const AlarmTrack right = alarm_track(1, 5, p, rule, sides);
  ASSERT_EQ(right.alarm_sides.size(), 1U);
  EXPECT_EQ(right.alarm_sides[0], Side::kRight);
  AlarmReport report = judge_alarms(r, std::span(&right, 1));
  ASSERT_EQ(report.lane_changes.size(), 1U);
  EXPECT_EQ(report.lane_changes[0].side, Side::kRight);
  EXPECT_EQ(report.lane_changes[0].warned, Side::kRight);
  EXPECT_EQ(report.sided(), 1U);
  EXPECT_DOUBLE_EQ(report.side_accuracy(), 1.0);

  sides[440 - 5] = Side::kLeft;
  const AlarmTrack wrong = alarm_track(1, 5, p, rule, sides);
  report = judge_alarms(r, std::span(&wrong, 1));
  EXPECT_EQ(report.right_side(), 0U);
  EXPECT_DOUBLE_EQ(report.side_accuracy(), 0.0);

  const AlarmTrack undirected = alarm_track(1, 5, p, rule);
  report = judge_alarms(r, std::span(&undirected, 1));
  EXPECT_EQ(report.sided(), 0U);
  EXPECT_TRUE(std::isnan(report.side_accuracy()));

  // The live tracker names the same side from the same decisions.
  AlarmTracker live;
  for (std::size_t i = 0; i < p.size(); ++i) {
    live.add(1, 5 + static_cast<int>(i), p[i] >= 0.6F, sides[i]);
  }
  EXPECT_EQ(live.tracks()[0].alarm_sides, wrong.alarm_sides);
}

// The seconds to the crossing a warning estimates are the ones at the first frame of its episode,
// against the time from there to the crossing (frame 500: 2.4 s after frame 440).
TEST(Alarms, AWarningsTimeToTheCrossingIsJudgedAtTheFirstFrameOfItsEpisode) {
  const Recording r = two_vehicles();
  const DecisionRule rule{0.6, 0.3, 1, 1};
  std::vector<float> p(996, 0.1F);
  for (int f = 440; f < 530; ++f) p[static_cast<std::size_t>(f - 5)] = 0.9F;
  std::vector<float> seconds(p.size(), 9.0F);  // later frames of the episode do not count
  seconds[440 - 5] = 2.1F;
  const AlarmTrack offline = alarm_track(1, 5, p, rule, {}, seconds);
  AlarmReport report = judge_alarms(r, std::span(&offline, 1));
  ASSERT_EQ(report.lane_changes.size(), 1U);
  EXPECT_DOUBLE_EQ(report.lane_changes[0].until_crossing_s, 2.4);
  const std::vector<double> errors = report.time_errors_s();
  ASSERT_EQ(errors.size(), 1U);
  EXPECT_NEAR(errors[0], 0.3, 1e-6);
  EXPECT_EQ(alarm_report_json(report, 1)["time_to_crossing_error_s"]["lane_changes"], 1);

  AlarmTracker live;
  for (std::size_t i = 0; i < p.size(); ++i) {
    live.add(1, 5 + static_cast<int>(i), p[i] >= 0.6F, Side::kUnknown, seconds[i]);
  }
  EXPECT_EQ(live.tracks()[0].alarm_seconds, offline.alarm_seconds);

  // A model without the estimate: none judged.
  const AlarmTrack plain = alarm_track(1, 5, p, rule);
  report = judge_alarms(r, std::span(&plain, 1));
  EXPECT_TRUE(report.time_errors_s().empty());
  EXPECT_TRUE(alarm_report_json(report, 1)["time_to_crossing_error_s"].is_null());
}

TEST(Alarms, BootstrapIntervalsBracketTheEstimate) {
  AlarmReport report;
  for (int i = 0; i < 200; ++i) {
    report.lane_changes.push_back({1, i + 1, 500, i % 10 != 0, 1.0 + (i % 7) * 0.5});
    report.vehicles.push_back({1, i + 1, 0.01, i % 20 == 0 ? 1 : 0});
  }
  report.exposure_hours = 2.0;
  report.false_alarms = 10;
  const AlarmIntervals ci = bootstrap_intervals(report, 1, 500);
  EXPECT_LT(ci.recall.low, 0.9);
  EXPECT_GT(ci.recall.high, 0.9);
  EXPECT_GT(ci.recall.low, 0.8);
  EXPECT_LE(ci.median_lead_s.low, report.median_lead_s());
  EXPECT_GE(ci.median_lead_s.high, report.median_lead_s());
  EXPECT_LT(ci.false_alarms_per_hour.low, 5.0);
  EXPECT_GT(ci.false_alarms_per_hour.high, 5.0);
  const AlarmIntervals again = bootstrap_intervals(report, 1, 500);
  EXPECT_EQ(again.recall.low, ci.recall.low);  // deterministic for a seed
}

}  // namespace
}  // namespace lanecast::core
