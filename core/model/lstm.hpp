// The paper's network as a batched window classifier: two stacked LSTM layers (gate order i, f,
// g, o; recurrent activation sigmoid; cell activation tanh or relu), a dense layer with ReLU, and
// a sigmoid output (lane change vs keep) or a softmax over {keep, left, right}, optionally with
// a linear fourth output beside the softmax: the seconds to the crossing, should one come.
// Every window starts from zero state.
//
// lstm_forward runs B windows at once: one GEMM for the input projection of every step and window
// of a layer, one GEMM per step for the recurrence, vectorised activations, in a caller-owned
// workspace (no heap allocation once the workspace is reserved). The network is read-only during
// inference, so one instance is shared by any number of threads, each with its own workspace.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "core/model/bf16_gemm.hpp"
#include "core/model/int8_gemm.hpp"
#include "core/model/small_gemm.hpp"
#include "core/status.hpp"

namespace lanecast::core {

enum class Activation : std::uint8_t { kTanh, kRelu };
std::string_view activation_name(Activation a);
bool parse_activation(std::string_view name, Activation& out);

enum class OutputKind : std::uint8_t {
  kBinary,          // one sigmoid output: P(lane change)
  kThreeClass,      // softmax over {keep, left, right}
  kThreeClassTime,  // the same and, linear, the seconds to the crossing (if the vehicle changes)
};
// The class probabilities an output kind has (1 or 3), and every output (1, 3 or 4).
Eigen::Index num_classes(OutputKind kind);
Eigen::Index num_outputs(OutputKind kind);
// Where the seconds to the crossing are among a window's outputs (kThreeClassTime).
inline constexpr Eigen::Index kTimeOutput = 3;

struct LstmLayerWeights {
  Eigen::MatrixXf w_ih;  // 4H x input, rows in gate order i, f, g, o
  Eigen::MatrixXf w_hh;  // 4H x H
  Eigen::VectorXf bias;  // 4H (PyTorch's b_ih + b_hh)
};

struct DenseWeights {
  Eigen::MatrixXf w;     // out x in
  Eigen::VectorXf bias;  // out
};

struct LstmNetwork {
  Activation cell_activation = Activation::kTanh;
  OutputKind output_kind = OutputKind::kBinary;
  std::vector<LstmLayerWeights> lstm;  // stacked layers, the first sees the features
  DenseWeights dense;                  // H -> D, ReLU
  DenseWeights output;                 // D -> 1 (sigmoid), 3 (softmax) or 3 + 1 (and linear)

  Eigen::Index input_size() const { return lstm.empty() ? 0 : lstm.front().w_ih.cols(); }
  Eigen::Index hidden_size() const { return lstm.empty() ? 0 : lstm.front().w_hh.cols(); }
  Eigen::Index num_outputs() const { return output.w.rows(); }
  Eigen::Index num_classes() const { return core::num_classes(output_kind); }
  bool has_time_output() const { return output_kind == OutputKind::kThreeClassTime; }
  // Checks every shape against the others and that every weight is finite.
  Status validate() const;
};

// A network of the given shape with small random weights (Glorot-uniform-like), for tests,
// benchmarks and the start of training.
LstmNetwork random_network(Eigen::Index input_size, Eigen::Index hidden_size,
                           Eigen::Index num_layers, Eigen::Index dense_size, Activation activation,
                           OutputKind output_kind, std::uint64_t seed);

// Each lanecast thread runs its own matrix products: OpenBLAS (when it is the backend) must not
// start threads of its own, which only compete with ours for the cores. Results are the same
// either way (OpenBLAS splits a product's output, not its sums). Idempotent.
void use_one_blas_thread();

// Which code multiplies the matrices, for a model file's provenance: the weights a training run
// produces depend on it ("openblas 0.3.21 ... core Haswell", or "eigen"). OpenBLAS picks its
// kernels for the CPU at run time unless OPENBLAS_CORETYPE names them.
std::string gemm_backend_description();

// Scratch for lstm_forward, owned by one thread.
class LstmWorkspace {
 public:
  // Sizes the buffers for windows of `frames` frames, `max_batch` at a time. Only grows.
  void reserve(const LstmNetwork& network, Eigen::Index frames, Eigen::Index max_batch);
  Eigen::Index max_batch() const { return max_batch_; }
  Eigen::Index frames() const { return frames_; }

