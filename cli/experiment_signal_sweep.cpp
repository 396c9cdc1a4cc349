// lanecast experiment signal-sweep --model M --out reports/signal-sweep: how a model's warning
// depends on the two turn-indicator assumptions no study has published (docs/simulation.md, "Turn
// indicator"): how long before the lateral motion drivers signal, and how often a signal is
// followed by no lane change. Recordings of one location are simulated at each point
// (cli/simulation_sweep.hpp); the indicator is drawn after the motion, so every point's vehicles
// move exactly alike and only the indicator differs. One more point has sources that report no
// indicator at all: what the model warns from the motion alone.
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
#include "core/sim/signalling.hpp"

namespace lanecast::cli {

namespace {

struct SignalPoint {
  core::SignallingMix mix;
  bool reported = true;  // false: the sources report no indicator (indicator share 0)
};

struct PointResult {
  SignalPoint point;
  core::LateralStatistics lateral;  // of the true tracks: the signals as drawn
  SweepScore score;
};

struct SweepPoints {
  std::vector<double> leads;
  std::vector<double> unfollowed;
  std::vector<SignalPoint> points;
};

// One point per lead (the other assumptions at their defaults), one per unfollowed share that is
// not the default (the lead at its default), and the default without an indicator.
std::vector<SignalPoint> sweep_points(const SweepPoints& in) {
  std::vector<SignalPoint> points;
  const core::SignallingMix defaults;
  for (const double lead : in.leads) {
    SignalPoint p;
    p.mix.lead_median_s = lead;
    points.push_back(p);
  }
  for (const double share : in.unfollowed) {
    if (share == defaults.unfollowed_share) continue;
    SignalPoint p;
    p.mix.unfollowed_share = share;
    points.push_back(p);
  }
  points.push_back({defaults, false});
  return points;
}

core::Result<SweepPoints> sweep_points_of(const Args& args) {
  // The ranges `lanecast simulate` accepts.
  core::Result<std::vector<double>> leads =
      args.numbers("signal-lead", {0.5, 1.0, 1.5, 3.0}, 0.1, 10.0);
  if (!leads) return leads.status();
  core::Result<std::vector<double>> unfollowed =
      args.numbers("unfollowed-signals", {0.0, 0.05, 0.15}, 0.0, 1.0);
  if (!unfollowed) return unfollowed.status();
  SweepPoints in{*leads, *unfollowed, {}};
  in.points = sweep_points(in);
  return in;
}

core::Result<PointResult> score_point(const SweepSetup& setup, const SignalPoint& point) {
  core::Result<std::vector<core::Recording>> truth = simulate_sweep(
      setup.recordings, [&point](core::RecordingPlan& plan) { plan.signalling = point.mix; });
  if (!truth) return truth.status();
  std::vector<const core::Recording*> truth_ptrs;
  for (const core::Recording& r : *truth) truth_ptrs.push_back(&r);
  Sensing sensing = setup.sensing;
  if (!point.reported) sensing.profile.indicator_share = 0.0;
  return PointResult{point, core::compute_lateral_statistics(truth_ptrs),
                     score_sweep_point(*setup.model, sensing, *truth)};
}

std::string point_label(const SignalPoint& p) {
  if (!p.reported) return "no indicator reported";
  return core::format_text("lead %g s, unfollowed %g%%", p.mix.lead_median_s,
                           100.0 * p.mix.unfollowed_share);
}

std::string sweep_readme(const SweepSetup& setup, const SweepPoints& in,
                         const std::vector<PointResult>& results) {
  std::string md = "# The warning against the turn indicator's assumptions\n\nMade by:\n\n```sh\n";
  md += "lanecast experiment signal-sweep --model " + setup.model_path + " --out " + setup.out;
  for (const double v : in.leads) md += " --signal-lead " + core::format_text("%g", v);
  for (const double v : in.unfollowed) md += " --unfollowed-signals " + core::format_text("%g", v);
  md += " \\\n  " + sweep_recording_flags(setup.recordings) + "\n```\n\n";
  md += "Model: `" + setup.model->definition().name +
        "` at its own decision rule. Data: " + describe(setup.recordings) +
        ", simulated at each point with the drivers' turn indicator drawn as `lanecast simulate "
        "--signal-lead L --unfollowed-signals U` draws it: L the median (log-normal, sigma 0.5) "
        "of how long before the lateral motion starts the 60% who signal early do so, U the "
        "signals no lane change follows per signalled lane change. The simulator's defaults are "
        "L = 1.5 s and U = 5%; neither is published. The vehicles move alike at every point; the "
        "last point reports no indicator (`--indicator-share 0`, as from highD or radar). Scored "
        "per alarm as docs/early-warning.md defines it; 95% bootstrap intervals over lane "
        "changes and vehicles.\n\n";
  md +=
      "| signals | before the lateral start / after / never, measured | signal before the start, "
      "median, measured | lane changes | recall | warned >= 1 s / >= 2 s ahead | median lead, s "
      "[95% CI] | false alarms per vehicle-hour [95% CI] | best lateral baseline at the same "
      "recall: false alarms per vehicle-hour, median lead |\n|---|---|---|---|---|---|---|---|---|"
      "\n";
  using Signal = core::LaneChangeMotion::Signal;
  for (const PointResult& r : results) {
    const core::AlarmReport& report = r.score.report;
    const core::AlarmIntervals ci = core::bootstrap_intervals(report, setup.recordings.seed);
    md += "| " + point_label(r.point) + " | " +
          decimals(100.0 * r.lateral.signal_share(Signal::kBeforeOnset), 0) + " / " +
          decimals(100.0 * r.lateral.signal_share(Signal::kAfterOnset), 0) + " / " +
          decimals(100.0 * r.lateral.signal_share(Signal::kNever), 0) + "% | " +
          decimals(r.lateral.signal_lead_s.p50, 2) + " s | " +
          std::to_string(report.lane_changes.size()) + " | " + decimals(report.recall(), 3) +
          " | " + decimals(report.recall_with_lead(1.0), 3) + " / " +
          decimals(report.recall_with_lead(2.0), 3) + " | " + lead_cell(report, ci) + " | " +
          false_alarm_cell(report, ci) + " | " + baseline_cell(r.score.at_recall) + " |\n";
  }
  md +=
      "\nMeasured from the true tracks (core/data/lateral_statistics.hpp): when the indicator "
      "towards the new lane came on, against the onset of the fitted lateral motion. Exposure: "
      "judged vehicle-hours.\n\nFigures as JSON: results.json.\n";
  return md;
}

nlohmann::json sweep_json(const SweepSetup& setup, const std::vector<PointResult>& results) {
  nlohmann::json points = nlohmann::json::array();
  for (const PointResult& r : results) {
    nlohmann::json point = sweep_score_json(r.score, setup.recordings.seed);
    point["signal_lead_median_s"] = r.point.mix.lead_median_s;
    point["unfollowed_share"] = r.point.mix.unfollowed_share;
    point["indicator_reported"] = r.point.reported;
    point["measured_signal_before_onset_median_s"] = r.lateral.signal_lead_s.p50;
    points.push_back(std::move(point));
  }
  return sweep_results_json(setup, "points", std::move(points));
}

}  // namespace

int run_experiment_signal_sweep(const std::vector<std::string>& argv) {
  const SweepCommand command{
      "lanecast experiment signal-sweep --model M --out DIR [--signal-lead S]... "
      "[--unfollowed-signals U]...",
      "A model's alarms on recordings simulated under several assumptions about the turn "
      "indicator, and without it.",
      {{"signal-lead", true,
        "a median lead of the early signals over the lateral start, s, 0.1..10 (repeatable; "
        "default 0.5, 1, 1.5 and 3)"},
       {"unfollowed-signals", true,
        "signals no lane change follows, per signalled lane change, 0..1 (repeatable; default 0, "
        "0.05 and 0.15)"}}};
  int exit_code = kExitOk;
  const std::optional<SweepSetup> setup = set_up_sweep(argv, command, exit_code);
  if (!setup) return exit_code;
  const core::Result<SweepPoints> in = sweep_points_of(setup->args);
  if (!in) return fail("experiment", in.status(), kExitUsage);
  std::vector<PointResult> results;
  for (const SignalPoint& point : in->points) {
    core::Result<PointResult> r = score_point(*setup, point);
    if (!r) return fail("experiment", r.status());
    std::printf("%s: %s\n", point_label(point).c_str(),
                core::format_alarm_report(r->score.report, setup->recordings.seed).c_str());
    std::fflush(stdout);
    results.push_back(std::move(*r));
  }
  return write_sweep_report(*setup, sweep_readme(*setup, *in, results),
                            sweep_json(*setup, results));
}

}  // namespace lanecast::cli
