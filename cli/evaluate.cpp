// lanecast evaluate --model M --data DIR...: a model's figures on held-out recordings, on the
// paper's balanced windows and at the natural class ratio, per recording and overall.
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <string>

#include "cli/alarm_scoring.hpp"
#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "cli/dataset.hpp"
#include "core/data/number_text.hpp"
#include "core/model/model.hpp"

namespace lanecast::cli {

namespace {

std::vector<OptionSpec> evaluate_options() {
  std::vector<OptionSpec> o = {
      {"model", true, "model file (required)"},
      {"data", true, "folder of highD-format recordings (repeatable; required)"},
      {"split", true,
       "test (default: the recordings the model's training held out), validation, train, or all"},
      {"recording", true, "only this recording id (repeatable; overrides --split)"},
      {"natural-stride", true,
       "lane-keeping windows every this many frames for the natural-ratio set (default 25)"},
      {"alarms", true,
       "score alarms on every frame of the recordings (the model's decision rule, per vehicle): "
       "yes (default) or no"},
      {"curve", false,
       "also print recall, median lead and false alarms at 40 thresholds (the rule's shape kept)"},
      {"warned-ahead", true,
       "also set the baselines at the model's recall of lane changes warned at least this many "
       "seconds ahead (default 1; an alarm at the crossing warns nobody)"},
      {"csv", true, "write every window's score to this CSV file"},
      {"json", true, "write the figures to this JSON file"},
      {"help", false, "show this help"},
  };
  append_sensing_options(o, "the profile and seed the model was trained under");
  return o;
}

std::vector<int> provenance_recordings(const nlohmann::json& provenance, const std::string& part) {
  std::vector<int> ids;
  const auto split = provenance.find("split");
  if (split == provenance.end() || !split->is_object()) return ids;
  const auto list = split->find(part + "_recordings");
  if (list == split->end() || !list->is_array()) return ids;
  for (const auto& v : *list) {
    if (v.is_number_integer()) ids.push_back(v.get<int>());
  }
  return ids;
}

// The recordings to evaluate on: the ones given, or a part of the model's own split.
core::Result<std::vector<int>> evaluation_recordings(const Args& args,
                                                     const core::ModelDefinition& def,
                                                     const std::vector<int>& only) {
  const std::string part = *args.string("split", "test");
  if (!only.empty() || part == "all") return only;
  if (part != "test" && part != "validation" && part != "train") {
    return core::Status::invalid_argument(
        "--split: expected test, validation, train or all, got '" + part + "'");
  }
  std::vector<int> ids = provenance_recordings(def.provenance, part);
  if (ids.empty()) {
    return core::Status::failed_precondition("the model names no " + part +
                                             " recordings (it was not trained with a split by "
                                             "recording): give --recording N or --split all");
  }
  return ids;
}

// One window set's figures, overall (and per recording for the balanced set), into `report`.
void report_window_set(const core::Model& model, const char* name, const core::SampleSet& set,
                       int stride, double frame_rate, nlohmann::json& report, std::string& csv) {
  const std::vector<float> scores = score_samples(model, set);
  std::vector<int> labels;
  for (const core::SampleInfo& info : set.info) labels.push_back(info.label);
  const core::BinaryMetrics m = core::binary_metrics(labels, scores, model.threshold());
  nlohmann::json j = metrics_json(m);
  std::printf("%-8s %6zu windows (%zu lane changes): %s\n", name, set.size(), set.count_label(1),
              format_metrics(m).c_str());
  const bool natural = std::string_view(name) == "natural";
  if (natural) {
    const double keep_hours =
        static_cast<double>(set.count_label(0)) * stride / frame_rate / 3600.0;
    const double per_hour = keep_hours > 0 ? static_cast<double>(m.confusion.fp) / keep_hours : 0.0;
    j["false_alarms_per_hour_of_lane_keeping"] = per_hour;
    std::printf("         false alarms: %.1f per hour of lane keeping (one window per %d frames)\n",
                per_hour, stride);
  }
  std::map<int, std::pair<std::vector<int>, std::vector<float>>> per;
  for (std::size_t i = 0; i < set.size(); ++i) {
    per[set.info[i].recording_id].first.push_back(labels[i]);
    per[set.info[i].recording_id].second.push_back(scores[i]);
    csv += std::string(name) + "," + std::to_string(set.info[i].recording_id) + "," +
           std::to_string(set.info[i].vehicle_id) + "," + std::to_string(set.info[i].end_frame) +
           "," + std::to_string(labels[i]) + ",";
    core::append_fixed(csv, static_cast<double>(scores[i]), 6);
    csv += "\n";
  }
  for (const auto& [rec, ls] : per) {
    if (natural) break;
    const core::BinaryMetrics pm = core::binary_metrics(ls.first, ls.second, model.threshold());
    j["per_recording"][std::to_string(rec)] = metrics_json(pm);
    std::printf("  recording %02d: %s\n", rec, format_metrics(pm).c_str());
  }
  report[name] = j;
}

// The paper's windows: balanced, and lane keeping every `stride` frames (the natural ratio).
core::Status evaluate_windows(const core::Model& model,
                              const std::vector<const core::Recording*>& recordings,
                              const core::SampleOptions& balanced, int stride,
                              nlohmann::json& report, std::string& csv) {
  core::SampleOptions natural = balanced;
  natural.keep_stride_frames = stride;
  core::Result<core::SampleSet> b = core::extract_samples(recordings, balanced);
  if (!b) return b.status().with_context("the model's features on this data");
  core::Result<core::SampleSet> n = core::extract_samples(recordings, natural);
  if (!n) return n.status();
  const double fps = recordings.front()->meta.frame_rate;
  report_window_set(model, "balanced", *b, stride, fps, report, csv);
  report_window_set(model, "natural", *n, stride, fps, report, csv);
  return core::Status::ok();
}

// Each lateral baseline's scores on every frame of the recordings (computed once, judged at
// several recalls).
using BaselineScores = std::vector<std::pair<Baseline, std::vector<RecordingScores>>>;
BaselineScores lateral_baseline_scores(const std::vector<const core::Recording*>& recordings,
                                       const core::FeatureSpec& spec) {
  BaselineScores all;
  for (const Baseline b : {Baseline::kLateralSpeed, Baseline::kLateralOffset}) {
    all.emplace_back(b, baseline_scores_of(b, recordings, spec));
  }
  return all;
}

// The baselines at the model's recall of lane changes warned at least `ahead_s` ahead (0:
// detected at all), through the rule's k of n.
nlohmann::json baselines_at_recall(const BaselineScores& baselines, const core::DecisionRule& rule,
                                   double recall, double ahead_s, std::uint64_t seed) {
  nlohmann::json j;
  for (const auto& [b, base] : baselines) {
    const core::DecisionRule shape = baseline_shape(rule);
    const core::DecisionRule at = rule_for_recall(base, shape, recall, ahead_s);
    const core::AlarmReport br = judge(base, at);
    nlohmann::json bj = core::alarm_report_json(br, seed);
    bj["threshold"] = baseline_value(at.on_threshold);
    bj["recall_warned_ahead"] = br.recall_with_lead(ahead_s);
    j[baseline_name(b)] = bj;
    std::printf("         %s at %.3f: %s", baseline_name(b), baseline_value(at.on_threshold),
                core::format_alarm_report(br, seed).c_str());
    if (ahead_s > 0.0)
      std::printf("; warned >= %g s ahead %.3f", ahead_s, br.recall_with_lead(ahead_s));
    std::printf("\n");
  }
  return j;
}

// The curve's points, then the trade-off in one line: the longest median lead at a recall of at
// least 0.9 (the goal's) within 2, 3 and 4 false alarms per vehicle-hour.
void print_curve(const std::vector<CurvePoint>& curve, nlohmann::json& j) {
  for (const CurvePoint& p : curve) {
    std::printf(
        "         at %.4f: recall %.3f, median lead %.2f s, %.2f false alarms per "
        "vehicle-hour\n",
        p.threshold, p.recall, p.median_lead_s, p.false_alarms_per_hour);
    j["curve"].push_back({{"threshold", p.threshold},
                          {"recall", p.recall},
                          {"median_lead_s", p.median_lead_s},
                          {"false_alarms_per_vehicle_hour", p.false_alarms_per_hour}});
  }
  std::string leads;
  for (const double budget : {2.0, 3.0, 4.0}) {
    const double best = best_lead_within(curve, budget, 0.9);
    leads += (leads.empty() ? "" : " / ") +
             (std::isnan(best) ? std::string("-") : core::format_text("%.2f", best));
    j["best_lead_within"].push_back(
        {{"false_alarms_per_vehicle_hour", budget}, {"median_lead_s", best}});
  }
  std::printf(
      "         best median lead at recall >= 0.9 within 2 / 3 / 4 false alarms per "
      "vehicle-hour: %s s\n",
      leads.c_str());
}

// Every frame of every vehicle, as lanecastd serves them: the model's alarms under its decision
// rule, and the lateral baselines at the same recall, and at the same recall of lane changes
// warned at least `ahead_s` ahead.
nlohmann::json evaluate_alarms(const core::Model& model,
                               const std::vector<const core::Recording*>& recordings,
                               const core::SensingProfile& sensing, std::uint64_t seed, bool curve,
                               double ahead_s) {
  const std::vector<RecordingScores> scores = scores_of(model, recordings, sensing);
  const core::AlarmReport report = judge(scores, model.decision());
  nlohmann::json j = core::alarm_report_json(report, seed);
  const core::DecisionRule& rule = model.decision();
  j["rule"] = rule_json(rule);
  std::printf("alarms   every frame (rule: %s): %s\n", rule_text(rule).c_str(),
              core::format_alarm_report(report, seed).c_str());
  if (curve) print_curve(alarm_curve(scores, rule), j);
  std::printf("         baselines at the same recall:\n");
  const BaselineScores baselines = lateral_baseline_scores(recordings, model.spec());
  j["baselines"] = baselines_at_recall(baselines, rule, report.recall(), 0.0, seed);
  const double early = report.recall_with_lead(ahead_s);
  std::printf("         warned >= %g s ahead: recall %.3f; baselines at that recall of warnings:\n",
              ahead_s, early);
  j["warned_ahead"] = {{"seconds", ahead_s},
                       {"recall", early},
                       {"baselines", baselines_at_recall(baselines, rule, early, ahead_s, seed)}};
  return j;
}

}  // namespace

constexpr const char* kEvaluateAbout =
    "Evaluates a model: per alarm on every frame (recall, lead time, false alarms per "
    "vehicle-hour, beside the lateral baselines), and per window on balanced windows and at the "
    "natural class ratio (accuracy, precision, recall, F1, balanced accuracy, ROC-AUC), per "
    "recording and overall.";

int run_evaluate(const std::vector<std::string>& argv) {
  const std::string usage =
      "lanecast evaluate --model M --data DIR... [--split test|validation|train|all]";
  const std::vector<OptionSpec> options = evaluate_options();
  core::Result<Args> args = Args::parse(argv, options);
  if (!args) return fail("evaluate", args.status(), kExitUsage);
  if (args->has("help")) {
    std::printf("%s", format_help(usage, kEvaluateAbout, options).c_str());
    return kExitOk;
  }
  const std::string model_path = *args->string("model", "");
  core::Result<std::vector<std::filesystem::path>> dirs = data_dirs(*args);
  core::Result<std::vector<int>> only = recording_ids(*args);
  core::Result<int> stride = args->integer("natural-stride", 25, 1, 100000);
  const std::string alarms = *args->string("alarms", "yes");
  const core::Result<double> ahead = args->number("warned-ahead", 1.0, 0.0, 5.0);
  if (!ahead) return fail("evaluate", ahead.status(), kExitUsage);
  for (const core::Status& s : {dirs.status(), only.status(), stride.status()}) {
    if (!s.is_ok()) return fail("evaluate", s, kExitUsage);
  }
  if (alarms != "yes" && alarms != "no") {
    return fail(
        "evaluate",
        core::Status::invalid_argument("--alarms: expected yes or no, got '" + alarms + "'"),
        kExitUsage);
  }
  if (model_path.empty())
    return fail("evaluate", core::Status::invalid_argument("--model FILE is required"), kExitUsage);
  for (const core::Status& s :
       {check_output_file(*args, "csv"), check_output_file(*args, "json")}) {
    if (!s.is_ok()) return fail("evaluate", s);
  }
  core::Result<std::shared_ptr<const core::Model>> model = core::load_model(model_path);
  if (!model) return fail("evaluate", model.status());
  const core::ModelDefinition& def = (*model)->definition();
  core::Result<Sensing> trained_under = sensing_of_model(def);
  if (!trained_under) return fail("evaluate", trained_under.status().with_context(model_path));
  core::Result<std::uint64_t> seed = provenance_seed(def.provenance, "provenance");
  if (!seed) return fail("evaluate", seed.status().with_context(model_path));
  core::Result<Sensing> sensing = sensing_from_args(*args, *trained_under);
  if (!sensing) return fail("evaluate", sensing.status(), kExitUsage);

  core::Result<std::vector<int>> ids = evaluation_recordings(*args, def, *only);
  if (!ids) return fail("evaluate", ids.status(), kExitUsage);
  core::Result<std::vector<core::Recording>> recordings = core::read_recordings(*dirs, *ids);
  if (!recordings) return fail("evaluate", recordings.status());
  core::SampleOptions balanced;
  balanced.spec = def.spec;
  balanced.seed = *seed;
  apply_sensing(*sensing, *recordings, &balanced);
  std::vector<const core::Recording*> ptrs;
  for (const core::Recording& r : *recordings) ptrs.push_back(&r);
  std::printf("%zu recordings, sensing %s (seed %llu)\n", ptrs.size(),
              sensing->profile.name.c_str(), static_cast<unsigned long long>(sensing->seed));

  nlohmann::json report = {{"model", def.name},
                           {"version", def.version},
                           {"recordings", *ids},
                           {"sensing", sensing->to_json()}};
  std::string csv = "set,recording,vehicle,end_frame,label,score\n";
  if (const core::Status s = evaluate_windows(**model, ptrs, balanced, *stride, report, csv);
      !s.is_ok()) {
    return fail("evaluate", s);
  }
  if (alarms == "yes") {
    report["alarms"] =
        evaluate_alarms(**model, ptrs, sensing->profile, balanced.seed, args->has("curve"), *ahead);
  }
  for (const auto& [option, text] : {std::pair{"csv", csv}, {"json", report.dump(1) + "\n"}}) {
    if (!args->has(option)) continue;
    if (const core::Status s = core::write_file(*args->string(option, ""), text); !s.is_ok())
      return fail("evaluate", s);
  }
  return kExitOk;
}

}  // namespace lanecast::cli
