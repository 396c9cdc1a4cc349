// lanecast experiment horizon --data DIR --out reports/horizon: how early lane changes can be
// predicted. Windows end tau seconds before the crossing; beside the LSTMs at every tau stand plain
// baselines, so that a high score can be read against what geometry alone gives.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "cli/dataset.hpp"
#include "cli/logistic.hpp"
#include "cli/svg.hpp"
#include "core/data/highd_io.hpp"
#include "core/model/model.hpp"
#include "core/train/trainer.hpp"

namespace lanecast::cli {

std::vector<float> score_samples(const core::Model& model, const core::SampleSet& samples);

namespace {

using enum core::Role;
using Q = core::Quantity;
using E = core::EgoQuantity;

struct Parts {
  core::SampleSet train, validation, test;
};

core::Result<Parts> make_parts(const std::vector<const core::Recording*>& recordings,
                               const core::FeatureSpec& spec, const core::SplitOptions& split,
                               std::uint64_t seed) {
  core::SampleOptions so;
  so.spec = spec;
  so.seed = seed;
  core::Result<core::SampleSet> samples = core::extract_samples(recordings, so);
  if (!samples) return samples.status();
  core::Result<core::Split> s = core::split_samples(*samples, split);
  if (!s) return s.status();
  if (s->validation.empty() || s->test.empty()) {
    return core::Status::failed_precondition(
        "the horizon experiment needs validation and test parts");
  }
  return Parts{samples->subset(s->train), samples->subset(s->validation), samples->subset(s->test)};
}

std::vector<int> labels_of(const core::SampleSet& s) {
  std::vector<int> l;
  for (const core::SampleInfo& i : s.info) l.push_back(i.label);
  return l;
}

// The threshold on a score that maximises balanced accuracy on the validation part.
double best_threshold(const std::vector<int>& labels, const std::vector<float>& scores) {
  std::vector<float> candidates = scores;
  std::sort(candidates.begin(), candidates.end());
  double best = 0.5;
  double best_value = -1.0;
  for (std::size_t i = 0; i < candidates.size();
       i += std::max<std::size_t>(1, candidates.size() / 400)) {
    const auto t = static_cast<double>(candidates[i]);
    const double v = core::binary_metrics(labels, scores, t).balanced_accuracy;
    if (v > best_value) {
      best_value = v;
      best = t;
    }
  }
  return best;
}

// One value of the last frame of every window.
std::vector<float> last_frame_feature(const core::SampleSet& s, std::size_t index, bool absolute) {
  std::vector<float> out;
  const auto f = static_cast<std::size_t>(s.spec.features_per_frame());
  for (std::size_t i = 0; i < s.size(); ++i) {
    const float v = s.row(i)[(static_cast<std::size_t>(s.spec.frames) - 1) * f + index];
    out.push_back(absolute ? std::abs(v) : v);
  }
  return out;
}

struct Row {
  std::string method;
  core::BinaryMetrics test;
  double macro_f1 = std::numeric_limits<double>::quiet_NaN();  // three-class only
  std::vector<double> class_f1;
  double lead_time_s =
      std::numeric_limits<double>::quiet_NaN();  // mean prediction time before the crossing
};

std::string fmt(double v, int decimals = 3) {
  if (!std::isfinite(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", decimals, v);
  return b;
}

// Mean time before the crossing from which a model's "change" decision holds up to the crossing,
// over the test part's lane changes: windows ending at every frame from 5 s before f_lc to f_lc.
double mean_lead_time(const core::Model& model,
                      const std::vector<const core::Recording*>& recordings,
                      const std::vector<int>& test_recordings) {
  const core::FeatureSpec& spec = model.spec();
  double sum = 0.0;
  int count = 0;
  core::LstmWorkspace ws = model.make_workspace(128);
  std::vector<float> window(static_cast<std::size_t>(spec.features_per_window()));
  std::vector<float> out(static_cast<std::size_t>(model.num_outputs()));
  for (const core::Recording* r : recordings) {
    if (std::find(test_recordings.begin(), test_recordings.end(), r->meta.id) ==
        test_recordings.end())
      continue;
    const core::RecordingScenes scenes(*r, core::RoleSource::kRecorded);
    const int fps = r->meta.frame_rate;
    for (const core::LaneChange& lc : core::find_lane_changes(*r)) {
      int earliest = -1;  // frames before f_lc from which every decision is "change"
      for (int back = 0; back <= 5 * fps; ++back) {
        const int end = lc.frame - back;
        if (!scenes.encode_window(spec, lc.vehicle_id, end, window)) break;
        model.predict(window.data(), 1, ws, out.data());
        if (static_cast<double>(model.change_probability(out.data())) < model.threshold()) break;
        earliest = back;
      }
      if (earliest < 0) continue;  // not even detected at the crossing: no lead time
      sum += static_cast<double>(earliest) / fps;
      ++count;
    }
  }
  return count ? sum / count : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace

int run_experiment_horizon(const std::vector<std::string>& argv) {
  std::vector<OptionSpec> options = {
      {"out", true, "folder for the report (required)"},
      {"quick", false, "a small profile for CI: tau 0 and 1 s, 3 epochs"},
      {"epochs", true,
       "maximum epochs per LSTM (default 60, early stopping with patience 8 on validation)"},
      {"seed", true, "seed (default 1)"},
      {"help", false, "show this help"},
  };
  append_data_options(options);
  core::Result<Args> args = Args::parse(argv, options);
  const std::string usage = "lanecast experiment horizon --data DIR... --out DIR [--quick]";
  if (!args) return fail("experiment", args.status(), kExitUsage);
  if (args->has("help")) {
    std::printf(
        "%s",
        format_help(usage,
                    "Windows ending tau before the crossing, tau in {0, 0.2, 0.5, 1, 2, 3} s: "
                    "LSTMs beside a lateral-velocity threshold, a lateral-offset threshold, "
                    "logistic regression on the last frame and an ego-lateral-only "
                    "ablation; a split by recording, selection on validation only.",
                    options)
            .c_str());
    return kExitOk;
  }
  core::Result<ExperimentInputs> in = experiment_inputs(*args, 60, 3);
  if (!in) return fail("experiment", in.status(), kExitUsage);
  const bool quick = in->quick;
  const std::string& out = in->out;
  const std::vector<core::Recording>* recordings = &in->recordings;
  const core::SplitOptions* split = &in->split;
  const int* epochs = &in->epochs;
  const std::uint64_t* seed = &in->seed;
  if (split->kind != core::SplitKind::kRecording) {
    return fail("experiment",
                core::Status::invalid_argument("the horizon experiment splits by recording"),
                kExitUsage);
  }
  const std::vector<const core::Recording*> ptrs = in->pointers();
  core::Result<core::Split> which = [&]() -> core::Result<core::Split> {
    core::SampleOptions so;
    so.spec = *core::feature_preset("acc");
    core::Result<core::SampleSet> s = core::extract_samples(ptrs, so);
    if (!s) return s.status();
    return core::split_samples(*s, *split);
  }();
  if (!which) return fail("experiment", which.status());

  const std::vector<double> taus =
      quick ? std::vector<double>{0.0, 1.0} : std::vector<double>{0.0, 0.2, 0.5, 1.0, 2.0, 3.0};
  const std::vector<core::Role> all8 = {kLA, kLP, kPV, kRP, kRA, kRF, kFV, kLF};
  // The feature sets: the paper's CACC; the richer one (signed deltas, presence mask, the ego's own
  // lateral state); the ego's lateral state alone.
  core::FeatureSpec paper = *core::feature_preset("cacc");
  core::FeatureSpec rich;
  rich.preset = "cacc-signed-ego";
  rich.roles = all8;
  rich.quantities = {Q::kDx, Q::kDy, Q::kDvx, Q::kDvy};
  rich.missing = core::MissingEncoding::kMask;
  rich.ego_quantities = {E::kLaneOffset, E::kVy, E::kAy};
  core::FeatureSpec ego;
  ego.preset = "ego-lateral";
  ego.ego_quantities = {E::kLaneOffset, E::kVy, E::kAy};

  core::TrainOptions to;
  to.epochs = *epochs;
  to.patience = quick ? 0 : 8;
  to.seed = *seed;
  const auto started = std::chrono::steady_clock::now();
  std::map<double, std::vector<Row>> results;
  nlohmann::json json = nlohmann::json::object();

  auto train_lstm =
      [&](const Parts& p, core::OutputKind kind,
          const core::FeatureSpec& spec) -> core::Result<std::shared_ptr<const core::Model>> {
    core::TrainOptions o = to;
    o.output = kind;
    core::Result<core::TrainResult> t = core::train_network(p.train, &p.validation, o);
    if (!t) return t.status();
    return model_from_training(*t, spec, p.test.row(0));
  };

  for (double tau : taus) {
    std::printf("tau = %.1f s\n", tau);
    std::vector<Row>& rows = results[tau];
    for (const core::FeatureSpec* base : {&paper, &rich, &ego}) {
      core::FeatureSpec spec = *base;
      spec.horizon_s = tau;
      core::Result<Parts> p = make_parts(ptrs, spec, *split, *seed);
      if (!p) return fail("experiment", p.status().with_context("tau " + std::to_string(tau)));
      core::Result<std::shared_ptr<const core::Model>> model =
          train_lstm(*p, core::OutputKind::kBinary, spec);
      if (!model) return fail("experiment", model.status());
      Row row;
      row.method = "LSTM, " + std::string(base == &paper  ? "the paper's CACC features"
                                          : base == &rich ? "signed deltas + mask + ego lateral"
                                                          : "ego lateral only (ablation)");
      row.test = core::binary_metrics(labels_of(p->test), score_samples(**model, p->test), 0.5);
      if (base == &rich) row.lead_time_s = mean_lead_time(**model, ptrs, which->test_recordings);
      rows.push_back(row);
      if (base == &rich) {
        // The baselines, on the rich spec's windows (it holds the ego's lateral state).
        const std::size_t f = static_cast<std::size_t>(spec.features_per_frame());
        const std::size_t offset_index = f - 3;
        const std::size_t vy_index = f - 2;
        for (const auto& [name, index] :
             {std::pair<std::string, std::size_t>{"|lateral velocity| threshold (last frame)",
                                                  vy_index},
              {"|lateral offset from lane centre| threshold (last frame)", offset_index}}) {
          const double t = best_threshold(labels_of(p->validation),
                                          last_frame_feature(p->validation, index, true));
          Row b;
          b.method = name;
          b.test =
              core::binary_metrics(labels_of(p->test), last_frame_feature(p->test, index, true), t);
          rows.push_back(b);
        }
        const Logistic lr = fit_logistic(p->train);
        Row l;
        l.method = "logistic regression (last frame, same features)";
        l.test = core::binary_metrics(labels_of(p->test), lr.scores(p->test), 0.5);
        rows.push_back(l);
        // Three classes: keep / left / right, with left and right in each driver's frame.
        core::Result<std::shared_ptr<const core::Model>> three =
            train_lstm(*p, core::OutputKind::kThreeClass, spec);
        if (!three) return fail("experiment", three.status());
        core::LstmWorkspace ws = (*three)->make_workspace(256);
        std::vector<int> truth;
        std::vector<int> predicted;
        std::vector<float> change;
        std::vector<float> outp(3);
        for (std::size_t i = 0; i < p->test.size(); ++i) {
          (*three)->predict(p->test.row(i), 1, ws, outp.data());
          truth.push_back(core::sample_class(p->test.info[i], core::OutputKind::kThreeClass));
          predicted.push_back(
              static_cast<int>(std::max_element(outp.begin(), outp.end()) - outp.begin()));
          change.push_back(1.0F - outp[0]);
        }
        const core::MultiClassMetrics mc = core::multiclass_metrics(truth, predicted, 3);
        Row t3;
        t3.method = "LSTM, three classes (keep/left/right), same features";
        t3.test = core::binary_metrics(labels_of(p->test), change, 0.5);
        t3.macro_f1 = mc.macro_f1;
        t3.class_f1 = mc.f1;
        rows.push_back(t3);
      }
    }
    for (const Row& r : rows) {
      std::printf("  %-60s accuracy %s  F1 %s  AUC %s%s\n", r.method.c_str(),
                  (fmt(100 * r.test.accuracy, 2) + "%").c_str(), fmt(r.test.f1).c_str(),
                  fmt(r.test.roc_auc).c_str(),
                  std::isfinite(r.macro_f1) ? ("  macro-F1 " + fmt(r.macro_f1)).c_str() : "");
      json[fmt(tau, 1)][r.method] = {
          {"test", metrics_json(r.test)},
          {"macro_f1",
           std::isfinite(r.macro_f1) ? nlohmann::json(r.macro_f1) : nlohmann::json(nullptr)},
          {"class_f1", r.class_f1},
          {"mean_lead_time_s",
           std::isfinite(r.lead_time_s) ? nlohmann::json(r.lead_time_s) : nlohmann::json(nullptr)}};
    }
    std::fflush(stdout);
  }

  // Report.
  std::string command = "lanecast experiment";
  for (const std::string& a : argv) command += " " + a;
  std::string md =
      "# Predicting lane changes before the crossing\n\nMade by:\n\n```sh\nlanecast experiment "
      "horizon";
  for (const std::string& a : argv) md += " " + a;
  md += "\n```\n\n";
  char b[640];
  std::snprintf(
      b, sizeof b,
      "Data: %zu recordings, split by recording (train %zu, validation %zu, test %zu recordings); "
      "lane-change windows of 5 frames end tau before the first frame in the new lane; lane "
      "keeping balanced 1:1, drawn at least 5 s before any lane change. LSTMs: 2 x 128 (ReLU), at "
      "most %d epochs, early stopping on validation loss; baseline thresholds are chosen on "
      "validation (best balanced accuracy); everything is reported on the test recordings.\n\n",
      recordings->size(), which->train_recordings.size(), which->validation_recordings.size(),
      which->test_recordings.size(), *epochs);
  md += b;
  md += "Matrix products: " + core::gemm_backend_description() +
        " (the trained weights depend on which kernels ran).\n\n";
  std::vector<std::string> methods;
  for (const Row& r : results.begin()->second) methods.push_back(r.method);
  for (const char* metric : {"accuracy", "F1", "ROC-AUC"}) {
    md += std::string("## Test ") + metric + " against tau\n\n| method |";
    for (double tau : taus) md += " tau " + fmt(tau, 1) + " s |";
    md += "\n|---|";
    for (std::size_t i = 0; i < taus.size(); ++i) md += "---|";
    md += "\n";
    for (std::size_t m = 0; m < methods.size(); ++m) {
      md += "| " + methods[m] + " |";
      for (double tau : taus) {
        const core::BinaryMetrics& t = results[tau][m].test;
        const double v = std::string(metric) == "accuracy" ? 100 * t.accuracy
                         : std::string(metric) == "F1"     ? t.f1
                                                           : t.roc_auc;
        md += " " + fmt(v, std::string(metric) == "accuracy" ? 2 : 3) + " |";
      }
      md += "\n";
    }
    md += "\n";
  }
  md +=
      "## Three classes (keep / left / right)\n\n| tau (s) | macro-F1 | F1 keep | F1 left | F1 "
      "right |\n|---|---|---|---|---|\n";
  for (double tau : taus) {
    for (const Row& r : results[tau]) {
      if (r.class_f1.size() == 3) {
        md += "| " + fmt(tau, 1) + " | " + fmt(r.macro_f1) + " | " + fmt(r.class_f1[0]) + " | " +
              fmt(r.class_f1[1]) + " | " + fmt(r.class_f1[2]) + " |\n";
      }
    }
  }
  md +=
      "\n## Mean prediction time before the crossing\n\nFor the LSTM on signed deltas + mask + ego "
      "lateral "
      "state trained at each tau: over the test recordings' lane changes, the earliest time before "
      "the "
      "crossing from which its decision stays \"change\" up to the crossing (windows ending at "
      "every "
      "frame from 5 s before).\n\n| trained at tau (s) | mean prediction time (s) |\n|---|---|\n";
  for (double tau : taus) {
    for (const Row& r : results[tau]) {
      if (std::isfinite(r.lead_time_s))
        md += "| " + fmt(tau, 1) + " | " + fmt(r.lead_time_s, 2) + " |\n";
    }
  }
  std::vector<ChartSeries> series;
  const char* colours[] = {"#0072b2", "#d55e00", "#009e73", "#cc79a7",
                           "#e69f00", "#56b4e9", "#000000"};
  for (std::size_t m = 0; m < methods.size(); ++m) {
    ChartSeries s{methods[m], colours[m % 7], {}};
    for (double tau : taus) s.points.emplace_back(tau, results[tau][m].test.roc_auc);
    series.push_back(s);
  }
  ChartOptions chart;
  chart.title = "Test ROC-AUC against the horizon";
  chart.x_label = "tau: seconds between the window's end and the crossing";
  chart.y_label = "ROC-AUC";
  chart.width = 900;
  chart.y_max = 1.0;
  const double total_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  std::snprintf(b, sizeof b,
                "\nPlot: [auc_vs_tau.svg](auc_vs_tau.svg). Figures as JSON: results.json. The run "
                "took %.0f s.\n",
                total_s);
  md += b;
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  for (const auto& [name, text] : {std::pair<std::string, std::string>{"README.md", md},
                                   {"results.json", json.dump(1) + "\n"},
                                   {"auc_vs_tau.svg", line_chart(series, chart)}}) {
    if (const core::Status s = core::write_file(std::filesystem::path(out) / name, text);
        !s.is_ok())
      return fail("experiment", s);
  }
  std::printf("wrote %s/README.md, results.json, auc_vs_tau.svg (%.0f s)\n", out.c_str(), total_s);
  return kExitOk;
}

}  // namespace lanecast::cli
