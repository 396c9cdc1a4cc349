// Turns a recording into the frame-by-frame samples a replay client publishes (test helper).
#pragma once

#include <functional>
#include <vector>

#include "core/data/recording.hpp"
#include "service/session/sample.hpp"

namespace lanecast::service::testing {

// A plausible car on lane 5 (driving towards +x at 30 m/s), for tests to vary.
VehicleSample car_sample(std::int32_t id, std::int64_t source_time_ns, double x_m, int lane_id = 5);

// Calls `on_frame(samples, ended)` for every frame in order: `ended` are the vehicles whose track
// ended in the previous frame (a replay unregisters them before the frame's samples).
void replay_frames(const core::Recording& recording,
                   const std::function<void(const std::vector<VehicleSample>&,
                                            const std::vector<std::int32_t>&)>& on_frame);

}  // namespace lanecast::service::testing
