// lanecast experiment paper --data DIR --out reports/paper: the seed paper's experiments (Tables
// III, IV and V, Figure 4, ACC vs CACC) on the given data, with the paper's own figures beside
// ours.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>

#include "cli/alarm_scoring.hpp"
#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "cli/dataset.hpp"
#include "cli/svg.hpp"
#include "core/data/highd_io.hpp"
#include "core/model/model.hpp"
#include "core/train/trainer.hpp"

namespace lanecast::cli {

int run_experiment_horizon(const std::vector<std::string>& argv);
int run_experiment_abort_sweep(const std::vector<std::string>& argv);
int run_experiment_early_warning(const std::vector<std::string>& argv);
int run_experiment_signal_sweep(const std::vector<std::string>& argv);

namespace {

struct PaperFigures {
  double accuracy = std::numeric_limits<double>::quiet_NaN();
  double precision = std::numeric_limits<double>::quiet_NaN();
  double recall = std::numeric_limits<double>::quiet_NaN();
  double seconds = std::numeric_limits<double>::quiet_NaN();
};

struct Config {
  std::string label;
  core::FeatureSpec spec;
  Eigen::Index units = 128;
  PaperFigures paper;
};

struct Outcome {
  core::BinaryMetrics test;
  double seconds = 0.0;
  int best_epoch = 0;
  std::size_t train_windows = 0;
  std::size_t test_windows = 0;
  std::vector<core::RocPoint> roc;
};

core::FeatureSpec spec_of(std::vector<core::Role> roles, std::vector<core::Quantity> quantities,
                          int frames) {
  core::FeatureSpec s;
  s.preset = "custom";
  s.roles = std::move(roles);
  s.quantities = std::move(quantities);
  s.frames = frames;
  return s;
}

std::string key_of(const Config& c) {
  std::string k = std::to_string(c.units) + "|" + std::to_string(c.spec.frames) + "|";
  for (core::Role r : c.spec.roles) k += std::string(core::role_name(r)) + ",";
  k += "|";
  for (core::Quantity q : c.spec.quantities) k += std::string(core::quantity_name(q)) + ",";
  return k;
}

using Tables = std::vector<std::pair<std::string, std::vector<Config>>>;

// The paper's tables and Figure 4, each configuration with the paper's figures beside it.
Tables paper_tables(bool quick) {
  using enum core::Role;
  using Q = core::Quantity;
  const std::vector<core::Role> all8 = {kLA, kLP, kPV, kRP, kRA, kRF, kFV, kLF};
  const std::vector<Q> dpdvda = {Q::kDp, Q::kDv, Q::kDa};
  Tables tables;
  std::vector<Config> t3;
  const std::map<int, PaperFigures> paper = {
      {8, {90.47, 95.33, 85.43}},  {16, {91.49, 96.33, 86.03}},  {32, {91.74, 96.11, 87.23}},
      {64, {91.15, 95.98, 85.79}}, {128, {92.43, 96.87, 87.96}}, {256, {91.97, 96.21, 87.14}}};
  for (const auto& [units, figures] : paper)
    t3.push_back({std::to_string(units), spec_of(all8, dpdvda, 5), units, figures});
  tables.emplace_back("Table III: LSTM units (CACC features)", t3);
  tables.emplace_back(
      "Table IV: vehicles' information (all eight vehicles)",
      std::vector<Config>{
          {"dp", spec_of(all8, {Q::kDp}, 5), 128, {89.45, 96.12, 82.67, 540}},
          {"dp, dv", spec_of(all8, {Q::kDp, Q::kDv}, 5), 128, {90.94, 93.57, 87.92, 986}},
          {"dp, dv, da", spec_of(all8, dpdvda, 5), 128, {92.43, 96.87, 87.96, 1624}}});
  tables.emplace_back(
      "Table V: type of vehicles (dp, dv, da)",
      std::vector<Config>{
          {"LP, PV, RP", spec_of({kLP, kPV, kRP}, dpdvda, 5), 128, {59.15, 78.54, 28.43}},
          {"LF, FV, RF", spec_of({kLF, kFV, kRF}, dpdvda, 5), 128, {92.26, 96.18, 87.65}},
          {"LP, PV, RP, LA, RA",
           spec_of({kLP, kPV, kRP, kLA, kRA}, dpdvda, 5),
           128,
           {62.89, 75.29, 34.8}},
          {"LP, PV, RP, LA, RA, LF, FV, RF",
           spec_of(all8, dpdvda, 5),
           128,
           {92.43, 96.87, 87.96}}});
  tables.emplace_back("ACC vs CACC (Table II's inputs)",
                      std::vector<Config>{{"ACC: LP, PV, RP x dp, dv (30 inputs)",
                                           spec_of({kLP, kPV, kRP}, {Q::kDp, Q::kDv}, 5),
                                           128,
                                           {59.15, 78.54, 28.43}},
                                          {"CACC: all eight x dp, dv, da (120 inputs)",
                                           spec_of(all8, dpdvda, 5),
                                           128,
                                           {92.43, 96.87, 87.96}}});
  std::vector<Config> f4;
  const std::vector<int> frames =
      quick ? std::vector<int>{1, 3, 5, 8}
            : std::vector<int>{1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15};
  for (int n : frames) f4.push_back({std::to_string(n), spec_of(all8, dpdvda, n), 128, {}});
  tables.emplace_back("Figure 4: frame set size (CACC features)", f4);
  return tables;
}

// Trains and tests each distinct configuration once (the tables share some): windows of its
// spec, split as asked, trained, scored on the test part at a 0.5 threshold.
class PaperRuns {
 public:
  explicit PaperRuns(const ExperimentInputs& in) : in_(in), recordings_(in.pointers()) {
    train_options_.epochs = in.epochs;
    train_options_.seed = in.seed;
  }

