// A vehicle state as the service holds it once it has left the wire, and why one gets rejected.
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

#include "core/data/recording.hpp"
#include "core/roles/roles.hpp"

namespace lanecast::service {

struct VehicleSample {
  std::int32_t vehicle_id = 0;
  std::int64_t source_time_ns = 0;
  std::int64_t frame = -1;
  std::uint32_t segment_id = 0;
  double x_m = 0.0;  // box centre, highD road frame
  double y_m = 0.0;
  double vx_mps = 0.0;
  double vy_mps = 0.0;
  double ax_mps2 = 0.0;
  double ay_mps2 = 0.0;
  double length_m = 0.0;
  double width_m = 0.0;
  int lane_id = 0;
  int driving_direction = 0;
  core::NeighbourIds reported_neighbours{};  // 0 = not reported
  std::int64_t receive_ns = 0;               // service's steady clock at receipt
  std::int64_t written_ns = 0;               // DDS source timestamp of the sample (writer's clock)
};

// Why a sample was dropped. Every reason has a counter in ServiceStatus and /metrics.
enum class RejectReason : std::uint8_t {
  kNone,
  kZeroId,         // vehicle id <= 0
  kNonFinite,      // a NaN or infinite number
  kOutOfRange,     // a magnitude no road vehicle has (speed, acceleration, size, position, time)
  kUnknownLane,    // lane id not a driving lane of the segment
  kBadDirection,   // driving direction not 1 or 2, or not the direction of its lane
  kTimeBackwards,  // older than the vehicle's last accepted sample
  kTimeDuplicate,  // same source time as the vehicle's last accepted sample
  kCapacity,       // a new vehicle while the session already holds max_vehicles
  kAdmission,      // a new vehicle beyond the budget of new ids (session.new_vehicles_per_s)
};
inline constexpr int kNumRejectReasons = 10;

std::string_view reject_reason_name(RejectReason reason);

// A highD row as a sample: top-left corner -> box centre, highD's width/height -> length/width,
// the track's driving direction. Used by replays of recordings.
VehicleSample sample_from_track_row(const core::Recording& recording, const core::TrackRow& row,
                                    std::int64_t source_time_ns, std::uint32_t segment_id);

}  // namespace lanecast::service
