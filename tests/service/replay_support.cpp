#include "tests/service/replay_support.hpp"

#include <cmath>

namespace lanecast::service::testing {

VehicleSample car_sample(std::int32_t id, std::int64_t source_time_ns, double x_m, int lane_id) {
  VehicleSample s;
  s.vehicle_id = id;
  s.source_time_ns = source_time_ns;
  s.x_m = x_m;
  s.y_m = 21.0;
  s.vx_mps = 30.0;
  s.length_m = 4.5;
  s.width_m = 1.8;
  s.lane_id = lane_id;
  s.driving_direction = 2;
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
      const core::TrackRow& row = recording.rows[index];
      samples.push_back(sample_from_track_row(recording, row, row.frame * period_ns, 1));
    }
    for (const core::TrackMeta& track : recording.tracks) {
      if (track.final_frame == f - 1) ended.push_back(track.id);
    }
    on_frame(samples, ended);
  }
}

}  // namespace lanecast::service::testing
