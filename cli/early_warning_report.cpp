// The early-warning experiment's report: reports/early-warning/README.md, results.json and plots.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "cli/early_warning.hpp"
#include "cli/svg.hpp"
#include "core/data/highd_io.hpp"
#include "core/data/number_text.hpp"

namespace lanecast::cli {

namespace {

std::string ids_text(const std::vector<int>& ids) {
  std::string s;
  for (int id : ids) {
    if (!s.empty()) s += ',';
    s += std::to_string(id);
  }
  return s;
}

// "0.912 [0.88, 0.94]"
std::string with_interval(double v, const core::Interval& i, int decimals) {
  if (!std::isfinite(v)) return "-";
  return core::format_text("%.*f [%.*f, %.*f]", decimals, v, decimals, i.low, decimals, i.high);
}

std::string seconds_text(double s) {
  return std::isfinite(s) ? core::format_text("%.2f s", s) : "-";
}

std::string ratio_text(double model, double baseline) {
  if (!(model > 0.0)) return baseline > 0.0 ? "model has none" : "-";
  return core::format_text("%.1fx", baseline / model);
}

// The lateral baseline with the fewest false alarms, `fa(reports)` of each baseline's reports,
// and that figure; an empty name when there is none.
template <typename Reports, typename FalseAlarms>
std::pair<std::string, double> fewest_lateral(const std::map<std::string, Reports>& baselines,
                                              FalseAlarms fa) {
  std::pair<std::string, double> best{"", std::numeric_limits<double>::infinity()};
  for (const auto& [name, reports] : baselines) {
    if (name.find("lateral") == std::string::npos) continue;
    if (fa(reports) < best.second) best = {name, fa(reports)};
  }
  return best;
}

// "right of named (share)" over the detected lane changes whose warning named a side; "-" for a
// model without direction.
std::string side_text(const core::AlarmReport& report) {
  if (report.sided() == 0) return "-";
  return core::format_text("%zu of %zu (%.1f%%)", report.right_side(), report.sided(),
                           100.0 * report.side_accuracy());
}

std::string headline_table(const EarlyWarningReport& r) {
  std::string t =
      "| model | sensing | recall [95% CI] | median lead, s [95% CI] | false alarms per "
      "vehicle-hour [95% CI] | of them at an aborted-like motion | lane changes | side named "
      "right | vehicle-hours | decision rule |\n"
      "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const ArmResult& a : r.arms) {
    const core::AlarmIntervals ci = core::bootstrap_intervals(a.report, r.seed);
    t += core::format_text(
        "| %s | %s | %s | %s | %s | %d of %d | %zu | %s | %.1f | %s |\n", a.name.c_str(),
        a.sensing.c_str(), with_interval(a.report.recall(), ci.recall, 3).c_str(),
        with_interval(a.report.median_lead_s(), ci.median_lead_s, 2).c_str(),
        with_interval(a.report.false_alarms_per_hour(), ci.false_alarms_per_hour, 2).c_str(),
        a.false_alarms_at_aborts, a.report.false_alarms, a.report.lane_changes.size(),
        side_text(a.report).c_str(), a.report.exposure_hours, rule_text(a.rule).c_str());
  }
  return t;
}

std::string baseline_table(const EarlyWarningReport& r) {
  std::string t =
      "| model | baseline | at the model's recall: false alarms / vehicle-hour, median lead | "
      "model's advantage | at the model's median lead: false alarms / vehicle-hour, recall | "
      "model's advantage |\n|---|---|---|---|---|---|\n";
  for (const ArmResult& a : r.arms) {
    const double model_fa = a.report.false_alarms_per_hour();
    for (const auto& [name, reports] : a.baselines) {
      const auto& [at_recall, at_lead] = reports;
      t += core::format_text("| %s | %s | %.2f, %s | %s | %.2f, %.3f | %s |\n", a.name.c_str(),
                             name.c_str(), at_recall.false_alarms_per_hour(),
                             seconds_text(at_recall.median_lead_s()).c_str(),
                             ratio_text(model_fa, at_recall.false_alarms_per_hour()).c_str(),
                             at_lead.false_alarms_per_hour(), at_lead.recall(),
                             ratio_text(model_fa, at_lead.false_alarms_per_hour()).c_str());
    }
  }
  return t;
}

// The baselines at the model's recall of lane changes warned at least 1 s and 2 s ahead.
std::string warned_table(const EarlyWarningReport& r) {
  std::string t = "| model | baseline |";
  for (const double ahead : kWarnedAheadS) {
    t += core::format_text(
        " warned >= %g s ahead: the model's recall, baseline's false alarms / vehicle-hour | "
        "model's advantage |",
        ahead);
  }
  t += "\n|---|---|---|---|---|---|\n";
  for (const ArmResult& a : r.arms) {
    const double model_fa = a.report.false_alarms_per_hour();
    for (const auto& [name, reports] : a.baselines_warned) {
      t += "| " + a.name + " | " + name + " |";
      for (std::size_t i = 0; i < reports.size(); ++i) {
        t += core::format_text(" %.3f, %.2f | %s |", a.report.recall_with_lead(kWarnedAheadS[i]),
                               reports[i].false_alarms_per_hour(),
                               ratio_text(model_fa, reports[i].false_alarms_per_hour()).c_str());
      }
      t += "\n";
    }
  }
  return t;
}

// The best lateral baseline's false alarms and the model's advantage over them: "lateral speed
// threshold 10.35, 5.9x".
template <typename Reports, typename FalseAlarms>
std::string best_lateral_text(const std::map<std::string, Reports>& baselines, FalseAlarms fa,
                              double model_fa) {
  const auto [name, baseline_fa] = fewest_lateral(baselines, fa);
  if (name.empty()) return "-";
  return core::format_text("%s %.2f, %s", name.c_str(), baseline_fa,
                           ratio_text(model_fa, baseline_fa).c_str());
}

// Each model under its rule calibrated for the budget on the site's recordings, on the test.
std::string site_table(const EarlyWarningReport& r) {
  std::string t =
      "| model | sensing | decision rule | on the site's recordings: false alarms per "
      "vehicle-hour, recall | recall [95% CI] | median lead, s [95% CI] | false alarms per "
      "vehicle-hour [95% CI] | of them at an aborted-like motion | best lateral baseline at the "
      "model's recall: false alarms per vehicle-hour, model's advantage |";
  for (const double ahead : kWarnedAheadS) {
    t += core::format_text(" the same at its recall of lane changes warned >= %g s ahead |", ahead);
  }
  t += "\n|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const ArmResult& a : r.arms) {
    if (!a.site) continue;
    const SiteCalibrated& c = *a.site;
    const double fa = c.report.false_alarms_per_hour();
    const core::AlarmIntervals ci = core::bootstrap_intervals(c.report, r.seed);
    t += core::format_text(
        "| %s | %s | %s | %.2f, %.3f | %s | %s | %s | %d of %d | %s |", a.name.c_str(),
        a.sensing.c_str(), rule_text(c.rule).c_str(), c.on_site.false_alarms_per_hour(),
        c.on_site.recall(), with_interval(c.report.recall(), ci.recall, 3).c_str(),
        with_interval(c.report.median_lead_s(), ci.median_lead_s, 2).c_str(),
        with_interval(fa, ci.false_alarms_per_hour, 2).c_str(), c.false_alarms_at_aborts,
        c.report.false_alarms,
        best_lateral_text(
            c.baselines_at_recall, [](const auto& b) { return b.false_alarms_per_hour(); }, fa)
            .c_str());
    for (std::size_t i = 0; i < std::size(kWarnedAheadS); ++i) {
      t +=
          " " +
          best_lateral_text(
              c.baselines_warned, [i](const auto& b) { return b[i].false_alarms_per_hour(); }, fa) +
          " |";
    }
    t += "\n";
  }
  return t;
}

