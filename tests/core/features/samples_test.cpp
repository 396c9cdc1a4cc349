#include "core/features/samples.hpp"

#include <gtest/gtest.h>

#include <set>

#include "tests/support/recording_builder.hpp"

namespace lanecast::core {
namespace {

using testing::VehiclePlan;

// Lower carriageway (lanes 5, 6); `changers` vehicles change from 5 to 6 (a right change in
// direction 2), the rest keep their lane.
Recording traffic(int id, int changers, int keepers) {
  std::vector<VehiclePlan> plans;
  for (int i = 0; i < changers; ++i) {
    VehiclePlan p;
    p.first_frame = 1 + 40 * i;
    p.last_frame = p.first_frame + 300;
    p.start_x_m = 0;
    p.change_frame = p.first_frame + 150;
    p.to_lane = 6;
    plans.push_back(p);
  }
  for (int i = 0; i < keepers; ++i) {
    VehiclePlan p;
    p.first_frame = 1 + 30 * i;
    p.last_frame = p.first_frame + 400;
    p.lane = 5 + i % 2;
    p.start_x_m = -60.0 - 10 * (i % 3);
    plans.push_back(p);
  }
  return testing::build_recording(plans, id);
}

SampleOptions options(std::string_view preset = "cacc") {
  SampleOptions o;
  o.spec = *feature_preset(preset);
  return o;
}

TEST(Samples, FindsLaneChangesWithTheirDirection) {
  const Recording r = traffic(1, 2, 1);
  const std::vector<LaneChange> lcs = find_lane_changes(r);
  ASSERT_EQ(lcs.size(), 2U);
  EXPECT_EQ(lcs[0].vehicle_id, 1);
  EXPECT_EQ(lcs[0].frame, 151);
  EXPECT_EQ(lcs[0].from_lane, 5);
  EXPECT_EQ(lcs[0].to_lane, 6);
  EXPECT_EQ(lcs[0].manoeuvre, Manoeuvre::kRight);
  EXPECT_EQ(manoeuvre_of(3, 2, 1), Manoeuvre::kRight);  // direction 1: right decreases the id
  EXPECT_EQ(manoeuvre_of(2, 3, 1), Manoeuvre::kLeft);
  EXPECT_EQ(manoeuvre_of(6, 5, 2), Manoeuvre::kLeft);
}

TEST(Samples, LaneChangeWindowsEndAtTheCrossingOrBeforeIt) {
  const Recording r = traffic(1, 1, 6);
  SampleOptions o = options();
  Result<SampleSet> s = extract_samples(r, o);
  ASSERT_TRUE(s) << s.status().message();
  ASSERT_EQ(s->count_label(1), 1U);
  EXPECT_EQ(s->info[0].end_frame, 151);  // the window includes f_lc (Eq. 2, t = f_lc)
  EXPECT_EQ(s->info[0].lane_change_frame, 151);
  EXPECT_EQ(s->info[0].manoeuvre, Manoeuvre::kRight);
  EXPECT_EQ(s->row_size(), 120U);

  o.spec.window_end = WindowEnd::kBeforeCrossing;
  EXPECT_EQ(extract_samples(r, o)->info[0].end_frame, 150);
  o.spec.horizon_s = 1.0;
  EXPECT_EQ(extract_samples(r, o)->info[0].end_frame, 125);
  o.spec.horizon_s = 7.0;  // the window would start before the track
  EXPECT_EQ(extract_samples(r, o)->count_label(1), 0U);

  // The features are those of the window's frames.
  const RecordingScenes scenes(r, RoleSource::kRecorded);
  std::vector<float> window(120);
  ASSERT_TRUE(scenes.encode_window(s->spec, 1, 151, window));
  EXPECT_EQ(std::vector<float>(s->row(0), s->row(0) + 120), window);
}

TEST(Samples, LaneKeepingWindowsAreBalancedAndClearOfLaneChanges) {
  const Recording r = traffic(1, 3, 8);
  const SampleOptions o = options();
  Result<SampleSet> s = extract_samples(r, o);
  ASSERT_TRUE(s) << s.status().message();
  EXPECT_EQ(s->count_label(1), 3U);
  EXPECT_EQ(s->count_label(0), 3U);
  std::set<int> keep_vehicles;
  for (const SampleInfo& info : s->info) {
    if (info.label == 1) continue;
    keep_vehicles.insert(info.vehicle_id);
    const TrackMeta& t = r.track(info.vehicle_id);
    const int lane = r.row_at(info.vehicle_id, info.end_frame)->lane_id;
    // In one lane from the window's start to 5 s after its end, all in view.
    ASSERT_LE(info.end_frame + 125, t.final_frame);
    for (int f = info.end_frame - 4; f <= info.end_frame + 125; ++f) {
      EXPECT_EQ(r.row_at(info.vehicle_id, f)->lane_id, lane);
    }
  }
  EXPECT_EQ(keep_vehicles.size(), 3U);  // distinct vehicles first
}

TEST(Samples, NaturalRatioTakesEveryLaneKeepingWindowOnTheStride) {
  const Recording r = traffic(1, 1, 4);
  SampleOptions o = options("acc");
  o.keep_stride_frames = 25;
  Result<SampleSet> s = extract_samples(r, o);
  ASSERT_TRUE(s);
  EXPECT_GT(s->count_label(0), 20U * s->count_label(1));
  for (const SampleInfo& info : s->info) {
    if (info.label == 0) {
      EXPECT_EQ(info.end_frame % 25, 0);
    }
  }
}

// Every window on the stride, labelled by whether the crossing comes within the horizon, except
// just after a crossing and near the end of a track with no crossing ahead.
TEST(Samples, EarlyWarningWindowsAreLabelledByTheTimeToTheCrossing) {
  const Recording r = traffic(1, 2, 2);  // crossings at frames 151 and 191; 25 frames a second
  SampleOptions o = options("acc");
  o.spec.frame_stride = 10;  // 41 frames of history
  o.warning_horizon_s = 2.0;
  o.keep_stride_frames = 10;
  Result<SampleSet> s = extract_samples(r, o);
  ASSERT_TRUE(s) << s.status().message();
  std::set<std::pair<int, int>> ends;
  for (const SampleInfo& info : s->info) {
    const TrackMeta& track = r.track(info.vehicle_id);
    EXPECT_EQ(info.end_frame % 10, 0);
    EXPECT_GE(info.end_frame, track.initial_frame + o.spec.span_frames() - 1);
    const bool changer = info.vehicle_id <= 2;
    const int crossing = changer ? track.initial_frame + 150 : 0;
    EXPECT_EQ(info.label, changer && info.end_frame < crossing && crossing - info.end_frame <= 50)
        << info.vehicle_id << " " << info.end_frame;
    if (changer) {
      EXPECT_FALSE(info.end_frame >= crossing && info.end_frame - crossing <= 25);
    } else {
      EXPECT_LE(info.end_frame, track.final_frame - 50);
    }
    ends.insert({info.vehicle_id, info.end_frame});
  }
  EXPECT_EQ(s->count_label(1), 10U);  // 5 windows before each crossing
  // Padded, each track's windows start at its first frame on the stride; the rest are the same.
  o.spec.pad_history = true;
  Result<SampleSet> padded = extract_samples(r, o);
  ASSERT_TRUE(padded) << padded.status().message();
  std::size_t early = 0;
  for (const SampleInfo& info : padded->info) {
    const TrackMeta& track = r.track(info.vehicle_id);
    EXPECT_GE(info.end_frame, track.initial_frame);
    if (info.end_frame < track.initial_frame + o.spec.span_frames() - 1) {
      ++early;
    } else {
      EXPECT_TRUE(ends.count({info.vehicle_id, info.end_frame})) << info.end_frame;
    }
  }
  EXPECT_EQ(padded->info.size(), s->info.size() + early);
  EXPECT_GT(early, 0U);
}

TEST(Samples, SameSeedSameSamplesOtherSeedOtherKeepingWindows) {
  const Recording r = traffic(1, 4, 10);
  SampleOptions o = options();
  const SampleSet a = *extract_samples(r, o);
  const SampleSet b = *extract_samples(r, o);
  EXPECT_EQ(a.features, b.features);
  o.seed = 2;
  const SampleSet c = *extract_samples(r, o);
  std::vector<int> frames_a;
  std::vector<int> frames_c;
  for (const SampleInfo& i : a.info) frames_a.push_back(i.vehicle_id * 10000 + i.end_frame);
  for (const SampleInfo& i : c.info) frames_c.push_back(i.vehicle_id * 10000 + i.end_frame);
  EXPECT_NE(frames_a, frames_c);
}

TEST(Samples, ComputedRolesGiveTheSameSamplesAsRecordedOnes) {
  const Recording r = traffic(1, 3, 8);
  SampleOptions o = options();
  const SampleSet recorded = *extract_samples(r, o);
  o.roles = RoleSource::kComputed;
  const SampleSet computed = *extract_samples(r, o);
  EXPECT_EQ(recorded.features, computed.features);
}

TEST(Samples, SplitsByRecordingKeepRecordingsWhole) {
  std::vector<Recording> recordings;
  for (int id = 1; id <= 6; ++id) recordings.push_back(traffic(id, 2, 4));
  std::vector<const Recording*> ptrs;
  for (const Recording& r : recordings) ptrs.push_back(&r);
  const SampleSet all = *extract_samples(ptrs, options());
  SplitOptions so;
  Result<Split> split = split_samples(all, so);
  ASSERT_TRUE(split) << split.status().message();
  EXPECT_EQ(split->test_recordings.size(), 1U);
  EXPECT_EQ(split->validation_recordings.size(), 1U);
  EXPECT_EQ(split->train_recordings.size(), 4U);
  EXPECT_EQ(split->train.size() + split->validation.size() + split->test.size(), all.size());
  const std::set<int> test(split->test_recordings.begin(), split->test_recordings.end());
  for (std::size_t i : split->test) EXPECT_TRUE(test.count(all.info[i].recording_id));
  for (std::size_t i : split->train) EXPECT_FALSE(test.count(all.info[i].recording_id));

  so.kind = SplitKind::kRandom;
  Result<Split> random = split_samples(all, so);
  ASSERT_TRUE(random);
  std::set<std::size_t> seen(random->train.begin(), random->train.end());
  seen.insert(random->validation.begin(), random->validation.end());
  seen.insert(random->test.begin(), random->test.end());
  EXPECT_EQ(seen.size(), all.size());

  const SampleSet two = *extract_samples({ptrs[0], ptrs[1]}, options());
  so.kind = SplitKind::kRecording;
  const Result<Split> too_few = split_samples(two, so);
  ASSERT_FALSE(too_few);
  EXPECT_NE(too_few.status().message().find("got 2 recording(s), need at least 3"),
            std::string::npos);
  so.train = 0.9;
  EXPECT_FALSE(split_samples(all, so));
}

TEST(Samples, ErrorsWhenNoLaneChangeFits) {
  const Recording r = traffic(1, 0, 5);
  const Recording* ptr = &r;
  const Result<SampleSet> s = extract_samples({ptr}, options());
  ASSERT_FALSE(s);
  EXPECT_EQ(s.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(s.status().message().find("no lane change"), std::string::npos);
}

TEST(Samples, CsvExportHasAHeaderAndOneLinePerSample) {
  const Recording r = traffic(3, 1, 4);
  const SampleSet s = *extract_samples(r, options("acc"));
  const std::string csv = format_samples_csv(s);
  EXPECT_EQ(csv.substr(0, csv.find('\n')).substr(0, 82),
            "label,recording,vehicle,end_frame,lane_change_frame,manoeuvre,t-4.LP.dp,t-4.LP.dv,");
  EXPECT_EQ(static_cast<std::size_t>(std::count(csv.begin(), csv.end(), '\n')), s.size() + 1);
  const std::string first = csv.substr(csv.find('\n') + 1, 24);
  EXPECT_EQ(first.substr(0, 18), "1,3,1,151,151,righ");
}

}  // namespace
}  // namespace lanecast::core
