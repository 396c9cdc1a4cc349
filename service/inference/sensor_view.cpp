#include "service/inference/sensor_view.hpp"

#include <algorithm>

namespace lanecast::service {

bool SensorView::applies_to(const std::string& preset) const {
  return enabled && std::find(presets.begin(), presets.end(), preset) != presets.end();
}

void apply_sensor_view(const SensorView& view, core::Scene& scene) {
  core::limit_to_sensor_view(view.range_m, view.field_of_view_deg, scene);
}

}  // namespace lanecast::service
