// lanecast train --data DIR... --out model.json: trains the paper's LSTM and writes a complete,
// self-verifying model file (features, normalisation, decision rule, provenance, test metrics,
// test vectors). With --warning-horizon it trains an early warning instead: every window at the
// natural class ratio, labelled by whether the vehicle crosses within the horizon, and a decision
// rule chosen on the validation recordings for a false-alarm budget.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "cli/alarm_scoring.hpp"
#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "cli/dataset.hpp"
#include "cli/spec_options.hpp"
#include "core/model/model.hpp"
#include "core/train/trainer.hpp"

namespace lanecast::cli {

namespace {

std::vector<OptionSpec> train_options() {
  std::vector<OptionSpec> o = {
      {"out", true, "model file to write (required)"},
      {"name", true, "model name (default: the feature preset)"},
      {"version", true, "model version (default 1)"},
      {"units", true, "LSTM units per layer (default 128)"},
      {"layers", true, "LSTM layers (default 2)"},
      {"dense", true, "units of the dense layer (default 32)"},
      {"activation", true, "cell activation: relu (default, the paper's Table II) or tanh"},
      {"classes", true, "2 (keep/change, default) or 3 (keep/left/right)"},
      {"time-to-crossing", false,
       "early warning, 3 classes: a fourth output, the seconds to the crossing, learnt from the "
       "lane-change windows and published in the intents"},
      {"epochs", true, "epochs (default 100)"},
      {"batch", true, "batch size (default 32)"},
      {"lr", true, "RMSprop learning rate (default 0.001)"},
      {"dropout", true, "dropout after each LSTM layer (default 0.2)"},
      {"patience", true,
       "stop after this many epochs without a better validation loss (default 0: never)"},
      {"seed", true,
       "seed of initialisation, shuffling, dropout and lane-keeping draws (default 1)"},
      {"threads", true,
       "threads per batch, data-parallel (default 1: the bit-for-bit reproducible path; more give "
       "the same model up to float rounding)"},
      {"warning-horizon", true,
       "train an early warning: every window labelled 'change' when the vehicle crosses within "
       "this many seconds after it (the natural class ratio; default 0: the paper's windows)"},
      {"stride", true, "early warning: a window every this many frames (default 5)"},
      {"positive-weight", true,
       "weight of a lane-change window's loss, for the natural class ratio (default 1)"},
      {"focal-gamma", true,
       "focal loss: each window's cross-entropy times (1 - p)^gamma, p its true class's "
       "probability, 0..5 (default 0: plain cross-entropy)"},
      {"clip-norm", true, "clip the gradient's global norm to this (default 0: never)"},
      {"false-alarm-budget", true,
       "early warning: choose the decision threshold on the validation recordings, every frame, "
       "for at most this many false alarms per vehicle-hour (default: threshold 0.5)"},
      {"select-epoch", true,
       "early warning with --false-alarm-budget: keep the epoch of the lowest validation 'loss' "
       "(default), or of the longest median 'lead' on the validation recordings at the budget's "
       "threshold (recall >= 0.9), the operating point the model is served at"},
      {"decision-k", true, "decision rule: an alarm starts at k of the last n frames (default 1)"},
      {"decision-n", true, "decision rule: n, up to 32 (default 1)"},
      {"decision-off", true,
       "decision rule: an alarm ends below this fraction of the on threshold (default 1)"},
      {"decision-release", true,
       "decision rule: an alarm ends after this many frames in a row below the off threshold, up "
       "to 1000 (default 1)"},
      {"quiet", false, "no progress line per epoch"},
      {"help", false, "show this help"},
  };
  append_data_options(o);
  append_spec_options(o);
  append_sensing_options(o);
  return o;
}

// What --warning-horizon and the decision options ask for.
struct WarningOptions {
  double horizon_s = 0.0;
  int stride = 5;
  double budget = -1.0;         // false alarms per vehicle-hour; < 0: keep the threshold
  bool select_by_lead = false;  // the epoch kept: the validation lead at the budget, not the loss
  core::DecisionRule shape;
};

core::Result<WarningOptions> warning_options(const Args& args) {
  WarningOptions w;
  core::Result<double> horizon = args.number("warning-horizon", 0.0, 0.0, 30.0);
  core::Result<int> stride = args.integer("stride", 5, 1, 1000);
  core::Result<double> budget = args.number("false-alarm-budget", -1.0, 0.0, 10000.0);
  core::Result<int> k = args.integer("decision-k", 1, 1, core::DecisionRule::kMaxFrames);
  core::Result<int> n = args.integer("decision-n", 1, 1, core::DecisionRule::kMaxFrames);
  core::Result<double> off = args.number("decision-off", 1.0, 0.01, 1.0);
  core::Result<int> release =
      args.integer("decision-release", 1, 1, core::DecisionRule::kMaxReleaseFrames);
  for (const core::Status& s : {horizon.status(), stride.status(), budget.status(), k.status(),
                                n.status(), off.status(), release.status()}) {
    if (!s.is_ok()) return s;
  }
  w.horizon_s = *horizon;
  w.stride = *stride;
  w.budget = args.has("false-alarm-budget") ? *budget : -1.0;
  w.shape = {0.5, 0.5 * *off, *k, *n, *release};
  if (*k > *n) return core::Status::invalid_argument("--decision-k: expected at most --decision-n");
  if (w.budget >= 0.0 && w.horizon_s <= 0.0) {
    return core::Status::invalid_argument("--false-alarm-budget needs --warning-horizon");
  }
  const std::string select = *args.string("select-epoch", "loss");
  if (select != "loss" && select != "lead") {
    return core::Status::invalid_argument("--select-epoch: expected loss or lead, got '" + select +
                                          "'");
  }
  w.select_by_lead = select == "lead";
  if (w.select_by_lead && w.budget < 0.0) {
    return core::Status::invalid_argument("--select-epoch lead needs --false-alarm-budget");
  }
  return w;
}

core::Result<core::TrainOptions> train_options_from(const Args& args) {
  core::TrainOptions to;
  core::Result<int> units = args.integer("units", 128, 1, 4096);
  core::Result<int> layers = args.integer("layers", 2, 1, 8);
  core::Result<int> dense = args.integer("dense", 32, 1, 4096);
  core::Result<int> classes = args.integer("classes", 2, 2, 3);
  core::Result<int> epochs = args.integer("epochs", 100, 1, 100000);
  core::Result<int> batch = args.integer("batch", 32, 1, 65536);
  core::Result<double> lr = args.number("lr", 1e-3, 1e-7, 1.0);
  core::Result<double> dropout = args.number("dropout", 0.2, 0.0, 0.95);
  core::Result<int> patience = args.integer("patience", 0, 0, 100000);
  core::Result<std::uint64_t> seed = args.seed("seed", 1);
  core::Result<int> threads = args.integer("threads", 1, 1, 256);
  core::Result<double> weight = args.number("positive-weight", 1.0, 0.01, 1000.0);
  core::Result<double> focal = args.number("focal-gamma", 0.0, 0.0, 5.0);
  core::Result<double> clip = args.number("clip-norm", 0.0, 0.0, 1e5);
  for (const core::Status& s :
       {units.status(), layers.status(), dense.status(), classes.status(), epochs.status(),
        batch.status(), lr.status(), dropout.status(), patience.status(), seed.status(),
        threads.status(), weight.status(), focal.status(), clip.status()}) {
    if (!s.is_ok()) return s;
  }
  to.units = *units;
  to.lstm_layers = *layers;
  to.dense_units = *dense;
  to.output = *classes == 3 ? core::OutputKind::kThreeClass : core::OutputKind::kBinary;
  if (args.has("time-to-crossing")) {
    if (*classes != 3)
      return core::Status::invalid_argument("--time-to-crossing needs --classes 3");
    to.output = core::OutputKind::kThreeClassTime;
  }
  const std::string activation = *args.string("activation", "relu");
  if (!core::parse_activation(activation, to.activation)) {
    return core::Status::invalid_argument("--activation: expected relu or tanh, got '" +
                                          activation + "'");
  }
  to.epochs = *epochs;
  to.batch = *batch;
  to.learning_rate = *lr;
  to.dropout = *dropout;
  to.patience = *patience;
  to.seed = *seed;
  to.threads = *threads;
  to.loss = {*weight, *focal};
  to.clip_norm = *clip;
  if (to.loss.positive_weight != 1.0 && to.output != core::OutputKind::kBinary) {
    return core::Status::invalid_argument("--positive-weight: binary models only");
  }
  return to;
}

const char* output_name(core::OutputKind kind) {
  switch (kind) {
    case core::OutputKind::kBinary:
      return "sigmoid";
    case core::OutputKind::kThreeClass:
      return "softmax(3)";
    case core::OutputKind::kThreeClassTime:
      return "softmax(3) + seconds to the crossing";
  }
  return "?";
}

// Trains, printing a line per epoch unless quiet; the seconds it took in `seconds`.
core::Result<core::TrainResult> train_printing(const core::SampleSet& train,
                                               const core::SampleSet& validation,
                                               const core::TrainOptions& to,
                                               const core::EpochScore& score, bool quiet,
                                               double& seconds, std::size_t& windows_seen) {
  const auto started = std::chrono::steady_clock::now();
  auto last = started;
  core::Result<core::TrainResult> trained = core::train_network(
      train, validation.size() > 0 ? &validation : nullptr, to,
      [&](const core::EpochReport& e) {
        const auto now = std::chrono::steady_clock::now();
        const double epoch_s = std::chrono::duration<double>(now - last).count();
        const double total_s = std::chrono::duration<double>(now - started).count();
        last = now;
        windows_seen += e.windows;
        if (quiet) return;
        // (A score below 0 is the recall - 1 of an epoch short of the recall: warning_epoch_score.)
        char lead[48] = "";
        if (std::isfinite(e.score)) {
          std::snprintf(lead, sizeof lead,
                        e.score >= 0.0 ? "  val lead %.2f s" : "  val recall %.3f",
                        e.score >= 0.0 ? e.score : e.score + 1.0);
        }
        std::printf(
            "epoch %3d/%d  loss %.4f  acc %.2f%%  val loss %.4f  val acc %.2f%%%s  %.0f windows/s  "
            "ETA %.0f s%s\n",
            e.epoch, e.epochs, e.train_loss, 100 * e.train_accuracy, e.validation_loss,
            100 * e.validation_accuracy, lead, static_cast<double>(e.windows) / epoch_s,
            total_s / e.epoch * (e.epochs - e.epoch), e.best ? "  *" : "");
        std::fflush(stdout);
      },
      score);
  seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return trained;
}

nlohmann::json provenance_of(const std::vector<std::string>& argv,
                             const std::vector<std::filesystem::path>& dirs,
                             const core::SplitOptions& split, const core::Split& parts,
                             const core::TrainOptions& to, const core::TrainResult& trained,
                             const WarningOptions& warning, double seconds) {
  std::string command = "lanecast train";
  for (const std::string& a : argv) command += " " + a;
  nlohmann::json data = nlohmann::json::array();
  for (const auto& p : dirs) data.push_back(p.string());
  nlohmann::json provenance = {
      {"command", command},
      {"data", data},
      {"split",
       {{"kind", split.kind == core::SplitKind::kRecording ? "recording" : "random"},
        {"seed", split.seed},
        {"train", split.train},
        {"validation", split.validation},
        {"test", split.test},
        {"train_recordings", parts.train_recordings},
        {"validation_recordings", parts.validation_recordings},
        {"test_recordings", parts.test_recordings}}},
      {"seed", to.seed},
      {"training",
       {{"epochs", to.epochs},
        {"epochs_run", trained.history.size()},
        {"best_epoch", trained.best_epoch},
        {"batch", to.batch},
        {"learning_rate", to.learning_rate},
        {"dropout", to.dropout},
        {"optimizer", "rmsprop(rho=0.9, eps=1e-7)"},
        {"patience", to.patience},
        {"threads", to.threads},
        {"positive_weight", to.loss.positive_weight},
        {"focal_gamma", to.loss.focal_gamma},
        {"clip_norm", to.clip_norm},
        {"gemm", core::gemm_backend_description()},
        {"seconds", std::round(seconds * 10) / 10}}},
  };
  if (warning.horizon_s > 0.0) {
    provenance["labels"] = {{"kind", "crosses within the horizon"},
                            {"horizon_s", warning.horizon_s},
                            {"stride_frames", warning.stride}};
  }
  return provenance;
}

// Test vectors from held-out windows (raw features, as the service will see them): eight of each
// class, spread over the set, so a file whose weights were altered must fail them, and windows of
// one class alone, which can all sit where the output saturates, do not hide it.
std::vector<std::vector<float>> test_vector_windows(const core::SampleSet& source) {
  std::vector<std::vector<float>> vectors;
  for (const int label : {1, 0}) {
    std::vector<std::size_t> rows;
    for (std::size_t i = 0; i < source.size(); ++i) {
      if (source.info[i].label == label) rows.push_back(i);
    }
    const std::size_t take = std::min<std::size_t>(8, rows.size());
    for (std::size_t j = 0; j < take; ++j) {
      const float* row = source.row(rows[j * rows.size() / take]);
      vectors.emplace_back(row, row + source.row_size());
    }
  }
  return vectors;
}

std::vector<const core::Recording*> recordings_of(const std::vector<core::Recording>& all,
                                                  const std::vector<int>& ids) {
  std::vector<const core::Recording*> out;
  for (const core::Recording& r : all) {
    if (std::find(ids.begin(), ids.end(), r.meta.id) != ids.end()) out.push_back(&r);
  }
  return out;
}

// The early warning's decision rule: the shape asked for, its threshold chosen on the validation
// recordings (every frame) for the false-alarm budget.
core::Result<core::DecisionRule> choose_decision(const core::Model& model,
                                                 const std::vector<const core::Recording*>& val,
                                                 const Sensing& sensing,
                                                 const WarningOptions& warning) {
  if (warning.budget < 0.0) return warning.shape;
  if (val.empty()) {
    return core::Status::failed_precondition(
        "--false-alarm-budget chooses the threshold on validation recordings: the split has none");
  }
  const core::DecisionRule rule =
      rule_for_budget(scores_of(model, val, sensing.profile), warning.shape, warning.budget);
  std::printf("decision rule chosen on validation for <= %.2f false alarms per vehicle-hour: %s\n",
              warning.budget, rule_text(rule).c_str());
  return rule;
}

// Window metrics of the validation and test parts, and, for an early warning, the alarm figures
// of every frame of their recordings.
nlohmann::json held_out_metrics(const core::Model& model, const Dataset& data,
                                const core::SampleSet& validation, const core::SampleSet& test,
                                const Sensing& sensing, bool warning, std::uint64_t seed) {
  nlohmann::json metrics = nlohmann::json::object();
  for (const auto& [name, set] :
       {std::pair<const char*, const core::SampleSet*>{"validation", &validation},
        {"test", &test}}) {
    if (set->size() == 0) continue;
    std::vector<int> labels;
    for (const core::SampleInfo& info : set->info) labels.push_back(info.label);
    const core::BinaryMetrics m =
        core::binary_metrics(labels, score_samples(model, *set), model.threshold());
    metrics[name] = metrics_json(m);
    std::printf("%s (%zu windows, %s): %s\n", name, set->size(),
                warning ? "natural ratio" : "balanced", format_metrics(m).c_str());
    if (!warning) continue;
    const std::vector<int>& ids = std::string_view(name) == "test"
                                      ? data.split.test_recordings
                                      : data.split.validation_recordings;
    const core::AlarmReport report = judge(
        scores_of(model, recordings_of(data.recordings, ids), sensing.profile), model.decision());
    metrics[name]["alarms"] = core::alarm_report_json(report, seed);
    metrics[name]["alarms"].erase("leads_s");
    std::printf("%s alarms, every frame: %s\n", name,
                core::format_alarm_report(report, seed).c_str());
  }
  return metrics;
}

// Everything `lanecast train` is asked for, checked.
struct TrainInputs {
  std::vector<std::filesystem::path> dirs;
  core::FeatureSpec spec;
  core::RoleSource roles{};
  core::SplitOptions split;
  std::vector<int> only;
  core::TrainOptions train;
  WarningOptions warning;
  Sensing sensing;
};

core::Result<TrainInputs> train_inputs(const Args& args) {
  core::Result<std::vector<std::filesystem::path>> dirs = data_dirs(args);
  core::Result<core::FeatureSpec> spec = spec_from_args(args);
  core::Result<core::RoleSource> roles = role_source_from_args(args);
  core::Result<core::SplitOptions> split = split_options(args);
  core::Result<std::vector<int>> only = recording_ids(args);
  core::Result<core::TrainOptions> to = train_options_from(args);
  core::Result<WarningOptions> warning = warning_options(args);
  core::Result<Sensing> sensing = sensing_from_args(args);
  for (const core::Status& s : {dirs.status(), spec.status(), roles.status(), split.status(),
                                only.status(), to.status(), warning.status(), sensing.status()}) {
    if (!s.is_ok()) return s;
  }
  if (to->output == core::OutputKind::kThreeClassTime && warning->horizon_s <= 0.0) {
    return core::Status::invalid_argument("--time-to-crossing needs --warning-horizon");
  }
  return TrainInputs{*dirs, *spec, *roles, *split, *only, *to, *warning, *sensing};
}

// The windows asked for: the paper's, or with --warning-horizon every `stride`-th at the natural
// ratio.
core::SampleOptions sample_options(const TrainInputs& in) {
  core::SampleOptions so;
  so.spec = in.spec;
  so.roles = in.roles;
  so.seed = in.train.seed;
  so.warning_horizon_s = in.warning.horizon_s;
  if (in.warning.horizon_s > 0.0) so.keep_stride_frames = in.warning.stride;
  return so;
}

// What chooses the epoch kept: the validation loss (no score), or with --select-epoch lead the
// validation recordings' lead at the budget's threshold.
core::Result<core::EpochScore> epoch_score(const TrainInputs& in, const core::SampleSet& validation,
                                           const std::vector<const core::Recording*>& recordings) {
  if (!in.warning.select_by_lead) return core::EpochScore{};
  return warning_epoch_score(validation, recordings, in.sensing.profile, in.warning.shape,
                             in.warning.budget);
}

void print_plan(const TrainInputs& in, const Dataset& data, std::size_t train,
                std::size_t validation, std::size_t test) {
  std::printf(
      "data: %zu recordings, %zu windows (%zu lane changes); train %zu, validation %zu, test %zu "
      "(split by %s)\n",
      data.recordings.size(), data.samples.size(), data.samples.count_label(1), train, validation,
      test, in.split.kind == core::SplitKind::kRecording ? "recording" : "window");
  const core::TrainOptions& to = in.train;
  std::printf(
      "model: %s, %td features x %d frames, %d x LSTM(%d, %s) + dense %d + %s, %d epochs, batch "
      "%d, RMSprop lr %g, dropout %g\n",
      in.spec.preset.c_str(), in.spec.features_per_frame(), in.spec.frames, to.lstm_layers,
      static_cast<int>(to.units), to.activation == core::Activation::kRelu ? "relu" : "tanh",
      static_cast<int>(to.dense_units), output_name(to.output), to.epochs, to.batch,
      to.learning_rate, to.dropout);
}

}  // namespace

int run_train(const std::vector<std::string>& argv) {
  const std::vector<OptionSpec> options = train_options();
  const std::string usage =
      "lanecast train --data DIR... --out model.json [--features cacc] [options]";
  core::Result<Args> args = Args::parse(argv, options);
  if (!args) return fail("train", args.status(), kExitUsage);
  if (args->has("help")) {
    std::printf("%s",
                format_help(usage,
                            "Trains the paper's two-layer LSTM (backpropagation through time, "
                            "RMSprop, dropout) on highD-format recordings, or, with "
                            "--warning-horizon, an early warning.",
                            options)
                    .c_str());
    return kExitOk;
  }
  const std::string out = *args->string("out", "");
  if (out.empty())
    return fail("train",
                core::Status::invalid_argument("--out FILE is required (usage: " + usage + ")"),
                kExitUsage);
  core::Result<TrainInputs> in = train_inputs(*args);
  if (!in) return fail("train", in.status(), kExitUsage);
  if (const core::Status s = check_output_file(*args, "out"); !s.is_ok()) return fail("train", s);

  core::Result<Dataset> data =
      load_dataset(in->dirs, in->only, in->sensing, sample_options(*in), in->split);
  if (!data) return fail("train", data.status());
  const core::SampleSet train = data->samples.subset(data->split.train);
  const core::SampleSet validation = data->samples.subset(data->split.validation);
  const core::SampleSet test = data->samples.subset(data->split.test);
  print_plan(*in, *data, train.size(), validation.size(), test.size());

  const std::vector<const core::Recording*> validation_recordings =
      recordings_of(data->recordings, data->split.validation_recordings);
  core::Result<core::EpochScore> score = epoch_score(*in, validation, validation_recordings);
  if (!score) return fail("train", score.status());
  double train_s = 0.0;
  std::size_t windows_seen = 0;
  core::Result<core::TrainResult> trained = train_printing(
      train, validation, in->train, *score, args->has("quiet"), train_s, windows_seen);
  if (!trained) return fail("train", trained.status());

  // The model file: its network and provenance, test vectors, and the decision rule chosen on
  // the validation recordings; then the held-out figures.
  core::ModelDefinition def;
  def.name = *args->string("name", in->spec.preset);
  def.version = *args->string("version", "1");
  def.spec = in->spec;
  def.normalisation = trained->normalisation;
  def.network = trained->network;
  def.decision = core::DecisionRule::threshold(0.5);
  def.provenance = provenance_of(argv, in->dirs, in->split, data->split, in->train, *trained,
                                 in->warning, train_s);
  def.provenance["sensing"] = in->sensing.to_json();
  const core::SampleSet& vector_source = test.size() > 0         ? test
                                         : validation.size() > 0 ? validation
                                                                 : train;
  if (const core::Status s = core::attach_test_vectors(def, test_vector_windows(vector_source));
      !s.is_ok())
    return fail("train", s);
  core::Result<std::shared_ptr<const core::Model>> model = core::Model::create(def);
  if (!model) return fail("train", model.status());
  core::Result<core::DecisionRule> rule =
      choose_decision(**model, validation_recordings, in->sensing, in->warning);
  if (!rule) return fail("train", rule.status());
  def.decision = *rule;
  model = core::Model::create(def);
  if (!model) return fail("train", model.status());
  def.metrics = held_out_metrics(**model, *data, validation, test, in->sensing,
                                 in->warning.horizon_s > 0.0, in->train.seed);
  if (const core::Status s = core::save_model(def, out); !s.is_ok()) return fail("train", s);
  std::printf("trained in %.1f s (%.0f windows/s), best epoch %d of %zu%s; wrote %s\n", train_s,
              static_cast<double>(windows_seen) / train_s, trained->best_epoch,
              trained->history.size(), trained->stopped_early ? " (stopped early)" : "",
              out.c_str());
  return kExitOk;
}

}  // namespace lanecast::cli
