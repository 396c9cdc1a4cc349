// Loading labelled windows for training and evaluation, shared by `train` and `evaluate`.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/args.hpp"
#include "core/data/recording.hpp"
#include "core/features/samples.hpp"
#include "core/metrics/metrics.hpp"
#include "core/model/model.hpp"
#include "core/sensing/sensing.hpp"
#include "core/train/trainer.hpp"

namespace lanecast::cli {

struct Dataset {
  std::vector<core::Recording> recordings;
  core::SampleSet samples;
  core::Split split;
};

// --data DIR (repeatable), --recording N (repeatable), --split recording|random, --split-seed S.
void append_data_options(std::vector<OptionSpec>& options);
core::Result<std::vector<std::filesystem::path>> data_dirs(const Args& args);
core::Result<core::SplitOptions> split_options(const Args& args);

// --sensing ideal|radar|v2v, --sensing-seed S and --indicator-share X: what the commands see of
// the recordings.
struct Sensing {
  core::SensingProfile profile;
  std::uint64_t seed = 1;
  nlohmann::json to_json() const {
    return {
        {"profile", profile.name}, {"seed", seed}, {"indicator_share", profile.indicator_share}};
  }
};
// `defaults` says what applies without the options.
void append_sensing_options(std::vector<OptionSpec>& options,
                            const std::string& defaults = "ideal, seed 1");
// The sensing asked for, else `fallback` (e.g. what a model was trained under).
core::Result<Sensing> sensing_from_args(const Args& args, const Sensing& fallback = {});
// The seed `object` (a model file's provenance, or a part of it at `where`) names, 1 when none.
core::Result<std::uint64_t> provenance_seed(const nlohmann::json& object, const std::string& where);
// The sensing a model file's provenance names (ideal when it names none).
core::Result<Sensing> sensing_of_model(const core::ModelDefinition& model);
// Every recording as received under the sensing (core::sense_recording), in place; and the
// sensor view set in `options`.
void apply_sensing(const Sensing& sensing, std::vector<core::Recording>& recordings,
                   core::SampleOptions* options = nullptr);

// Reads the recordings, applies the sensing, extracts the windows of `sample_options`, then
// splits them.
core::Result<Dataset> load_dataset(const std::vector<std::filesystem::path>& dirs,
                                   const std::vector<int>& only, const Sensing& sensing,
                                   core::SampleOptions sample_options,
                                   const core::SplitOptions& split_options);

// Each recording's address, for the functions that take a selection of recordings.
std::vector<const core::Recording*> pointers_to(const std::vector<core::Recording>& recordings);

// What both experiments read from their options: --out, --quick, --epochs, --seed and the data
// options; the recordings are loaded.
struct ExperimentInputs {
  bool quick = false;
  std::string out;
  std::vector<std::filesystem::path> dirs;
  std::vector<core::Recording> recordings;
  core::SplitOptions split;
  int epochs = 0;
  std::uint64_t seed = 1;
  std::vector<const core::Recording*> pointers() const;
};
core::Result<ExperimentInputs> experiment_inputs(const Args& args, int default_epochs,
                                                 int quick_epochs);

// A model (with one test vector from `test_window`) from a training result, to score windows with.
core::Result<std::shared_ptr<const core::Model>> model_from_training(
    const core::TrainResult& trained, const core::FeatureSpec& spec, const float* test_window);

// The metrics of binary scores as JSON (NaN as null).
nlohmann::json metrics_json(const core::BinaryMetrics& m);
std::string format_metrics(const core::BinaryMetrics& m);

}  // namespace lanecast::cli