std::string calibration_table(const EarlyWarningReport& r) {
  std::string t =
      "| model | windows | expected calibration error | predicted -> observed by bin |\n"
      "|---|---|---|---|\n";
  for (const ArmResult& a : r.arms) {
    std::string bins;
    for (const ReliabilityBin& b : a.calibration.bins) {
      if (b.windows == 0) continue;
      bins += core::format_text("%s%.2f->%.2f", bins.empty() ? "" : ", ", b.predicted, b.observed);
    }
    t += core::format_text("| %s | %zu | %.4f | %s |\n", a.name.c_str(), a.calibration.windows,
                           a.calibration.expected_calibration_error, bins.c_str());
  }
  return t;
}

std::string goal_row(const std::string& goal, const std::string& measured, bool met) {
  return "| " + goal + " | " + measured + " | " + (met ? "yes" : "**no**") + " |\n";
}

// The goals at the rules calibrated for the site (--site-data): all three figures at one rule,
// the advantage over the lateral baselines, and ACC under radar against CACC under V2V.
std::string site_goal_rows(const SiteCalibrated& cacc, const ArmResult* acc_radar,
                           const ArmResult* cacc_v2v) {
  const core::AlarmReport& m = cacc.report;
  const double fa = m.false_alarms_per_hour();
  std::string t = goal_row(
      "recall >= 0.90, median lead >= 2.5 s and <= 2 false alarms per vehicle-hour at one rule, "
      "calibrated for the site",
      core::format_text("recall %.3f, median lead %s, %.2f false alarms per vehicle-hour",
                        m.recall(), seconds_text(m.median_lead_s()).c_str(), fa),
      m.recall() >= 0.90 && m.median_lead_s() >= 2.5 && fa <= 2.0);
  t += goal_row("<= 2 false alarms per vehicle-hour at the rule calibrated for the site",
                core::format_text("%.2f", fa), fa <= 2.0);
  for (std::size_t i = 0; i < std::size(kWarnedAheadS); ++i) {
    const auto [name, baseline_fa] = fewest_lateral(
        cacc.baselines_warned, [i](const auto& b) { return b[i].false_alarms_per_hour(); });
    if (name.empty()) continue;
    t += goal_row(
        core::format_text("at the same rule and the recall of lane changes warned >= %g s "
                          "ahead, >= 5x fewer false alarms than the best lateral baseline",
                          kWarnedAheadS[i]),
        name + ": " + ratio_text(fa, baseline_fa), baseline_fa > 0.0 && fa * 5.0 <= baseline_fa);
  }
  if (acc_radar != nullptr && acc_radar->site && cacc_v2v != nullptr && cacc_v2v->site) {
    const double a = acc_radar->site->report.false_alarms_per_hour();
    const double c = cacc_v2v->site->report.false_alarms_per_hour();
    t += goal_row("ACC under radar at most 2x the false alarms of CACC under V2V, both calibrated",
                  core::format_text("%.2f against %.2f", a, c), a <= 2.0 * c);
  }
  return t;
}

