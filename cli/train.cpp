// lanecast train --data DIR... --out model.json: trains the paper's LSTM and writes a complete,
// self-verifying model file (features, normalisation, provenance, test metrics, test vectors).
#include <chrono>
#include <cmath>
#include <cstdio>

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
      {"quiet", false, "no progress line per epoch"},
      {"help", false, "show this help"},
  };
  append_data_options(o);
  append_spec_options(o);
  return o;
}

}  // namespace

// Scores of `samples` by `model`: P(change) per window.
std::vector<float> score_samples(const core::Model& model, const core::SampleSet& samples) {
  std::vector<float> scores(samples.size());
  constexpr std::size_t kBatch = 256;
  core::LstmWorkspace ws = model.make_workspace(kBatch);
  const auto k = static_cast<std::size_t>(model.num_outputs());
  std::vector<float> out(kBatch * k);
  for (std::size_t start = 0; start < samples.size(); start += kBatch) {
    const std::size_t n = std::min(kBatch, samples.size() - start);
    model.predict(samples.row(start), static_cast<Eigen::Index>(n), ws, out.data());
    for (std::size_t i = 0; i < n; ++i)
      scores[start + i] = model.change_probability(out.data() + i * k);
  }
  return scores;
}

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
                            "RMSprop, dropout) on highD-format recordings.",
                            options)
                    .c_str());
    return kExitOk;
  }
  const std::string out = *args->string("out", "");
  if (out.empty())
    return fail("train",
                core::Status::invalid_argument("--out FILE is required (usage: " + usage + ")"),
                kExitUsage);
  core::Result<std::vector<std::filesystem::path>> dirs = data_dirs(*args);
  core::Result<core::FeatureSpec> spec = spec_from_args(*args);
  core::Result<core::RoleSource> roles = role_source_from_args(*args);
  core::Result<core::SplitOptions> split = split_options(*args);
  core::Result<std::vector<int>> only = recording_ids(*args);
  core::Result<int> units = args->integer("units", 128, 1, 4096);
  core::Result<int> layers = args->integer("layers", 2, 1, 8);
  core::Result<int> dense = args->integer("dense", 32, 1, 4096);
  core::Result<int> classes = args->integer("classes", 2, 2, 3);
  core::Result<int> epochs = args->integer("epochs", 100, 1, 100000);
  core::Result<int> batch = args->integer("batch", 32, 1, 65536);
  core::Result<double> lr = args->number("lr", 1e-3, 1e-7, 1.0);
  core::Result<double> dropout = args->number("dropout", 0.2, 0.0, 0.95);
  core::Result<int> patience = args->integer("patience", 0, 0, 100000);
  core::Result<std::uint64_t> seed = args->seed("seed", 1);
  core::Result<int> threads = args->integer("threads", 1, 1, 256);
  for (const core::Status& s :
       {dirs.status(), spec.status(), roles.status(), split.status(), only.status(), units.status(),
        layers.status(), dense.status(), classes.status(), epochs.status(), batch.status(),
        lr.status(), dropout.status(), patience.status(), seed.status(), threads.status()}) {
    if (!s.is_ok()) return fail("train", s, kExitUsage);
  }
  core::TrainOptions to;
  to.units = *units;
  to.lstm_layers = *layers;
  to.dense_units = *dense;
  to.output = *classes == 3 ? core::OutputKind::kThreeClass : core::OutputKind::kBinary;
  const std::string activation = *args->string("activation", "relu");
  if (!core::parse_activation(activation, to.activation)) {
    return fail("train",
                core::Status::invalid_argument("--activation: expected relu or tanh, got '" +
                                               activation + "'"),
                kExitUsage);
  }
  to.epochs = *epochs;
  to.batch = *batch;
  to.learning_rate = *lr;
  to.dropout = *dropout;
  to.patience = *patience;
  to.seed = *seed;
  to.threads = *threads;

  core::SampleOptions so;
  so.spec = *spec;
  so.roles = *roles;
  so.seed = *seed;
  core::Result<Dataset> data = load_dataset(*dirs, *only, so, *split);
  if (!data) return fail("train", data.status());
  const core::SampleSet train = data->samples.subset(data->split.train);
  const core::SampleSet validation = data->samples.subset(data->split.validation);
  const core::SampleSet test = data->samples.subset(data->split.test);
  std::printf(
      "data: %zu recordings, %zu windows (%zu lane changes); train %zu, validation %zu, test %zu "
      "(split by %s)\n",
      data->recordings.size(), data->samples.size(), data->samples.count_label(1), train.size(),
      validation.size(), test.size(),
      split->kind == core::SplitKind::kRecording ? "recording" : "window");
  std::printf(
      "model: %s, %td features x %d frames, %d x LSTM(%d, %s) + dense %d + %s, %d epochs, batch "
      "%d, "
      "RMSprop lr %g, dropout %g\n",
      spec->preset.c_str(), spec->features_per_frame(), spec->frames, to.lstm_layers,
      static_cast<int>(to.units), activation.c_str(), static_cast<int>(to.dense_units),
      *classes == 3 ? "softmax(3)" : "sigmoid", to.epochs, to.batch, to.learning_rate, to.dropout);

  const bool quiet = args->has("quiet");
  const auto started = std::chrono::steady_clock::now();
  auto last = started;
  std::size_t windows_seen = 0;
  core::Result<core::TrainResult> trained = core::train_network(
      train, validation.size() > 0 ? &validation : nullptr, to, [&](const core::EpochReport& e) {
        const auto now = std::chrono::steady_clock::now();
        const double epoch_s = std::chrono::duration<double>(now - last).count();
        const double total_s = std::chrono::duration<double>(now - started).count();
        last = now;
        windows_seen += e.windows;
        if (quiet) return;
        std::printf(
            "epoch %3d/%d  loss %.4f  acc %.2f%%  val loss %.4f  val acc %.2f%%  %.0f windows/s  "
            "ETA %.0f s%s\n",
            e.epoch, e.epochs, e.train_loss, 100 * e.train_accuracy, e.validation_loss,
            100 * e.validation_accuracy, static_cast<double>(e.windows) / epoch_s,
            total_s / e.epoch * (e.epochs - e.epoch), e.best ? "  *" : "");
        std::fflush(stdout);
      });
  if (!trained) return fail("train", trained.status());
  const double train_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();

  core::ModelDefinition def;
  def.name = *args->string("name", spec->preset);
  def.version = *args->string("version", "1");
  def.spec = *spec;
  def.normalisation = trained->normalisation;
  def.network = trained->network;
  def.decision = core::DecisionRule::threshold(0.5);
  std::string command = "lanecast train";
  for (const std::string& a : argv) command += " " + a;
  def.provenance = {
      {"command", command},
      {"data",
       [&] {
         nlohmann::json d = nlohmann::json::array();
         for (const auto& p : *dirs) d.push_back(p.string());
         return d;
       }()},
      {"split",
       {{"kind", split->kind == core::SplitKind::kRecording ? "recording" : "random"},
        {"seed", split->seed},
        {"train", split->train},
        {"validation", split->validation},
        {"test", split->test},
        {"train_recordings", data->split.train_recordings},
        {"validation_recordings", data->split.validation_recordings},
        {"test_recordings", data->split.test_recordings}}},
      {"seed", to.seed},
      {"training",
       {{"epochs", to.epochs},
        {"epochs_run", trained->history.size()},
        {"best_epoch", trained->best_epoch},
        {"batch", to.batch},
        {"learning_rate", to.learning_rate},
        {"dropout", to.dropout},
        {"optimizer", "rmsprop(rho=0.9, eps=1e-7)"},
        {"patience", to.patience},
        {"threads", to.threads},
        {"gemm", core::gemm_backend_description()},
        {"seconds", std::round(train_s * 10) / 10}}},
  };
  // Test vectors from held-out windows (raw features, as the service will see them).
  const core::SampleSet& vector_source = test.size() > 0         ? test
                                         : validation.size() > 0 ? validation
                                                                 : train;
  // Eight of each class, spread over the set: a file whose weights were altered must fail them, and
  // windows of one class alone can all sit where the output saturates.
  std::vector<std::vector<float>> vectors;
  for (const int label : {1, 0}) {
    std::vector<std::size_t> rows;
    for (std::size_t i = 0; i < vector_source.size(); ++i) {
      if (vector_source.info[i].label == label) rows.push_back(i);
    }
    const std::size_t take = std::min<std::size_t>(8, rows.size());
    for (std::size_t j = 0; j < take; ++j) {
      const float* row = vector_source.row(rows[j * rows.size() / take]);
      vectors.emplace_back(row, row + vector_source.row_size());
    }
  }
  if (const core::Status s = core::attach_test_vectors(def, vectors); !s.is_ok())
    return fail("train", s);
  core::Result<std::shared_ptr<const core::Model>> model = core::Model::create(def);
  if (!model) return fail("train", model.status());

  nlohmann::json metrics = nlohmann::json::object();
  for (const auto& [name, set] :
       {std::pair<const char*, const core::SampleSet*>{"validation", &validation},
        {"test", &test}}) {
    if (set->size() == 0) continue;
    std::vector<int> labels;
    for (const core::SampleInfo& info : set->info) labels.push_back(info.label);
    const core::BinaryMetrics m =
        core::binary_metrics(labels, score_samples(**model, *set), def.decision.on_threshold);
    metrics[name] = metrics_json(m);
    std::printf("%s (%zu windows, balanced): %s\n", name, set->size(), format_metrics(m).c_str());
  }
  def.metrics = metrics;
  if (const core::Status s = core::save_model(def, out); !s.is_ok()) return fail("train", s);
  std::printf("trained in %.1f s (%.0f windows/s), best epoch %d of %zu%s; wrote %s\n", train_s,
              static_cast<double>(windows_seen) / train_s, trained->best_epoch,
              trained->history.size(), trained->stopped_early ? " (stopped early)" : "",
              out.c_str());
  return kExitOk;
}

}  // namespace lanecast::cli
