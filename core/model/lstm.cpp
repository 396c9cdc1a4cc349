#include "core/model/lstm.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>

#include "core/model/lstm_cell.hpp"
#include "core/model/small_gemm.hpp"
#include "core/random.hpp"

#ifdef LANECAST_USE_OPENBLAS
extern "C" void openblas_set_num_threads(int num_threads);
extern "C" char* openblas_get_config(void);
extern "C" char* openblas_get_corename(void);
#endif

namespace lanecast::core {

std::string_view activation_name(Activation a) { return a == Activation::kRelu ? "relu" : "tanh"; }

bool parse_activation(std::string_view name, Activation& out) {
  if (name == "tanh") {
    out = Activation::kTanh;
  } else if (name == "relu") {
    out = Activation::kRelu;
  } else {
    return false;
  }
  return true;
}

namespace {

std::string shape(Eigen::Index rows, Eigen::Index cols) {
  return std::to_string(rows) + "x" + std::to_string(cols);
}

Status check_shape(const Eigen::MatrixXf& m, Eigen::Index rows, Eigen::Index cols,
                   const std::string& name) {
  if (m.rows() != rows || m.cols() != cols) {
    return Status::invalid_argument(name + ": expected " + shape(rows, cols) + ", got " +
                                    shape(m.rows(), m.cols()));
  }
  if (!m.allFinite()) return Status::invalid_argument(name + ": holds a non-finite number");
  return Status::ok();
}

Status check_shape(const Eigen::VectorXf& v, Eigen::Index size, const std::string& name) {
  if (v.size() != size) {
    return Status::invalid_argument(name + ": expected " + std::to_string(size) + " values, got " +
                                    std::to_string(v.size()));
  }
  if (!v.allFinite()) return Status::invalid_argument(name + ": holds a non-finite number");
  return Status::ok();
}

}  // namespace

Status LstmNetwork::validate() const {
  if (lstm.empty()) return Status::invalid_argument("layers: expected at least one LSTM layer");
  const Eigen::Index h = hidden_size();
  if (h < 1) return Status::invalid_argument("lstm[0].w_hh: expected at least one unit");
  if (input_size() < 1)
    return Status::invalid_argument("lstm[0].w_ih: expected at least one input");
  for (std::size_t l = 0; l < lstm.size(); ++l) {
    const std::string name = "lstm[" + std::to_string(l) + "]";
    const Eigen::Index in = l == 0 ? input_size() : h;
    LANECAST_RETURN_IF_ERROR(check_shape(lstm[l].w_ih, 4 * h, in, name + ".w_ih"));
    LANECAST_RETURN_IF_ERROR(check_shape(lstm[l].w_hh, 4 * h, h, name + ".w_hh"));
    LANECAST_RETURN_IF_ERROR(check_shape(lstm[l].bias, 4 * h, name + ".bias"));
  }
  const Eigen::Index d = dense.w.rows();
  if (d < 1) return Status::invalid_argument("dense.w: expected at least one unit");
  LANECAST_RETURN_IF_ERROR(check_shape(dense.w, d, h, "dense.w"));
  LANECAST_RETURN_IF_ERROR(check_shape(dense.bias, d, "dense.bias"));
  const Eigen::Index k = core::num_outputs(output_kind);
  LANECAST_RETURN_IF_ERROR(check_shape(output.w, k, d, "output.w"));
  LANECAST_RETURN_IF_ERROR(check_shape(output.bias, k, "output.bias"));
  return Status::ok();
}

Eigen::Index num_classes(OutputKind kind) { return kind == OutputKind::kBinary ? 1 : 3; }

Eigen::Index num_outputs(OutputKind kind) {
  return num_classes(kind) + (kind == OutputKind::kThreeClassTime ? 1 : 0);
}

LstmNetwork random_network(Eigen::Index input_size, Eigen::Index hidden_size,
                           Eigen::Index num_layers, Eigen::Index dense_size, Activation activation,
                           OutputKind output_kind, std::uint64_t seed) {
  Rng rng(seed);
  auto uniform = [&](Eigen::Index rows, Eigen::Index cols) {
    const double limit = std::sqrt(6.0 / static_cast<double>(rows + cols));
    Eigen::MatrixXf m(rows, cols);
    for (Eigen::Index j = 0; j < cols; ++j) {
      for (Eigen::Index i = 0; i < rows; ++i)
        m(i, j) = static_cast<float>(rng.uniform(-limit, limit));
    }
    return m;
  };
  auto small = [&](Eigen::Index n) {
    Eigen::VectorXf v(n);
    for (Eigen::Index i = 0; i < n; ++i) v(i) = static_cast<float>(rng.uniform(-0.1, 0.1));
    return v;
  };
  LstmNetwork net;
  net.cell_activation = activation;
  net.output_kind = output_kind;
  for (Eigen::Index l = 0; l < num_layers; ++l) {
    net.lstm.push_back({uniform(4 * hidden_size, l == 0 ? input_size : hidden_size),
                        uniform(4 * hidden_size, hidden_size), small(4 * hidden_size)});
  }
  net.dense = {uniform(dense_size, hidden_size), small(dense_size)};
  const Eigen::Index k = num_outputs(output_kind);
  net.output = {uniform(k, dense_size), small(k)};
  return net;
}

void use_one_blas_thread() {
#ifdef LANECAST_USE_OPENBLAS
  [[maybe_unused]] static const bool single_threaded = [] {
    openblas_set_num_threads(1);
    return true;
  }();
#endif
}

std::string gemm_backend_description() {
#ifdef LANECAST_USE_OPENBLAS
  return std::string("openblas: ") + openblas_get_config() + ", core " + openblas_get_corename();
#else
  return "eigen";
#endif
}

void LstmWorkspace::reserve(const LstmNetwork& network, Eigen::Index frames,
                            Eigen::Index max_batch) {
  use_one_blas_thread();
  const Eigen::Index f = network.input_size();
  const Eigen::Index h = network.hidden_size();
  const Eigen::Index d = network.dense.w.rows();
  const Eigen::Index k = network.num_outputs();
  const Eigen::Index tb = frames * max_batch;
  auto grow = [](Eigen::VectorXf& v, Eigen::Index size) {
    if (v.size() < size) v.resize(size);
  };
  grow(x_, f * tb);
  grow(gates_, 4 * h * tb);
  grow(hseq_, h * tb);
  grow(cell_, h * max_batch);
  grow(dense_, d * max_batch);
  grow(out_, k * max_batch);
  const auto even = [](Eigen::Index v) { return static_cast<std::size_t>((v + 1) / 2 * 2); };
  if (x_bf16_.size() < even(f) * static_cast<std::size_t>(tb))
    x_bf16_.resize(even(f) * static_cast<std::size_t>(tb));
  if (h_bf16_.size() < even(h) * static_cast<std::size_t>(tb))
    h_bf16_.resize(even(h) * static_cast<std::size_t>(tb));
  const auto quad = static_cast<std::size_t>((h + 3) / 4 * 4);
  if (h_u8_.size() < quad * static_cast<std::size_t>(tb))
    h_u8_.resize(quad * static_cast<std::size_t>(tb));
  if (h_scale_.size() < static_cast<std::size_t>(tb)) h_scale_.resize(static_cast<std::size_t>(tb));
  const auto window_floats = static_cast<std::size_t>(frames * f);
  if (refine_in_.size() < window_floats * static_cast<std::size_t>(max_batch))
    refine_in_.resize(window_floats * static_cast<std::size_t>(max_batch));
  if (refine_out_.size() < static_cast<std::size_t>(k * max_batch))
    refine_out_.resize(static_cast<std::size_t>(k * max_batch));
  if (refine_index_.size() < static_cast<std::size_t>(max_batch))
    refine_index_.resize(static_cast<std::size_t>(max_batch));
  max_batch_ = std::max(max_batch_, max_batch);
  frames_ = std::max(frames_, frames);
}

namespace {

using MatrixMap = Eigen::Map<Eigen::MatrixXf>;
using ConstMatrixMap = Eigen::Map<const Eigen::MatrixXf>;

template <typename Derived>
void apply_activation(Eigen::ArrayBase<Derived>&& x, Activation activation) {
  if (activation == Activation::kTanh) {
    x = x.tanh();
  } else {
    x = x.max(0.0F);
  }
}

}  // namespace

// The forward pass shared by the FP32, BF16 and INT8 paths; they differ only in who multiplies
// (at most one of bf16 and int8 is given): the two products of each layer are their own steps
// (project_inputs, add_recurrence), so the gate equations (cell_step) read as they are.
struct LstmForwardPass {
  static void run(const LstmNetwork& network, const LstmBf16Weights* bf16,
                  const LstmInt8Weights* int8, const LstmPanels* panels, Eigen::Index frames,
                  const float* windows, Eigen::Index batch, LstmWorkspace& ws,
                  float* probabilities) {
    assert(frames >= 1 && batch >= 0);
    if (batch == 0) return;
    ws.reserve(network, frames, batch);  // a no-op once the buffers are large enough
    LstmForwardPass pass(network, bf16, int8, panels, frames, batch, ws);
    pass.load_inputs(windows);
    for (std::size_t l = 0; l < network.lstm.size(); ++l) {
      pass.project_inputs(l);
      for (Eigen::Index t = 0; t < frames; ++t) {
        if (t > 0) pass.add_recurrence(l, t);  // at t = 0 the state is zero: no recurrence
        pass.cell_step(t);
        pass.keep_reduced_copy(t);
      }
    }
    pass.head(probabilities);
  }