// The goals against the figures.
std::string goals_table(const EarlyWarningReport& r) {
  const ArmResult* cacc = nullptr;
  const ArmResult* acc_radar = nullptr;
  const ArmResult* cacc_v2v = nullptr;
  for (const ArmResult& a : r.arms) {
    if (a.features == "cacc" && a.sensing == "ideal") cacc = &a;
    if (a.features == "cacc" && a.sensing == "v2v") cacc_v2v = &a;
    if (a.features == "acc" && a.sensing == "radar") acc_radar = &a;
  }
  std::string t = "| goal | measured | met |\n|---|---|---|\n";
  if (cacc == nullptr) return t;
  const core::AlarmReport& m = cacc->report;
  auto row = [&](const std::string& goal, const std::string& measured, bool met) {
    t += goal_row(goal, measured, met);
  };
  row("recall >= 0.90", core::format_text("%.3f", m.recall()), m.recall() >= 0.90);
  row("median lead >= 2.5 s", seconds_text(m.median_lead_s()), m.median_lead_s() >= 2.5);
  row("<= 2 false alarms per vehicle-hour",
      core::format_text(
          "%.2f (%.2f overlap an aborted-like motion; the test vehicles make %.2f such "
          "motions per vehicle-hour)",
          m.false_alarms_per_hour(),
          m.exposure_hours > 0.0 ? cacc->false_alarms_at_aborts / m.exposure_hours : 0.0,
          cacc->aborted_like_per_hour),
      m.false_alarms_per_hour() <= 2.0);
  const auto five_times = [&](const std::string& goal, const std::pair<std::string, double>& b) {
    if (b.first.empty()) return;
    row(goal, b.first + ": " + ratio_text(m.false_alarms_per_hour(), b.second),
        b.second > 0.0 && m.false_alarms_per_hour() * 5.0 <= b.second);
  };
  five_times("at the same recall, >= 5x fewer false alarms than the best lateral baseline",
             fewest_lateral(cacc->baselines, [](const auto& reports) {
               return reports.first.false_alarms_per_hour();
             }));
  for (std::size_t i = 0; i < std::size(kWarnedAheadS); ++i) {
    five_times(core::format_text("the same, at the recall of lane changes warned >= %g s ahead",
                                 kWarnedAheadS[i]),
               fewest_lateral(cacc->baselines_warned, [i](const auto& reports) {
                 return reports[i].false_alarms_per_hour();
               }));
  }
  if (acc_radar != nullptr && cacc_v2v != nullptr) {
    const double a = acc_radar->report.false_alarms_per_hour();
    const double c = cacc_v2v->report.false_alarms_per_hour();
    row("ACC under radar at most 2x the false alarms of CACC under V2V",
        core::format_text("%.2f against %.2f", a, c), a <= 2.0 * c);
  }
  if (cacc->site) t += site_goal_rows(*cacc->site, acc_radar, cacc_v2v);
  return t;
}

