// lanecast experiment early-warning --data DIR... --out reports/early-warning: early warnings
// scored as a fleet operator lives with them, per alarm on every frame of recordings of a location
// the models never saw (docs/early-warning.md, "Scoring per alarm"). CACC and ACC feature sets
// under ideal sensing and under what each would sense (V2V messages, radar), beside the lateral
// baselines and logistic regression at the same recall and at the same median lead; bootstrap
// intervals, lead-time distributions, the false-alarm trade-off and calibration.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>

#include "cli/alarm_scoring.hpp"
#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "cli/dataset.hpp"
#include "cli/early_warning.hpp"
#include "cli/svg.hpp"
#include "core/data/highd_io.hpp"
#include "core/data/number_text.hpp"

namespace lanecast::cli {

namespace {

// Recordings by part: the held-out location's for testing, the last recording of each of up to
// three other locations for validation (model selection, the decision rule), the rest for
// training.
struct RecordingParts {
  std::vector<int> train, validation, test;
};

core::Result<RecordingParts> split_by_location(const std::vector<core::Recording>& recordings,
                                               int held_out) {
  RecordingParts parts;
  std::map<int, std::vector<int>> by_location;
  for (const core::Recording& r : recordings) {
    (r.meta.location_id == held_out ? parts.test : by_location[r.meta.location_id])
        .push_back(r.meta.id);
  }
  std::size_t others = 0;
  for (const auto& [location, ids] : by_location) others += ids.size();
  for (auto& [location, ids] : by_location) {
    if (parts.validation.size() == 3 || others <= parts.validation.size() + 1) break;
    parts.validation.push_back(ids.back());
    ids.pop_back();
  }
  for (const auto& [location, ids] : by_location) {
    parts.train.insert(parts.train.end(), ids.begin(), ids.end());
  }
  if (parts.test.empty() || parts.validation.empty() || parts.train.empty()) {
    return core::Status::failed_precondition(
        "early-warning experiment: location " + std::to_string(held_out) +
        " must have recordings, and the other locations enough to train and validate on");
  }
  return parts;
}

std::vector<const core::Recording*> pick(const std::vector<core::Recording>& all,
                                         const std::vector<int>& ids) {
  std::vector<const core::Recording*> out;
  for (const core::Recording& r : all) {
    if (std::find(ids.begin(), ids.end(), r.meta.id) != ids.end()) out.push_back(&r);
  }
  return out;
}

// One model of the report: a feature set under a sensing profile.
struct Arm {
  std::string name;  // e.g. "CACC, V2V"
  std::string features;
  std::string sensing;
};

// The recordings as one sensing profile receives them, made once per profile.
using SensedRecordings = std::map<std::string, std::vector<core::Recording>>;

struct Context {
  SensedRecordings sensed;  // of the recordings of --data
  RecordingParts parts;
  std::vector<core::Recording> site;  // --site-data: the held-out location's, not tested on
  SensedRecordings site_sensed;
  EarlyWarningRecipe recipe;
  double budget = 2.0;
  std::uint64_t seed = 1;
};

const std::vector<core::Recording>& sensed(SensedRecordings& cache,
                                           const std::vector<core::Recording>& truth,
                                           const std::string& profile, std::uint64_t seed) {
  auto it = cache.find(profile);
  if (it != cache.end()) return it->second;
  std::vector<core::Recording> copy = truth;
  Sensing s;
  s.profile = *core::sensing_profile(profile);
  s.seed = seed;
  apply_sensing(s, copy);
  return cache.emplace(profile, std::move(copy)).first->second;
}

// Every baseline's scores on the test recordings, by name.
using ScoresByBaseline = std::map<std::string, std::vector<RecordingScores>>;

ScoresByBaseline baseline_scores_on(const std::vector<const core::Recording*>& test,
                                    const core::FeatureSpec& spec,
                                    const std::vector<RecordingScores>& logistic) {
  ScoresByBaseline all;
  for (const Baseline b : {Baseline::kLateralSpeed, Baseline::kLateralOffset}) {
    all[baseline_name(b)] = baseline_scores_of(b, test, spec);
  }
  all["logistic regression (last frame)"] = logistic;
  return all;
}

// A baseline at `model`'s recall of lane changes warned at least kWarnedAheadS[i] ahead, by i.
std::vector<core::AlarmReport> at_recalls_warned(const std::vector<RecordingScores>& scores,
                                                 const core::DecisionRule& shape,
                                                 const core::AlarmReport& model) {
  std::vector<core::AlarmReport> out;
  for (const double ahead : kWarnedAheadS) {
    out.push_back(
        judge(scores, rule_for_recall(scores, shape, model.recall_with_lead(ahead), ahead)));
  }
  return out;
}

// Each baseline at the model's recall, at its recall of warnings kWarnedAheadS ahead and at its
// median lead, and its trade-off curve.
void score_baselines(const ScoresByBaseline& all, ArmResult& result) {
  const core::DecisionRule shape = baseline_shape(result.rule);
  for (const auto& [name, scores] : all) {
    const core::AlarmReport at_recall =
        judge(scores, rule_for_recall(scores, shape, result.report.recall()));
    const core::AlarmReport at_lead =
        judge(scores, rule_for_lead(scores, shape, result.report.median_lead_s()));
    result.baselines[name] = {at_recall, at_lead};
    result.baselines_warned[name] = at_recalls_warned(scores, shape, result.report);
    result.baseline_curves[name] = alarm_curve(scores, shape);
  }
}

// The model's rule calibrated for the budget on the site's recordings (under the arm's sensing),
// judged on the test recordings beside the baselines; nothing without --site-data.
core::Status calibrate_for_site(Context& c, const core::Model& model,
                                const core::SensingProfile& profile,
                                const std::vector<RecordingScores>& test_scores,
                                const ScoresByBaseline& baselines,
                                const std::vector<core::Recording>& truth, ArmResult& result) {
  if (c.site.empty()) return core::Status::ok();
  const std::vector<core::Recording>& site = sensed(c.site_sensed, c.site, result.sensing, c.seed);
  core::Result<RuleCalibration> calibrated = calibrate_rule(
      scores_of(model, pointers_to(site), profile), result.rule, result.rule, c.budget);
  if (!calibrated) return calibrated.status().with_context("calibrating on --site-data");
  SiteCalibrated s;
  s.rule = calibrated->rule;
  s.on_site = calibrated->after;
  s.report = judge(test_scores, s.rule);
  s.false_alarms_at_aborts = false_alarms_at_aborts(s.report, truth);
  const core::DecisionRule shape = baseline_shape(s.rule);
  for (const auto& [name, scores] : baselines) {
    s.baselines_at_recall[name] = judge(scores, rule_for_recall(scores, shape, s.report.recall()));
    s.baselines_warned[name] = at_recalls_warned(scores, shape, s.report);
  }
  std::printf("%-14s calibrated for the site: %s (rule on %.3f)\n", result.name.c_str(),
              core::format_alarm_report(s.report, c.seed).c_str(), s.rule.on_threshold);
  result.site = std::move(s);
  return core::Status::ok();
}

core::Result<ArmResult> run_arm(Context& c, const std::vector<core::Recording>& truth,
                                const Arm& arm, int epochs) {
  ArmResult result;
  result.name = arm.name;
  result.features = arm.features;
  result.sensing = arm.sensing;
  const std::vector<core::Recording>& recordings = sensed(c.sensed, truth, arm.sensing, c.seed);
  const core::SensingProfile profile = *core::sensing_profile(arm.sensing);
  core::Result<core::FeatureSpec> spec = early_warning_spec(arm.features);
  if (!spec) return spec.status();
  const auto started = std::chrono::steady_clock::now();
  core::Result<TrainedWarning> trained =
      train_early_warning(pick(recordings, c.parts.train), pick(recordings, c.parts.validation),
                          *spec, profile, c.recipe, epochs, c.budget);
  if (!trained) return trained.status();
  result.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  result.best_epoch = trained->best_epoch;
  result.rule = trained->model->decision();
  const std::vector<const core::Recording*> test = pick(recordings, c.parts.test);
  const std::vector<RecordingScores> scores = scores_of(*trained->model, test, profile);
  result.report = judge(scores, result.rule);
  result.false_alarms_at_aborts = false_alarms_at_aborts(result.report, truth);
  result.aborted_like_per_hour = aborted_like_per_hour(result.report, truth);
  result.curve = alarm_curve(scores, result.rule);
  core::Result<Calibration> calibration = calibration_of(*trained->model, test, profile, c.recipe);
  if (!calibration) return calibration.status();
  result.calibration = *calibration;
  core::Result<std::vector<RecordingScores>> logistic =
      logistic_scores(pick(recordings, c.parts.train), test, *spec, profile, c.recipe);
  if (!logistic) return logistic.status();
  const ScoresByBaseline baselines = baseline_scores_on(test, *spec, *logistic);
  score_baselines(baselines, result);
  std::printf("%-14s %s (rule %s; %.0f s, best epoch %d)\n", result.name.c_str(),
              core::format_alarm_report(result.report, c.seed).c_str(),
              rule_text(result.rule).c_str(), result.seconds, result.best_epoch);
  LANECAST_RETURN_IF_ERROR(
      calibrate_for_site(c, *trained->model, profile, scores, baselines, truth, result));
  std::fflush(stdout);
  return result;
}

// The recordings of --site-data: of the held-out location, and none of them among --data's.
core::Result<std::vector<core::Recording>> site_recordings(const Args& args, int held_out,
                                                           const RecordingParts& parts) {
  std::vector<std::filesystem::path> dirs;
  for (const std::string& d : args.all("site-data")) dirs.emplace_back(d);
  if (dirs.empty()) return std::vector<core::Recording>{};
  core::Result<std::vector<core::Recording>> site = core::read_recordings(dirs, {});
  if (!site) return site.status().with_context("--site-data");
  if (site->empty()) return core::Status::invalid_argument("--site-data: no recordings found");
  for (const core::Recording& r : *site) {
    const std::string name = "--site-data: recording " + std::to_string(r.meta.id);
    if (r.meta.location_id != held_out) {
      return core::Status::invalid_argument(
          core::format_text("%s is of location %d, expected the held-out location %d", name.c_str(),
                            r.meta.location_id, held_out));
    }
    for (const std::vector<int>* part : {&parts.train, &parts.validation, &parts.test}) {
      if (std::find(part->begin(), part->end(), r.meta.id) != part->end()) {
        return core::Status::invalid_argument(name +
                                              " is also in --data: the site's must be others");
      }
    }
  }
  return site;
}

// The report's models: CACC and ACC features, each under ideal sensing and under what it would
// sense; CACC under ideal sensing only for --quick.
std::vector<Arm> arms_of(bool quick) {
  std::vector<Arm> arms = {{"CACC, ideal", "cacc", "ideal"},
                           {"CACC, V2V", "cacc", "v2v"},
                           {"ACC, ideal", "acc", "ideal"},
                           {"ACC, radar", "acc", "radar"}};
  if (quick) arms.resize(1);
  return arms;
}

// The report's description of the run, its models to come.
EarlyWarningReport report_of(const Context& c, const ExperimentInputs& in, const Args& args,
                             int held_out) {
  EarlyWarningReport report;
  report.held_out_location = held_out;
  report.train = c.parts.train;
  report.validation = c.parts.validation;
  report.test = c.parts.test;
  report.budget = c.budget;
  report.seed = c.seed;
  for (const auto& d : in.dirs) report.data.push_back(d.string());
  for (const std::string& d : args.all("site-data")) report.site_data.push_back(d);
  for (const core::Recording& r : c.site) report.site.push_back(r.meta.id);
  report.recipe = c.recipe;
  return report;
}

}  // namespace

int run_experiment_early_warning(const std::vector<std::string>& argv) {
  std::vector<OptionSpec> options = {
      {"out", true, "folder for the report (required)"},
      {"hold-out-location", true, "the simulated location tested on, 1..6 (default 1)"},
      {"budget", true,
       "false alarms per vehicle-hour the decision rule is chosen for, on validation (default 2)"},
      {"site-data", true,
       "folder of other recordings of the held-out location: each model's rule is calibrated on "
       "them for the budget too, as `lanecast calibrate` does, and judged on the test beside the "
       "shipped rule (repeatable)"},
      {"quick", false, "a small profile for CI: 1 epoch, ideal sensing only"},
      {"epochs", true, "maximum epochs per model (default: the recipe's)"},
      {"seed", true, "seed (default 1)"},
      {"help", false, "show this help"},
  };
  append_data_options(options);
  core::Result<Args> args = Args::parse(argv, options);
  const std::string usage =
      "lanecast experiment early-warning --data DIR... --out DIR [--hold-out-location L] "
      "[--site-data DIR...]";
  if (!args) return fail("experiment", args.status(), kExitUsage);
  if (args->has("help")) {
    std::printf("%s",
                format_help(usage,
                            "Early warnings scored per alarm on every frame of a held-out "
                            "location: CACC and ACC features under ideal, V2V and radar sensing, "
                            "beside lateral baselines and logistic regression.",
                            options)
                    .c_str());
    return kExitOk;
  }
  const EarlyWarningRecipe recipe;
  core::Result<ExperimentInputs> in = experiment_inputs(*args, recipe.epochs, 1);
  core::Result<int> location = args->integer("hold-out-location", 1, 1, 6);
  core::Result<double> budget = args->number("budget", 2.0, 0.0, 10000.0);
  for (const core::Status& s : {in.status(), location.status(), budget.status()}) {
    if (!s.is_ok()) return fail("experiment", s, kExitUsage);
  }
  Context c;
  c.recipe = recipe;
  c.budget = *budget;
  c.seed = in->seed;
  core::Result<RecordingParts> parts = split_by_location(in->recordings, *location);
  if (!parts) return fail("experiment", parts.status());
  c.parts = *parts;
  core::Result<std::vector<core::Recording>> site = site_recordings(*args, *location, c.parts);
  if (!site) return fail("experiment", site.status(), kExitUsage);
  c.site = std::move(*site);
  const auto started = std::chrono::steady_clock::now();
  EarlyWarningReport report = report_of(c, *in, *args, *location);
  for (const Arm& arm : arms_of(in->quick)) {
    core::Result<ArmResult> r = run_arm(c, in->recordings, arm, in->epochs);
    if (!r) return fail("experiment", r.status().with_context(arm.name));
    report.arms.push_back(std::move(*r));
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  report.seconds = seconds;
  if (const core::Status s = write_early_warning_report(report, in->out); !s.is_ok()) {
    return fail("experiment", s);
  }
  std::printf("wrote %s/README.md, results.json and plots (%.0f s)\n", in->out.c_str(), seconds);
  return kExitOk;
}

}  // namespace lanecast::cli