  core::Result<Outcome> run(const Config& c) {
    const std::string key = key_of(c);
    if (const auto it = done_.find(key); it != done_.end()) return it->second;
    core::SampleOptions so;
    so.spec = c.spec;
    so.seed = in_.seed;
    core::Result<core::SampleSet> samples = core::extract_samples(recordings_, so);
    if (!samples) return samples.status();
    core::Result<core::Split> s = core::split_samples(*samples, in_.split);
    if (!s) return s.status();
    const core::SampleSet train = samples->subset(s->train);
    const core::SampleSet val = samples->subset(s->validation);
    const core::SampleSet test = samples->subset(s->test);
    core::TrainOptions o = train_options_;
    o.units = c.units;
    const auto t0 = std::chrono::steady_clock::now();
    core::Result<core::TrainResult> trained =
        core::train_network(train, val.size() ? &val : nullptr, o);
    if (!trained) return trained.status();
    Outcome outcome;
    outcome.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    outcome.best_epoch = trained->best_epoch;
    outcome.train_windows = train.size();
    outcome.test_windows = test.size();
    const core::SampleSet& eval = test.size() ? test : val;
    core::Result<std::shared_ptr<const core::Model>> model =
        model_from_training(*trained, c.spec, eval.row(0));
    if (!model) return model.status();
    std::vector<int> labels;
    for (const core::SampleInfo& i : eval.info) labels.push_back(i.label);
    const std::vector<float> scores = score_samples(**model, eval);
    outcome.test = core::binary_metrics(labels, scores, 0.5);
    outcome.roc = core::roc_curve(labels, scores);
    print(c, outcome);
    done_[key] = outcome;
    return outcome;
  }

  const Outcome& outcome(const Config& c) const { return done_.at(key_of(c)); }
  std::size_t trainings() const { return done_.size(); }

 private:
  static void print(const Config& c, const Outcome& o) {
    std::printf("  %-48s accuracy %6s%%  precision %6s%%  recall %6s%%  (%.1f s, best epoch %d)\n",
                (c.label + " [" + std::to_string(c.units) + " units, " +
                 std::to_string(c.spec.frames) + " frames]")
                    .c_str(),
                decimals(100.0 * o.test.accuracy, 2).c_str(),
                decimals(100.0 * o.test.precision, 2).c_str(),
                decimals(100.0 * o.test.recall, 2).c_str(), o.seconds, o.best_epoch);
    std::fflush(stdout);
  }

