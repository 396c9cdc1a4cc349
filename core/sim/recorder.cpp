#include "core/sim/recorder.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <unordered_map>

#include "core/roles/roles.hpp"

namespace lanecast::core {

namespace {
double round2(double v) {
  const double r = std::round(v * 100.0) / 100.0;
  return r == 0.0 ? 0.0 : r;  // no "-0.00"
}
}  // namespace

Status RecordingPlan::validate() const {
  LANECAST_RETURN_IF_ERROR(simulation.validate());
  if (recording_id < 1 || recording_id > 9999) {
    return Status::invalid_argument("recording id: expected 1..9999, got " +
                                    std::to_string(recording_id));
  }
  if (!(minutes > 0.0) || minutes > 240.0) {
    return Status::invalid_argument("minutes: expected a duration in (0, 240], got " +
                                    std::to_string(minutes));
  }
  if (!(warmup_s >= 0.0) || warmup_s > 3600.0) {
    return Status::invalid_argument("warm-up: expected 0..3600 s, got " + std::to_string(warmup_s));
  }
  return Status::ok();
}

RecordingPlan default_recording_plan(int id, std::uint64_t seed) {
  return location_recording_plan(id, (id - 1) % kSimulatedLocations + 1, seed);
}

RecordingPlan location_recording_plan(int id, int location, std::uint64_t seed) {
  struct Location {
    int lanes;
    double flow;
    double limit_mps;
    double truck_share;
  };
  static constexpr std::array<Location, kSimulatedLocations> kLocations = {{
      {3, 2300.0, -1.0, 0.16},
      {2, 1700.0, -1.0, 0.18},
      {3, 2400.0, 120.0 / 3.6, 0.15},
      {2, 1500.0, -1.0, 0.20},
      {3, 2000.0, -1.0, 0.17},
      {2, 1900.0, 130.0 / 3.6, 0.17},
  }};
  const Location& l = kLocations[static_cast<std::size_t>(location - 1)];
  RecordingPlan plan;
  plan.recording_id = id;
  plan.location_id = location;
  plan.simulation.lanes_per_direction = l.lanes;
  plan.simulation.flow_veh_per_hour = l.flow;
  plan.simulation.speed_limit_mps = l.limit_mps;
  plan.simulation.truck_share = l.truck_share;
  plan.simulation.seed = seed * std::uint64_t{1000003} + static_cast<unsigned>(id);
  return plan;
}

Result<Recording> simulate_recording(const RecordingPlan& plan) {
  LANECAST_RETURN_IF_ERROR(plan.validate());
  Simulator sim(plan.simulation);
  const SimulationConfig& cfg = plan.simulation;
  const int warmup_steps = static_cast<int>(std::lround(plan.warmup_s * Simulator::kFrameRate));
  for (int i = 0; i < warmup_steps; ++i) sim.step();

  const int frames = static_cast<int>(std::lround(plan.minutes * 60.0 * Simulator::kFrameRate));
  std::unordered_map<std::uint64_t, int> track_of;  // simulator id -> track id
  std::vector<std::vector<TrackRow>> tracks;
  std::vector<TrackMeta> meta;

  std::vector<RoleVehicle> role_input;
  std::vector<NeighbourIds> roles;
  std::vector<TrackRow> frame_rows;
  for (int frame = 1; frame <= frames; ++frame) {
    sim.step();
    const std::vector<SimVehicle>& vehicles = sim.vehicles();
    frame_rows.clear();
    role_input.clear();
    for (std::size_t i = 0; i < vehicles.size(); ++i) {
      const SimVehicle& v = vehicles[i];
      if (v.x_m < 0.0 || v.x_m > cfg.window_length_m) continue;  // outside the drone's view
      auto [it, inserted] = track_of.emplace(v.id, static_cast<int>(tracks.size()) + 1);
      if (inserted) {
        tracks.emplace_back();
        TrackMeta t;
        t.id = it->second;
        t.width_m = round2(v.length_m);
        t.height_m = round2(v.width_m);
        t.initial_frame = frame;
        t.vehicle_class = v.vehicle_class;
        t.driving_direction = v.direction;
        meta.push_back(t);
      } else if (tracks[static_cast<std::size_t>(it->second - 1)].back().frame != frame - 1) {
        continue;  // highD tracks are contiguous: a vehicle seen again is not recorded twice
      }
      TrackRow row;
      row.frame = frame;
      row.id = it->second;
      row.width_m = round2(v.length_m);
      row.height_m = round2(v.width_m);
      row.x_m = round2(v.x_m - v.length_m / 2.0);
      row.y_m = round2(v.y_m - v.width_m / 2.0);
      row.x_velocity_mps = round2(v.vx_mps);
      row.y_velocity_mps = round2(v.vy_mps);
      row.x_acceleration_mps2 = round2(v.ax_mps2);
      row.y_acceleration_mps2 = round2(v.ay_mps2);
      const double centre_along = v.direction == 1 ? cfg.window_length_m - v.x_m : v.x_m;
      row.front_sight_distance_m = round2(cfg.window_length_m - centre_along);
      row.back_sight_distance_m = round2(centre_along);
      row.lane_id = sim.lanes().lane_at(row.centre_y_m());
      frame_rows.push_back(row);
      role_input.push_back({row.id, row.centre_x_m(), row.width_m, row.lane_id, v.direction});
    }
    // Neighbours from the rounded values, exactly as compute_roles sees the written file.
    roles.resize(role_input.size());
    compute_roles(role_input, roles);
    std::unordered_map<int, std::size_t> index_of;
    for (std::size_t k = 0; k < frame_rows.size(); ++k) index_of[frame_rows[k].id] = k;
    for (std::size_t k = 0; k < frame_rows.size(); ++k) {
      TrackRow& row = frame_rows[k];
      set_recorded_neighbours(row, roles[k]);
      if (row.preceding_id != 0) {
        const TrackRow& lead = frame_rows[index_of[row.preceding_id]];
        const double gap =
            std::abs(lead.centre_x_m() - row.centre_x_m()) - (lead.width_m + row.width_m) / 2.0;
        const double speed = std::abs(row.x_velocity_mps);
        const double closing = speed - std::abs(lead.x_velocity_mps);
        row.dhw_m = round2(std::max(gap, 0.0));
        row.thw_s = speed > 0.0 ? round2(row.dhw_m / speed) : 0.0;
        row.ttc_s = std::abs(closing) > 1e-3
                        ? round2(std::clamp(row.dhw_m / closing, -9999.0, 9999.0))
                        : 0.0;
        row.preceding_x_velocity_mps = lead.x_velocity_mps;
      }
      tracks[static_cast<std::size_t>(row.id - 1)].push_back(row);
    }
  }

  Recording r;
  r.meta.id = plan.recording_id;
  r.meta.frame_rate = static_cast<int>(Simulator::kFrameRate);
  r.meta.location_id = plan.location_id;
  r.meta.speed_limit_mps = cfg.speed_limit_mps < 0 ? -1.0 : round2(cfg.speed_limit_mps);
  r.meta.month = "12.2026";
  static constexpr std::array<const char*, 5> kDays = {"Mon", "Tue", "Wed", "Thu", "Fri"};
  r.meta.week_day = kDays[static_cast<std::size_t>(plan.recording_id - 1) % kDays.size()];
  const int start_minutes = 8 * 60 + 17 * ((plan.recording_id - 1) % 20);
  char start[8];
  std::snprintf(start, sizeof start, "%02d:%02d", start_minutes / 60 % 24, start_minutes % 60);
  r.meta.start_time = start;
  r.meta.duration_s = frames / Simulator::kFrameRate;
  r.meta.upper_lane_markings_m = sim.upper_markings_m();
  r.meta.lower_lane_markings_m = sim.lower_markings_m();

  double driven_distance = 0.0;
  double driven_time = 0.0;
  for (std::size_t t = 0; t < tracks.size(); ++t) {
    TrackMeta& m = meta[t];
    const std::vector<TrackRow>& rows = tracks[t];
    m.final_frame = rows.back().frame;
    m.num_frames = static_cast<int>(rows.size());
    double min_v = 1e9;
    double max_v = 0.0;
    double sum_v = 0.0;
    double min_dhw = 1e9;
    double min_thw = 1e9;
    double min_ttc = 1e9;
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const double v = std::abs(rows[i].x_velocity_mps);
      min_v = std::min(min_v, v);
      max_v = std::max(max_v, v);
      sum_v += v;
      if (rows[i].dhw_m > 0.0) min_dhw = std::min(min_dhw, rows[i].dhw_m);
      if (rows[i].thw_s > 0.0) min_thw = std::min(min_thw, rows[i].thw_s);
      if (rows[i].ttc_s > 0.0) min_ttc = std::min(min_ttc, rows[i].ttc_s);
      if (i > 0 && rows[i].lane_id != rows[i - 1].lane_id) ++m.num_lane_changes;
    }
    m.traveled_distance_m = round2(std::abs(rows.back().centre_x_m() - rows.front().centre_x_m()));
    m.min_x_velocity_mps = round2(min_v);
    m.max_x_velocity_mps = round2(max_v);
    m.mean_x_velocity_mps = round2(sum_v / static_cast<double>(rows.size()));
    m.min_dhw_m = min_dhw < 1e9 ? min_dhw : -1.0;
    m.min_thw_s = min_thw < 1e9 ? min_thw : -1.0;
    m.min_ttc_s = min_ttc < 1e9 ? min_ttc : -1.0;
    driven_distance += m.traveled_distance_m;
    driven_time += m.num_frames / Simulator::kFrameRate;
    (m.vehicle_class == VehicleClass::kTruck ? r.meta.num_trucks : r.meta.num_cars)++;
    r.rows.insert(r.rows.end(), rows.begin(), rows.end());
  }
  r.meta.num_vehicles = static_cast<int>(meta.size());
  r.meta.total_driven_distance_m = round2(driven_distance);
  r.meta.total_driven_time_s = round2(driven_time);
  r.tracks = std::move(meta);
  r.build_indexes();
  return r;
}

}  // namespace lanecast::core
