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

struct ShareResult {
  double share = 0.0;
  int aborted_like = 0;  // aborted-like motions in the tracks (core::LateralStatistics)
  SweepScore score;
};

core::Result<ShareResult> score_share(const SweepSetup& setup, double share) {
  core::Result<std::vector<core::Recording>> truth =
      simulate_sweep(setup.recordings, [share](core::RecordingPlan& plan) {
        plan.simulation.lane_change_mix.aborted_share = share;
      });
  if (!truth) return truth.status();
  std::vector<const core::Recording*> truth_ptrs;
  for (const core::Recording& r : *truth) truth_ptrs.push_back(&r);
  return ShareResult{share, core::compute_lateral_statistics(truth_ptrs).aborted_like,
                     score_sweep_point(*setup.model, setup.sensing, *truth)};
}

std::string sweep_readme(const SweepSetup& setup, const std::vector<double>& shares,
                         const std::vector<ShareResult>& results) {
  std::string md =
      "# False alarms against the share of aborted lane changes\n\nMade by:\n\n```sh\n";
  md += "lanecast experiment abort-sweep --model " + setup.model_path + " --out " + setup.out;
  for (const double share : shares) md += " --aborted-share " + core::format_text("%g", share);
  md += " \\\n  " + sweep_recording_flags(setup.recordings) + "\n```\n\n";
  md += "Model: `" + setup.model->definition().name +
        "` at its own decision rule. Data: " + describe(setup.recordings) +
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
    const core::AlarmIntervals ci = core::bootstrap_intervals(report, setup.recordings.seed);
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

nlohmann::json sweep_json(const SweepSetup& setup, const std::vector<ShareResult>& results) {
  nlohmann::json shares = nlohmann::json::array();
  for (const ShareResult& r : results) {
    nlohmann::json point = sweep_score_json(r.score, setup.recordings.seed);
    point["aborted_share"] = r.share;
    point["aborted_like_motions"] = r.aborted_like;
    shares.push_back(std::move(point));
  }
  return sweep_results_json(setup, "shares", std::move(shares));
}

}  // namespace

int run_experiment_abort_sweep(const std::vector<std::string>& argv) {
  const SweepCommand command{
      "lanecast experiment abort-sweep --model M --out DIR [--aborted-share S]...",
      "A model's alarms on recordings simulated at several shares of aborted lane changes, "
      "beside the lateral baselines.",
      {{"aborted-share", true,
        "a share of started lane changes that turn back, 0..0.5 (repeatable; default 0, 0.02, "
        "0.05 and 0.1)"}}};
  int exit_code = kExitOk;
  const std::optional<SweepSetup> setup = set_up_sweep(argv, command, exit_code);
  if (!setup) return exit_code;
  const core::Result<std::vector<double>> shares =
      setup->args.numbers("aborted-share", {0.0, 0.02, 0.05, 0.10}, 0.0, 0.5);
  if (!shares) return fail("experiment", shares.status(), kExitUsage);
  std::vector<ShareResult> results;
  for (const double share : *shares) {
    core::Result<ShareResult> r = score_share(*setup, share);
    if (!r) return fail("experiment", r.status());
    std::printf("aborted share %.2f: %s\n", share,
                core::format_alarm_report(r->score.report, setup->recordings.seed).c_str());
    std::fflush(stdout);
    results.push_back(std::move(*r));
  }
  return write_sweep_report(*setup, sweep_readme(*setup, *shares, results),
                            sweep_json(*setup, results));
}

}  // namespace lanecast::cli
