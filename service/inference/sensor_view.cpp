#include "service/inference/sensor_view.hpp"

#include <algorithm>

namespace lanecast::service {

bool SensorView::applies_to(std::string_view preset, std::string_view trained) const {
  if (!enabled) return false;
  const auto listed = [](const std::vector<std::string>& names, std::string_view name) {
    return !name.empty() && std::find(names.begin(), names.end(), name) != names.end();
  };
  return listed(presets, preset) || listed(sensing, trained);
}

bool SensorView::applies_to(const core::Model& model) const {
  return applies_to(model.spec().preset, model.trained_sensing());
}

void apply_sensor_view(const SensorView& view, core::Scene& scene) {
  core::limit_to_sensor_view(view.range_m, view.field_of_view_deg, scene);
}

}  // namespace lanecast::service
