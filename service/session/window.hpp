// What the session manager hands to inference: one ego's last frames as Scenes (the ego and its
// neighbours by role, time-aligned), encoded by the worker with the spec of the model it runs.
// Scenes rather than encoded features, so a model swapped in with another feature spec still gets
// windows it can read.
#pragma once

#include <chrono>
#include <cstdint>
#include <vector>

#include "core/features/features.hpp"

namespace lanecast::service {

// The steady clock in nanoseconds: the clock of every *_ns stage time below and in the intents.
inline std::int64_t steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// The longest history, in frames, the service keeps per ego unless configured otherwise
// (session.max_window_frames): a model whose window spans more is refused.
inline constexpr int kDefaultMaxWindowFrames = 64;

// The frames a model reads: `frames` of them, `stride` frames apart (core::FeatureSpec).
struct WindowShape {
  int frames = 5;
  int stride = 1;
  // A window reaching back before the ego's first scene repeats that scene (FeatureSpec::
  // pad_history), so an ego is answered from its first scene on.
  bool pad_history = false;
  int span() const { return (frames - 1) * stride + 1; }   // frames of history it reads
  int needed() const { return pad_history ? 1 : span(); }  // scenes before its first window
  bool operator==(const WindowShape&) const = default;
};

// The windows a model with `spec` reads.
inline WindowShape window_shape(const core::FeatureSpec& spec) {
  return {spec.frames, spec.frame_stride, spec.pad_history};
}

struct WindowRequest {
  std::int32_t ego_id = 0;
  std::uint32_t segment_id = 0;
  std::int64_t source_time_ns = 0;  // of the ego state the window ends with
  std::int64_t frame = -1;
  std::int64_t receive_ns = 0;      // steady clock at the receipt of that state
  std::int64_t queued_ns = 0;       // steady clock when it was handed to a worker's queue
  std::int64_t written_ns = 0;      // DDS source timestamp of that state
  bool has_lane_geometry = false;   // lane offsets in the scenes are meaningful
  std::vector<core::Scene> scenes;  // oldest first, `stride` frames apart
  int stride = 1;
  bool padded = false;  // its oldest scenes repeat the ego's first (pad_history)
};

}  // namespace lanecast::service
