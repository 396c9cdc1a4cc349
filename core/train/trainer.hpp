// Training the paper's network: backpropagation through time on Eigen, binary cross-entropy (or
// cross-entropy over keep/left/right), RMSprop with Keras' defaults, dropout after each LSTM layer
// as in the paper's Keras model, normalisation fitted on the training split only, optional early
// stopping on validation loss (or on a score the caller gives each epoch) with the best epoch's
// weights kept.
//
// The trainer has no clock and prints nothing: it reports each epoch to a callback, and the CLI
// measures time and prints.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "core/features/samples.hpp"
#include "core/model/lstm.hpp"
#include "core/model/model.hpp"
#include "core/random.hpp"
#include "core/status.hpp"

namespace lanecast::core {

// How each window's cross-entropy is weighted.
struct LossWeighting {
  // Binary models: the weight of a lane-change window's loss (1: none), for training at the
  // natural class ratio, where lane changes are a few per cent of the windows.
  double positive_weight = 1.0;
  // The focal loss's gamma (Lin et al., ICCV 2017): each window's loss times (1 - p)^gamma, p the
  // probability of its true class, so the windows the network already gets right weigh less and
  // the confusable ones more (0: plain cross-entropy).
  double focal_gamma = 0.0;
};

struct TrainOptions {
  Eigen::Index units = 128;  // per LSTM layer (the paper's Table III best)
  int lstm_layers = 2;
  Eigen::Index dense_units = 32;
  Activation activation = Activation::kRelu;  // the paper's Table II
  OutputKind output = OutputKind::kBinary;
  int epochs = 100;
  int batch = 32;
  double learning_rate = 1e-3;  // RMSprop, Keras defaults
  double rho = 0.9;
  double epsilon = 1e-7;
  double dropout = 0.2;  // after each LSTM layer
  int patience = 0;  // epochs without a better validation loss (or score) before stopping; 0: never
  std::uint64_t seed = 1;
  // Data-parallel: each batch is split over this many threads and their gradients summed. The
  // dropout masks are drawn as one thread draws them, so any count gives the one-thread result up
  // to float rounding (1 runs the one-thread path itself, bit for bit reproducible).
  int threads = 1;
  LossWeighting loss;
  // The gradient's global norm is clipped to this (0: never), which keeps ReLU cells trained on
  // long, imbalanced data from diverging.
  double clip_norm = 0.0;
  Status validate() const;
};

struct EpochReport {
  int epoch = 0;  // 1-based
  int epochs = 0;
  double train_loss = 0.0;
  double train_accuracy = 0.0;
  double validation_loss = 0.0;      // NaN without validation data
  double validation_accuracy = 0.0;  // NaN without validation data
  double score = 0.0;                // the epoch's EpochScore; NaN without one
  bool best = false;                 // the best validation loss (or score) so far (kept)
  std::size_t windows = 0;           // training windows seen in the epoch
};

struct TrainResult {
  LstmNetwork network;  // the best-on-validation weights (the last, without validation data)
  Normalisation normalisation;
  int best_epoch = 0;
  bool stopped_early = false;
  std::vector<EpochReport> history;
};

// Per-feature mean and standard deviation over every frame of every window (a standard deviation
// below 1e-6, a constant feature, becomes 1).
Normalisation fit_normalisation(const SampleSet& samples);
// (x - mean) / std of every window, in place.
void normalise(const Normalisation& normalisation, std::vector<float>& features);

// The class of a sample for an output kind: 0/1 (keep/change) or 0/1/2 (keep/left/right).
int sample_class(const SampleInfo& info, OutputKind output);
// The time output's target: the seconds to the crossing of an early-warning lane-change window,
// NaN for the others (no target: the time output learns only from lane changes).
float sample_seconds_to_crossing(const SampleInfo& info);

// Keras' initialisation: Glorot-uniform input kernels, orthogonal recurrent kernels, zero biases
// with the forget gate's at 1.
LstmNetwork initial_network(Eigen::Index inputs, const TrainOptions& options, Rng& rng);

// Scratch of the training passes, owned by one thread.
struct TrainScratch;
struct TrainScratchDeleter {
  void operator()(TrainScratch* s) const;
};
using TrainScratchPtr = std::unique_ptr<TrainScratch, TrainScratchDeleter>;
TrainScratchPtr make_train_scratch();

// The probabilities of window `w` of the last loss_and_gradients call (P(change), or P(keep) for
// three-class networks, at output 0).
float scratch_probability(const TrainScratch& scratch, Eigen::Index w, Eigen::Index output = 0);

// Which ReLUs of the last loss_and_gradients call were active (cell inputs, cell outputs, dense
// layer): where a change of weights flips one, the loss has a kink and finite differences do not
// hold.
std::vector<bool> relu_pattern(const TrainScratch& scratch);

// The mean loss of a batch of normalised windows (each window's cross-entropy weighted by
// `weighting`; a time output's Huber loss on `seconds_to_crossing`, one per window, NaN
// where none, weighted 0.05) and, when `gradients` is given, its gradient with
// respect to every weight (same shapes as `network`, overwritten). `dropout_rng` null: no dropout.
// `dropout_masks`, when given, are used instead of drawing: one per LSTM layer, hidden x
// (frames * batch) in time-major columns (step t, window w at t * batch + w), each entry 0 or
// 1 / (1 - dropout).
double loss_and_gradients(const LstmNetwork& network, Eigen::Index frames, const float* windows,
                          const int* classes, Eigen::Index batch, double dropout, Rng* dropout_rng,
                          LstmNetwork* gradients, TrainScratch& scratch,
                          const std::vector<Eigen::MatrixXf>* dropout_masks = nullptr,
                          const LossWeighting& weighting = {},
                          const float* seconds_to_crossing = nullptr);

// Draws the dropout masks of a batch exactly as loss_and_gradients draws them from `rng`.
std::vector<Eigen::MatrixXf> draw_dropout_masks(const LstmNetwork& network, Eigen::Index frames,
                                                Eigen::Index batch, double dropout, Rng& rng);

// How good an epoch's weights are, higher better; when given, it chooses the kept epoch (and
// counts the patience) instead of the validation loss.
using EpochScore = std::function<double(const LstmNetwork&, const Normalisation&)>;

// Trains on `train` (and early-stops / selects on `validation`, when given and not empty, or on
// `score`).
Result<TrainResult> train_network(const SampleSet& train, const SampleSet* validation,
                                  const TrainOptions& options,
                                  const std::function<void(const EpochReport&)>& on_epoch = {},
                                  const EpochScore& score = {});

}  // namespace lanecast::core
