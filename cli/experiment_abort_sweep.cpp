// lanecast experiment abort-sweep --model M --out reports/abort-sweep: how a model's alarms depend
// on the share of started lane changes that turn back, a rate no study has published (the
// simulator's default is 5%, docs/simulation.md). Recordings of one location are simulated at
// each share (the same ids and seed, so only the lane-change mix differs), every frame served
// through the model's rule, and each share's figures set beside the lateral baselines at the same
// recall. An aborted lane change is lane keeping by the scoring's definition, so an alarm at its
// start is a false alarm: this measures the floor that puts under any early warning.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/alarm_scoring.hpp"
#include "cli/args.hpp"
#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "cli/dataset.hpp"
#include "cli/early_warning.hpp"
#include "core/data/highd_io.hpp"
#include "core/data/lateral_statistics.hpp"
#include "core/data/number_text.hpp"
#include "core/model/model.hpp"
#include "core/sim/recorder.hpp"

namespace lanecast::cli {

namespace {

struct SweepInputs {
  std::string model_path;
  std::string out;
  int location = 1;
  int first_id = 201;
  int recordings = 8;
  double minutes = 17.0;
  std::uint64_t seed = 1;
  std::vector<double> shares;
};

struct BaselineAt {
  std::string name;
  core::AlarmReport report;
};

// Keeps `candidate` when it has fewer false alarms than what `best` holds.
void keep_best(BaselineAt& best, const std::string& name, const core::AlarmReport& candidate) {
  if (best.name.empty() ||
      candidate.false_alarms_per_hour() < best.report.false_alarms_per_hour()) {
    best = {name, candidate};
  }
}

struct ShareResult {
  double share = 0.0;
  int aborted_like = 0;  // aborted-like motions in the tracks (core::LateralStatistics)
  core::AlarmReport report;
  int false_alarms_at_aborts = 0;
  // The best lateral baselines (fewest false alarms) at the model's recall and at its median lead.
  BaselineAt at_recall;
  BaselineAt at_lead;
};

core::Result<SweepInputs> sweep_inputs(const Args& args) {
  SweepInputs in;
  in.model_path = *args.string("model", "");
  in.out = *args.string("out", "");
  if (in.model_path.empty()) return core::Status::invalid_argument("--model FILE is required");
  if (in.out.empty()) return core::Status::invalid_argument("--out DIR is required");
  core::Result<int> location = args.integer("location", 1, 1, core::kSimulatedLocations);
  core::Result<int> first_id = args.integer("first-id", 201, 1, 9000);
  core::Result<int> count = args.integer("recordings", 8, 1, 99);
  core::Result<double> minutes = args.number("minutes", 17.0, 0.5, 240.0);
  core::Result<std::uint64_t> seed = args.seed("seed", 1);
  for (const core::Status& s :
       {location.status(), first_id.status(), count.status(), minutes.status(), seed.status()}) {
    if (!s.is_ok()) return s;
  }
  in.location = *location;
  in.first_id = *first_id;
  in.recordings = *count;
  in.minutes = *minutes;
  in.seed = *seed;
  for (const std::string& text : args.all("aborted-share")) {
    double v = 0.0;
    if (!core::parse_double(text, v) || !(v >= 0.0 && v <= 0.5)) {
      return core::Status::invalid_argument("--aborted-share: expected a share in 0..0.5, got '" +
                                            text + "'");
    }
    in.shares.push_back(v);
  }
  if (in.shares.empty()) in.shares = {0.0, 0.02, 0.05, 0.10};
  return in;
}

core::Result<std::vector<core::Recording>> simulate_at(const SweepInputs& in, double share) {
  std::vector<core::Recording> out;
  for (int k = 0; k < in.recordings; ++k) {
    core::RecordingPlan plan = core::location_recording_plan(in.first_id + k, in.location, in.seed);
    plan.minutes = in.minutes;
    plan.simulation.lane_change_mix.aborted_share = share;
    core::Result<core::Recording> r = core::simulate_recording(plan);
    if (!r) return r.status();
    out.push_back(std::move(*r));
  }
  return out;
}

core::Result<ShareResult> score_share(const core::Model& model, const Sensing& sensing,
                                      const SweepInputs& in, double share) {
  core::Result<std::vector<core::Recording>> truth = simulate_at(in, share);
  if (!truth) return truth.status();
  ShareResult result;
  result.share = share;
  std::vector<const core::Recording*> truth_ptrs;
  for (const core::Recording& r : *truth) truth_ptrs.push_back(&r);
  result.aborted_like = core::compute_lateral_statistics(truth_ptrs).aborted_like;

  std::vector<core::Recording> sensed = *truth;
  apply_sensing(sensing, sensed);
  std::vector<const core::Recording*> ptrs;
  for (const core::Recording& r : sensed) ptrs.push_back(&r);
  result.report = judge(scores_of(model, ptrs, sensing.profile), model.decision());
  result.false_alarms_at_aborts = false_alarms_at_aborts(result.report, *truth);

  // Baselines read the ego's own lateral state, which sensing leaves as it is.
  const core::DecisionRule shape{0.5, 0.5, model.decision().k, model.decision().n};
  for (const Baseline b : {Baseline::kLateralSpeed, Baseline::kLateralOffset}) {
    std::vector<RecordingScores> scores;
    for (const core::Recording* r : ptrs) scores.push_back(baseline_scores(b, *r));
    keep_best(result.at_recall, baseline_name(b),
              judge(scores, rule_for_recall(scores, shape, result.report.recall())));
    keep_best(result.at_lead, baseline_name(b),
              judge(scores, rule_for_lead(scores, shape, result.report.median_lead_s())));
  }
  return result;
}

std::string sweep_readme(const SweepInputs& in, const std::string& model_name,
                         const std::vector<ShareResult>& results) {
  std::string md =
      "# False alarms against the share of aborted lane changes\n\nMade by:\n\n```sh\n";
  md += "lanecast experiment abort-sweep --model " + in.model_path + " --out " + in.out;
  for (const double share : in.shares) md += " --aborted-share " + core::format_text("%g", share);
  md += " \\\n  --location " + std::to_string(in.location) + " --first-id " +
        std::to_string(in.first_id) + " --recordings " + std::to_string(in.recordings) +
        " --minutes " + core::format_text("%g", in.minutes) + " --seed " + std::to_string(in.seed) +
        "\n```\n\n";
  md += "Model: `" + model_name +
        "` at its own decision rule. Data: " + std::to_string(in.recordings) +
        " recordings of simulated location " + std::to_string(in.location) + " (ids " +
        std::to_string(in.first_id) + "-" + std::to_string(in.first_id + in.recordings - 1) +
        ", seed " + std::to_string(in.seed) + ", " + decimals(in.minutes, 0) +
        " minutes each), simulated at each share of started lane changes that turn back before "
        "the crossing (`lanecast simulate --aborted-share`); nothing else differs. Scored per "
        "alarm as docs/early-warning.md defines it: an aborted lane change is lane keeping, so an "
        "alarm at its start is a false alarm. 95% bootstrap intervals.\n\n";
  md +=
      "| aborted share | lane changes | aborted-like motions per vehicle-hour | recall | median "
      "lead, s | false alarms per vehicle-hour [95% CI] | of them at an aborted-like motion | "
      "the rest, per vehicle-hour | best lateral baseline at the same recall: false alarms per "
      "vehicle-hour, median lead | at the same median lead: false alarms per vehicle-hour, "
      "recall |\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (const ShareResult& r : results) {
    const core::AlarmIntervals ci = core::bootstrap_intervals(r.report, in.seed);
    const double hours = r.report.exposure_hours;
    const int rest = r.report.false_alarms - r.false_alarms_at_aborts;
    md += "| " + decimals(100.0 * r.share, 0) + "% | " +
          std::to_string(r.report.lane_changes.size()) + " | " +
          decimals(r.aborted_like / hours, 2) + " | " + decimals(r.report.recall(), 3) + " | " +
          decimals(r.report.median_lead_s(), 2) + " | " +
          decimals(r.report.false_alarms_per_hour(), 2) + " [" +
          decimals(ci.false_alarms_per_hour.low, 2) + ", " +
          decimals(ci.false_alarms_per_hour.high, 2) + "] | " +
          std::to_string(r.false_alarms_at_aborts) + " of " +
          std::to_string(r.report.false_alarms) + " | " + decimals(rest / hours, 2) + " | " +
          r.at_recall.name + ": " + decimals(r.at_recall.report.false_alarms_per_hour(), 2) + ", " +
          decimals(r.at_recall.report.median_lead_s(), 2) + " s | " + r.at_lead.name + ": " +
          decimals(r.at_lead.report.false_alarms_per_hour(), 2) + ", " +
          decimals(r.at_lead.report.recall(), 3) + " |\n";
  }
  md +=
      "\nAborted-like motions are counted in the tracks (a lateral motion of 0.45 m/s or more "
      "towards a marking that turns back within 6 s without crossing it, "
      "core/data/lateral_statistics.hpp); a false alarm is at one when it overlaps it within "
      "1 s. Exposure: judged vehicle-hours.\n\nFigures as JSON: results.json.\n";
  return md;
}

nlohmann::json sweep_json(const SweepInputs& in, const std::string& model_name,
                          const std::vector<ShareResult>& results) {
  nlohmann::json shares = nlohmann::json::array();
  for (const ShareResult& r : results) {
    shares.push_back({{"aborted_share", r.share},
                      {"aborted_like_motions", r.aborted_like},
                      {"alarms", core::alarm_report_json(r.report, in.seed)},
                      {"false_alarms_at_aborted_like_motions", r.false_alarms_at_aborts},
                      {"best_lateral_baseline_at_same_recall",
                       {{"name", r.at_recall.name},
                        {"alarms", core::alarm_report_json(r.at_recall.report, in.seed)}}},
                      {"best_lateral_baseline_at_same_median_lead",
                       {{"name", r.at_lead.name},
                        {"alarms", core::alarm_report_json(r.at_lead.report, in.seed)}}}});
  }
  return {{"model", model_name},     {"location", in.location},
          {"first_id", in.first_id}, {"recordings", in.recordings},
          {"minutes", in.minutes},   {"seed", in.seed},
          {"shares", shares}};
}

}  // namespace

