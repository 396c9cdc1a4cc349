// lanecast experiment abort-sweep --model M --out reports/abort-sweep: how a model's alarms depend
// on the share of started lane changes that turn back, a rate no study has published (the
// simulator's default is 5%, docs/simulation.md). Recordings of one location are simulated at
// each share (cli/simulation_sweep.hpp: only the lane-change mix differs), every frame served
// through the model's rule, and each share's figures set beside the lateral baselines at the same
// recall. An aborted lane change is lane keeping by the scoring's definition, so an alarm at its
// start is a false alarm: this measures the floor that puts under any early warning.
#include <cstdio>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/args.hpp"
#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "cli/dataset.hpp"
#include "cli/simulation_sweep.hpp"
#include "core/data/lateral_statistics.hpp"
#include "core/data/number_text.hpp"
#include "core/model/model.hpp"

namespace lanecast::cli {

namespace {

struct SweepInputs {
  std::string model_path;
  std::string out;
  SweepRecordings recordings;
  std::vector<double> shares;
};

struct ShareResult {
  double share = 0.0;
  int aborted_like = 0;  // aborted-like motions in the tracks (core::LateralStatistics)
  SweepScore score;
};

core::Result<SweepInputs> sweep_inputs(const Args& args) {
  SweepInputs in;
  in.model_path = *args.string("model", "");
  in.out = *args.string("out", "");
  if (in.model_path.empty()) return core::Status::invalid_argument("--model FILE is required");
  if (in.out.empty()) return core::Status::invalid_argument("--out DIR is required");
  core::Result<SweepRecordings> recordings = sweep_recordings_from(args);
  if (!recordings) return recordings.status();
  in.recordings = *recordings;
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

core::Result<ShareResult> score_share(const core::Model& model, const Sensing& sensing,
                                      const SweepInputs& in, double share) {
  core::Result<std::vector<core::Recording>> truth =
      simulate_sweep(in.recordings, [share](core::RecordingPlan& plan) {
        plan.simulation.lane_change_mix.aborted_share = share;
      });
  if (!truth) return truth.status();
  std::vector<const core::Recording*> truth_ptrs;
  for (const core::Recording& r : *truth) truth_ptrs.push_back(&r);
  return ShareResult{share, core::compute_lateral_statistics(truth_ptrs).aborted_like,
                     score_sweep_point(model, sensing, *truth)};
}

std::string sweep_readme(const SweepInputs& in, const std::string& model_name,
                         const std::vector<ShareResult>& results) {
  std::string md =
      "# False alarms against the share of aborted lane changes\n\nMade by:\n\n```sh\n";
  md += "lanecast experiment abort-sweep --model " + in.model_path + " --out " + in.out;
  for (const double share : in.shares) md += " --aborted-share " + core::format_text("%g", share);
  md += " \\\n  " + sweep_recording_flags(in.recordings) + "\n```\n\n";
  md += "Model: `" + model_name + "` at its own decision rule. Data: " + describe(in.recordings) +
        ", simulated at each share of started lane changes that turn back before "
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
    const core::AlarmReport& report = r.score.report;
    const core::AlarmIntervals ci = core::bootstrap_intervals(report, in.recordings.seed);
    const double hours = report.exposure_hours;
    const int rest = report.false_alarms - r.score.false_alarms_at_aborts;
    const BaselineAt& at_lead = r.score.at_lead;
    md += "| " + decimals(100.0 * r.share, 0) + "% | " +
          std::to_string(report.lane_changes.size()) + " | " + decimals(r.aborted_like / hours, 2) +
          " | " + decimals(report.recall(), 3) + " | " + decimals(report.median_lead_s(), 2) +
          " | " + false_alarm_cell(report, ci) + " | " +
          std::to_string(r.score.false_alarms_at_aborts) + " of " +
          std::to_string(report.false_alarms) + " | " + decimals(rest / hours, 2) + " | " +
          baseline_cell(r.score.at_recall) + " | " + at_lead.name + ": " +
          decimals(at_lead.report.false_alarms_per_hour(), 2) + ", " +
          decimals(at_lead.report.recall(), 3) + " |\n";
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
    nlohmann::json point = sweep_score_json(r.score, in.recordings.seed);
    point["aborted_share"] = r.share;
    point["aborted_like_motions"] = r.aborted_like;
    shares.push_back(std::move(point));
  }
  const SweepRecordings& rec = in.recordings;
  return {{"model", model_name},      {"location", rec.location},
          {"first_id", rec.first_id}, {"recordings", rec.recordings},
          {"minutes", rec.minutes},   {"seed", rec.seed},
          {"shares", shares}};
}

}  // namespace

int run_experiment_abort_sweep(const std::vector<std::string>& argv) {
  std::vector<OptionSpec> options = {
      {"model", true, "model file (required)"},
      {"out", true, "folder for the report (required)"},
      {"aborted-share", true,
       "a share of started lane changes that turn back, 0..0.5 (repeatable; default 0, 0.02, 0.05 "
       "and 0.1)"},
  };
  append_sweep_recording_options(options);
  options.push_back({"help", false, "show this help"});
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
                core::format_alarm_report(r->score.report, in->recordings.seed).c_str());
    std::fflush(stdout);
    results.push_back(std::move(*r));
  }
  const std::string name = (*model)->definition().name;
  if (const core::Status s = write_sweep_report(in->out, sweep_readme(*in, name, results),
                                                sweep_json(*in, name, results));
      !s.is_ok()) {
    return fail("experiment", s);
  }
  std::printf("wrote %s/README.md and results.json\n", in->out.c_str());
  return kExitOk;
}

}  // namespace lanecast::cli
