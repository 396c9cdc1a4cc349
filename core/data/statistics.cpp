#include "core/data/statistics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace lanecast::core {

Percentiles percentiles(std::vector<double> values) {
  Percentiles p;
  p.count = values.size();
  if (values.empty()) {
    p.p10 = p.p50 = p.p90 = std::numeric_limits<double>::quiet_NaN();
    return p;
  }
  std::sort(values.begin(), values.end());
  auto at = [&](double q) {
    const double pos = q * static_cast<double>(values.size() - 1);
    const auto lo = static_cast<std::size_t>(std::floor(pos));
    const std::size_t hi = std::min(lo + 1, values.size() - 1);
    return values[lo] + (values[hi] - values[lo]) * (pos - static_cast<double>(lo));
  };
  p.p10 = at(0.1);
  p.p50 = at(0.5);
  p.p90 = at(0.9);
  return p;
}

DatasetStatistics compute_statistics(std::span<const Recording* const> recordings) {
  DatasetStatistics s;
  std::vector<double> car_speed, truck_speed, visible, min_thw;
  for (const Recording* r : recordings) {
    ++s.recordings;
    s.duration_s += r->meta.duration_s;
    for (const TrackMeta& t : r->tracks) {
      ++s.vehicles;
      const bool truck = t.vehicle_class == VehicleClass::kTruck;
      (truck ? s.trucks : s.cars)++;
      (t.driving_direction == 1 ? s.direction1 : s.direction2)++;
      (truck ? truck_speed : car_speed).push_back(t.mean_x_velocity_mps);
      visible.push_back(static_cast<double>(t.num_frames) / r->meta.frame_rate);
      if (t.min_thw_s > 0.0) min_thw.push_back(t.min_thw_s);
      s.lane_changes_declared += t.num_lane_changes;
      int changes = 0;
      const std::span<const TrackRow> rows = r->track_rows(t.id);
      for (std::size_t i = 0; i < rows.size(); ++i) {
        const TrackRow& row = rows[i];
        s.min_ax_mps2 = std::min(s.min_ax_mps2,
                                 row.x_acceleration_mps2 * (t.driving_direction == 1 ? -1.0 : 1.0));
        s.max_ax_mps2 = std::max(s.max_ax_mps2,
                                 row.x_acceleration_mps2 * (t.driving_direction == 1 ? -1.0 : 1.0));
        s.max_abs_ax_mps2 = std::max(s.max_abs_ax_mps2, std::abs(row.x_acceleration_mps2));
        s.max_abs_vy_mps = std::max(s.max_abs_vy_mps, std::abs(row.y_velocity_mps));
        if (i > 0 && row.lane_id != rows[i - 1].lane_id) ++changes;
      }
      s.lane_changes_found += changes;
      if (changes > 0) (truck ? s.trucks_changing : s.cars_changing)++;
    }
  }
  s.car_mean_speed_mps = percentiles(car_speed);
  s.truck_mean_speed_mps = percentiles(truck_speed);
  s.visible_time_s = percentiles(visible);
  s.min_thw_s = percentiles(min_thw);
  return s;
}

}  // namespace lanecast::core
