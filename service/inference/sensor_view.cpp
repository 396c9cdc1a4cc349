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
  return applies_to(model.spec().preset, trained_sensing(model));
}

// Looked up per batch: the keys are compared in place, nothing is allocated.
std::string_view trained_sensing(const core::Model& model) {
  const nlohmann::json& provenance = model.definition().provenance;
  const auto sensing = provenance.find("sensing");
  if (sensing == provenance.end() || !sensing->is_object()) return {};
  const auto profile = sensing->find("profile");
  if (profile == sensing->end() || !profile->is_string()) return {};
  return profile->get_ref<const std::string&>();
}

void apply_sensor_view(const SensorView& view, core::Scene& scene) {
  core::limit_to_sensor_view(view.range_m, view.field_of_view_deg, scene);
}

}  // namespace lanecast::service
