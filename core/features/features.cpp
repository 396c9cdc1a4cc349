#include "core/features/features.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numbers>
#include <tuple>

namespace lanecast::core {

Kinematics kinematics_of(const TrackRow& row) {
  return {row.centre_x_m(),   row.centre_y_m(),        row.x_velocity_mps,
          row.y_velocity_mps, row.x_acceleration_mps2, row.y_acceleration_mps2};
}

double lane_offset_left_m(const LaneGeometry& lanes, int lane_id, double centre_y_m,
                          int driving_direction) {
  if (!lanes.is_driving_lane(lane_id)) return 0.0;
  return (centre_y_m - lanes.lane_centre_y_m(lane_id)) * left_sign(driving_direction);
}

std::pair<std::int8_t, std::int8_t> lanes_beside(const LaneGeometry& lanes, int lane_id,
                                                 int driving_direction) {
  std::int8_t left = 0;
  std::int8_t right = 0;
  if (!lanes.is_driving_lane(lane_id)) return {left, right};
  for (int l = lanes.left_lane(lane_id, driving_direction); l != 0 && left < 8;
       l = lanes.left_lane(l, driving_direction)) {
    ++left;
  }
  for (int l = lanes.right_lane(lane_id, driving_direction); l != 0 && right < 8;
       l = lanes.right_lane(l, driving_direction)) {
    ++right;
  }
  return {left, right};
}

void limit_to_sensor_view(double range_m, double field_of_view_deg, Scene& scene) {
  const double half_angle = field_of_view_deg * std::numbers::pi / 360.0;
  const double fwd = forward_sign(scene.driving_direction);
  for (auto& neighbour : scene.neighbours) {
    if (!neighbour) continue;
    const double ahead_m = (neighbour->x_m - scene.ego.x_m) * fwd;
    const double lateral_m = std::abs(neighbour->y_m - scene.ego.y_m);
    const bool visible = ahead_m > 0.0 && std::hypot(ahead_m, lateral_m) <= range_m &&
                         std::atan2(lateral_m, ahead_m) <= half_angle;
    if (!visible) neighbour.reset();
  }
}

namespace {
// +1 signalling to the driver's left, -1 to the right, 0 off or not reported.
double indicator_sign(Indicator indicator) {
  return indicator == Indicator::kLeft ? 1.0 : indicator == Indicator::kRight ? -1.0 : 0.0;
}

// One quantity of neighbour `n` relative to ego `e`, in the ego's frame (forward, to its left).
double neighbour_quantity(Quantity q, const Kinematics& n, const Kinematics& e, double fwd,
                          double left) {
  const double dx = n.x_m - e.x_m;
  const double dy = n.y_m - e.y_m;
  const double dvx = n.vx_mps - e.vx_mps;
  const double dvy = n.vy_mps - e.vy_mps;
  const double dax = n.ax_mps2 - e.ax_mps2;
  const double day = n.ay_mps2 - e.ay_mps2;
  switch (q) {
    case Quantity::kDp:
      return std::abs(dx) + std::abs(dy);
    case Quantity::kDv:
      return std::abs(dvx) + std::abs(dvy);
    case Quantity::kDa:
      return std::abs(dax) + std::abs(day);
    case Quantity::kDx:
      return dx * fwd;
    case Quantity::kDy:
      return dy * left;
    case Quantity::kDvx:
      return dvx * fwd;
    case Quantity::kDvy:
      return dvy * left;
    case Quantity::kDax:
      return dax * fwd;
    case Quantity::kDay:
      return day * left;
  }
  return 0.0;
}

// One quantity of the ego's own state, in its frame.
double ego_quantity(EgoQuantity q, const Scene& scene, double fwd, double left) {
  const Kinematics& e = scene.ego;
  switch (q) {
    case EgoQuantity::kLaneOffset:
      return scene.lane_offset_m;
    case EgoQuantity::kVy:
      return e.vy_mps * left;
    case EgoQuantity::kAy:
      return e.ay_mps2 * left;
    case EgoQuantity::kVx:
      return e.vx_mps * fwd;
    case EgoQuantity::kAx:
      return e.ax_mps2 * fwd;
    case EgoQuantity::kLanesLeft:
      return scene.lanes_left;
    case EgoQuantity::kLanesRight:
      return scene.lanes_right;
    case EgoQuantity::kIndicator:
      return indicator_sign(scene.indicator);
    case EgoQuantity::kIndicatorKnown:
      return scene.indicator == Indicator::kUnknown ? 0.0 : 1.0;
    case EgoQuantity::kIndicatorTime:
      return indicator_sign(scene.indicator) * std::min(scene.indicator_on_s, kIndicatorTimeCap_s);
  }
  return 0.0;
}

}  // namespace

void encode_scene(const FeatureSpec& spec, const Scene& scene, std::span<float> out) {
  assert(static_cast<Eigen::Index>(out.size()) == spec.features_per_frame());
  const double fwd = forward_sign(scene.driving_direction);
  const double left = left_sign(scene.driving_direction);
  std::size_t k = 0;
  for (Role role : spec.roles) {
    const std::optional<Kinematics>& n = scene.neighbours[static_cast<std::size_t>(role)];
    for (Quantity q : spec.quantities) {
      // An absent neighbour encodes as zeros, as in the paper.
      out[k++] = n ? static_cast<float>(neighbour_quantity(q, *n, scene.ego, fwd, left)) : 0.0F;
    }
    if (spec.missing == MissingEncoding::kMask) out[k++] = n ? 1.0F : 0.0F;
  }
  for (EgoQuantity q : spec.ego_quantities) {
    out[k++] = static_cast<float>(ego_quantity(q, scene, fwd, left));
  }
  assert(k == out.size());
}

RecordingScenes::RecordingScenes(const Recording& recording, RoleSource source, double view_range_m,
                                 double view_field_of_view_deg)
    : recording_(recording),
      lanes_(recording.meta),
      source_(source),
      view_range_m_(view_range_m),
      view_field_of_view_deg_(view_field_of_view_deg) {
  if (source_ == RoleSource::kComputed) {
    computed_.resize(recording.rows.size());
    for (int f = 1; f <= recording.num_frames(); ++f) {
      const std::span<const std::uint32_t> rows = recording.frame_row_indexes(f);
      const std::vector<NeighbourIds> ids = compute_roles_in_frame(recording, f);
      for (std::size_t i = 0; i < rows.size(); ++i) computed_[rows[i]] = ids[i];
    }
  }
  // Rows are grouped by track in frame order: a run continues while the track and code do.
  indicator_since_frame_.resize(recording.rows.size());
  for (std::size_t i = 0; i < recording.rows.size(); ++i) {
    const TrackRow& row = recording.rows[i];
    const bool continues = i > 0 && recording.rows[i - 1].id == row.id &&
                           recording.rows[i - 1].indicator == row.indicator;
    indicator_since_frame_[i] = continues ? indicator_since_frame_[i - 1] : row.frame;
  }
}

NeighbourIds RecordingScenes::neighbours(std::size_t row_index) const {
  if (source_ == RoleSource::kComputed) return computed_[row_index];
  return recorded_neighbours(recording_.rows[row_index]);
}

Scene RecordingScenes::scene(int vehicle_id, int frame) const {
  const TrackRow* row = recording_.row_at(vehicle_id, frame);
  assert(row != nullptr);
  const auto row_index = static_cast<std::size_t>(row - recording_.rows.data());
  Scene scene;
  scene.ego = kinematics_of(*row);
  scene.driving_direction = recording_.track(vehicle_id).driving_direction;
  scene.lane_offset_m =
      lane_offset_left_m(lanes_, row->lane_id, row->centre_y_m(), scene.driving_direction);
  std::tie(scene.lanes_left, scene.lanes_right) =
      lanes_beside(lanes_, row->lane_id, scene.driving_direction);
  scene.indicator = row->turn_indicator();
  scene.indicator_on_s =
      static_cast<double>(frame - indicator_since_frame_[row_index]) / recording_.meta.frame_rate;
  const NeighbourIds ids = neighbours(row_index);
  for (std::size_t r = 0; r < ids.size(); ++r) {
    if (ids[r] == 0) continue;
    const TrackRow* other = recording_.row_at(ids[r], frame);
    if (other != nullptr) scene.neighbours[r] = kinematics_of(*other);
  }
  if (view_range_m_ > 0.0) limit_to_sensor_view(view_range_m_, view_field_of_view_deg_, scene);
  return scene;
}

bool RecordingScenes::encode_window(const FeatureSpec& spec, int vehicle_id, int end_frame,
                                    std::span<float> out) const {
  assert(static_cast<Eigen::Index>(out.size()) == spec.features_per_window());
  const TrackMeta& track = recording_.track(vehicle_id);
  const int first = end_frame - spec.span_frames() + 1;
  if (end_frame - spec.history_needed() + 1 < track.initial_frame ||
      end_frame > track.final_frame) {
    return false;
  }
  const auto per_frame = static_cast<std::size_t>(spec.features_per_frame());
  for (int t = 0; t < spec.frames; ++t) {
    const int frame = std::max(first + t * spec.frame_stride, track.initial_frame);
    encode_scene(spec, scene(vehicle_id, frame),
                 out.subspan(static_cast<std::size_t>(t) * per_frame, per_frame));
  }
  return true;
}

}  // namespace lanecast::core
