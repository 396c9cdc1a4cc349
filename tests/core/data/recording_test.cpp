#include "core/data/recording.hpp"

#include <gtest/gtest.h>

#include "tests/support/recording_builder.hpp"

namespace lanecast::core {
namespace {

TEST(Recording, FrameIndexListsExactlyTheVehiclesPresent) {
  testing::VehiclePlan a;
  a.first_frame = 1;
  a.last_frame = 10;
  testing::VehiclePlan b;
  b.first_frame = 5;
  b.last_frame = 20;
  b.start_x_m = 40;
  const Recording r = testing::build_recording({a, b});
  ASSERT_EQ(r.num_frames(), 20);
  EXPECT_EQ(r.frame_row_indexes(1).size(), 1U);
  EXPECT_EQ(r.frame_row_indexes(5).size(), 2U);
  EXPECT_EQ(r.frame_row_indexes(10).size(), 2U);
  EXPECT_EQ(r.frame_row_indexes(11).size(), 1U);
  EXPECT_TRUE(r.frame_row_indexes(0).empty());
  EXPECT_TRUE(r.frame_row_indexes(21).empty());
  for (int f = 1; f <= 20; ++f) {
    for (std::uint32_t i : r.frame_row_indexes(f)) EXPECT_EQ(r.rows[i].frame, f);
  }
  ASSERT_NE(r.row_at(2, 7), nullptr);
  EXPECT_EQ(r.row_at(2, 7)->frame, 7);
  EXPECT_EQ(r.row_at(2, 7)->id, 2);
  EXPECT_EQ(r.row_at(2, 4), nullptr);
  EXPECT_EQ(r.track_rows(2).size(), 16U);
  EXPECT_EQ(r.track_rows(2).front().frame, 5);
}

}  // namespace
}  // namespace lanecast::core
