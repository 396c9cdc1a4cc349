#include "clients/loadgen_fleet.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>

#include "wire/conversions.hpp"

namespace lanecast::clients {

namespace {

// Vehicle id = (segment id) * kIdsPerSegment + the simulator's id; with reidentify_s, the
// simulator's id mod kSimIdSpan in the epoch's block of kSimIdSpan ids.
constexpr std::int32_t kIdsPerSegment = 10'000'000;
constexpr std::int32_t kSimIdSpan = 10'000;
// Segment ids start at 1: the largest keeps its ids within an int32.
constexpr std::size_t kMaxSegments = std::numeric_limits<std::int32_t>::max() / kIdsPerSegment - 1;
// A segment publishes once traffic has crossed its road this many times at a typical speed:
// its vehicles are then spread over the whole road, as on a real one.
constexpr double kWarmUpCrossings = 1.3;
constexpr double kTypicalSpeed_mps = 30.0;
constexpr double kSimulationRate_hz = 25.0;

}  // namespace

core::Result<LoadgenFleet> LoadgenFleet::create(const LoadgenOptions& options,
                                                std::size_t partitions) {
  LoadgenFleet fleet(options);
  int vehicles = 0;
  while (vehicles < options.vehicles) {
    if (fleet.segments_.size() == kMaxSegments) {
      return core::Status::invalid_argument("vehicles: more segments than vehicle ids allow");
    }
    core::SimulationConfig config;
    config.lanes_per_direction = 3;
    config.flow_veh_per_hour = options.flow_veh_per_hour;
    config.road_length_m = options.segment_length_m;
    // Positions are published for the whole road; the "window" only sets the x origin.
    config.window_start_m = 200.0;
    config.window_length_m = options.segment_length_m - 400.0;
    config.seed = options.seed * 1000 + fleet.segments_.size();
    LANECAST_RETURN_IF_ERROR(config.validate().with_context("segment simulation"));
    Segment segment;
    segment.sim = std::make_unique<core::Simulator>(config);
    const auto warm_steps = static_cast<int>(kWarmUpCrossings * options.segment_length_m /
                                             kTypicalSpeed_mps * kSimulationRate_hz);
    for (int i = 0; i < warm_steps; ++i) segment.sim->step();
    if (segment.sim->vehicles().empty()) {
      return core::Status::failed_precondition("a segment holds no vehicles after its warm-up");
    }
    segment.partition = fleet.segments_.size() % partitions;
    segment.segment_id = static_cast<std::uint32_t>(fleet.segments_.size() + 1);
    vehicles += static_cast<int>(segment.sim->vehicles().size());
    fleet.segments_.push_back(std::move(segment));
  }
  const auto n = static_cast<double>(fleet.segments_.size());
  for (std::size_t k = 0; k < fleet.segments_.size(); ++k) {
    fleet.segments_[k].start_s = options.ramp_s * static_cast<double>(k) / n;
  }
  return fleet;
}

void LoadgenFleet::publish_geometry(std::span<const dds_entity_t> geometry_writers) const {
  for (const Segment& seg : segments_) {
    core::RecordingMeta meta;
    meta.upper_lane_markings_m = seg.sim->upper_markings_m();
    meta.lower_lane_markings_m = seg.sim->lower_markings_m();
    lanecast_RoadGeometry g{};
    if (wire::geometry_to_wire(seg.segment_id, meta, g)) {
      dds_write(geometry_writers[seg.partition], &g);
      dds_write_flush(geometry_writers[seg.partition]);
    }
  }
}

int LoadgenFleet::publish_frame(std::size_t k, std::int64_t f, double t_s,
                                std::int64_t source_time_ns, bool measured, dds_entity_t writer) {
  Segment& seg = segments_[k];
  seg.sim->step();
  assign_ids(seg, t_s);
  unregister_departed(seg, writer);
  // New vehicles first (see the service's time alignment).
  const auto is_new = [&seg](std::int32_t id) {
    return !std::binary_search(seg.present.begin(), seg.present.end(), id);
  };
  order_.clear();
  for (std::size_t i = 0; i < seg.seen_now.size(); ++i) {
    if (is_new(seg.seen_now[i])) order_.push_back(i);
  }
  for (std::size_t i = 0; i < seg.seen_now.size(); ++i) {
    if (!is_new(seg.seen_now[i])) order_.push_back(i);
  }
  for (const std::size_t i : order_) write_state(seg, i, f, source_time_ns, measured, writer);
  dds_write_flush(writer);
  seg.present.swap(seg.seen_sorted);
  return static_cast<int>(seg.seen_now.size());
}

void LoadgenFleet::assign_ids(Segment& seg, double t_s) const {
  const auto base = static_cast<std::int32_t>(seg.segment_id) * kIdsPerSegment;
  seg.seen_now.clear();
  for (const core::SimVehicle& v : seg.sim->vehicles()) {
    if (options_.reidentify_s <= 0.0) {
      seg.seen_now.push_back(base + static_cast<std::int32_t>(v.id));
      continue;
    }
    // Staggered by the golden ratio so that ids change a few at a time.
    const double stagger = std::fmod(static_cast<double>(v.id) * 0.6180339887, 1.0);
    const auto epoch = static_cast<std::int32_t>(t_s / options_.reidentify_s + stagger);
    seg.seen_now.push_back(base + (epoch % (kIdsPerSegment / kSimIdSpan)) * kSimIdSpan +
                           static_cast<std::int32_t>(v.id % kSimIdSpan));
  }
  seg.seen_sorted = seg.seen_now;  // already ascending unless ids are reassigned
  if (options_.reidentify_s > 0.0) std::sort(seg.seen_sorted.begin(), seg.seen_sorted.end());
}

void LoadgenFleet::unregister_departed(Segment& seg, dds_entity_t writer) {
  seg.left.clear();
  std::set_difference(seg.present.begin(), seg.present.end(), seg.seen_sorted.begin(),
                      seg.seen_sorted.end(), std::back_inserter(seg.left));
  for (const std::int32_t id : seg.left) {
    state_ = lanecast_VehicleState{};
    state_.vehicle_id = id;
    dds_unregister_instance(writer, &state_);
    frames_of_.erase(id);
  }
}

void LoadgenFleet::write_state(Segment& seg, std::size_t i, std::int64_t f,
                               std::int64_t source_time_ns, bool measured, dds_entity_t writer) {
  const core::SimVehicle& v = seg.sim->vehicles()[i];
  const std::int32_t id = seg.seen_now[i];
  wire::VehicleSample s = wire::sample_from_sim_vehicle(v, id, source_time_ns, seg.segment_id);
  s.frame = f;
  wire::sample_to_wire(s, state_);
  if (dds_write(writer, &state_) < 0) return;
  const auto bit =
      static_cast<std::size_t>(id - static_cast<std::int32_t>(seg.segment_id) * kIdsPerSegment);
  if (bit >= seg.ids_seen.size()) seg.ids_seen.resize(std::max(2 * seg.ids_seen.size(), bit + 1));
  if (!seg.ids_seen[bit]) {
    seg.ids_seen[bit] = true;
    ++distinct_;
  }
  const int frames = ++frames_of_[id];
  if (measured) {
    ++sent_;
    if (frames >= options_.window_frames) ++expected_;
  }
}

void LoadgenFleet::leave(std::span<const dds_entity_t> writers) {
  for (const Segment& seg : segments_) {
    for (std::int32_t id : seg.present) {
      state_ = lanecast_VehicleState{};
      state_.vehicle_id = id;
      dds_unregister_instance(writers[seg.partition], &state_);
    }
  }
  for (const dds_entity_t w : writers) dds_write_flush(w);
}

}  // namespace lanecast::clients
