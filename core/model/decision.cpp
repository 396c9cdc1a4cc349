#include "core/model/decision.hpp"

#include <string>

namespace lanecast::core {

Status DecisionRule::validate() const {
  if (!(on_threshold > 0.0 && on_threshold < 1.0)) {
    return Status::invalid_argument("decision.threshold: expected a probability in (0, 1)");
  }
  if (!(off_threshold > 0.0 && off_threshold <= on_threshold)) {
    return Status::invalid_argument(
        "decision.off_threshold: expected a probability in (0, threshold]");
  }
  if (n < 1 || n > kMaxFrames) {
    return Status::invalid_argument("decision.n: expected 1.." + std::to_string(kMaxFrames) +
                                    " frames, got " + std::to_string(n));
  }
  if (k < 1 || k > n) {
    return Status::invalid_argument("decision.k: expected 1..n (" + std::to_string(n) + "), got " +
                                    std::to_string(k));
  }
  if (release < 1 || release > kMaxReleaseFrames) {
    return Status::invalid_argument("decision.release: expected 1.." +
                                    std::to_string(kMaxReleaseFrames) + " frames, got " +
                                    std::to_string(release));
  }
  return Status::ok();
}

}  // namespace lanecast::core