  LstmForwardPass(const LstmNetwork& network, const LstmBf16Weights* bf16_weights,
                  const LstmInt8Weights* int8_weights, const LstmPanels* fp32_panels,
                  Eigen::Index frames, Eigen::Index batch, LstmWorkspace& workspace)
      : net(network),
        bf16(bf16_weights),
        int8(int8_weights),
        panels(fp32_panels),
        ws(workspace),
        f(network.input_size()),
        h(network.hidden_size()),
        b(batch),
        t_count(frames),
        f_even((f + 1) / 2 * 2),
        h_even((h + 1) / 2 * 2),
        h_quad((h + 3) / 4 * 4),
        first_bf16(bf16 != nullptr                       ? &bf16->w_ih.front()
                   : int8 != nullptr && int8->w_ih_first ? &*int8->w_ih_first
                                                         : nullptr),
        x(workspace.x_.data(), f, frames * batch),
        hseq(workspace.hseq_.data(), h, frames * batch),
        cell(workspace.cell_.data(), h, batch),
        gates(workspace.gates_.data(), 4 * h, frames * batch) {
    assert(int8 == nullptr || (bf16 == nullptr && net.cell_activation == Activation::kRelu));
  }

  // The input arrives window-major (window b, frame t at (b*T + t)*F); the recurrence wants each
  // step's columns together, so reorder to time-major: column t*B + b. Inputs are clamped to
  // +-kMaxLstmInput on the way (NaN becomes 0): no physical feature comes near the bound, and
  // extreme finite inputs can then never overflow into a NaN probability.
  void load_inputs(const float* windows) {
    const ConstMatrixMap in(windows, f, b * t_count);
    for (Eigen::Index w = 0; w < b; ++w) {
      for (Eigen::Index t = 0; t < t_count; ++t) {
        x.col(t * b + w) = in.col(w * t_count + t)
                               .array()
                               .max(-kMaxLstmInput)
                               .min(kMaxLstmInput)
                               .unaryExpr([](float v) { return v == v ? v : 0.0F; })
                               .matrix();
      }
    }
    if (first_bf16 != nullptr)
      columns_to_bf16(x.data(), f, t_count * b, f, ws.x_bf16_.data(), f_even);
  }