  const ExperimentInputs& in_;
  std::vector<const core::Recording*> recordings_;
  core::TrainOptions train_options_;
  std::map<std::string, Outcome> done_;
};

// The report's opening: the command, the data and the protocol.
std::string paper_preamble(const std::vector<std::string>& argv, const ExperimentInputs& in) {
  std::string command = "lanecast experiment";
  for (const std::string& a : argv) command += " " + a;
  std::size_t lane_changes = 0;
  for (const core::Recording& r : in.recordings) {
    for (const core::TrackMeta& t : r.tracks)
      lane_changes += static_cast<std::size_t>(t.num_lane_changes);
  }
  char b[512];
  std::snprintf(
      b, sizeof b,
      "Data: %zu recordings (%s), %zu lane changes. Protocol (the paper's): windows of n frames "
      "ending at the lane-change frame (Eq. 2, t = f_lc), lane keeping balanced 1:1; 2 x LSTM "
      "(ReLU), dropout 0.2, dense 32, sigmoid; RMSprop lr 0.001; batch 32; %d epochs; the "
      "epoch with the best validation loss is kept. Split by %s (train / validation / test "
      "%.2f / %.2f / %.2f, seed %llu); figures are on the test part. Times are ours on one "
      "core of this machine; the paper's on its hardware.\n\n",
      in.recordings.size(), in.dirs.front().string().c_str(), lane_changes, in.epochs,
      in.split.kind == core::SplitKind::kRecording ? "recording" : "window", in.split.train,
      in.split.validation, in.split.test, static_cast<unsigned long long>(in.split.seed));
  return "# The seed paper's experiments on lanecast data\n\nMade by:\n\n```sh\n" + command +
         "\n```\n\n" + b + "Matrix products: " + core::gemm_backend_description() +
         " (the trained weights depend on which kernels ran).\n\n";
}

std::string table_row(const Config& c, const Outcome& o) {
  return "| " + c.label + " | " + decimals(100.0 * o.test.accuracy, 2) + " | " +
         decimals(100.0 * o.test.precision, 2) + " | " + decimals(100.0 * o.test.recall, 2) +
         " | " + decimals(c.paper.accuracy, 2) + " | " + decimals(c.paper.precision, 2) + " | " +
         decimals(c.paper.recall, 2) + " | " + decimals(o.seconds, 1) + " | " +
         decimals(c.paper.seconds, 1) + " |\n";
}

nlohmann::json outcome_json(const Config& c, const Outcome& o) {
  return {{"units", c.units},
          {"frames", c.spec.frames},
          {"test", metrics_json(o.test)},
          {"seconds", o.seconds},
          {"best_epoch", o.best_epoch},
          {"train_windows", o.train_windows},
          {"test_windows", o.test_windows}};
}

// Figure 4: test accuracy against the frames per window.
std::string figure4_svg(const std::vector<Config>& figure4, const PaperRuns& runs) {
  ChartSeries accuracy{"lanecast, accuracy (%)", "#0072b2", {}};
  for (const Config& c : figure4) {
    accuracy.points.emplace_back(c.spec.frames, 100.0 * runs.outcome(c).test.accuracy);
  }
  ChartOptions o;
  o.title = "Figure 4: accuracy against frame set size (CACC features)";
  o.x_label = "frames per window";
  o.y_label = "test accuracy (%)";
  o.reference_lines = {{92.43, "paper, 5 frames: 92.43%"}};
  return line_chart({accuracy}, o);
}

// The ROC curves of ACC and CACC on their test windows.
std::string roc_svg(const std::vector<Config>& acc_vs_cacc, const PaperRuns& runs) {
  std::vector<ChartSeries> roc;
  const char* colours[] = {"#d55e00", "#0072b2"};
  for (std::size_t i = 0; i < acc_vs_cacc.size(); ++i) {
    ChartSeries s{acc_vs_cacc[i].label.substr(0, acc_vs_cacc[i].label.find(':')), colours[i], {}};
    for (const core::RocPoint& p : runs.outcome(acc_vs_cacc[i]).roc)
      s.points.emplace_back(p.false_positive_rate, p.true_positive_rate);
    roc.push_back(s);
  }
  ChartOptions o;
  o.title = "ROC on the test windows: ACC vs CACC";
  o.x_label = "false positive rate";
  o.y_label = "true positive rate";
  o.x_min = o.y_min = 0.0;
  o.x_max = o.y_max = 1.0;
  return line_chart(roc, o);
}

constexpr const char* kReadingThePaperFigures =
    "## Reading these figures\n\nThe paper's window ends at the crossing: its last frame already "
    "holds the new lane's neighbours (highD's ids switch at f_lc) and every dp includes |dy|, "
    "which grows as the ego drifts towards the marking. That is late detection more than "
    "prediction, and on simulated lane changes, which are cleaner than real ones, it is close to "
    "perfect for every feature set, including the preceding vehicles alone. The balanced test set "
    "also hides how often lane keeping is flagged: see `lanecast evaluate` for the natural class "
    "ratio and false alarms per hour, and the horizon experiment for prediction before the "
    "crossing.\n";

int run_experiment_paper(const std::vector<std::string>& argv) {
  std::vector<OptionSpec> options = {
      {"out", true, "folder for the report (required)"},
      {"quick", false, "a small profile for CI: 2 epochs, Figure 4 at 1, 3, 5 and 8 frames"},
      {"epochs", true, "epochs per configuration (default 100, the paper's; --quick: 2)"},
      {"seed", true, "seed of training and lane-keeping draws (default 1)"},
      {"help", false, "show this help"},
  };
  append_data_options(options);
  core::Result<Args> args =
      Args::parse(std::vector<std::string>(argv.begin() + 1, argv.end()), options);
  if (!args) return fail("experiment", args.status(), kExitUsage);
  if (args->has("help")) {
    std::printf("%s",
                format_help("lanecast experiment paper --data DIR... --out DIR [--quick]",
                            "Reproduces the seed paper's Tables III, IV and V, Figure 4 and "
                            "the ACC vs CACC comparison with its protocol (windows of n frames "
                            "ending at the lane-change frame, balanced lane keeping, 2 x LSTM "
                            "with ReLU, dropout 0.2, RMSprop, batch 32).",
                            options)
                    .c_str());
    return kExitOk;
  }
  core::Result<ExperimentInputs> in = experiment_inputs(*args, 100, 2);
  if (!in) return fail("experiment", in.status(), kExitUsage);
  std::error_code ec;
  std::filesystem::create_directories(in->out, ec);
  if (ec) return fail("experiment", core::Status::io_error(in->out + ": " + ec.message()));

  const auto started = std::chrono::steady_clock::now();
  const Tables tables = paper_tables(in->quick);
  PaperRuns runs(*in);
  std::string md = paper_preamble(argv, *in);
  nlohmann::json results = nlohmann::json::object();
  for (const auto& [title, configs] : tables) {
    std::printf("%s\n", title.c_str());
    md += "## " + title +
          "\n\n| configuration | accuracy | precision | recall | paper accuracy | paper precision "
          "| paper recall | training time (s) | paper time (s) "
          "|\n|---|---|---|---|---|---|---|---|---|\n";
    for (const Config& c : configs) {
      core::Result<Outcome> o = runs.run(c);
      if (!o) return fail("experiment", o.status().with_context(title + ", " + c.label));
      md += table_row(c, *o);
      results[title][c.label] = outcome_json(c, *o);
    }
    md += "\n";
  }
  const double total_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  char b[256];
  std::snprintf(
      b, sizeof b,
      "Plots: [figure4.svg](figure4.svg), [roc.svg](roc.svg). Figures as JSON: results.json. "
      "The whole run took %.0f s (%zu distinct trainings).\n\n",
      total_s, runs.trainings());
  md += std::string(b) + kReadingThePaperFigures;
  for (const auto& [name, text] : {std::pair<std::string, std::string>{"README.md", md},
                                   {"results.json", results.dump(1) + "\n"},
                                   {"figure4.svg", figure4_svg(tables.back().second, runs)},
                                   {"roc.svg", roc_svg(tables[3].second, runs)}}) {
    if (const core::Status s = core::write_file(std::filesystem::path(in->out) / name, text);
        !s.is_ok()) {
      return fail("experiment", s);
    }
  }
  std::printf("wrote %s/README.md, results.json, figure4.svg, roc.svg (%.0f s)\n", in->out.c_str(),
              total_s);
  return kExitOk;
}

}  // namespace

int run_experiment(const std::vector<std::string>& argv) {
  const std::string name = argv.empty() ? "" : argv.front();
  const std::vector<std::string> rest(argv.begin() + (argv.empty() ? 0 : 1), argv.end());
  if (name == "paper") return run_experiment_paper(argv);
  if (name == "horizon") return run_experiment_horizon(rest);
  if (name == "early-warning") return run_experiment_early_warning(rest);
  if (name == "abort-sweep") return run_experiment_abort_sweep(rest);
  if (name == "signal-sweep") return run_experiment_signal_sweep(rest);
  return fail("experiment",
              core::Status::invalid_argument(
                  "expected an experiment name, paper, horizon, early-warning, abort-sweep or "
                  "signal-sweep (usage: lanecast experiment "
                  "paper|horizon|early-warning|abort-sweep|signal-sweep ... --out DIR)"),
              kExitUsage);
}

}  // namespace lanecast::cli