ChartSeries curve_series(const std::string& name, const std::string& colour,
                         const std::vector<CurvePoint>& curve) {
  ChartSeries s{name, colour, {}};
  for (const CurvePoint& p : curve) {
    if (std::isfinite(p.median_lead_s) && p.false_alarms_per_hour > 0.0) {
      s.points.emplace_back(p.median_lead_s, std::log10(p.false_alarms_per_hour));
    }
  }
  return s;
}

const std::vector<std::string> kColours = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd",
                                           "#ff7f0e", "#8c564b", "#17becf"};

std::string tradeoff_plot(const ArmResult& a) {
  std::vector<ChartSeries> series = {curve_series(a.name + " (LSTM)", kColours[0], a.curve)};
  std::size_t c = 1;
  for (const auto& [name, curve] : a.baseline_curves) {
    series.push_back(curve_series(name, kColours[c++ % kColours.size()], curve));
  }
  ChartOptions o;
  o.title = a.name + ": false alarms against lead time, thresholds swept (test recordings)";
  o.x_label = "median lead time (s)";
  o.y_label = "log10 false alarms per vehicle-hour";
  o.reference_lines = {{std::log10(2.0), "2 per vehicle-hour"}};
  return line_chart(series, o);
}

std::string lead_plot(const EarlyWarningReport& r) {
  std::vector<ChartSeries> series;
  std::size_t c = 0;
  for (const ArmResult& a : r.arms) {
    std::vector<double> leads = a.report.leads_s();
    std::sort(leads.begin(), leads.end());
    ChartSeries s{a.name, kColours[c++ % kColours.size()], {}};
    for (std::size_t i = 0; i < leads.size(); ++i) {
      s.points.emplace_back(leads[i],
                            static_cast<double>(i + 1) / static_cast<double>(leads.size()));
    }
    series.push_back(std::move(s));
  }
  ChartOptions o;
  o.title = "Lead time of detected lane changes (cumulative share; capped at 5 s)";
  o.x_label = "lead time before the crossing (s)";
  o.y_label = "share of detected lane changes";
  o.y_min = 0.0;
  o.y_max = 1.0;
  return line_chart(series, o);
}

std::string reliability_plot(const EarlyWarningReport& r) {
  std::vector<ChartSeries> series = {{"perfect calibration", "#999999", {{0, 0}, {1, 1}}}};
  std::size_t c = 0;
  for (const ArmResult& a : r.arms) {
    ChartSeries s{a.name, kColours[c++ % kColours.size()], {}};
    for (const ReliabilityBin& b : a.calibration.bins) {
      if (b.windows > 0) s.points.emplace_back(b.predicted, b.observed);
    }
    series.push_back(std::move(s));
  }
  ChartOptions o;
  o.title = "Reliability: share of windows that cross within the horizon, by predicted P";
  o.x_label = "predicted P(crosses within the horizon)";
  o.y_label = "observed share";
  o.x_min = o.y_min = 0.0;
  o.x_max = o.y_max = 1.0;
  return line_chart(series, o);
}