  // gates = W_ih * (layer input) + bias, for every step and window of layer l in one product.
  // The reduced-precision products start from the bias in their stores (no pass over the gates
  // to fill them); FP32 adds it after the product, as training's forward does, so that its
  // results stay bit for bit.
  void project_inputs(std::size_t l) {
    const LstmLayerWeights& layer = net.lstm[l];
    const Eigen::Index columns = t_count * b;
    if (int8 != nullptr && l > 0) {
      gemm_int8_accumulate(int8->w_ih[l - 1], ws.h_u8_.data(), h_quad, ws.h_scale_.data(), columns,
                           gates.data(), 4 * h, layer.bias.data());
    } else if (l == 0 && first_bf16 != nullptr) {
      gemm_bf16_accumulate(*first_bf16, ws.x_bf16_.data(), f_even, columns, gates.data(), 4 * h,
                           layer.bias.data());
    } else if (bf16 != nullptr) {
      gemm_bf16_accumulate(bf16->w_ih[l], ws.h_bf16_.data(), h_even, columns, gates.data(), 4 * h,
                           layer.bias.data());
    } else {
      const MatrixMap& input = l == 0 ? x : hseq;
      if (small_gemm_fits(4 * h, columns)) {
        gates.setZero();
        if (panels != nullptr) {
          small_gemm_accumulate(panels->w_ih[l], input.data(), layer.w_ih.cols(), columns,
                                gates.data(), 4 * h);
        } else {
          small_gemm_accumulate(layer.w_ih.data(), 4 * h, layer.w_ih.cols(), 4 * h, input.data(),
                                layer.w_ih.cols(), columns, gates.data(), 4 * h);
        }
      } else {
        gates.noalias() = layer.w_ih * input;
      }
      gates.colwise() += layer.bias;
    }
  }

