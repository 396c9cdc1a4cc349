// Scores on every frame of every vehicle, as a served model sees traffic, and the alarm figures
// they give (core/metrics/alarms.hpp): for a model, for the plain lateral baselines, and the
// decision rules that meet a recall or a false-alarm budget. Shared by `evaluate`, `train` and the
// early-warning experiment.
#pragma once

#include <functional>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/data/recording.hpp"
#include "core/features/features.hpp"
#include "core/metrics/alarms.hpp"
#include "core/model/model.hpp"

namespace lanecast::cli {

struct VehicleScores {
  int vehicle_id = 0;
  int first_frame = 0;        // the scores are of consecutive frames from this one
  std::vector<float> scores;  // in (0, 1), higher = more like a lane change
};
struct RecordingScores {
  const core::Recording* recording = nullptr;
  std::vector<VehicleScores> vehicles;
};

// The model's P(change) on every frame where its window fits (from each vehicle's frames-th
// frame on); with `view_range_m` > 0, through a sensor's view (core::limit_to_sensor_view).
RecordingScores model_scores(const core::Model& model, const core::Recording& recording,
                             core::RoleSource roles, double view_range_m = 0.0,
                             double view_field_of_view_deg = 0.0);

// A baseline scores each frame from the ego's own lateral state at that frame.
enum class Baseline : std::uint8_t { kLateralSpeed, kLateralOffset };
const char* baseline_name(Baseline b);
// |lateral speed| or |offset from the lane centre| s, as s / (s + 1) (the same ranking, in (0, 1)).
RecordingScores baseline_scores(Baseline baseline, const core::Recording& recording);
// A score back in the baseline's own unit (m/s or m).
double baseline_value(double score);

// The alarm figures of `scores` under `rule`, over every recording.
core::AlarmReport judge(const std::vector<RecordingScores>& scores,
                        const core::DecisionRule& rule, const core::AlarmOptions& options = {});

// The rule of `shape` (its k, n and off / on ratio) with the highest on threshold whose recall
// is at least `recall` (the least false alarms at that recall); shape itself when none reaches it.
core::DecisionRule rule_for_recall(const std::vector<RecordingScores>& scores,
                                   const core::DecisionRule& shape, double recall);
// The rule of `shape` with the highest recall whose false alarms per vehicle-hour stay within
// `budget` (the lowest such on threshold); the highest threshold tried when none does.
core::DecisionRule rule_for_budget(const std::vector<RecordingScores>& scores,
                                   const core::DecisionRule& shape, double budget);

// The trade-off of a score: recall, median lead and false alarms per vehicle-hour at each on
// threshold of a grid (the rule's shape kept).
struct CurvePoint {
  double threshold = 0.0;
  double recall = 0.0;
  double median_lead_s = 0.0;
  double false_alarms_per_hour = 0.0;
};
std::vector<CurvePoint> alarm_curve(const std::vector<RecordingScores>& scores,
                                    const core::DecisionRule& shape, int points = 40);

}  // namespace lanecast::cli