nlohmann::json curve_json(const std::vector<CurvePoint>& curve) {
  nlohmann::json j = nlohmann::json::array();
  for (const CurvePoint& p : curve) {
    j.push_back({{"threshold", p.threshold},
                 {"recall", p.recall},
                 {"median_lead_s", std::isfinite(p.median_lead_s) ? nlohmann::json(p.median_lead_s)
                                                                  : nlohmann::json(nullptr)},
                 {"false_alarms_per_vehicle_hour", p.false_alarms_per_hour}});
  }
  return j;
}

// A baseline's reports at the model's recalls of warnings kWarnedAheadS ahead.
void add_warned_json(nlohmann::json& baseline, const std::vector<core::AlarmReport>& warned,
                     std::uint64_t seed) {
  for (std::size_t i = 0; i < warned.size(); ++i) {
    baseline[core::format_text("at_recall_warned_%gs_ahead", kWarnedAheadS[i])] =
        core::alarm_report_json(warned[i], seed);
  }
}

nlohmann::json site_json(const SiteCalibrated& c, std::uint64_t seed) {
  nlohmann::json baselines = nlohmann::json::object();
  for (const auto& [name, at_recall] : c.baselines_at_recall) {
    baselines[name]["at_recall"] = core::alarm_report_json(at_recall, seed);
    add_warned_json(baselines[name], c.baselines_warned.at(name), seed);
  }
  nlohmann::json on_site = core::alarm_report_json(c.on_site, seed);
  on_site.erase("leads_s");
  return {{"rule", rule_json(c.rule)},
          {"alarms_on_site", on_site},
          {"alarms", core::alarm_report_json(c.report, seed)},
          {"false_alarms_at_aborted_like_motions", c.false_alarms_at_aborts},
          {"baselines", baselines}};
}

nlohmann::json results_json(const EarlyWarningReport& r) {
  nlohmann::json arms = nlohmann::json::array();
  for (const ArmResult& a : r.arms) {
    nlohmann::json baselines = nlohmann::json::object();
    for (const auto& [name, reports] : a.baselines) {
      baselines[name] = {{"at_recall", core::alarm_report_json(reports.first, r.seed)},
                         {"at_median_lead", core::alarm_report_json(reports.second, r.seed)},
                         {"curve", curve_json(a.baseline_curves.at(name))}};
      add_warned_json(baselines[name], a.baselines_warned.at(name), r.seed);
    }
    nlohmann::json bins = nlohmann::json::array();
    for (const ReliabilityBin& b : a.calibration.bins) {
      bins.push_back(
          {{"predicted", b.predicted}, {"observed", b.observed}, {"windows", b.windows}});
    }
    arms.push_back({{"name", a.name},
                    {"features", a.features},
                    {"sensing", a.sensing},
                    {"rule", rule_json(a.rule)},
                    {"alarms", core::alarm_report_json(a.report, r.seed)},
                    {"false_alarms_at_aborted_like_motions", a.false_alarms_at_aborts},
                    {"aborted_like_motions_per_vehicle_hour", a.aborted_like_per_hour},
                    {"curve", curve_json(a.curve)},
                    {"calibration",
                     {{"expected_calibration_error", a.calibration.expected_calibration_error},
                      {"windows", a.calibration.windows},
                      {"bins", bins}}},
                    {"baselines", baselines},
                    {"training_seconds", a.seconds},
                    {"best_epoch", a.best_epoch}});
    if (a.site) arms.back()["site_calibrated"] = site_json(*a.site, r.seed);
  }
  return {{"held_out_location", r.held_out_location},
          {"recordings", {{"train", r.train}, {"validation", r.validation}, {"test", r.test}}},
          {"false_alarm_budget", r.budget},
          {"seed", r.seed},
          {"data", r.data},
          {"site", {{"data", r.site_data}, {"recordings", r.site}}},
          {"seconds", r.seconds},
          {"arms", arms}};
}

