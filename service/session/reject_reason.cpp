#include "service/session/reject_reason.hpp"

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

}  // namespace lanecast::service
