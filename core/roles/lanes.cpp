#include "core/roles/lanes.hpp"

#include <algorithm>
#include <cassert>

namespace lanecast::core {

LaneGeometry::LaneGeometry(std::vector<double> upper_markings_m,
                           std::vector<double> lower_markings_m)
    : markings_(std::move(upper_markings_m)), num_upper_(static_cast<int>(markings_.size())) {
  markings_.insert(markings_.end(), lower_markings_m.begin(), lower_markings_m.end());
  assert(std::is_sorted(markings_.begin(), markings_.end()));
}

int LaneGeometry::lane_at(double y_m) const {
  // Band j (1-based) lies between markings j-1 and j.
  return static_cast<int>(std::upper_bound(markings_.begin(), markings_.end(), y_m) -
                          markings_.begin()) +
         1;
}

int LaneGeometry::direction_of_lane(int lane_id) const {
  const int k = static_cast<int>(markings_.size());
  if (lane_id >= 2 && lane_id <= num_upper_) return 1;
  if (lane_id >= num_upper_ + 2 && lane_id <= k) return 2;
  return 0;
}

int LaneGeometry::left_lane(int lane_id, int direction) const {
  if (direction_of_lane(lane_id) != direction) return 0;
  const int left = direction == 1 ? lane_id + 1 : lane_id - 1;
  return direction_of_lane(left) == direction ? left : 0;
}

int LaneGeometry::right_lane(int lane_id, int direction) const {
  if (direction_of_lane(lane_id) != direction) return 0;
  const int right = direction == 1 ? lane_id - 1 : lane_id + 1;
  return direction_of_lane(right) == direction ? right : 0;
}

double LaneGeometry::lane_centre_y_m(int lane_id) const {
  assert(is_driving_lane(lane_id));
  const auto j = static_cast<std::size_t>(lane_id);
  return (markings_[j - 2] + markings_[j - 1]) / 2.0;
}

double LaneGeometry::lane_width_m(int lane_id) const {
  assert(is_driving_lane(lane_id));
  const auto j = static_cast<std::size_t>(lane_id);
  return markings_[j - 1] - markings_[j - 2];
}

double LaneGeometry::marking_between_m(int lane_a, int lane_b) const {
  assert(lane_b == lane_a + 1 || lane_b == lane_a - 1);
  return markings_[static_cast<std::size_t>(std::min(lane_a, lane_b)) - 1];
}

int LaneGeometry::lanes_per_direction(int direction) const {
  return direction == 1 ? num_upper_ - 1 : static_cast<int>(markings_.size()) - num_upper_ - 1;
}

}  // namespace lanecast::core
