#include "tests/support/recording_builder.hpp"

#include <algorithm>
#include <cmath>

#include "core/roles/lanes.hpp"
#include "core/roles/roles.hpp"

namespace lanecast::testing {

namespace {
double round2(double v) { return std::round(v * 100.0) / 100.0; }
}  // namespace

core::Recording build_recording(const std::vector<VehiclePlan>& plans, int id, int num_frames) {
  core::Recording r;
  r.meta.id = id;
  r.meta.frame_rate = 25;
  r.meta.location_id = 1;
  r.meta.month = "12.2026";
  r.meta.week_day = "Mon";
  r.meta.start_time = "08:00";
  r.meta.upper_lane_markings_m = {8.51, 12.59, 16.43};
  r.meta.lower_lane_markings_m = {21.00, 24.96, 28.80};
  const core::LaneGeometry lanes(r.meta);
  const double dt = 1.0 / r.meta.frame_rate;

  int last = num_frames;
  for (const VehiclePlan& p : plans) last = std::max(last, p.last_frame);
  r.meta.duration_s = last / 25.0;

  int vid = 0;
  for (const VehiclePlan& p : plans) {
    ++vid;
    core::TrackMeta t;
    t.id = vid;
    t.width_m = p.length_m;
    t.height_m = p.width_m;
    t.initial_frame = p.first_frame;
    t.final_frame = p.last_frame;
    t.num_frames = p.last_frame - p.first_frame + 1;
    t.vehicle_class = p.vehicle_class;
    t.driving_direction = p.direction;
    t.min_x_velocity_mps = t.max_x_velocity_mps = t.mean_x_velocity_mps = round2(p.speed_mps);
    t.traveled_distance_m = round2(p.speed_mps * (t.num_frames - 1) * dt);
    t.num_lane_changes = p.change_frame > 0 ? 1 : 0;
    r.tracks.push_back(t);
    (p.vehicle_class == core::VehicleClass::kTruck ? r.meta.num_trucks : r.meta.num_cars)++;

    const double sign = p.direction == 1 ? -1.0 : 1.0;
    const double y0 = lanes.lane_centre_y_m(p.lane);
    const double y1 = p.change_frame > 0 ? lanes.lane_centre_y_m(p.to_lane) : y0;
    const double half = p.change_duration_s / 2.0;
    auto lateral = [&](double t_s) {  // minimum-jerk from y0 to y1, crossing at change_frame
      if (p.change_frame == 0) return y0;
      const double tc = (p.change_frame - 0.5 - p.first_frame) * dt;
      const double tau = std::clamp((t_s - (tc - half)) / p.change_duration_s, 0.0, 1.0);
      return y0 +
             (y1 - y0) * (10 * std::pow(tau, 3) - 15 * std::pow(tau, 4) + 6 * std::pow(tau, 5));
    };
    for (int f = p.first_frame; f <= p.last_frame; ++f) {
      const double ts = (f - p.first_frame) * dt;
      core::TrackRow row;
      row.frame = f;
      row.id = vid;
      const double cx = p.start_x_m + sign * p.speed_mps * ts;
      const double cy = lateral(ts);
      row.width_m = round2(p.length_m);
      row.height_m = round2(p.width_m);
      row.x_m = round2(cx - p.length_m / 2.0);
      row.y_m = round2(cy - p.width_m / 2.0);
      row.x_velocity_mps = round2(sign * p.speed_mps);
      row.y_velocity_mps = round2((lateral(ts + dt) - lateral(ts - dt)) / (2 * dt));
      row.lane_id = p.change_frame > 0 && f >= p.change_frame ? p.to_lane : p.lane;
      r.rows.push_back(row);
    }
  }
  r.meta.num_vehicles = static_cast<int>(r.tracks.size());
  r.build_indexes();
  for (int f = 1; f <= r.num_frames(); ++f) {
    const auto rows = r.frame_row_indexes(f);
    const auto ids = core::compute_roles_in_frame(r, f);
    for (std::size_t i = 0; i < rows.size(); ++i)
      core::set_recorded_neighbours(r.rows[rows[i]], ids[i]);
  }
  return r;
}

}  // namespace lanecast::testing