  // gates(t) += W_hh * h(t - 1).
  void add_recurrence(std::size_t l, Eigen::Index t) {
    MatrixMap g(gates.data() + t * b * 4 * h, 4 * h, b);
    if (int8 != nullptr) {
      gemm_int8_accumulate(int8->w_hh[l], ws.h_u8_.data() + (t - 1) * b * h_quad, h_quad,
                           ws.h_scale_.data() + (t - 1) * b, b, g.data(), 4 * h);
      return;
    }
    if (bf16 != nullptr) {
      gemm_bf16_accumulate(bf16->w_hh[l], ws.h_bf16_.data() + (t - 1) * b * h_even, h_even, b,
                           g.data(), 4 * h);
      return;
    }
    const LstmLayerWeights& layer = net.lstm[l];
    const MatrixMap h_prev(hseq.data() + (t - 1) * b * h, h, b);
    if (small_gemm_fits(4 * h, b)) {
      if (panels != nullptr) {
        small_gemm_accumulate(panels->w_hh[l], h_prev.data(), h, b, g.data(), 4 * h);
      } else {
        small_gemm_accumulate(layer.w_hh.data(), 4 * h, h, 4 * h, h_prev.data(), h, b, g.data(),
                              4 * h);
      }
    } else if (b == 1) {  // a matrix-vector product: Eigen's GEMV beats a one-column GEMM
      g.col(0).noalias() += layer.w_hh * h_prev.col(0);
    } else {
      g.noalias() += layer.w_hh * h_prev;
    }
  }

  // Gates i, f, o through the sigmoid, g through the cell activation; c = f * c + i * g and
  // h = o * act(c). One AVX-512 pass per window where the CPU and the layer allow.
  void cell_step(Eigen::Index t) {
    MatrixMap g(gates.data() + t * b * 4 * h, 4 * h, b);
    MatrixMap h_t(hseq.data() + t * b * h, h, b);
    const Activation act = net.cell_activation;
    if (lstm_cell_fits(h)) {
      lstm_cell_step(g.data(), h, b, t == 0, act == Activation::kRelu, cell.data(), h_t.data());
      return;
    }
    g.topRows(2 * h).array() = g.topRows(2 * h).array().logistic();
    g.bottomRows(h).array() = g.bottomRows(h).array().logistic();
    apply_activation(g.middleRows(2 * h, h).array(), act);
    if (t == 0) {
      cell.array() = g.topRows(h).array() * g.middleRows(2 * h, h).array();
    } else {
      cell.array() = g.middleRows(h, h).array() * cell.array() +
                     g.topRows(h).array() * g.middleRows(2 * h, h).array();
    }
    h_t = cell;
    apply_activation(h_t.array(), act);
    h_t.array() *= g.bottomRows(h).array();
  }

  // The BF16 or INT8 copy of h(t), which feeds the next step's recurrence and the next layer's
  // input projection.
  void keep_reduced_copy(Eigen::Index t) {
    const float* h_t = hseq.data() + t * b * h;
    if (bf16 != nullptr) columns_to_bf16(h_t, h, b, h, ws.h_bf16_.data() + t * b * h_even, h_even);
    if (int8 != nullptr) {
      columns_to_u8(h_t, h, b, h, ws.h_u8_.data() + t * b * h_quad, h_quad,
                    ws.h_scale_.data() + t * b);
    }
  }