int run_experiment_abort_sweep(const std::vector<std::string>& argv) {
  const std::vector<OptionSpec> options = {
      {"model", true, "model file (required)"},
      {"out", true, "folder for the report (required)"},
      {"aborted-share", true,
       "a share of started lane changes that turn back, 0..0.5 (repeatable; default 0, 0.02, 0.05 "
       "and 0.1)"},
      {"location", true, "the simulated location, 1..6 (default 1)"},
      {"first-id", true, "id of the first recording (default 201, beyond the default data's)"},
      {"recordings", true, "recordings per share (default 8)"},
      {"minutes", true, "recorded minutes per recording (default 17)"},
      {"seed", true, "seed of the simulation and the intervals (default 1)"},
      {"help", false, "show this help"},
  };
  const std::string usage =
      "lanecast experiment abort-sweep --model M --out DIR [--aborted-share S]...";
  core::Result<Args> args = Args::parse(argv, options);
  if (!args) return fail("experiment", args.status(), kExitUsage);
  if (args->has("help")) {
    std::printf("%s", format_help(usage,
                                  "A model's alarms on recordings simulated at several shares of "
                                  "aborted lane changes, beside the lateral baselines.",
                                  options)
                          .c_str());
    return kExitOk;
  }
  core::Result<SweepInputs> in = sweep_inputs(*args);
  if (!in) return fail("experiment", in.status(), kExitUsage);
  core::Result<std::shared_ptr<const core::Model>> model = core::load_model(in->model_path);
  if (!model) return fail("experiment", model.status());
  core::Result<Sensing> sensing = sensing_of_model((*model)->definition());
  if (!sensing) return fail("experiment", sensing.status());

  std::vector<ShareResult> results;
  for (const double share : in->shares) {
    core::Result<ShareResult> r = score_share(**model, *sensing, *in, share);
    if (!r) return fail("experiment", r.status());
    std::printf("aborted share %.2f: %s\n", share,
                core::format_alarm_report(r->report, in->seed).c_str());
    std::fflush(stdout);
    results.push_back(std::move(*r));
  }
  const std::string name = (*model)->definition().name;
  std::error_code ec;
  std::filesystem::create_directories(in->out, ec);
  if (ec) return fail("experiment", core::Status::io_error(in->out + ": " + ec.message()));
  for (const auto& [file, text] :
       {std::pair{"README.md", sweep_readme(*in, name, results)},
        {"results.json", sweep_json(*in, name, results).dump(1) + "\n"}}) {
    if (const core::Status s = core::write_file(std::filesystem::path(in->out) / file, text);
        !s.is_ok()) {
      return fail("experiment", s);
    }
  }
  std::printf("wrote %s/README.md and results.json\n", in->out.c_str());
  return kExitOk;
}

}  // namespace lanecast::cli
