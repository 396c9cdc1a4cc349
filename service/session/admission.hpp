// The budget of new vehicle ids: a token bucket of `burst` tokens refilled at `per_second`. A
// vehicle the session already holds needs no token, so a flood of new ids is turned away at the
// rate of the budget while the known fleet is served as before. No clock inside: callers pass
// `now_ns`.
#pragma once

#include <algorithm>
#include <cstdint>

namespace lanecast::service {

class AdmissionBudget {
 public:
  // per_second <= 0: no budget (every new id is admitted).
  AdmissionBudget(double per_second, double burst)
      : per_second_(per_second), burst_(std::max(burst, 1.0)), tokens_(burst_) {}

  // Takes a token for a new id; false when none is left.
  bool admit(std::int64_t now_ns) {
    if (per_second_ <= 0.0) return true;
    if (last_ns_ >= 0 && now_ns > last_ns_) {
      tokens_ =
          std::min(burst_, tokens_ + per_second_ * static_cast<double>(now_ns - last_ns_) * 1e-9);
    }
    last_ns_ = std::max(last_ns_, now_ns);
    if (tokens_ < 1.0) return false;
    tokens_ -= 1.0;
    return true;
  }

 private:
  double per_second_;
  double burst_;
  double tokens_;
  std::int64_t last_ns_ = -1;
};

}  // namespace lanecast::service