  // Head on the last step's output of the last layer, in FP32.
  void head(float* probabilities) {
    const MatrixMap h_last(hseq.data() + (t_count - 1) * b * h, h, b);
    const Eigen::Index d = net.dense.w.rows();
    MatrixMap dense(ws.dense_.data(), d, b);
    dense.noalias() = net.dense.w * h_last;
    dense.colwise() += net.dense.bias;
    dense.array() = dense.array().max(0.0F);
    const Eigen::Index k = net.num_outputs();
    MatrixMap logits(ws.out_.data(), k, b);
    logits.noalias() = net.output.w * dense;
    logits.colwise() += net.output.bias;
    // In the workspace's aligned buffer, then copied: Eigen splits an unaligned destination into
    // scalar and vector parts whose exp differ in the last bits (and below 1e-38), so a window's
    // probability would depend on where the caller's buffer happens to start.
    if (net.output_kind == OutputKind::kBinary) {
      logits.array() = logits.array().logistic();
    } else {
      // Softmax over the classes; a time output below them stays as it is.
      for (Eigen::Index w = 0; w < b; ++w) {
        auto classes = logits.col(w).head(3);
        const float m = classes.maxCoeff();
        classes = (classes.array() - m).exp().matrix();
        classes /= classes.sum();
      }
    }
    Eigen::Map<Eigen::MatrixXf>(probabilities, k, b) = logits;  // column per window = row-major
  }

  const LstmNetwork& net;
  const LstmBf16Weights* bf16;
  const LstmInt8Weights* int8;
  const LstmPanels* panels;
  LstmWorkspace& ws;
  const Eigen::Index f, h, b, t_count;  // features, hidden units, windows, frames
  const Eigen::Index f_even, h_even, h_quad;
  const Bf16PackedMatrix* first_bf16;  // the first layer's input weights in BF16, if any
  MatrixMap x;                         // inputs, time-major
  MatrixMap hseq;                      // every step's output of the current layer
  MatrixMap cell;
  MatrixMap gates;  // every step's gates of the current layer

