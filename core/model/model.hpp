// A lane-change model: the feature spec it reads, the normalisation fitted on its training data,
// the network, the decision threshold, where it came from, and test vectors that prove a loaded
// copy computes what its trainer computed.
//
// Model files are JSON in lanecast's own versioned format (docs/model-format.md). Loading checks
// every shape, every number and the embedded test vectors: a file that does not reproduce its own
// vectors is rejected. A loaded Model is immutable and shared between threads.
#pragma once

#include <atomic>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/data/file_read.hpp"
#include "core/features/feature_spec.hpp"
#include "core/model/decision.hpp"
#include "core/model/lstm.hpp"
#include "core/status.hpp"

namespace lanecast::core {

inline constexpr std::string_view kModelFormat = "lanecast-model";
inline constexpr int kModelFormatVersion = 1;

struct Normalisation {
  Eigen::VectorXf mean;  // per feature of one frame
  Eigen::VectorXf std;   // > 0
};

struct TestVectors {
  std::vector<std::vector<float>> inputs;   // raw windows (frames x features, frame-major)
  std::vector<std::vector<float>> outputs;  // expected probabilities
  double tolerance = 1e-5;
};

struct ModelDefinition {
  std::string name;
  std::string version;
  FeatureSpec spec;
  Normalisation normalisation;
  LstmNetwork network;
  DecisionRule decision;  // from an ego's P(change), frame by frame, to its decision
  nlohmann::json provenance = nlohmann::json::object();  // data, split, seed, command, ...
  nlohmann::json metrics = nlohmann::json::object();     // figures measured on held-out data
  TestVectors test_vectors;
};

class Model {
 public:
  // Validates `definition` (shapes, finiteness, spec against network) and replays its test vectors.
  static Result<std::shared_ptr<const Model>> create(ModelDefinition definition);

  const ModelDefinition& definition() const { return definition_; }
  const std::string& name() const { return definition_.name; }
  const std::string& version() const { return definition_.version; }
  const FeatureSpec& spec() const { return definition_.spec; }
  const DecisionRule& decision() const { return definition_.decision; }
  // The sensing profile the provenance says it was trained under (provenance.sensing.profile),
  // "" when it names none; read once here, so serving does not look into the provenance.
  const std::string& trained_sensing() const { return trained_sensing_; }
  // P(change) at or above which one window on its own says "change" (the rule's on threshold).
  double threshold() const { return definition_.decision.on_threshold; }
  Eigen::Index num_outputs() const { return definition_.network.num_outputs(); }

  // The class probabilities (1 or 3), and whether the outputs also hold the seconds to the
  // crossing.
  Eigen::Index num_classes() const { return definition_.network.num_classes(); }
  bool has_time_output() const { return definition_.network.has_time_output(); }

  // Outputs for `batch` raw windows (spec().features_per_window() floats each): batch x
  // num_outputs() values, row-major. For binary models the value is P(change); for three-class
  // models {P(keep), P(left), P(right)}, then the seconds to the crossing where the model has
  // them. Thread-safe; allocation-free with a reserved workspace.
  void predict(const float* raw_windows, Eigen::Index batch, LstmWorkspace& workspace,
               float* probabilities) const;
  // The same on the reduced-precision path (BF16 products, uncertain windows recomputed in FP32:
  // see lstm_forward_bf16; how many, in `recomputed` when given); false, and nothing computed, on
  // CPUs without AVX512-BF16.
  bool predict_bf16(const float* raw_windows, Eigen::Index batch, LstmWorkspace& workspace,
                    float* probabilities, float refine_band = kBf16RefineBand,
                    Eigen::Index* recomputed = nullptr) const;
  bool has_bf16() const { return bf16_.has_value(); }
  // The same on the INT8 path (lstm_forward_int8); false, and nothing computed, on CPUs without
  // AVX512-VNNI and for networks it does not take (tanh cells).
  bool predict_int8(const float* raw_windows, Eigen::Index batch, LstmWorkspace& workspace,
                    float* probabilities, float refine_band = kInt8RefineBand,
                    Eigen::Index* recomputed = nullptr) const;
  bool has_int8() const { return int8_.has_value(); }
  // P(change) from one output row (1 - P(keep) for three-class models).
  float change_probability(const float* output_row) const;
  // The seconds to the crossing from one output row, should the vehicle change lane (trained on
  // the windows that do, within the warning horizon; at least 0), or NaN for a model without them.
  float seconds_to_crossing(const float* output_row) const;
  // A workspace sized for this model.
  LstmWorkspace make_workspace(Eigen::Index max_batch) const;

 private:
  explicit Model(ModelDefinition definition);
  ModelDefinition definition_;
  std::string trained_sensing_;
  LstmNetwork folded_;  // the network with the normalisation folded into its first layer
  std::optional<LstmPanels> panels_;     // folded_ laid out for small batches (both paths use them)
  std::optional<LstmBf16Weights> bf16_;  // folded_ packed for the BF16 path, where the CPU has it
  std::optional<LstmInt8Weights> int8_;  // and for the INT8 path, where the CPU and network allow
};

// The network with the normalisation folded into its first layer: forward(fold(net), x) equals
// forward(net, (x - mean) / std) up to float rounding.
LstmNetwork fold_normalisation(const LstmNetwork& network, const Normalisation& normalisation);

// The JSON text of a model definition.
nlohmann::json model_to_json(const ModelDefinition& definition);
std::string model_to_text(const ModelDefinition& definition);
// Parses and validates a model file's text (nested at most kJsonDepthLimit deep); errors name the
// JSON path and what was expected.
// When `cancel` (optional) becomes true, the parse stops within a few thousand values and
// returns a kCancelled status: a load on a starved background thread cannot hold up a shutdown.
Result<ModelDefinition> model_from_text(std::string_view text,
                                        const std::atomic<bool>* cancel = nullptr);
// Reads (a regular file of at most `max_bytes`), parses, validates and self-tests a model file.
Result<std::shared_ptr<const Model>> load_model(const std::filesystem::path& path,
                                                std::uint64_t max_bytes = kModelFileLimit);
Status save_model(const ModelDefinition& definition, const std::filesystem::path& path);

// Computes test vectors for `definition` from the given raw windows with the fast path (to be
// checked by every later load).
Status attach_test_vectors(ModelDefinition& definition,
                           const std::vector<std::vector<float>>& raw_windows);

}  // namespace lanecast::core
