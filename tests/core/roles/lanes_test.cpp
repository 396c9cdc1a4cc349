#include "core/roles/lanes.hpp"

#include <gtest/gtest.h>

namespace lanecast::core {
namespace {

TEST(LaneGeometry, TwoPlusTwoLanesHaveHighdIds) {
  const LaneGeometry g({8.51, 12.59, 16.43}, {21.00, 24.96, 28.80});
  EXPECT_EQ(g.num_bands(), 7);
  EXPECT_EQ(g.lane_at(5.0), 1);
  EXPECT_EQ(g.lane_at(10.0), 2);
  EXPECT_EQ(g.lane_at(14.0), 3);
  EXPECT_EQ(g.lane_at(18.0), 4);
  EXPECT_EQ(g.lane_at(22.0), 5);
  EXPECT_EQ(g.lane_at(26.0), 6);
  EXPECT_EQ(g.lane_at(30.0), 7);
  for (int lane : {2, 3}) EXPECT_EQ(g.direction_of_lane(lane), 1);
  for (int lane : {5, 6}) EXPECT_EQ(g.direction_of_lane(lane), 2);
  for (int lane : {1, 4, 7}) EXPECT_FALSE(g.is_driving_lane(lane));
  EXPECT_EQ(g.lanes_per_direction(1), 2);
  EXPECT_EQ(g.lanes_per_direction(2), 2);
  EXPECT_NEAR(g.lane_width_m(2), 4.08, 1e-12);
  EXPECT_NEAR(g.lane_centre_y_m(5), 22.98, 1e-12);
  EXPECT_NEAR(g.marking_between_m(5, 6), 24.96, 1e-12);
}

TEST(LaneGeometry, LeftAndRightFollowEachDrivingDirection) {
  const LaneGeometry g({8.51, 12.59, 16.43}, {21.00, 24.96, 28.80});
  // Direction 1 moves towards -x: its left is +y (higher id). The right lane is the outer one.
  EXPECT_EQ(g.left_lane(2, 1), 3);
  EXPECT_EQ(g.right_lane(3, 1), 2);
  EXPECT_EQ(g.left_lane(3, 1), 0);  // the median is no lane
  EXPECT_EQ(g.right_lane(2, 1), 0);
  // Direction 2 moves towards +x: its left is -y (lower id).
  EXPECT_EQ(g.left_lane(6, 2), 5);
  EXPECT_EQ(g.right_lane(5, 2), 6);
  EXPECT_EQ(g.left_lane(5, 2), 0);
  EXPECT_EQ(g.right_lane(6, 2), 0);
  EXPECT_EQ(g.left_lane(5, 1), 0);  // lane 5 is not direction 1's
}

TEST(LaneGeometry, ThreePlusThreeLanesHaveHighdIds) {
  const LaneGeometry g({5.0, 9.0, 13.0, 17.0}, {21.0, 25.0, 29.0, 33.0});
  EXPECT_EQ(g.num_bands(), 9);
  for (int lane : {2, 3, 4}) EXPECT_EQ(g.direction_of_lane(lane), 1);
  for (int lane : {6, 7, 8}) EXPECT_EQ(g.direction_of_lane(lane), 2);
  EXPECT_EQ(g.direction_of_lane(5), 0);
  EXPECT_EQ(g.lanes_per_direction(1), 3);
  EXPECT_EQ(g.left_lane(3, 1), 4);
  EXPECT_EQ(g.left_lane(7, 2), 6);
  EXPECT_EQ(g.right_lane(7, 2), 8);
}

}  // namespace
}  // namespace lanecast::core
