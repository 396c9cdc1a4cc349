#include "wire/conversions.hpp"

#include <cmath>
#include <string>
#include <vector>

#include "core/model/model.hpp"

namespace lanecast::wire {

VehicleSample sample_from_wire(const lanecast_VehicleState& state, std::int64_t receive_ns,
                               std::int64_t written_ns) {
  VehicleSample s;
  s.vehicle_id = state.vehicle_id;
  s.source_time_ns = state.source_time_ns;
  s.frame = state.frame;
  s.segment_id = state.segment_id;
  s.x_m = state.x_m;
  s.y_m = state.y_m;
  s.vx_mps = state.vx_mps;
  s.vy_mps = state.vy_mps;
  s.ax_mps2 = state.ax_mps2;
  s.ay_mps2 = state.ay_mps2;
  s.length_m = state.length_m;
  s.width_m = state.width_m;
  s.lane_id = state.lane_id;
  s.driving_direction = state.driving_direction;
  for (std::size_t r = 0; r < s.reported_neighbours.size(); ++r) {
    s.reported_neighbours[r] = state.reported_neighbours[r];
  }
  s.indicator = state.indicator;
  s.receive_ns = receive_ns;
  s.written_ns = written_ns;
  return s;
}

void sample_to_wire(const VehicleSample& s, lanecast_VehicleState& state) {
  state.vehicle_id = s.vehicle_id;
  state.source_time_ns = s.source_time_ns;
  state.frame = s.frame;
  state.segment_id = s.segment_id;
  state.x_m = s.x_m;
  state.y_m = s.y_m;
  state.vx_mps = s.vx_mps;
  state.vy_mps = s.vy_mps;
  state.ax_mps2 = s.ax_mps2;
  state.ay_mps2 = s.ay_mps2;
  state.length_m = s.length_m;
  state.width_m = s.width_m;
  state.lane_id = static_cast<std::int16_t>(s.lane_id);
  state.driving_direction = static_cast<std::uint8_t>(s.driving_direction);
  for (std::size_t r = 0; r < s.reported_neighbours.size(); ++r) {
    state.reported_neighbours[r] = s.reported_neighbours[r];
  }
  state.indicator = static_cast<std::uint8_t>(s.indicator);
}

namespace {

core::Status read_markings(const double* values, unsigned count, const char* name,
                           std::vector<double>& out) {
  if (count < 2 || count > 8) {
    return core::Status::invalid_argument(std::string(name) + ": expected 2..8 markings, got " +
                                          std::to_string(count));
  }
  for (unsigned i = 0; i < count; ++i) {
    if (!std::isfinite(values[i]) || std::abs(values[i]) > 1e5) {
      return core::Status::invalid_argument(std::string(name) + "[" + std::to_string(i) +
                                            "]: expected a finite position in metres");
    }
    if (i > 0 && !(values[i] > values[i - 1])) {
      return core::Status::invalid_argument(std::string(name) + "[" + std::to_string(i) +
                                            "]: markings must be strictly ascending");
    }
    out.push_back(values[i]);
  }
  return core::Status::ok();
}

}  // namespace

core::Result<core::LaneGeometry> geometry_from_wire(const lanecast_RoadGeometry& g) {
  std::vector<double> upper;
  std::vector<double> lower;
  LANECAST_RETURN_IF_ERROR(
      read_markings(g.upper_lane_markings_m, g.num_upper_markings, "upper_lane_markings_m", upper));
  LANECAST_RETURN_IF_ERROR(
      read_markings(g.lower_lane_markings_m, g.num_lower_markings, "lower_lane_markings_m", lower));
  if (!(upper.back() <= lower.front())) {
    return core::Status::invalid_argument(
        "lower_lane_markings_m: the lower carriageway must lie below the upper one");
  }
  return core::LaneGeometry(std::move(upper), std::move(lower));
}

bool geometry_to_wire(std::uint32_t segment_id, const core::RecordingMeta& meta,
                      lanecast_RoadGeometry& g) {
  if (meta.upper_lane_markings_m.size() > 8 || meta.lower_lane_markings_m.size() > 8) return false;
  g = lanecast_RoadGeometry{};
  g.segment_id = segment_id;
  g.num_upper_markings = static_cast<std::uint8_t>(meta.upper_lane_markings_m.size());
  g.num_lower_markings = static_cast<std::uint8_t>(meta.lower_lane_markings_m.size());
  for (std::size_t i = 0; i < meta.upper_lane_markings_m.size(); ++i) {
    g.upper_lane_markings_m[i] = meta.upper_lane_markings_m[i];
  }
  for (std::size_t i = 0; i < meta.lower_lane_markings_m.size(); ++i) {
    g.lower_lane_markings_m[i] = meta.lower_lane_markings_m[i];
  }
  return true;
}

nlohmann::json status_to_json(const lanecast_ServiceStatus& s) {
  return {{"instance", s.instance},
          {"active_vehicles", s.active_vehicles},
          {"active_egos", s.active_egos},
          {"input_rate_hz", s.input_rate_hz},
          {"output_rate_hz", s.output_rate_hz},
          {"queue_depth", s.queue_depth},
          {"mean_batch_size", s.mean_batch_size},
          {"latency_p50_ms", s.latency_p50_ms},
          {"latency_p99_ms", s.latency_p99_ms},
          {"samples_accepted", s.samples_accepted},
          {"intents_published", s.intents_published},
          {"superseded", s.superseded},
          {"superseded_rate_hz", s.superseded_rate_hz},
          {"overloaded", s.overloaded},
          {"deadline_missed", s.deadline_missed},
          {"evicted", s.evicted},
          {"windows_unbuildable", s.windows_unbuildable},
          {"model", std::string(s.model_name) + " " + s.model_version},
          {"model_swaps", s.model_swaps},
          {"model_rejects", s.model_rejects},
          {"ownership_strength", s.ownership_strength},
          {"duplicate_instances", s.duplicate_instances},
          {"keyless_intent_readers", s.keyless_intent_readers}};
}

void intent_to_wire(const Intent& intent, std::int64_t service_time_ns,
                    lanecast_LaneChangeIntent& out) {
  out.ego_id = intent.ego_id;
  out.segment_id = intent.segment_id;
  out.source_time_ns = intent.source_time_ns;
  out.frame = intent.frame;
  out.change_probability = intent.change_probability;
  out.change = intent.change;
  out.left_probability = intent.left_probability;
  out.right_probability = intent.right_probability;
  out.roles_present = intent.roles_present;
  copy_text(intent.model->name(), out.model_name);
  copy_text(intent.model->version(), out.model_version);
  copy_text(intent.model->spec().preset, out.feature_preset);
  out.state_written_ns = intent.written_ns;
  out.service_time_ns = service_time_ns;
  out.seconds_to_crossing = intent.seconds_to_crossing;
}

}  // namespace lanecast::wire
