// Lane geometry from a recording's lane markings, with highD's lane ids: one id per band between
// consecutive markings, counted over both carriageways from the top (y grows downwards).
// 2+2 lanes: upper lanes 2,3, lower 5,6; 3+3 lanes: upper 2,3,4, lower 6,7,8.
#pragma once

#include <vector>

#include "core/data/recording.hpp"

namespace lanecast::core {

class LaneGeometry {
 public:
  LaneGeometry() = default;
  // Markings in y, ascending, of the upper and the lower carriageway.
  LaneGeometry(std::vector<double> upper_markings_m, std::vector<double> lower_markings_m);
  explicit LaneGeometry(const RecordingMeta& meta)
      : LaneGeometry(meta.upper_lane_markings_m, meta.lower_lane_markings_m) {}

  // Number of bands (lane ids run 1..num_bands()).
  int num_bands() const { return static_cast<int>(markings_.size()) + 1; }
  // The band whose markings enclose `y_m`.
  int lane_at(double y_m) const;
  // 1 for the upper carriageway's lanes, 2 for the lower's, 0 for bands without traffic.
  int direction_of_lane(int lane_id) const;
  bool is_driving_lane(int lane_id) const { return direction_of_lane(lane_id) != 0; }
  // The driving lane to the driver's left/right of `lane_id` for a vehicle moving in `direction`,
  // or 0 when there is none. Direction 1 moves towards -x, so its left is +y (a higher lane id).
  int left_lane(int lane_id, int direction) const;
  int right_lane(int lane_id, int direction) const;
  // Lateral centre and width of a driving lane.
  double lane_centre_y_m(int lane_id) const;
  double lane_width_m(int lane_id) const;
  // y of the marking between lanes a and b (adjacent bands).
  double marking_between_m(int lane_a, int lane_b) const;
  int lanes_per_direction(int direction) const;

 private:
  std::vector<double> markings_;  // upper then lower, ascending
  int num_upper_ = 0;             // number of upper markings
};

}  // namespace lanecast::core
