// Scores live intents against a recording's real lane changes (the monitor's ground truth).
//
// A frame of an ego is positive when it lies within `tolerance` of one of the ego's lane-change
// crossings (f_lc, the first frame in the new lane: the paper's windows end there), negative when
// no crossing is within `clear_before` before it or `clear_after` after it (the offline
// lane-keeping rule), and not scored otherwise. A lane change counts as detected when an intent
// says "change" in [f_lc - horizon, f_lc + tolerance]; its lead time is f_lc minus the first such
// frame. The paper's protocol is scored too: positives only at f_lc itself (the window ending at
// the crossing), negatives as above. And the alarms are scored as `lanecast evaluate` scores them
// (core/metrics/alarms.hpp: episodes, recall, lead time, false alarms per vehicle-hour), from the
// decisions the service published.
#pragma once

#include <cstdint>
#include <limits>
#include <map>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/data/recording.hpp"
#include "core/metrics/alarms.hpp"

namespace lanecast::clients {

struct LiveScoreOptions {
  double tolerance_s = 0.5;
  double clear_before_s = 3.0;
  double clear_after_s = 5.0;
  double horizon_s = 3.0;
};

class LiveScore {
 public:
  LiveScore(const core::Recording& recording, LiveScoreOptions options);
  // `side`: the side a directional model favours (core::side_of the intent's probabilities);
  // `seconds_to_crossing`: the intent's estimate (NaN: none).
  void add(std::int32_t ego_id, std::int64_t frame, bool change,
           core::Side side = core::Side::kUnknown,
           float seconds_to_crossing = std::numeric_limits<float>::quiet_NaN());

  std::uint64_t true_positives() const { return tp_; }
  std::uint64_t false_positives() const { return fp_; }
  std::uint64_t true_negatives() const { return tn_; }
  std::uint64_t false_negatives() const { return fn_; }
  std::uint64_t unscored() const { return unscored_; }
  double accuracy() const;
  double balanced_accuracy() const;
  // The paper's protocol: the intent at f_lc against the lane-keeping frames.
  double balanced_accuracy_at_crossing() const;
  std::uint64_t crossings_scored() const { return tp_at_ + fn_at_; }
  double precision() const;
  double recall() const;
  std::size_t lane_changes_seen() const;  // lane changes of egos that had intents near them
  std::size_t lane_changes_detected() const;
  double median_lead_time_s() const;  // over detected lane changes; 0 when none
  // The alarm figures of the decisions so far.
  core::AlarmReport alarms() const;
  nlohmann::json to_json() const;

 private:
  struct Change {
    int frame = 0;
    bool seen = false;
    int first_alarm = 0;  // 0: none
  };
  const core::Recording& recording_;
  LiveScoreOptions options_;
  double frame_rate_;
  core::AlarmTracker alarms_;
  std::map<int, std::vector<Change>> changes_;  // by vehicle
  std::uint64_t tp_ = 0, fp_ = 0, tn_ = 0, fn_ = 0, unscored_ = 0;
  std::uint64_t tp_at_ = 0, fn_at_ = 0;
};

}  // namespace lanecast::clients
