#include "clients/live_score.hpp"

#include <gtest/gtest.h>

namespace lanecast::clients {
namespace {

// One vehicle that changes lane at frame 200 (25 fps): frames within 0.5 s (12 frames) of it are
// positive, frames 125..275 (5 s before to 3 s after) otherwise unscored, the rest negative.
core::Recording one_lane_change() {
  core::Recording r;
  r.meta.frame_rate = 25;
  core::TrackMeta t;
  t.id = 1;
  t.initial_frame = 1;
  t.final_frame = 400;
  t.num_frames = 400;
  t.driving_direction = 2;
  r.tracks.push_back(t);
  for (int f = 1; f <= 400; ++f) {
    core::TrackRow row;
    row.id = 1;
    row.frame = f;
    row.lane_id = f < 200 ? 6 : 5;
    r.rows.push_back(row);
  }
  r.build_indexes();
  return r;
}

TEST(LiveScore, ScoresFramesAroundTheCrossingAndTheLaneKeepingOnes) {
  const core::Recording r = one_lane_change();
  LiveScore score(r, LiveScoreOptions{});
  score.add(1, 200, true);   // at the crossing: TP (also the paper's protocol)
  score.add(1, 190, false);  // within 0.5 s: FN
  score.add(1, 150, true);   // near but outside the tolerance: unscored
  score.add(1, 50, false);   // lane keeping: TN
  score.add(1, 60, true);    // lane keeping: FP
  score.add(1, 350, false);  // 6 s after: TN
  EXPECT_EQ(score.true_positives(), 1U);
  EXPECT_EQ(score.false_negatives(), 1U);
  EXPECT_EQ(score.unscored(), 1U);
  EXPECT_EQ(score.true_negatives(), 2U);
  EXPECT_EQ(score.false_positives(), 1U);
  EXPECT_DOUBLE_EQ(score.recall(), 0.5);
  EXPECT_DOUBLE_EQ(score.precision(), 0.5);
  EXPECT_DOUBLE_EQ(score.balanced_accuracy_at_crossing(), 0.5 * (1.0 + 2.0 / 3.0));
  EXPECT_EQ(score.lane_changes_detected(), 1U);
  // The first alarm in [f_lc - 3 s, f_lc + 0.5 s] was at frame 150: 2 s before the crossing.
  EXPECT_DOUBLE_EQ(score.median_lead_time_s(), 2.0);
}

}  // namespace
}  // namespace lanecast::clients