std::string readme(const EarlyWarningReport& r) {
  std::string data;
  for (const std::string& d : r.data) data += " --data " + d;
  for (const std::string& d : r.site_data) data += " --site-data " + d;
  std::string s =
      "# Early warning, scored per alarm\n\nMade by:\n\n```sh\nlanecast experiment "
      "early-warning" +
      data + " --out reports/early-warning\n```\n\n";
  s += core::format_text(
      "Data: recordings of simulated location %d held out for testing (%s), validation %s (model "
      "selection and the decision rule), training %s. Every frame of every test vehicle is served, "
      "as lanecastd serves it; alarms are scored as docs/early-warning.md defines them: an episode "
      "is "
      "a run of 'change' decisions (gaps under 0.5 s bridged), a lane change is detected when an "
      "episode covers a frame of the 5 s before its crossing (lead capped at 5 s), a false alarm "
      "overlaps no [crossing - 5 s, crossing + 1 s] of the vehicle, the last 5 s of a vehicle in "
      "view are neither judged nor exposure. 95%% bootstrap intervals over lane changes (recall, "
      "lead) and over vehicles (false alarms).\n\n",
      r.held_out_location, ids_text(r.test).c_str(), ids_text(r.validation).c_str(),
      ids_text(r.train).c_str());
  s += core::format_text(
      "Recipe: `%s`; features `%s` (or `acc`); the threshold chosen on validation for at most %g "
      "false alarms per vehicle-hour. Sensing: docs/sensing.md. The run took %.0f s.\n\n",
      r.recipe.train_options().c_str(), early_warning_spec_options("cacc").c_str(), r.budget,
      r.seconds);
  s += "## Alarms on the held-out location\n\n" + headline_table(r);
  if (!r.site.empty()) {
    s += core::format_text(
        "\n## Calibrated for the site\n\nThe rule above was chosen on the validation recordings "
        "(other locations). Here each model's rule is chosen again for %g false alarms per "
        "vehicle-hour on recordings %s of the held-out location, which the test does not use "
        "(`lanecast calibrate`: the network and the rule's k of n and off/on ratio kept), then "
        "judged on the test recordings.\n\n",
        r.budget, ids_text(r.site).c_str());
    s += site_table(r);
  }
  s += "\n## The goals\n\n" + goals_table(r);
  s += "\n## Beside the baselines\n\nEach baseline's threshold is set so that it reaches the "
       "model's recall (left), or its median lead (right); 'model's advantage' is the "
       "baseline's false alarms over the model's.\n\n" +
       baseline_table(r);
  s += "\nAn alarm at the crossing counts in plain recall and warns nobody: here each baseline is "
       "set to the model's recall of lane changes warned at least 1 s (left) and 2 s (right) "
       "ahead.\n\n" +
       warned_table(r);
  s += "\n## Calibration\n\nP(change) against the share of windows that cross within the "
       "horizon, test windows at the natural ratio.\n\n" +
       calibration_table(r);
  s += "\n## Plots\n\n- [lead_times.svg](lead_times.svg): lead-time distributions\n"
       "- [reliability.svg](reliability.svg): calibration\n";
  for (std::size_t i = 0; i < r.arms.size(); ++i) {
    s += core::format_text(
        "- [tradeoff_%zu.svg](tradeoff_%zu.svg): %s, false alarms against lead time\n", i + 1,
        i + 1, r.arms[i].name.c_str());
  }
  s += "\nFigures as JSON: results.json.\n";
  return s;
}

}  // namespace

core::Status write_early_warning_report(const EarlyWarningReport& report, const std::string& out) {
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) return core::Status::io_error(out + ": " + ec.message());
  const std::filesystem::path dir(out);
  LANECAST_RETURN_IF_ERROR(core::write_file(dir / "README.md", readme(report)));
  LANECAST_RETURN_IF_ERROR(
      core::write_file(dir / "results.json", results_json(report).dump(1) + "\n"));
  LANECAST_RETURN_IF_ERROR(core::write_file(dir / "lead_times.svg", lead_plot(report)));
  LANECAST_RETURN_IF_ERROR(core::write_file(dir / "reliability.svg", reliability_plot(report)));
  for (std::size_t i = 0; i < report.arms.size(); ++i) {
    LANECAST_RETURN_IF_ERROR(core::write_file(dir / ("tradeoff_" + std::to_string(i + 1) + ".svg"),
                                              tradeoff_plot(report.arms[i])));
  }
  return core::Status::ok();
}

}  // namespace lanecast::cli
