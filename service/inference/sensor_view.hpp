// What an ego's on-board sensors would see: neighbours ahead within a range and a field of view.
// Applied to the Scenes of models whose preset is listed (the paper's ACC), so ACC and CACC can be
// compared live on the same traffic.
#pragma once

#include <string>
#include <vector>

#include "core/features/features.hpp"

namespace lanecast::service {

struct SensorView {
  bool enabled = false;
  double range_m = 150.0;
  double field_of_view_deg = 20.0;             // full opening angle, centred on the ego's heading
  std::vector<std::string> presets = {"acc"};  // the feature presets it applies to
  bool applies_to(const std::string& preset) const;
};

// Removes the neighbours of `scene` the sensors would not see.
void apply_sensor_view(const SensorView& view, core::Scene& scene);

}  // namespace lanecast::service
