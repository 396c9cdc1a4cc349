#include "service/inference/sensor_view.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace lanecast::service {

bool SensorView::applies_to(const std::string& preset) const {
  return enabled && std::find(presets.begin(), presets.end(), preset) != presets.end();
}

void apply_sensor_view(const SensorView& view, core::Scene& scene) {
  const double half_angle = view.field_of_view_deg * std::numbers::pi / 360.0;
  const double fwd = core::forward_sign(scene.driving_direction);
  for (auto& neighbour : scene.neighbours) {
    if (!neighbour) continue;
    const double ahead_m = (neighbour->x_m - scene.ego.x_m) * fwd;
    const double lateral_m = std::abs(neighbour->y_m - scene.ego.y_m);
    const bool visible = ahead_m > 0.0 && std::hypot(ahead_m, lateral_m) <= view.range_m &&
                         std::atan2(lateral_m, ahead_m) <= half_angle;
    if (!visible) neighbour.reset();
  }
}

}  // namespace lanecast::service
