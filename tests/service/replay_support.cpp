#include "tests/service/replay_support.hpp"

#include <cmath>

namespace lanecast::service::testing {

VehicleSample sample_of(const core::Recording& recording, const core::TrackRow& row,
                        std::int64_t frame_period_ns) {
  const core::TrackMeta& track = recording.track(row.id);
  VehicleSample s;
  s.vehicle_id = row.id;
  s.source_time_ns = static_cast<std::int64_t>(row.frame) * frame_period_ns;
  s.frame = row.frame;
  s.segment_id = 1;
  s.x_m = row.centre_x_m();
  s.y_m = row.centre_y_m();
  s.vx_mps = row.x_velocity_mps;
  s.vy_mps = row.y_velocity_mps;
  s.ax_mps2 = row.x_acceleration_mps2;
  s.ay_mps2 = row.y_acceleration_mps2;
  s.length_m = row.width_m;
  s.width_m = row.height_m;
  s.lane_id = row.lane_id;
  s.driving_direction = track.driving_direction;
  return s;
}

void replay_frames(const core::Recording& recording,
                   const std::function<void(const std::vector<VehicleSample>&,
                                            const std::vector<std::int32_t>&)>& on_frame) {
  const auto period_ns = static_cast<std::int64_t>(std::llround(1e9 / recording.meta.frame_rate));
  std::vector<VehicleSample> samples;
  std::vector<std::int32_t> ended;
  for (int f = 1; f <= recording.num_frames(); ++f) {
    samples.clear();
    ended.clear();
    for (const std::uint32_t index : recording.frame_row_indexes(f)) {
      samples.push_back(sample_of(recording, recording.rows[index], period_ns));
    }
    for (const core::TrackMeta& track : recording.tracks) {
      if (track.final_frame == f - 1) ended.push_back(track.id);
    }
    on_frame(samples, ended);
  }
}

}  // namespace lanecast::service::testing
