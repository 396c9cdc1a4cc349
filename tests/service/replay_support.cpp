#include "tests/service/replay_support.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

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
      samples.push_back(wire::sample_from_track_row(recording, row, row.frame * period_ns, 1));
    }
    for (const core::TrackMeta& track : recording.tracks) {
      if (track.final_frame == f - 1) ended.push_back(track.id);
    }
    on_frame(samples, ended);
  }
}

std::vector<float> offline_probabilities(const core::Model& model,
                                         const core::RecordingScenes& scenes,
                                         std::span<const WindowEnd> windows,
                                         std::vector<float>* seconds) {
  constexpr std::size_t kBatch = 256;
  const auto per_window = static_cast<std::size_t>(model.spec().features_per_window());
  const auto outputs = static_cast<std::size_t>(model.num_outputs());
  std::vector<float> batch(kBatch * per_window);
  std::vector<bool> present(kBatch);
  std::vector<float> out(kBatch * outputs);
  core::LstmWorkspace workspace = model.make_workspace(static_cast<Eigen::Index>(kBatch));
  std::vector<float> probabilities(windows.size(), std::numeric_limits<float>::quiet_NaN());
  if (seconds != nullptr) seconds->assign(windows.size(), std::numeric_limits<float>::quiet_NaN());
  for (std::size_t first = 0; first < windows.size(); first += kBatch) {
    const std::size_t n = std::min(kBatch, windows.size() - first);
    for (std::size_t k = 0; k < n; ++k) {
      const WindowEnd& w = windows[first + k];
      const std::span<float> window = std::span<float>(batch).subspan(k * per_window, per_window);
      present[k] = scenes.encode_window(model.spec(), w.ego_id, static_cast<int>(w.frame), window);
      if (!present[k]) std::fill(window.begin(), window.end(), 0.0F);
    }
    model.predict(batch.data(), static_cast<Eigen::Index>(n), workspace, out.data());
    for (std::size_t k = 0; k < n; ++k) {
      if (!present[k]) continue;
      probabilities[first + k] = model.change_probability(&out[k * outputs]);
      if (seconds != nullptr) (*seconds)[first + k] = model.seconds_to_crossing(&out[k * outputs]);
    }
  }
  return probabilities;
}

}  // namespace lanecast::service::testing
