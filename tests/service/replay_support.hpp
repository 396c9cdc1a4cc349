// Turns a recording into the frame-by-frame samples a replay client publishes (test helper).
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "core/data/recording.hpp"
#include "core/features/features.hpp"
#include "core/model/model.hpp"
#include "service/session/reject_reason.hpp"

namespace lanecast::service::testing {

// A plausible car on lane 5 (driving towards +x at 30 m/s), for tests to vary.
VehicleSample car_sample(std::int32_t id, std::int64_t source_time_ns, double x_m, int lane_id = 5);

// Calls `on_frame(samples, ended)` for every frame in order: `ended` are the vehicles whose track
// ended in the previous frame (a replay unregisters them before the frame's samples).
void replay_frames(const core::Recording& recording,
                   const std::function<void(const std::vector<VehicleSample>&,
                                            const std::vector<std::int32_t>&)>& on_frame);

// The window of an ego that ends at `frame` (what an intent answers).
struct WindowEnd {
  std::int32_t ego_id = 0;
  std::int64_t frame = 0;
};

// The offline pipeline's P(change) for each of `windows`: encoded from `scenes`, predicted in
// batches (one window at a time would take most of a test's time in sanitizer builds). NaN for a
// window the recording does not have (its ego absent over some of its frames). `seconds`, when
// given, receives each window's seconds to the crossing (core::Model::seconds_to_crossing).
std::vector<float> offline_probabilities(const core::Model& model,
                                         const core::RecordingScenes& scenes,
                                         std::span<const WindowEnd> windows,
                                         std::vector<float>* seconds = nullptr);

}  // namespace lanecast::service::testing
