// The early-warning recipe (features, labels, training, decision rule) and what the
// early-warning experiment measures of it: its alarms beside the baselines', its calibration, and
// the report it writes (reports/early-warning/). `lanecast train` with the options of
// EarlyWarningRecipe::train_options() trains the same model as the experiment does.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "cli/alarm_scoring.hpp"
#include "core/features/feature_spec.hpp"
#include "core/model/model.hpp"
#include "core/sensing/sensing.hpp"
#include "core/status.hpp"

namespace lanecast::cli {

// Chosen on the validation recordings of the default data (2026-12-23): tanh cells trained more
// steadily than the paper's ReLU ones on natural-ratio windows, at a lower loss.
struct EarlyWarningRecipe {
  double horizon_s = 4.0;  // labels: the vehicle crosses within this
  int stride = 10;         // a window every this many frames
  int epochs = 30;
  int patience = 5;
  int batch = 128;
  double learning_rate = 3e-4;
  double clip_norm = 1.0;
  core::Activation activation = core::Activation::kTanh;
  core::DecisionRule shape{0.5, 0.25, 3, 5};  // k of n; off at half the on threshold
  // Keep, left, right: a warning names the side (the intent's left and right probabilities);
  // models/README.md compares it with two classes.
  int classes = 3;
  // The epoch kept: the longest median lead on the validation recordings at the false-alarm
  // budget's threshold (cli::warning_epoch_score), not the lowest validation loss, which kept an
  // epoch-1 model for one seed in three (models/README.md).
  bool select_by_lead = true;
  // The `lanecast train` options of this recipe (features and data aside).
  std::string train_options() const;
};

// "cacc": all eight roles; "acc": the three ahead (LP, PV, RP); each with signed dx, dy, dvx, dvy,
// a presence mask and the ego's lateral and forward state, lanes beside it and turn indicator;
// 5 frames, 10 apart.
core::Result<core::FeatureSpec> early_warning_spec(std::string_view features);
// The feature options of `lanecast train` for it.
std::string early_warning_spec_options(std::string_view features);

struct TrainedWarning {
  std::shared_ptr<const core::Model> model;
  int best_epoch = 0;
};
// Trains on the windows of `train` (validation losses from `validation`), then chooses the decision
// rule's threshold on every frame of `validation` for `budget` false alarms per vehicle-hour.
core::Result<TrainedWarning> train_early_warning(
    const std::vector<const core::Recording*>& train,
    const std::vector<const core::Recording*>& validation, const core::FeatureSpec& spec,
    const core::SensingProfile& sensing, const EarlyWarningRecipe& recipe, int epochs,
    double budget);

// How well P(change) is calibrated on the labelled windows (the recipe's labels) of some
// recordings: ten bins of equal width.
struct ReliabilityBin {
  double predicted = 0.0;  // mean P(change) of the bin's windows
  double observed = 0.0;   // share of them labelled 'change'
  std::size_t windows = 0;
};
struct Calibration {
  std::vector<ReliabilityBin> bins;
  double expected_calibration_error = 0.0;
  std::size_t windows = 0;
};
core::Result<Calibration> calibration_of(const core::Model& model,
                                         const std::vector<const core::Recording*>& recordings,
                                         const core::SensingProfile& sensing,
                                         const EarlyWarningRecipe& recipe);

// How many of `report`'s false alarms overlap, within `margin_s`, an aborted-like motion of the
// vehicle in its true recording (core::aborted_like_motions).
int false_alarms_at_aborts(const core::AlarmReport& report,
                           const std::vector<core::Recording>& truth, double margin_s = 1.0);

// The aborted-like motions (core::aborted_like_motions) that `report`'s vehicles make in their
// true recordings, outside each one's last `options.unjudged_tail_s` in view, per vehicle-hour of
// its exposure. Each looks like the start of a lane change until it turns back: a warning that
// comes before then raises it as a false alarm.
double aborted_like_per_hour(const core::AlarmReport& report,
                             const std::vector<core::Recording>& truth,
                             const core::AlarmOptions& options = {});

// Logistic regression on the last frame of `spec`'s windows, trained on `train`'s labelled
// windows, scored on every frame of `test`.
core::Result<std::vector<RecordingScores>> logistic_scores(
    const std::vector<const core::Recording*>& train,
    const std::vector<const core::Recording*>& test, const core::FeatureSpec& spec,
    const core::SensingProfile& sensing, const EarlyWarningRecipe& recipe);

// The baselines are also set at the model's recall of lane changes warned this far ahead.
inline constexpr double kWarnedAheadS[] = {1.0, 2.0};

// A model under its rule calibrated for the budget on recordings of the held-out location that the
// test does not use (calibrate_rule, as `lanecast calibrate` does), and the baselines set to it.
struct SiteCalibrated {
  core::DecisionRule rule;
  core::AlarmReport on_site;  // on the calibration recordings
  core::AlarmReport report;   // on the test recordings
  int false_alarms_at_aborts = 0;
  // Per baseline: at the report's recall, and at its recall of lane changes warned at least
  // kWarnedAheadS[i] ahead.
  std::map<std::string, core::AlarmReport> baselines_at_recall;
  std::map<std::string, std::vector<core::AlarmReport>> baselines_warned;
};

// One model of the report and what stood beside it.
struct ArmResult {
  std::string name;      // e.g. "CACC, V2V"
  std::string features;  // "cacc" or "acc"
  std::string sensing;   // the profile's name
  core::DecisionRule rule;
  core::AlarmReport report;
  int false_alarms_at_aborts = 0;      // of report's, overlapping an aborted-like motion (+-1 s)
  double aborted_like_per_hour = 0.0;  // the test vehicles' aborted-like motions, per judged hour
  std::vector<CurvePoint> curve;
  Calibration calibration;
  double seconds = 0.0;
  int best_epoch = 0;
  // Per baseline: at the model's recall, and at its median lead.
  std::map<std::string, std::pair<core::AlarmReport, core::AlarmReport>> baselines;
  // Per baseline, at the model's recall of lane changes warned at least kWarnedAheadS[i] ahead
  // (an alarm at the crossing warns nobody, yet counts in plain recall).
  std::map<std::string, std::vector<core::AlarmReport>> baselines_warned;
  std::map<std::string, std::vector<CurvePoint>> baseline_curves;
  std::optional<SiteCalibrated> site;  // with --site-data
};

struct EarlyWarningReport {
  int held_out_location = 0;
  std::vector<int> train, validation, test;
  double budget = 0.0;
  std::uint64_t seed = 1;
  std::vector<std::string> data;
  std::vector<std::string> site_data;  // the calibration recordings' folders and ids
  std::vector<int> site;
  double seconds = 0.0;
  EarlyWarningRecipe recipe;
  std::vector<ArmResult> arms;
};
// README.md, results.json and SVG plots into `out`.
core::Status write_early_warning_report(const EarlyWarningReport& report, const std::string& out);

}  // namespace lanecast::cli
