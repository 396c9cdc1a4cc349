#include "core/features/features.hpp"

#include <gtest/gtest.h>

#include <array>

#include "tests/support/recording_builder.hpp"

namespace lanecast::core {
namespace {

Scene two_vehicle_scene(int direction) {
  Scene s;
  s.driving_direction = direction;
  s.ego = {100.0, 20.0, 30.0, 0.5, 1.0, -0.2};
  s.lane_offset_m = 0.3;
  s.neighbours[static_cast<std::size_t>(Role::kPV)] = Kinematics{130.0, 21.0, 27.0, 0.0, -0.5, 0.1};
  return s;
}

TEST(Features, ManhattanDifferencesAsInTheSeedsEquationOne) {
  const FeatureSpec spec = *feature_preset("cacc");
  std::vector<float> out(24);
  encode_scene(spec, two_vehicle_scene(2), out);
  // PV is the third role (LA, LP, PV, ...): dp = |30| + |1|, dv = |-3| + |-0.5|, da = 1.5 + 0.3.
  EXPECT_FLOAT_EQ(out[6], 31.0F);
  EXPECT_FLOAT_EQ(out[7], 3.5F);
  EXPECT_FLOAT_EQ(out[8], 1.8F);
  // Absent neighbours are zeros, as in the paper.
  for (std::size_t i = 0; i < 24; ++i) {
    if (i < 6 || i > 8) {
      EXPECT_EQ(out[i], 0.0F) << i;
    }
  }
}

TEST(Features, SignedDeltasAreInTheDriversFrameInBothDirections) {
  FeatureSpec spec;
  spec.roles = {Role::kPV};
  spec.quantities = {Quantity::kDx, Quantity::kDy, Quantity::kDvx, Quantity::kDvy};
  spec.ego_quantities = {EgoQuantity::kLaneOffset, EgoQuantity::kVy, EgoQuantity::kAy};
  std::vector<float> out(7);
  encode_scene(spec, two_vehicle_scene(2), out);
  // Direction 2 drives towards +x; its left is -y.
  EXPECT_FLOAT_EQ(out[0], 30.0F);
  EXPECT_FLOAT_EQ(out[1], -1.0F);
  EXPECT_FLOAT_EQ(out[2], -3.0F);
  EXPECT_FLOAT_EQ(out[3], 0.5F);
  EXPECT_FLOAT_EQ(out[4], 0.3F);   // lane offset is already in the driver's frame
  EXPECT_FLOAT_EQ(out[5], -0.5F);  // vy = +0.5 in image axes is to the right in direction 2
  EXPECT_FLOAT_EQ(out[6], 0.2F);

  // The mirror image in direction 1 (towards -x, left = +y) encodes the same numbers.
  Scene mirrored = two_vehicle_scene(1);
  auto mirror = [](Kinematics k) {
    return Kinematics{-k.x_m, -k.y_m, -k.vx_mps, -k.vy_mps, -k.ax_mps2, -k.ay_mps2};
  };
  mirrored.ego = mirror(mirrored.ego);
  mirrored.neighbours[static_cast<std::size_t>(Role::kPV)] =
      mirror(*mirrored.neighbours[static_cast<std::size_t>(Role::kPV)]);
  std::vector<float> out1(7);
  encode_scene(spec, mirrored, out1);
  EXPECT_EQ(out, out1);
}

TEST(Features, TheIndicatorIsSignedToTheDriversLeftAndKnownOnlyWhenReported) {
  FeatureSpec spec;
  spec.ego_quantities = {EgoQuantity::kIndicator, EgoQuantity::kIndicatorKnown};
  EXPECT_EQ(spec.feature_names(),
            (std::vector<std::string>{"ego.indicator", "ego.indicator_known"}));
  Scene scene = two_vehicle_scene(1);
  std::vector<float> out(2);
  const std::pair<Indicator, std::vector<float>> cases[] = {
      {Indicator::kUnknown, {0.0F, 0.0F}},
      {Indicator::kOff, {0.0F, 1.0F}},
      {Indicator::kLeft, {1.0F, 1.0F}},
      {Indicator::kRight, {-1.0F, 1.0F}},
  };
  for (const auto& [indicator, expected] : cases) {
    scene.indicator = indicator;
    encode_scene(spec, scene, out);
    EXPECT_EQ(out, expected) << static_cast<int>(indicator);
  }
}

TEST(Features, TheIndicatorsTimeOnCountsFramesSinceItCameOnAndIsCapped) {
  testing::VehiclePlan ego;
  ego.last_frame = 400;
  Recording r = testing::build_recording({ego});
  for (TrackRow& row : r.rows) {
    row.indicator = static_cast<int>(row.frame >= 20 && row.frame < 60    ? Indicator::kRight
                                     : row.frame >= 60 && row.frame < 400 ? Indicator::kLeft
                                                                          : Indicator::kOff);
  }
  const RecordingScenes scenes(r, RoleSource::kRecorded);
  FeatureSpec spec;
  spec.ego_quantities = {EgoQuantity::kIndicatorTime};
  std::vector<float> out(1);
  const std::pair<int, float> cases[] = {{10, 0.0F}, {20, -0.0F},  {45, -1.0F}, {60, 0.0F},
                                         {85, 1.0F}, {399, 10.0F}, {400, 0.0F}};
  for (const auto& [frame, expected] : cases) {
    encode_scene(spec, scenes.scene(1, frame), out);
    EXPECT_FLOAT_EQ(out[0], expected) << "frame " << frame;
  }
}

TEST(Features, MaskEncodingAddsAPresenceFlagPerRole) {
  FeatureSpec spec = *feature_preset("acc");
  spec.missing = MissingEncoding::kMask;
  std::vector<float> out(9);
  encode_scene(spec, two_vehicle_scene(2), out);
  EXPECT_EQ(out, (std::vector<float>{0, 0, 0, 31, 3.5, 1, 0, 0, 0}));
}

// Vehicle 1 at x = 100 m and vehicle 2 40 m ahead of it in lane 6, until `front_last_frame`.
Recording ego_and_front(int front_last_frame = 100) {
  testing::VehiclePlan ego;
  ego.start_x_m = 100;
  ego.lane = 6;
  testing::VehiclePlan front;
  front.start_x_m = 140;
  front.lane = 6;
  front.last_frame = front_last_frame;
  return testing::build_recording({ego, front});
}

TEST(Features, WindowsFromARecordingUseTheNeighboursOfEachFrame) {
  const Recording r = ego_and_front(3);  // the front vehicle leaves after frame 3
  const FeatureSpec spec = *feature_preset("acc");
  for (RoleSource source : {RoleSource::kRecorded, RoleSource::kComputed}) {
    const RecordingScenes scenes(r, source);
    std::vector<float> window(30);
    ASSERT_TRUE(scenes.encode_window(spec, 1, 5, window));
    // Frames 1..5: PV (feature 2 of each 6) present in frames 1..3 only.
    for (int t = 0; t < 5; ++t) {
      const float dp = window[static_cast<std::size_t>(t * 6 + 2)];
      if (t < 3) {
        EXPECT_NEAR(dp, 40.0F, 0.02F) << t;
      } else {
        EXPECT_EQ(dp, 0.0F) << t;
      }
    }
    EXPECT_FALSE(scenes.encode_window(spec, 1, 4, window));  // starts before the track
    EXPECT_FALSE(scenes.encode_window(spec, 2, 6, window));  // ends after it
  }
}

// With pad_history a window reaching back before the track repeats its first frame: the frames
// it has are those of the unpadded window that ends there.
TEST(Features, APaddedWindowRepeatsTheFirstFrameForTheFramesBeforeIt) {
  const Recording r = ego_and_front();
  FeatureSpec spec = *feature_preset("acc");
  spec.frame_stride = 2;  // frames end-8, end-6, ..., end
  const RecordingScenes scenes(r, RoleSource::kRecorded);
  std::vector<float> padded(30);
  EXPECT_FALSE(scenes.encode_window(spec, 1, 4, padded));
  spec.pad_history = true;
  ASSERT_TRUE(scenes.encode_window(spec, 1, 4, padded));  // frames 1, 1, 1, 2, 4 (from 1)
  std::vector<float> scene(6);
  const std::array<int, 5> frames = {1, 1, 1, 2, 4};
  for (std::size_t t = 0; t < frames.size(); ++t) {
    encode_scene(spec, scenes.scene(1, frames[t]), scene);
    EXPECT_EQ(std::vector<float>(padded.begin() + static_cast<std::ptrdiff_t>(t * 6),
                                 padded.begin() + static_cast<std::ptrdiff_t>(t * 6 + 6)),
              scene)
        << t;
  }
  EXPECT_FALSE(scenes.encode_window(spec, 1, 0, padded));  // before the track
  std::vector<float> full(30);
  ASSERT_TRUE(scenes.encode_window(spec, 1, 9, padded));  // its span fits: no padding
  spec.pad_history = false;
  ASSERT_TRUE(scenes.encode_window(spec, 1, 9, full));
  EXPECT_EQ(padded, full);
}

TEST(Features, LaneOffsetIsPositiveToTheDriversLeft) {
  const LaneGeometry g({8.51, 12.59, 16.43}, {21.00, 24.96, 28.80});
  // Lane 5 (direction 2) is centred at 22.98; its left is -y.
  EXPECT_NEAR(lane_offset_left_m(g, 5, 22.48, 2), 0.5, 1e-9);
  // Lane 2 (direction 1) is centred at 10.55; its left is +y.
  EXPECT_NEAR(lane_offset_left_m(g, 2, 11.05, 1), 0.5, 1e-9);
}

}  // namespace
}  // namespace lanecast::core
