#include "service/session/sample.hpp"

namespace lanecast::service {

std::string_view reject_reason_name(RejectReason reason) {
  switch (reason) {
    case RejectReason::kNone:
      return "none";
    case RejectReason::kZeroId:
      return "zero_id";
    case RejectReason::kNonFinite:
      return "non_finite";
    case RejectReason::kOutOfRange:
      return "out_of_range";
    case RejectReason::kUnknownLane:
      return "unknown_lane";
    case RejectReason::kBadDirection:
      return "bad_direction";
    case RejectReason::kTimeBackwards:
      return "time_backwards";
    case RejectReason::kTimeDuplicate:
      return "time_duplicate";
    case RejectReason::kCapacity:
      return "capacity";
    case RejectReason::kAdmission:
      return "admission";
  }
  return "unknown";
}

VehicleSample sample_from_track_row(const core::Recording& recording, const core::TrackRow& row,
                                    std::int64_t source_time_ns, std::uint32_t segment_id) {
  VehicleSample s;
  s.vehicle_id = row.id;
  s.source_time_ns = source_time_ns;
  s.frame = row.frame;
  s.segment_id = segment_id;
  s.x_m = row.centre_x_m();
  s.y_m = row.centre_y_m();
  s.vx_mps = row.x_velocity_mps;
  s.vy_mps = row.y_velocity_mps;
  s.ax_mps2 = row.x_acceleration_mps2;
  s.ay_mps2 = row.y_acceleration_mps2;
  s.length_m = row.width_m;
  s.width_m = row.height_m;
  s.lane_id = row.lane_id;
  s.driving_direction = recording.track(row.id).driving_direction;
  return s;
}

}  // namespace lanecast::service
