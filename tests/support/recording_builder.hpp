// Hand-built highD recordings for tests: vehicles with constant speed in a lane, optionally one
// lane change, written through the same types the loader fills. Neighbour ids come from
// compute_roles, values are rounded to highD's two decimals.
#pragma once

#include <vector>

#include "core/data/recording.hpp"

namespace lanecast::testing {

struct VehiclePlan {
  int first_frame = 1;
  int last_frame = 100;
  int direction = 2;        // 1: towards -x (upper carriageway), 2: towards +x
  int lane = 5;             // highD lane id at first_frame
  double start_x_m = 0.0;   // box centre at first_frame
  double speed_mps = 30.0;  // in the driving direction
  double length_m = 4.5;
  double width_m = 1.9;
  core::VehicleClass vehicle_class = core::VehicleClass::kCar;
  int change_frame = 0;  // first frame in to_lane (0: no lane change)
  int to_lane = 0;
  double change_duration_s = 4.0;  // lateral motion centred on change_frame
};

// A 2+2 recording (upper lanes 2,3; lower lanes 5,6), 25 frames/s.
core::Recording build_recording(const std::vector<VehiclePlan>& plans, int id = 1,
                                int num_frames = 0);

}  // namespace lanecast::testing