 private:
  friend struct LstmForwardPass;
  Eigen::Index max_batch_ = 0;
  Eigen::Index frames_ = 0;
  Eigen::VectorXf x_;                  // features, time-major: F x (T*B)
  Eigen::VectorXf gates_;              // input projection + recurrence: 4H x (T*B)
  Eigen::VectorXf hseq_;               // a layer's outputs: H x (T*B)
  Eigen::VectorXf cell_;               // H x B
  Eigen::VectorXf dense_;              // D x B
  Eigen::VectorXf out_;                // K x B
  std::vector<std::uint16_t> x_bf16_;  // BF16 path: features, (F rounded up to even) x (T*B)
  std::vector<std::uint16_t> h_bf16_;  // BF16 path: layer outputs, (H rounded up to even) x (T*B)
  std::vector<std::uint8_t> h_u8_;     // INT8 path: layer outputs, (H rounded up to 4) x (T*B)
  std::vector<float> h_scale_;         // INT8 path: their scales, one per column (T*B)
  std::vector<float> refine_in_;       // reduced precision: windows recomputed in FP32, T*F x B
  std::vector<float> refine_out_;      // their FP32 probabilities, K x B
  std::vector<Eigen::Index> refine_index_;  // and where they came from in the batch
};

// Inputs beyond +-kMaxLstmInput (raw feature units: m, m/s, m/s2) are clamped, and NaN inputs read
// as 0, so that no finite input can overflow the products into a non-finite probability.
inline constexpr float kMaxLstmInput = 1e6F;

// The LSTM layers' weights in the small-product kernel's panel layout (small_gemm.hpp), which it
// reads faster at batches of up to kSmallGemmMaxCols windows (a window at batch 1 takes ~40% less
// time: lstm_bench, panels:1 against panels:0).
// Results are equal bit for bit with or without them.
struct LstmPanels {
  std::vector<PanelMatrix> w_ih;
  std::vector<PanelMatrix> w_hh;
};
// Packs the network's LSTM weights; nothing when the CPU lacks AVX-512 or 4H is not a multiple of
// 16 (the kernel is not used then).
std::optional<LstmPanels> pack_for_small_batches(const LstmNetwork& network);

// Classifies `batch` windows. `windows` holds batch rows of frames x input_size floats
// (frame-major, as SampleSet stores them), already normalised. Writes batch x num_outputs()
// outputs (the class probabilities, then the seconds to the crossing if the network has them),
// row-major, to `probabilities`. `panels`, when given, are
// pack_for_small_batches(network). Grows the workspace if it is too small (which allocates);
// reserve it beforehand to keep the call allocation-free.
void lstm_forward(const LstmNetwork& network, Eigen::Index frames, const float* windows,
                  Eigen::Index batch, LstmWorkspace& workspace, float* probabilities,
                  const LstmPanels* panels = nullptr);

// The reduced-precision path: the LSTM layers' products in BF16 (AVX512-BF16) with FP32
// accumulation, activations and head in FP32.
struct LstmBf16Weights {
  std::vector<Bf16PackedMatrix> w_ih;
  std::vector<Bf16PackedMatrix> w_hh;
};
// Packs the network's LSTM weights; nothing when the CPU lacks AVX512-BF16 (callers then use
// lstm_forward) or 4H is not a multiple of 16: bf16_unavailable_reason() says which ("" when
// neither).
std::optional<LstmBf16Weights> pack_for_bf16(const LstmNetwork& network);
std::string bf16_unavailable_reason(const LstmNetwork& network);
// BF16 rounding moves a window's logits by up to ~0.1, which moves a probability most where the
// sigmoid is steepest: so the windows with any output probability strictly between `refine_band`
// and 1 - `refine_band` (the uncertain ones) are computed again in FP32. With the default band a
// probability's difference from lstm_forward is then at most ~0.02 times the logit's
// (Bf16.KeepsTheShippedModelsDecisions prints the measured ones); the cost grows with the share of
// uncertain windows, and a band of 0 turns the recomputation off. `panels`, when given, are
// pack_for_small_batches(network), for the recomputation. Returns how many windows were recomputed.
inline constexpr float kBf16RefineBand = 0.02F;
Eigen::Index lstm_forward_bf16(const LstmNetwork& network, const LstmBf16Weights& packed,
                               Eigen::Index frames, const float* windows, Eigen::Index batch,
                               LstmWorkspace& workspace, float* probabilities,
                               float refine_band = kBf16RefineBand,
                               const LstmPanels* panels = nullptr);

// The INT8 path, for networks with ReLU cells: each step's outputs h = o * relu(c) >= 0 become
// unsigned bytes with a scale per window, and the recurrences and the input projections of the
// layers after the first multiply them by signed-byte weights with a scale per row (AVX512-VNNI,
// int8_gemm.hpp), accumulating exactly in INT32. The first layer's input projection (signed
// features, ~6% of the products for the CACC model) stays in BF16, or FP32 on CPUs without
// AVX512-BF16; activations and head in FP32.
struct LstmInt8Weights {
  std::optional<Bf16PackedMatrix> w_ih_first;  // the first layer's input projection, in BF16
  std::vector<Int8PackedMatrix> w_ih;          // the input projection of layer l >= 1 at l - 1
  std::vector<Int8PackedMatrix> w_hh;          // every layer's recurrence
};
// Packs the network's LSTM weights; nothing when the CPU lacks AVX512-VNNI, the cells are not
// ReLU, or 4H is not a multiple of 16: int8_unavailable_reason() says which ("" when none).
std::optional<LstmInt8Weights> pack_for_int8(const LstmNetwork& network);
std::string int8_unavailable_reason(const LstmNetwork& network);
// As lstm_forward_bf16, with the same recomputation in FP32 of the windows with an output
// strictly between `refine_band` and 1 - `refine_band`. INT8 moves a logit further than BF16 (the
// shipped CACC model: a window of FP32 0.055 at 0.015), hence its narrower band; the measured
// differences are Int8.KeepsTheShippedModelsDecisions's output.
inline constexpr float kInt8RefineBand = 0.01F;
Eigen::Index lstm_forward_int8(const LstmNetwork& network, const LstmInt8Weights& packed,
                               Eigen::Index frames, const float* windows, Eigen::Index batch,
                               LstmWorkspace& workspace, float* probabilities,
                               float refine_band = kInt8RefineBand,
                               const LstmPanels* panels = nullptr);

}  // namespace lanecast::core