  // Recomputes in FP32 the windows with an output strictly inside (band, 1 - band). The
  // workspace's buffers are free again once run() has returned, so the FP32 pass reuses them.
  static Eigen::Index refine_uncertain(const LstmNetwork& network, const LstmPanels* panels,
                                       Eigen::Index frames, const float* windows,
                                       Eigen::Index batch, LstmWorkspace& ws, float* probabilities,
                                       float band) {
    if (!(band > 0.0F) || batch == 0) return 0;
    const Eigen::Index k = network.num_outputs();
    const Eigen::Index classes = network.num_classes();
    const Eigen::Index window_floats = frames * network.input_size();
    Eigen::Index n = 0;
    for (Eigen::Index w = 0; w < batch; ++w) {
      const float* p = probabilities + w * k;
      const auto uncertain = [band](float v) { return v > band && v < 1.0F - band; };
      if (!std::any_of(p, p + classes, uncertain)) continue;
      std::copy_n(windows + w * window_floats, window_floats,
                  ws.refine_in_.data() + n * window_floats);
      ws.refine_index_[static_cast<std::size_t>(n++)] = w;
    }
    if (n == 0) return 0;
    run(network, nullptr, nullptr, panels, frames, ws.refine_in_.data(), n, ws,
        ws.refine_out_.data());
    for (Eigen::Index i = 0; i < n; ++i) {
      std::copy_n(ws.refine_out_.data() + i * k, k,
                  probabilities + ws.refine_index_[static_cast<std::size_t>(i)] * k);
    }
    return n;
  }
};

std::optional<LstmPanels> pack_for_small_batches(const LstmNetwork& network) {
  if (network.lstm.empty() || !small_gemm_fits(4 * network.hidden_size(), 1)) return std::nullopt;
  LstmPanels panels;
  for (const LstmLayerWeights& l : network.lstm) {
    panels.w_ih.push_back(pack_panels(l.w_ih.data(), l.w_ih.rows(), l.w_ih.cols(), l.w_ih.rows()));
    panels.w_hh.push_back(pack_panels(l.w_hh.data(), l.w_hh.rows(), l.w_hh.cols(), l.w_hh.rows()));
  }
  return panels;
}

void lstm_forward(const LstmNetwork& network, Eigen::Index frames, const float* windows,
                  Eigen::Index batch, LstmWorkspace& ws, float* probabilities,
                  const LstmPanels* panels) {
  LstmForwardPass::run(network, nullptr, nullptr, panels, frames, windows, batch, ws,
                       probabilities);
}

namespace {

// The packed kernels take gate rows in blocks of 16.
std::string gate_rows_reason(const LstmNetwork& network) {
  const Eigen::Index rows = 4 * network.hidden_size();
  if (rows % 16 == 0) return "";
  return "its 4 x " + std::to_string(network.hidden_size()) + " = " + std::to_string(rows) +
         " gate rows are not a multiple of 16";
}

}  // namespace

std::string bf16_unavailable_reason(const LstmNetwork& network) {
  if (!bf16_gemm_supported()) return "this CPU has no AVX512-BF16";
  return gate_rows_reason(network);
}

std::optional<LstmBf16Weights> pack_for_bf16(const LstmNetwork& network) {
  if (!bf16_unavailable_reason(network).empty()) return std::nullopt;
  LstmBf16Weights packed;
  for (const LstmLayerWeights& l : network.lstm) {
    packed.w_ih.push_back(pack_bf16(l.w_ih.data(), l.w_ih.rows(), l.w_ih.cols(), l.w_ih.rows()));
    packed.w_hh.push_back(pack_bf16(l.w_hh.data(), l.w_hh.rows(), l.w_hh.cols(), l.w_hh.rows()));
  }
  return packed;
}

Eigen::Index lstm_forward_bf16(const LstmNetwork& network, const LstmBf16Weights& packed,
                               Eigen::Index frames, const float* windows, Eigen::Index batch,
                               LstmWorkspace& ws, float* probabilities, float refine_band,
                               const LstmPanels* panels) {
  LstmForwardPass::run(network, &packed, nullptr, nullptr, frames, windows, batch, ws,
                       probabilities);
  return LstmForwardPass::refine_uncertain(network, panels, frames, windows, batch, ws,
                                           probabilities, refine_band);
}

std::string int8_unavailable_reason(const LstmNetwork& network) {
  if (!int8_gemm_supported()) return "this CPU has no AVX512-VNNI";
  if (network.lstm.empty()) return "the network has no LSTM layer";
  if (network.cell_activation != Activation::kRelu) {
    return "its cells use " + std::string(activation_name(network.cell_activation)) +
           " (the INT8 path needs relu, whose outputs are never negative)";
  }
  return gate_rows_reason(network);
}

std::optional<LstmInt8Weights> pack_for_int8(const LstmNetwork& network) {
  if (!int8_unavailable_reason(network).empty()) return std::nullopt;
  LstmInt8Weights packed;
  const LstmLayerWeights& first = network.lstm.front();
  if (bf16_gemm_supported()) {
    packed.w_ih_first =
        pack_bf16(first.w_ih.data(), first.w_ih.rows(), first.w_ih.cols(), first.w_ih.rows());
  }
  for (std::size_t l = 0; l < network.lstm.size(); ++l) {
    const LstmLayerWeights& layer = network.lstm[l];
    if (l > 0) {
      packed.w_ih.push_back(
          pack_int8(layer.w_ih.data(), layer.w_ih.rows(), layer.w_ih.cols(), layer.w_ih.rows()));
    }
    packed.w_hh.push_back(
        pack_int8(layer.w_hh.data(), layer.w_hh.rows(), layer.w_hh.cols(), layer.w_hh.rows()));
  }
  return packed;
}

Eigen::Index lstm_forward_int8(const LstmNetwork& network, const LstmInt8Weights& packed,
                               Eigen::Index frames, const float* windows, Eigen::Index batch,
                               LstmWorkspace& ws, float* probabilities, float refine_band,
                               const LstmPanels* panels) {
  LstmForwardPass::run(network, nullptr, &packed, nullptr, frames, windows, batch, ws,
                       probabilities);
  return LstmForwardPass::refine_uncertain(network, panels, frames, windows, batch, ws,
                                           probabilities, refine_band);
}

}  // namespace lanecast::core
