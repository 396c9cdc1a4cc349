// From an ego's probabilities, frame by frame, to its decision: the rule a model file declares
// (docs/model-format.md, `decision`) and the state it keeps per ego. Served the same way offline
// (lanecast evaluate) and live (lanecastd's workers), so an alarm episode is the same in both.
//
// An alarm starts when at least `k` of the ego's last `n` probabilities are at or above
// `on_threshold` (debouncing a single high frame), and lasts while the probability stays at or
// above `off_threshold` (hysteresis: it does not flicker around one threshold). It ends once the
// probability has stayed below `off_threshold` for `release` frames in a row: a manoeuvre whose
// probability dips for a moment (a driver pausing part way) keeps one alarm, not several. The
// plain threshold is k = n = 1, off = on and release = 1 (it ends at the first frame below).
#pragma once

#include <cstdint>

#include "core/status.hpp"

namespace lanecast::core {

struct DecisionRule {
  static constexpr int kMaxFrames = 32;           // n: the window of the last frames kept per ego
  static constexpr int kMaxReleaseFrames = 1000;  // 40 s at 25 Hz

  double on_threshold = 0.5;
  double off_threshold = 0.5;  // <= on_threshold
  int k = 1;                   // 1 <= k <= n
  int n = 1;                   // 1 <= n <= kMaxFrames
  int release = 1;             // 1 <= release <= kMaxReleaseFrames

  static DecisionRule threshold(double p) { return {p, p, 1, 1}; }
  bool is_plain_threshold() const {
    return k == 1 && n == 1 && off_threshold == on_threshold && release == 1;
  }
  // Errors name the field (under `decision`) and what was expected.
  Status validate() const;
  bool operator==(const DecisionRule&) const = default;
};

// One ego's decision state: a few bytes, no allocation. Start a new one (or reset()) for a new
// ego, and when the rule changes.
class DecisionState {
 public:
  // The decision for the ego's next frame, whose probability is `p`.
  bool update(const DecisionRule& rule, double p) {
    recent_ = (recent_ << 1) | (p >= rule.on_threshold ? 1U : 0U);
    if (on_) {
      below_ = p >= rule.off_threshold ? 0 : below_ + 1;
      on_ = below_ < rule.release;
    } else {
      const std::uint32_t window = rule.n >= 32 ? ~0U : (1U << rule.n) - 1U;
      on_ = __builtin_popcount(recent_ & window) >= rule.k;
      below_ = 0;
    }
    return on_;
  }
  bool on() const { return on_; }
  void reset() { *this = DecisionState(); }

 private:
  std::uint32_t recent_ = 0;  // bit i: the probability i frames ago was at or above on
  int below_ = 0;             // while on: the frames in a row below off
  bool on_ = false;
};

}  // namespace lanecast::core
