#include "cli/simulation_sweep.hpp"

#include <cstdio>
#include <filesystem>
#include <utility>

#include "cli/alarm_scoring.hpp"
#include "cli/common.hpp"
#include "cli/early_warning.hpp"
#include "core/data/highd_io.hpp"
#include "core/data/number_text.hpp"

namespace lanecast::cli {

void append_sweep_recording_options(std::vector<OptionSpec>& options) {
  options.insert(options.end(),
                 {
                     {"location", true, "the simulated location, 1..6 (default 1)"},
                     {"first-id", true,
                      "id of the first recording (default 201, beyond the default "
                      "data's)"},
                     {"recordings", true, "recordings per point (default 8)"},
                     {"minutes", true, "recorded minutes per recording (default 17)"},
                     {"seed", true, "seed of the simulation and the intervals (default 1)"},
                 });
}

core::Result<SweepRecordings> sweep_recordings_from(const Args& args) {
  core::Result<int> location = args.integer("location", 1, 1, core::kSimulatedLocations);
  core::Result<int> first_id = args.integer("first-id", 201, 1, 9000);
  core::Result<int> count = args.integer("recordings", 8, 1, 99);
  core::Result<double> minutes = args.number("minutes", 17.0, 0.5, 240.0);
  core::Result<std::uint64_t> seed = args.seed("seed", 1);
  for (const core::Status& s :
       {location.status(), first_id.status(), count.status(), minutes.status(), seed.status()}) {
    if (!s.is_ok()) return s;
  }
  return SweepRecordings{*location, *first_id, *count, *minutes, *seed};
}

std::string sweep_recording_flags(const SweepRecordings& r) {
  return "--location " + std::to_string(r.location) + " --first-id " + std::to_string(r.first_id) +
         " --recordings " + std::to_string(r.recordings) + " --minutes " +
         core::format_text("%g", r.minutes) + " --seed " + std::to_string(r.seed);
}

std::string describe(const SweepRecordings& r) {
  const std::string ids = r.recordings == 1 ? "id " + std::to_string(r.first_id)
                                            : "ids " + std::to_string(r.first_id) + "-" +
                                                  std::to_string(r.first_id + r.recordings - 1);
  return std::to_string(r.recordings) + (r.recordings == 1 ? " recording" : " recordings") +
         " of simulated location " + std::to_string(r.location) + " (" + ids + ", seed " +
         std::to_string(r.seed) + ", " + decimals(r.minutes, 0) + " minutes each)";
}

core::Result<std::vector<core::Recording>> simulate_sweep(
    const SweepRecordings& r, const std::function<void(core::RecordingPlan&)>& vary) {
  std::vector<core::Recording> out;
  for (int k = 0; k < r.recordings; ++k) {
    core::RecordingPlan plan = core::location_recording_plan(r.first_id + k, r.location, r.seed);
    plan.minutes = r.minutes;
    vary(plan);
    core::Result<core::Recording> recording = core::simulate_recording(plan);
    if (!recording) return recording.status();
    out.push_back(std::move(*recording));
  }
  return out;
}

namespace {

// Keeps `candidate` when it has fewer false alarms than what `best` holds.
void keep_best(BaselineAt& best, const std::string& name, const core::AlarmReport& candidate) {
  if (best.name.empty() ||
      candidate.false_alarms_per_hour() < best.report.false_alarms_per_hour()) {
    best = {name, candidate};
  }
}

nlohmann::json baseline_json(const BaselineAt& b, std::uint64_t seed) {
  return {{"name", b.name}, {"alarms", core::alarm_report_json(b.report, seed)}};
}

}  // namespace

SweepScore score_sweep_point(const core::Model& model, const Sensing& sensing,
                             const std::vector<core::Recording>& truth) {
  std::vector<core::Recording> sensed = truth;
  apply_sensing(sensing, sensed);
  const std::vector<const core::Recording*> ptrs = pointers_to(sensed);
  SweepScore score;
  score.report = judge(scores_of(model, ptrs, sensing.profile), model.decision());
  score.false_alarms_at_aborts = false_alarms_at_aborts(score.report, truth);

  // Baselines read the ego's own lateral state, which sensing leaves as it is.
  const core::DecisionRule shape = baseline_shape(model.decision());
  for (const Baseline b : {Baseline::kLateralSpeed, Baseline::kLateralOffset}) {
    const std::vector<RecordingScores> scores = baseline_scores_of(b, ptrs, model.spec());
    keep_best(score.at_recall, baseline_name(b),
              judge(scores, rule_for_recall(scores, shape, score.report.recall())));
    keep_best(score.at_lead, baseline_name(b),
              judge(scores, rule_for_lead(scores, shape, score.report.median_lead_s())));
  }
  return score;
}

nlohmann::json sweep_score_json(const SweepScore& score, std::uint64_t seed) {
  return {{"alarms", core::alarm_report_json(score.report, seed)},
          {"false_alarms_at_aborted_like_motions", score.false_alarms_at_aborts},
          {"best_lateral_baseline_at_same_recall", baseline_json(score.at_recall, seed)},
          {"best_lateral_baseline_at_same_median_lead", baseline_json(score.at_lead, seed)}};
}

std::string lead_cell(const core::AlarmReport& report, const core::AlarmIntervals& ci) {
  return decimals(report.median_lead_s(), 2) + " [" + decimals(ci.median_lead_s.low, 2) + ", " +
         decimals(ci.median_lead_s.high, 2) + "]";
}

std::string false_alarm_cell(const core::AlarmReport& report, const core::AlarmIntervals& ci) {
  return decimals(report.false_alarms_per_hour(), 2) + " [" +
         decimals(ci.false_alarms_per_hour.low, 2) + ", " +
         decimals(ci.false_alarms_per_hour.high, 2) + "]";
}

std::string baseline_cell(const BaselineAt& baseline) {
  return baseline.name + ": " + decimals(baseline.report.false_alarms_per_hour(), 2) + ", " +
         decimals(baseline.report.median_lead_s(), 2) + " s";
}

std::optional<SweepSetup> set_up_sweep(const std::vector<std::string>& argv,
                                       const SweepCommand& command, int& exit_code) {
  std::vector<OptionSpec> options = {{"model", true, "model file (required)"},
                                     {"out", true, "folder for the report (required)"}};
  options.insert(options.end(), command.options.begin(), command.options.end());
  append_sweep_recording_options(options);
  options.push_back({"help", false, "show this help"});
  core::Result<Args> args = Args::parse(argv, options);
  if (!args) {
    exit_code = fail("experiment", args.status(), kExitUsage);
    return std::nullopt;
  }
  if (args->has("help")) {
    std::printf("%s", format_help(command.usage, command.summary, options).c_str());
    exit_code = kExitOk;
    return std::nullopt;
  }
  SweepSetup setup{*args, *args->string("model", ""), *args->string("out", ""), {}, nullptr, {}};
  core::Status status = core::Status::ok();
  if (setup.model_path.empty()) status = core::Status::invalid_argument("--model FILE is required");
  if (status.is_ok() && setup.out.empty()) {
    status = core::Status::invalid_argument("--out DIR is required");
  }
  core::Result<SweepRecordings> recordings = sweep_recordings_from(*args);
  if (status.is_ok()) status = recordings.status();
  if (!status.is_ok()) {
    exit_code = fail("experiment", status, kExitUsage);
    return std::nullopt;
  }
  setup.recordings = *recordings;
  core::Result<std::shared_ptr<const core::Model>> model = core::load_model(setup.model_path);
  core::Result<Sensing> sensing =
      model ? sensing_of_model((*model)->definition()) : core::Result<Sensing>(model.status());
  if (!sensing) {
    exit_code = fail("experiment", sensing.status());
    return std::nullopt;
  }
  setup.model = *model;
  setup.sensing = *sensing;
  return setup;
}

nlohmann::json sweep_results_json(const SweepSetup& setup, const std::string& points_key,
                                  nlohmann::json points) {
  const SweepRecordings& r = setup.recordings;
  return {{"model", setup.model->definition().name},
          {"location", r.location},
          {"first_id", r.first_id},
          {"recordings", r.recordings},
          {"minutes", r.minutes},
          {"seed", r.seed},
          {points_key, std::move(points)}};
}

int write_sweep_report(const SweepSetup& setup, const std::string& readme,
                       const nlohmann::json& results) {
  std::error_code ec;
  std::filesystem::create_directories(setup.out, ec);
  if (ec) return fail("experiment", core::Status::io_error(setup.out + ": " + ec.message()));
  for (const auto& [file, text] :
       {std::pair{"README.md", readme}, std::pair{"results.json", results.dump(1) + "\n"}}) {
    if (const core::Status s = core::write_file(std::filesystem::path(setup.out) / file, text);
        !s.is_ok()) {
      return fail("experiment", s);
    }
  }
  std::printf("wrote %s/README.md and results.json\n", setup.out.c_str());
  return kExitOk;
}

}  // namespace lanecast::cli
