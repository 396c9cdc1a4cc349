// From traffic to the numbers a model sees. A Scene is one ego at one instant with its neighbours
// by role; encode_scene turns it into one frame of features. The offline pipeline builds Scenes
// from recordings (RecordingScenes), the live service from its session state, so both produce
// the same windows through the same encoder.
#pragma once

#include <array>
#include <optional>
#include <span>
#include <vector>

#include "core/data/recording.hpp"
#include "core/features/feature_spec.hpp"
#include "core/roles/lanes.hpp"
#include "core/roles/roles.hpp"

namespace lanecast::core {

// A vehicle's box-centre kinematics in highD's image axes (x right, y down).
struct Kinematics {
  double x_m = 0.0;
  double y_m = 0.0;
  double vx_mps = 0.0;
  double vy_mps = 0.0;
  double ax_mps2 = 0.0;
  double ay_mps2 = 0.0;
};
Kinematics kinematics_of(const TrackRow& row);

struct Scene {
  Kinematics ego;
  int driving_direction = 2;
  // Ego centre minus its lane's centre, positive towards the driver's left.
  double lane_offset_m = 0.0;
  // Driving lanes beside the ego's, to the driver's left and right.
  std::int8_t lanes_left = 0;
  std::int8_t lanes_right = 0;
  Indicator indicator = Indicator::kUnknown;
  double indicator_on_s = 0.0;  // since the indicator took its current value
  std::array<std::optional<Kinematics>, kNumRoles> neighbours;
};

// The lateral offset of a centre at `centre_y_m` from the centre of `lane_id`, positive to the
// left.
double lane_offset_left_m(const LaneGeometry& lanes, int lane_id, double centre_y_m,
                          int driving_direction);
// The driving lanes beside `lane_id` to the driver's left and right.
std::pair<std::int8_t, std::int8_t> lanes_beside(const LaneGeometry& lanes, int lane_id,
                                                 int driving_direction);

// Drops the neighbours of `scene` outside a sensor's range and field of view (full opening
// angle, centred ahead of the ego): what an on-board radar sees.
void limit_to_sensor_view(double range_m, double field_of_view_deg, Scene& scene);

// Writes one frame of features (spec.features_per_frame() values) into `out`.
void encode_scene(const FeatureSpec& spec, const Scene& scene, std::span<float> out);

// Where the neighbour ids of a recording's scenes come from.
enum class RoleSource : std::uint8_t {
  kRecorded,  // the id columns of the tracks file
  kComputed,  // compute_roles() on positions, lanes and directions
};

// Builds Scenes and feature windows from one recording.
class RecordingScenes {
 public:
  // With `view_range_m` > 0, each scene holds only the neighbours within that range and field of
  // view (limit_to_sensor_view).
  RecordingScenes(const Recording& recording, RoleSource source, double view_range_m = 0.0,
                  double view_field_of_view_deg = 0.0);

  // The scene of `vehicle_id` at `frame`; the vehicle must be present then.
  Scene scene(int vehicle_id, int frame) const;
  // Encodes the window of spec.frames frames, spec.frame_stride apart, ending at `end_frame` into
  // `out` (spec.features_per_window() values, frame-major). False when the vehicle is not present
  // at `end_frame`, or (without spec.pad_history) over the whole window.
  bool encode_window(const FeatureSpec& spec, int vehicle_id, int end_frame,
                     std::span<float> out) const;

  const Recording& recording() const { return recording_; }
  const LaneGeometry& lanes() const { return lanes_; }

 private:
  NeighbourIds neighbours(std::size_t row_index) const;

  const Recording& recording_;
  LaneGeometry lanes_;
  RoleSource source_;
  double view_range_m_;
  double view_field_of_view_deg_;
  std::vector<NeighbourIds> computed_;  // per row, when source_ == kComputed
  // Per row, the first frame of the run of frames its track has had this indicator in.
  std::vector<int> indicator_since_frame_;
};

}  // namespace lanecast::core
