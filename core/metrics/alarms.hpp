// Scoring an early warning per alarm, as a user of a served model lives with it
// (docs/early-warning.md, "Scoring per alarm"), rather than per frame:
//  - an alarm episode is a maximal run of frames whose decision is "change", runs less than
//    `bridge_s` apart joined;
//  - a lane change is detected when an episode covers a frame of the `before_s` before its crossing
//    (the first frame in the new lane); its lead time is the crossing minus the start of the first
//    such episode, capped at `lead_cap_s`;
//  - a false alarm is an episode that overlaps no [crossing - before_s, crossing + after_s] of the
//    same vehicle;
//  - an episode that starts in a vehicle's last `unjudged_tail_s` in view is not judged (its
//    crossing may lie beyond the recording), and that time is not exposure;
//  - recall is over the lane changes served for the whole `before_s` before their crossing;
//  - with a directional model, a detected lane change's warning names the right side when the
//    side the model favoured at the first frame of its episode is the side of the crossing;
//  - with a model that estimates the seconds to the crossing, a detected lane change's estimate
//    is the one at the first frame of its episode, against the time from there to the crossing.
// One implementation for both paths: `lanecast evaluate` builds the tracks from a model's
// probabilities on every frame, `lanecast monitor` from the intents lanecastd publishes.
#pragma once

#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/data/recording.hpp"
#include "core/model/decision.hpp"

namespace lanecast::core {

struct AlarmOptions {
  double bridge_s = 0.5;
  double before_s = 5.0;
  double after_s = 1.0;
  double lead_cap_s = 5.0;
  double unjudged_tail_s = 5.0;
};

// Consecutive frames [first, last].
struct FrameRun {
  int first = 0;
  int last = 0;
};

// The side a directional model favours at a frame (P(left) against P(right)); unknown for a model
// without direction.
enum class Side : std::uint8_t { kUnknown, kLeft, kRight };
Side side_of(double left_probability, double right_probability);  // unknown when either is < 0

// What one vehicle was served: the frames it had a decision for, and those that said "change",
// each as ascending, disjoint runs, with the side favoured and the seconds to the crossing
// estimated (NaN: none) at the first frame of each alarm run.
struct AlarmTrack {
  int vehicle_id = 0;
  std::vector<FrameRun> served;
  std::vector<FrameRun> alarms;
  std::vector<Side> alarm_sides;     // one per run of `alarms`
  std::vector<float> alarm_seconds;  // one per run of `alarms`
};

// The track of a vehicle given its probabilities on consecutive frames from `first_frame`, through
// `rule` (a fresh DecisionState); `sides` and `seconds`, when not empty, the favoured side and the
// estimated seconds to the crossing at each of them.
AlarmTrack alarm_track(int vehicle_id, int first_frame, std::span<const float> probabilities,
                       const DecisionRule& rule, std::span<const Side> sides = {},
                       std::span<const float> seconds = {});

// Builds tracks from decisions as they come (the live path): frames of a vehicle in increasing
// order; a frame at or before the vehicle's last one is ignored and counted.
class AlarmTracker {
 public:
  void add(int vehicle_id, int frame, bool change, Side side = Side::kUnknown,
           float seconds_to_crossing = std::numeric_limits<float>::quiet_NaN());
  std::vector<AlarmTrack> tracks() const;  // in order of vehicle id
  std::uint64_t ignored() const { return ignored_; }

 private:
  std::unordered_map<int, AlarmTrack> tracks_;
  std::uint64_t ignored_ = 0;
};

struct LaneChangeOutcome {
  int recording_id = 0;
  int vehicle_id = 0;
  int crossing_frame = 0;
  bool detected = false;
  double lead_s = 0.0;           // when detected
  Side side = Side::kUnknown;    // of the crossing (set by judge_alarms)
  Side warned = Side::kUnknown;  // the side its earliest warning favoured, when detected
  // When detected: the seconds to the crossing its earliest warning estimated (NaN: none), and
  // the seconds from that warning's start to the crossing (not capped).
  double estimated_s = std::numeric_limits<double>::quiet_NaN();
  double until_crossing_s = 0.0;
};

struct VehicleExposure {
  int recording_id = 0;
  int vehicle_id = 0;
  double hours = 0.0;
  int false_alarms = 0;
};

// A false alarm: its vehicle and frames.
struct FalseAlarm {
  int recording_id = 0;
  int vehicle_id = 0;
  FrameRun frames;
};

struct AlarmReport {
  std::vector<LaneChangeOutcome> lane_changes;  // those served for the whole before_s
  std::vector<FalseAlarm> false_alarm_episodes;
  std::vector<VehicleExposure> vehicles;  // every vehicle served
  int episodes = 0;                       // judged
  int unjudged_episodes = 0;
  int false_alarms = 0;
  double exposure_hours = 0.0;
  double false_alarm_hours = 0.0;  // the false alarms' own length: a long one costs more attention

  std::size_t detected() const;
  double recall() const;  // NaN without lane changes
  // Of the lane changes, those detected at least `min_lead_s` ahead (recall_with_lead(0) is
  // recall()): an alarm at the crossing warns nobody.
  double recall_with_lead(double min_lead_s) const;
  double median_lead_s() const;  // over detected lane changes; NaN when none
  // Of the detected lane changes whose warning named a side, those it named right, and how many
  // named one (0 for a model without direction).
  std::size_t right_side() const;
  std::size_t sided() const;
  double side_accuracy() const;  // right_side() / sided(); NaN when none named a side
  // |estimated - actual| seconds to the crossing at each detected lane change with an estimate.
  std::vector<double> time_errors_s() const;
  std::vector<double> leads_s() const;
  double false_alarms_per_hour() const;   // per vehicle-hour of exposure; NaN without exposure
  double false_alarm_time_share() const;  // of the exposure, the time under a false alarm
  void append(const AlarmReport& other);
};

// Judges the tracks of one recording against its lane changes.
AlarmReport judge_alarms(const Recording& recording, std::span<const AlarmTrack> tracks,
                         const AlarmOptions& options = {});

struct Interval {
  double low = 0.0;
  double high = 0.0;
};
struct AlarmIntervals {
  Interval recall;
  Interval median_lead_s;
  Interval false_alarms_per_hour;
};
// 95% percentile-bootstrap intervals: recall and median lead over lane changes, false alarms per
// vehicle-hour over vehicles (each resample a ratio of sums). Deterministic for a seed.
AlarmIntervals bootstrap_intervals(const AlarmReport& report, std::uint64_t seed,
                                   int resamples = 1000);

// The report's figures with their 95% bootstrap intervals (NaN as null), and as one line.
nlohmann::json alarm_report_json(const AlarmReport& report, std::uint64_t seed);
std::string format_alarm_report(const AlarmReport& report, std::uint64_t seed);

}  // namespace lanecast::core
