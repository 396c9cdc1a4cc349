// An ego's prediction as lanecast holds it before it goes on the wire (LaneChangeIntent in
// idl/lanecast.idl), with the service's timestamps of its stages.
#pragma once

#include <cstdint>
#include <limits>

namespace lanecast::core {
class Model;
}

namespace lanecast::wire {

struct Intent {
  std::int32_t ego_id = 0;
  std::uint32_t segment_id = 0;
  std::int64_t source_time_ns = 0;
  std::int64_t frame = -1;
  float change_probability = 0.0F;
  bool change = false;  // the model's decision rule on this ego's probabilities so far
  float left_probability = -1.0F;
  float right_probability = -1.0F;
  // Should the ego change lane (NaN: the model does not estimate it).
  float seconds_to_crossing = std::numeric_limits<float>::quiet_NaN();
  std::uint8_t roles_present = 0;
  std::int64_t receive_ns = 0;
  std::int64_t written_ns = 0;
  // Steady clock at the stages (for the per-stage latencies): the window joined a worker's
  // queue; its batch was taken by the worker; the batch's forward was done.
  std::int64_t queued_ns = 0;
  std::int64_t batch_taken_ns = 0;
  std::int64_t batch_inferred_ns = 0;
  const core::Model* model = nullptr;  // valid during the publish call
};

}  // namespace lanecast::wire
