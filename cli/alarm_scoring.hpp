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
#include "core/features/samples.hpp"
#include "core/metrics/alarms.hpp"
#include "core/model/model.hpp"
#include "core/sensing/sensing.hpp"
#include "core/train/trainer.hpp"

namespace lanecast::cli {

struct VehicleScores {
  int vehicle_id = 0;
  int first_frame = 0;            // the scores are of consecutive frames from this one
  std::vector<float> scores;      // in (0, 1), higher = more like a lane change
  std::vector<core::Side> sides;  // the side favoured at each frame (unknown without direction)
  std::vector<float> seconds;     // the seconds to the crossing estimated at each (NaN: none)
};
struct RecordingScores {
  const core::Recording* recording = nullptr;
  std::vector<VehicleScores> vehicles;
};

// Scores every frame where a window of `spec` fits (from each vehicle's span-th frame on), from
// batches of encoded windows; with a view range > 0, through a sensor's view
// (core::limit_to_sensor_view). A directional scorer also names each window's favoured side, and
// one with a time output the seconds to the crossing it estimates; `out`'s arrays hold `count`
// entries each, sides unknown and seconds NaN until set.
struct WindowOutputs {
  float* scores;
  core::Side* sides;
  float* seconds;
};
using WindowScorer =
    std::function<void(const float* windows, std::size_t count, const WindowOutputs& out)>;
RecordingScores frame_scores(const core::Recording& recording, const core::FeatureSpec& spec,
                             core::RoleSource roles, double view_range_m,
                             double view_field_of_view_deg, const WindowScorer& score);
// The model's P(change) on every such frame, and for a three-class model the side it favours.
RecordingScores model_scores(const core::Model& model, const core::Recording& recording,
                             core::RoleSource roles, double view_range_m = 0.0,
                             double view_field_of_view_deg = 0.0);
// The same over several recordings, through the sensing profile's view (recorded roles).
std::vector<RecordingScores> scores_of(const core::Model& model,
                                       const std::vector<const core::Recording*>& recordings,
                                       const core::SensingProfile& sensing);

// The model's P(change) on each window of a labelled set.
std::vector<float> score_samples(const core::Model& model, const core::SampleSet& samples);

// A baseline scores each frame from the ego's own lateral state at that frame.
enum class Baseline : std::uint8_t { kLateralSpeed, kLateralOffset };
const char* baseline_name(Baseline b);
// |lateral speed| or |offset from the lane centre| s, as s / (s + 1) (the same ranking, in (0, 1)),
// from each vehicle's `history_frames`-th frame on: where a model needing that many frames first
// answers (FeatureSpec::history_needed()), so both are judged on the same lane changes.
RecordingScores baseline_scores(Baseline baseline, const core::Recording& recording,
                                int history_frames);
// The same over several recordings, from the frame a model of `spec` first answers.
std::vector<RecordingScores> baseline_scores_of(
    Baseline baseline, const std::vector<const core::Recording*>& recordings,
    const core::FeatureSpec& spec);
// A score back in the baseline's own unit (m/s or m).
double baseline_value(double score);

// The rule a baseline is judged through beside a model: the model's k of n, the thresholds to be
// set (rule_for_recall, rule_for_lead).
inline core::DecisionRule baseline_shape(const core::DecisionRule& model) {
  return {0.5, 0.5, model.k, model.n, model.release};
}

// A decision rule in the reports' JSON: threshold, off_threshold, k, n, release.
nlohmann::json rule_json(const core::DecisionRule& rule);
// A decision rule in words: "on 0.676, off 0.338, 3 of 5 frames[, ends after 50 frames below off]".
std::string rule_text(const core::DecisionRule& rule);

// The alarm figures of `scores` under `rule`, over every recording.
core::AlarmReport judge(const std::vector<RecordingScores>& scores, const core::DecisionRule& rule,
                        const core::AlarmOptions& options = {});

// The rule of `shape` (its k, n and off / on ratio) with the highest on threshold whose recall
// of lane changes warned at least `min_lead_s` ahead is at least `recall` (the least false alarms
// at that recall); shape itself when none reaches it.
core::DecisionRule rule_for_recall(const std::vector<RecordingScores>& scores,
                                   const core::DecisionRule& shape, double recall,
                                   double min_lead_s = 0.0);
// The rule of `shape` with the highest on threshold whose median lead is at least `lead_s` (the
// least false alarms at that lead); shape itself when none reaches it.
core::DecisionRule rule_for_lead(const std::vector<RecordingScores>& scores,
                                 const core::DecisionRule& shape, double lead_s);
// The rule of `shape` with the highest recall whose false alarms per vehicle-hour stay within
// `budget` (the lowest such on threshold); the highest threshold tried when none does.
core::DecisionRule rule_for_budget(const std::vector<RecordingScores>& scores,
                                   const core::DecisionRule& shape, double budget);

// A rule of `shape` chosen for `budget` on recordings of a site (rule_for_budget), with the
// figures there under the `rule` it replaces and under it; an error when the recordings judge no
// lane change or no threshold of the shape keeps within the budget.
struct RuleCalibration {
  core::DecisionRule rule;
  core::AlarmReport before;
  core::AlarmReport after;
};
core::Result<RuleCalibration> calibrate_rule(const std::vector<RecordingScores>& scores,
                                             const core::DecisionRule& rule,
                                             const core::DecisionRule& shape, double budget);

// The score an early warning's training epochs are chosen by (core::EpochScore): the epoch's
// model scored on every frame of `validation` through the sensing profile's view, its rule of
// `shape` for `budget` false alarms per vehicle-hour; that rule's median lead in seconds when its
// recall reaches `min_recall`, else its recall - 1 (below any lead). So the epoch kept is the one
// that warns earliest at the operating point it will be served at, which the validation loss
// over windows does not measure. `windows` are the validation windows (at least one): their spec
// is the model's, and the first verifies each epoch's model as a model file's test vector would.
core::Result<core::EpochScore> warning_epoch_score(
    const core::SampleSet& windows, const std::vector<const core::Recording*>& validation,
    const core::SensingProfile& sensing, const core::DecisionRule& shape, double budget,
    double min_recall = 0.9);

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
// The longest median lead of the curve's points with a recall of at least `min_recall` and at most
// `budget` false alarms per vehicle-hour; NaN when no point is.
double best_lead_within(const std::vector<CurvePoint>& curve, double budget, double min_recall);

}  // namespace lanecast::cli
