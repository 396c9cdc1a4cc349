#include "core/train/trainer.hpp"

#include <Eigen/QR>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <thread>

namespace lanecast::core {

namespace {
using Matrix = Eigen::MatrixXf;
using Map = Eigen::Map<Matrix>;
using ConstMap = Eigen::Map<const Matrix>;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

Status TrainOptions::validate() const {
  if (units < 1 || units > 4096) return Status::invalid_argument("units: expected 1..4096");
  if (lstm_layers < 1 || lstm_layers > 8)
    return Status::invalid_argument("layers: expected 1..8 LSTM layers");
  if (dense_units < 1 || dense_units > 4096)
    return Status::invalid_argument("dense units: expected 1..4096");
  if (epochs < 1 || epochs > 100000) return Status::invalid_argument("epochs: expected 1..100000");
  if (batch < 1 || batch > 65536) return Status::invalid_argument("batch: expected 1..65536");
  if (!(learning_rate > 0.0 && learning_rate < 10.0))
    return Status::invalid_argument("learning rate: expected a value in (0, 10)");
  if (!(rho > 0.0 && rho < 1.0)) return Status::invalid_argument("rho: expected a value in (0, 1)");
  if (!(epsilon > 0.0 && epsilon < 1.0))
    return Status::invalid_argument("epsilon: expected a value in (0, 1)");
  if (!(dropout >= 0.0 && dropout < 1.0))
    return Status::invalid_argument("dropout: expected a rate in [0, 1)");
  if (patience < 0) return Status::invalid_argument("patience: expected >= 0");
  if (threads < 1 || threads > 256) return Status::invalid_argument("threads: expected 1..256");
  if (!(loss.positive_weight > 0.0 && loss.positive_weight <= 1000.0))
    return Status::invalid_argument("positive weight: expected a value in (0, 1000]");
  if (!(loss.focal_gamma >= 0.0 && loss.focal_gamma <= 5.0))
    return Status::invalid_argument("focal gamma: expected a value in [0, 5]");
  if (!(clip_norm >= 0.0 && clip_norm < 1e6))
    return Status::invalid_argument("clip norm: expected a value >= 0 (0: none)");
  return Status::ok();
}

Normalisation fit_normalisation(const SampleSet& samples) {
  const Eigen::Index f = samples.spec.features_per_frame();
  Eigen::ArrayXd sum = Eigen::ArrayXd::Zero(f);
  Eigen::ArrayXd sum_sq = Eigen::ArrayXd::Zero(f);
  const ConstMap all(
      samples.features.data(), f,
      static_cast<Eigen::Index>(samples.features.size()) / std::max<Eigen::Index>(f, 1));
  const double n = static_cast<double>(all.cols());
  for (Eigen::Index c = 0; c < all.cols(); ++c) {
    const Eigen::ArrayXd col = all.col(c).cast<double>().array();
    sum += col;
    sum_sq += col * col;
  }
  Normalisation norm;
  const Eigen::ArrayXd mean = n > 0 ? (sum / n).eval() : Eigen::ArrayXd::Zero(f).eval();
  Eigen::ArrayXd var = n > 0 ? (sum_sq / n - mean * mean).eval() : Eigen::ArrayXd::Ones(f).eval();
  norm.mean = mean.cast<float>().matrix();
  norm.std = var.max(0.0).sqrt().cast<float>().matrix();
  for (Eigen::Index i = 0; i < f; ++i) {
    if (!(norm.std(i) >= 1e-6F)) norm.std(i) = 1.0F;
  }
  return norm;
}

void normalise(const Normalisation& normalisation, std::vector<float>& features) {
  const Eigen::Index f = normalisation.mean.size();
  Map all(features.data(), f, static_cast<Eigen::Index>(features.size()) / f);
  const Eigen::ArrayXf inv = normalisation.std.array().inverse();
  for (Eigen::Index c = 0; c < all.cols(); ++c) {
    all.col(c).array() = (all.col(c).array() - normalisation.mean.array()) * inv;
  }
}

int sample_class(const SampleInfo& info, OutputKind output) {
  if (output == OutputKind::kBinary) return info.label;
  return static_cast<int>(info.manoeuvre);  // keep 0, left 1, right 2
}

float sample_seconds_to_crossing(const SampleInfo& info) {
  return info.label == 1 ? static_cast<float>(info.crossing_in_s) : std::nanf("");
}

LstmNetwork initial_network(Eigen::Index inputs, const TrainOptions& options, Rng& rng) {
  auto glorot = [&](Eigen::Index rows, Eigen::Index cols) {
    const double limit = std::sqrt(6.0 / static_cast<double>(rows + cols));
    Matrix m(rows, cols);
    for (Eigen::Index j = 0; j < cols; ++j) {
      for (Eigen::Index i = 0; i < rows; ++i)
        m(i, j) = static_cast<float>(rng.uniform(-limit, limit));
    }
    return m;
  };
  // Keras' orthogonal initialiser on the (4H x H) recurrent kernel: Q of a Gaussian matrix.
  auto orthogonal = [&](Eigen::Index rows, Eigen::Index cols) {
    Eigen::MatrixXd g(rows, cols);
    for (Eigen::Index j = 0; j < cols; ++j) {
      for (Eigen::Index i = 0; i < rows; ++i) g(i, j) = rng.normal();
    }
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(g);
    Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(rows, cols);
    const Eigen::VectorXd d = qr.matrixQR().diagonal();
    for (Eigen::Index j = 0; j < cols; ++j) {
      if (d(j) < 0) q.col(j) = -q.col(j);
    }
    return Matrix(q.cast<float>());
  };
  const Eigen::Index h = options.units;
  LstmNetwork net;
  net.cell_activation = options.activation;
  net.output_kind = options.output;
  for (int l = 0; l < options.lstm_layers; ++l) {
    LstmLayerWeights layer;
    layer.w_ih = glorot(4 * h, l == 0 ? inputs : h);
    layer.w_hh = orthogonal(4 * h, h);
    layer.bias = Eigen::VectorXf::Zero(4 * h);
    layer.bias.segment(h, h).setOnes();  // unit_forget_bias
    net.lstm.push_back(std::move(layer));
  }
  net.dense = {glorot(options.dense_units, h), Eigen::VectorXf::Zero(options.dense_units)};
  const Eigen::Index k = num_outputs(options.output);
  net.output = {glorot(k, options.dense_units), Eigen::VectorXf::Zero(k)};
  return net;
}

// -----------------------------------------------------------------------------------------------
// Forward with caches, and backward.

struct TrainScratch {
  Activation activation = Activation::kTanh;  // of the last pass
  Matrix x;                                   // normalised input, time-major: F x (T*B)
  struct Layer {
    Matrix gates;     // post-activation i, f, g, o: 4H x TB
    Matrix cell;      // H x TB
    Matrix act_cell;  // act(c): H x TB
    Matrix h;         // outputs: H x TB
    Matrix mask;      // dropout scale (0 or 1/(1-p)): H x TB
    Matrix out;       // h after dropout: the next layer's (or the head's) input
  };
  std::vector<Layer> layers;
  Matrix z1, a1, logits, probs;
  Matrix d_gates, d_h;
  Matrix dh_next, dc_next;
};

void TrainScratchDeleter::operator()(TrainScratch* s) const { delete s; }
float scratch_probability(const TrainScratch& scratch, Eigen::Index w, Eigen::Index output) {
  return scratch.probs(output, w);
}

std::vector<bool> relu_pattern(const TrainScratch& scratch) {
  std::vector<bool> out;
  auto add = [&](const auto& m) {
    for (Eigen::Index j = 0; j < m.cols(); ++j) {
      for (Eigen::Index i = 0; i < m.rows(); ++i) out.push_back(m(i, j) > 0.0F);
    }
  };
  if (scratch.activation == Activation::kRelu) {
    for (const TrainScratch::Layer& l : scratch.layers) {
      const Eigen::Index h = l.cell.rows();
      add(l.gates.middleRows(2 * h, h));
      add(l.act_cell);
    }
  }
  add(scratch.z1);
  return out;
}
TrainScratchPtr make_train_scratch() { return TrainScratchPtr(new TrainScratch()); }

namespace {

void sigmoid_in_place(Eigen::Ref<Matrix> m) { m.array() = m.array().logistic(); }

template <typename Derived>
void activation_in_place(Eigen::MatrixBase<Derived>& m, Activation a) {
  if (a == Activation::kTanh) {
    m.array() = m.array().tanh();
  } else {
    m.array() = m.array().max(0.0F);
  }
}

// act'(x) from y = act(x).
Eigen::ArrayXXf activation_derivative(const Eigen::ArrayXXf& y, Activation a) {
  if (a == Activation::kTanh) return 1.0F - y * y;
  return (y > 0.0F).cast<float>();
}

}  // namespace

std::vector<Eigen::MatrixXf> draw_dropout_masks(const LstmNetwork& net, Eigen::Index frames,
                                                Eigen::Index batch, double dropout, Rng& rng) {
  const Eigen::Index h = net.hidden_size();
  const Eigen::Index tb = frames * batch;
  const auto keep_scale = static_cast<float>(1.0 / (1.0 - dropout));
  std::vector<Eigen::MatrixXf> masks(net.lstm.size(), Eigen::MatrixXf(h, tb));
  for (Eigen::MatrixXf& mask : masks) {
    for (Eigen::Index j = 0; j < tb; ++j) {
      for (Eigen::Index i = 0; i < h; ++i) {
        mask(i, j) = rng.uniform() < dropout ? 0.0F : keep_scale;
      }
    }
  }
  return masks;
}

namespace {

// The forward pass of every LSTM layer, keeping what the backward pass needs (gates, cells, their
// activations, outputs, dropout masks) in `s`.
void forward_layers(const LstmNetwork& net, Eigen::Index tn, const float* windows, Eigen::Index b,
                    const std::vector<Eigen::MatrixXf>* dropout_masks, TrainScratch& s) {
  const Eigen::Index f = net.input_size();
  const Eigen::Index h = net.hidden_size();
  const Eigen::Index tb = tn * b;
  const Activation act = net.cell_activation;
  s.activation = act;
  // Input to time-major columns.
  s.x.resize(f, tb);
  const ConstMap in(windows, f, b * tn);
  for (Eigen::Index w = 0; w < b; ++w) {
    for (Eigen::Index t = 0; t < tn; ++t) s.x.col(t * b + w) = in.col(w * tn + t);
  }
  s.layers.resize(net.lstm.size());
  for (std::size_t l = 0; l < net.lstm.size(); ++l) {
    const LstmLayerWeights& w = net.lstm[l];
    TrainScratch::Layer& L = s.layers[l];
    const Matrix& input = l == 0 ? s.x : s.layers[l - 1].out;
    L.gates.noalias() = w.w_ih * input;
    L.gates.colwise() += w.bias;
    L.cell.resize(h, tb);
    L.act_cell.resize(h, tb);
    L.h.resize(h, tb);
    for (Eigen::Index t = 0; t < tn; ++t) {
      auto g = L.gates.middleCols(t * b, b);
      if (t > 0) g.noalias() += w.w_hh * L.h.middleCols((t - 1) * b, b);
      sigmoid_in_place(g.topRows(2 * h));
      sigmoid_in_place(g.bottomRows(h));
      auto cand = g.middleRows(2 * h, h);
      activation_in_place(cand, act);
      auto c = L.cell.middleCols(t * b, b);
      if (t == 0) {
        c.array() = g.topRows(h).array() * cand.array();
      } else {
        c.array() = g.middleRows(h, h).array() * L.cell.middleCols((t - 1) * b, b).array() +
                    g.topRows(h).array() * cand.array();
      }
      auto ac = L.act_cell.middleCols(t * b, b);
      ac = c;
      activation_in_place(ac, act);
      L.h.middleCols(t * b, b).array() = g.bottomRows(h).array() * ac.array();
    }
    // Dropout on the layer's outputs (every step, as Keras' Dropout on a sequence).
    if (dropout_masks != nullptr) {
      assert((*dropout_masks)[l].rows() == h && (*dropout_masks)[l].cols() == tb);
      L.mask = (*dropout_masks)[l];
      L.out = L.h.cwiseProduct(L.mask);
    } else {
      L.out = L.h;
    }
  }
}

// The dense layer and the logits on the last step's output of the last layer.
void forward_head(const LstmNetwork& net, Eigen::Index tn, Eigen::Index b, TrainScratch& s) {
  const auto last = s.layers.back().out.middleCols((tn - 1) * b, b);
  s.z1.noalias() = net.dense.w * last;
  s.z1.colwise() += net.dense.bias;
  s.a1 = s.z1.array().max(0.0F).matrix();
  s.logits.noalias() = net.output.w * s.a1;
  s.logits.colwise() += net.output.bias;
}

// The time output's share of the loss, and the error (s) beyond which its loss grows linearly
// (Huber): the seconds to the crossing help the warning's user, the classes decide it.
constexpr double kTimeLossWeight = 0.05;
constexpr double kTimeHuberS = 1.0;

// A window's loss on the time output (`target` NaN: none, the window is no lane change), and its
// gradient with respect to that output, into the batch's mean.
double time_loss(double predicted, float target, Eigen::Index b, float& d_output) {
  d_output = 0.0F;
  if (std::isnan(target)) return 0.0;
  const double e = predicted - static_cast<double>(target);
  const double a = std::abs(e);
  d_output = static_cast<float>(kTimeLossWeight * std::clamp(e, -kTimeHuberS, kTimeHuberS) /
                                static_cast<double>(b));
  return kTimeLossWeight * (a <= kTimeHuberS ? 0.5 * e * e : kTimeHuberS * (a - 0.5 * kTimeHuberS));
}

// A window's focal cross-entropy -(1 - p)^gamma log p, p the probability of its true class, and
// the factor g with d(loss)/d(log p) = -g: the plain cross-entropy's gradient scaled by it.
// `log_p` and `one_minus_p` come in separately, each computed stably by the caller.
struct FocalTerm {
  double loss = 0.0;
  double gradient_factor = 1.0;
};
FocalTerm focal_term(double log_p, double one_minus_p, double gamma) {
  if (gamma == 0.0) return {-log_p, 1.0};
  const double modulation = std::pow(one_minus_p, gamma);
  // d/d(log p) of -(1-p)^g log p = -(1-p)^g + g (1-p)^(g-1) p log p
  const double p = std::exp(log_p);
  const double slope = one_minus_p > 0.0 ? gamma * modulation / one_minus_p * p * log_p : 0.0;
  return {-modulation * log_p, modulation - slope};
}

// Binary: weighted (focal) cross-entropy of the logit z, P(change) into `p`, d/dz returned.
double binary_loss(double z, int y, const LossWeighting& weighting, double& p, double& d_z) {
  const double weight = y == 1 ? weighting.positive_weight : 1.0;
  const double cross_entropy =
      std::max(z, 0.0) + std::log1p(std::exp(-std::abs(z))) - (y == 1 ? z : 0.0);
  const double one_minus_p = 1.0 / (1.0 + std::exp(y == 1 ? z : -z));  // of the true class
  const FocalTerm f = focal_term(-cross_entropy, one_minus_p, weighting.focal_gamma);
  p = 1.0 / (1.0 + std::exp(-z));
  d_z = weight * f.gradient_factor * (p - y);  // d(log p_true)/dz = y - p
  return weight * f.loss;
}

// Softmax over the first k logits of column w: (focal) cross-entropy of class y, the
// probabilities into `probs` and the gradient of the batch's mean into `d_logits`.
double softmax_loss(const Matrix& logits, Eigen::Index k, Eigen::Index w, int y, double batch,
                    const LossWeighting& weighting, Matrix& probs, Matrix& d_logits) {
  const double m = logits.col(w).head(k).cast<double>().maxCoeff();
  double sum = 0.0;
  for (Eigen::Index c = 0; c < k; ++c) sum += std::exp(static_cast<double>(logits(c, w)) - m);
  const auto p_of = [&](Eigen::Index c) {
    return std::exp(static_cast<double>(logits(c, w)) - m) / sum;
  };
  double others = 0.0;  // 1 - p_true, summed so it keeps its digits when p_true is near 1
  for (Eigen::Index c = 0; c < k; ++c) others += c != y ? p_of(c) : 0.0;
  const FocalTerm f = focal_term(static_cast<double>(logits(y, w)) - m - std::log(sum), others,
                                 weighting.focal_gamma);
  for (Eigen::Index c = 0; c < k; ++c) {
    const double p = p_of(c);
    probs(c, w) = static_cast<float>(p);
    d_logits(c, w) = static_cast<float>(f.gradient_factor * (p - (c == y ? 1.0 : 0.0)) / batch);
  }
  return f.loss;
}

// The batch's mean loss ((focal) cross-entropy, binary or over the classes, plus the time
// output's) and its gradient with respect to the logits; the probabilities (and the time output)
// into `s`.
double loss_of_logits(const LstmNetwork& net, const int* classes, const float* seconds,
                      Eigen::Index b, const LossWeighting& weighting, TrainScratch& s,
                      Matrix& d_logits) {
  const Eigen::Index k = net.num_classes();
  const auto batch = static_cast<double>(b);
  double loss = 0.0;
  s.probs.resize(net.num_outputs(), b);
  d_logits.resize(net.num_outputs(), b);
  for (Eigen::Index w = 0; w < b; ++w) {
    const int y = classes[w];
    if (net.has_time_output()) {
      const float predicted = s.logits(kTimeOutput, w);
      s.probs(kTimeOutput, w) = predicted;
      const float target = seconds != nullptr ? seconds[w] : std::nanf("");
      loss += time_loss(static_cast<double>(predicted), target, b, d_logits(kTimeOutput, w));
    }
    if (net.output_kind == OutputKind::kBinary) {
      double p = 0.0;
      double d_z = 0.0;
      loss += binary_loss(static_cast<double>(s.logits(0, w)), y, weighting, p, d_z);
      s.probs(0, w) = static_cast<float>(p);
      d_logits(0, w) = static_cast<float>(d_z / batch);
    } else {
      loss += softmax_loss(s.logits, k, w, y, batch, weighting, s.probs, d_logits);
    }
  }
  return loss / batch;
}

// Backward through the head: its weight gradients, and the gradient at the last step's output
// of the last layer into s.d_h.
void backward_head(const LstmNetwork& net, Eigen::Index tn, Eigen::Index b, const Matrix& d_logits,
                   TrainScratch& s, LstmNetwork& grads) {
  const Eigen::Index h = net.hidden_size();
  const auto last = s.layers.back().out.middleCols((tn - 1) * b, b);
  grads.cell_activation = net.cell_activation;
  grads.output_kind = net.output_kind;
  grads.lstm.resize(net.lstm.size());
  grads.output.w.noalias() = d_logits * s.a1.transpose();
  grads.output.bias = d_logits.rowwise().sum();
  Matrix d_z1 = (net.output.w.transpose() * d_logits)
                    .cwiseProduct((s.z1.array() > 0.0F).cast<float>().matrix());
  grads.dense.w.noalias() = d_z1 * last.transpose();
  grads.dense.bias = d_z1.rowwise().sum();
  s.d_h.setZero(h, tn * b);
  s.d_h.middleCols((tn - 1) * b, b).noalias() = net.dense.w.transpose() * d_z1;
}

// Backpropagation through time in layer li, from the gradient at its outputs (s.d_h): its weight
// gradients, and (below the top) the gradient at the outputs of the layer below into s.d_h.
void backward_layer(const LstmNetwork& net, std::size_t li, Eigen::Index tn, Eigen::Index b,
                    bool use_dropout, TrainScratch& s, LstmNetwork& grads) {
  const Eigen::Index h = net.hidden_size();
  const Activation act = net.cell_activation;
  const LstmLayerWeights& w = net.lstm[li];
  TrainScratch::Layer& L = s.layers[li];
  LstmLayerWeights& gw = grads.lstm[li];
  // The gradient arrives at the dropped-out outputs; pass it through the mask.
  if (use_dropout) s.d_h.array() *= L.mask.array();
  s.d_gates.resize(4 * h, tn * b);
  s.dh_next.setZero(h, b);
  s.dc_next.setZero(h, b);
  for (Eigen::Index t = tn; t-- > 0;) {
    const auto g = L.gates.middleCols(t * b, b);
    const Eigen::ArrayXXf i_g = g.topRows(h).array();
    const Eigen::ArrayXXf f_g = g.middleRows(h, h).array();
    const Eigen::ArrayXXf c_g = g.middleRows(2 * h, h).array();
    const Eigen::ArrayXXf o_g = g.bottomRows(h).array();
    const Eigen::ArrayXXf ac = L.act_cell.middleCols(t * b, b).array();
    const Eigen::ArrayXXf dh = s.d_h.middleCols(t * b, b).array() + s.dh_next.array();
    const Eigen::ArrayXXf dc = dh * o_g * activation_derivative(ac, act) + s.dc_next.array();
    auto dg = s.d_gates.middleCols(t * b, b);
    dg.topRows(h).array() = dc * c_g * i_g * (1.0F - i_g);
    if (t > 0) {
      dg.middleRows(h, h).array() =
          dc * L.cell.middleCols((t - 1) * b, b).array() * f_g * (1.0F - f_g);
    } else {
      dg.middleRows(h, h).setZero();
    }
    dg.middleRows(2 * h, h).array() = dc * i_g * activation_derivative(c_g, act);
    dg.bottomRows(h).array() = dh * ac * o_g * (1.0F - o_g);
    s.dc_next = (dc * f_g).matrix();
    if (t > 0) s.dh_next.noalias() = w.w_hh.transpose() * dg;
  }
  // Weight gradients over all steps at once.
  const Matrix& input = li == 0 ? s.x : s.layers[li - 1].out;
  gw.w_ih.noalias() = s.d_gates * input.transpose();
  gw.bias = s.d_gates.rowwise().sum();
  if (tn > 1) {
    gw.w_hh.noalias() = s.d_gates.rightCols((tn - 1) * b) * L.h.leftCols((tn - 1) * b).transpose();
  } else {
    gw.w_hh.setZero(4 * h, h);
  }
  if (li > 0) s.d_h.noalias() = w.w_ih.transpose() * s.d_gates;  // into the layer below's outputs
}

}  // namespace

double loss_and_gradients(const LstmNetwork& net, Eigen::Index frames, const float* windows,
                          const int* classes, Eigen::Index batch, double dropout, Rng* dropout_rng,
                          LstmNetwork* grads, TrainScratch& s,
                          const std::vector<Eigen::MatrixXf>* dropout_masks,
                          const LossWeighting& weighting, const float* seconds_to_crossing) {
  // Masks given, or drawn here (the generator serves nothing else, so drawing them up front keeps
  // its sequence).
  std::vector<Eigen::MatrixXf> drawn;
  if (dropout_masks == nullptr && dropout_rng != nullptr && dropout > 0.0) {
    drawn = draw_dropout_masks(net, frames, batch, dropout, *dropout_rng);
    dropout_masks = &drawn;
  }
  forward_layers(net, frames, windows, batch, dropout_masks, s);
  forward_head(net, frames, batch, s);
  Matrix d_logits;
  const double loss =
      loss_of_logits(net, classes, seconds_to_crossing, batch, weighting, s, d_logits);
  if (grads == nullptr) return loss;
  backward_head(net, frames, batch, d_logits, s, *grads);
  for (std::size_t li = net.lstm.size(); li-- > 0;) {
    backward_layer(net, li, frames, batch, dropout_masks != nullptr, s, *grads);
  }
  return loss;
}

// -----------------------------------------------------------------------------------------------

namespace {

// Every weight tensor of a network as a flat array, in one fixed order.
std::vector<std::pair<float*, Eigen::Index>> tensors(LstmNetwork& n) {
  std::vector<std::pair<float*, Eigen::Index>> out;
  for (LstmLayerWeights& l : n.lstm) {
    out.emplace_back(l.w_ih.data(), l.w_ih.size());
    out.emplace_back(l.w_hh.data(), l.w_hh.size());
    out.emplace_back(l.bias.data(), l.bias.size());
  }
  out.emplace_back(n.dense.w.data(), n.dense.w.size());
  out.emplace_back(n.dense.bias.data(), n.dense.bias.size());
  out.emplace_back(n.output.w.data(), n.output.w.size());
  out.emplace_back(n.output.bias.data(), n.output.bias.size());
  return out;
}

LstmNetwork zeros_like(const LstmNetwork& n) {
  LstmNetwork z = n;
  for (auto& [data, size] : tensors(z)) std::fill(data, data + size, 0.0F);
  return z;
}

// Scales the gradient down to `limit` where its global norm (over every weight) exceeds it
// (Keras' clipnorm): one bad batch of a ReLU LSTM cannot throw the weights far.
template <typename Tensors>
void clip_to_norm(Tensors& gradients, double limit) {
  double squares = 0.0;
  for (const auto& [data, size] : gradients) {
    squares += Eigen::Map<const Eigen::ArrayXf>(data, size).cast<double>().square().sum();
  }
  const double norm = std::sqrt(squares);
  if (!(norm > limit)) return;
  const auto scale = static_cast<float>(limit / norm);
  for (auto& [data, size] : gradients) Eigen::Map<Eigen::ArrayXf>(data, size) *= scale;
}

struct Evaluation {
  double loss = 0.0;
  double accuracy = 0.0;
};

// The class a window's outputs favour.
int predicted_class(OutputKind kind, const Matrix& probs, Eigen::Index column) {
  if (kind == OutputKind::kBinary) return probs(0, column) >= 0.5F ? 1 : 0;
  Eigen::Index predicted = 0;
  probs.col(column).head(num_classes(kind)).maxCoeff(&predicted);
  return static_cast<int>(predicted);
}

Evaluation evaluate_set(const LstmNetwork& net, Eigen::Index frames,
                        const std::vector<float>& features, const std::vector<int>& classes,
                        const std::vector<float>& seconds, const LossWeighting& weighting,
                        TrainScratch& scratch) {
  const std::size_t n = classes.size();
  const auto row = static_cast<std::size_t>(net.input_size() * frames);
  constexpr std::size_t kBatch = 256;
  double loss = 0.0;
  std::size_t correct = 0;
  for (std::size_t start = 0; start < n; start += kBatch) {
    const std::size_t count = std::min(kBatch, n - start);
    loss +=
        loss_and_gradients(net, frames, features.data() + start * row, classes.data() + start,
                           static_cast<Eigen::Index>(count), 0.0, nullptr, nullptr, scratch,
                           nullptr, weighting, seconds.empty() ? nullptr : seconds.data() + start) *
        static_cast<double>(count);
    for (std::size_t w = 0; w < count; ++w) {
      const int predicted =
          predicted_class(net.output_kind, scratch.probs, static_cast<Eigen::Index>(w));
      correct += predicted == classes[start + w] ? 1U : 0U;
    }
  }
  return {loss / static_cast<double>(n), static_cast<double>(correct) / static_cast<double>(n)};
}

// One batch split over threads: chunk k holds a contiguous run of the batch's windows and its own
// gradients and scratch; the batch's gradient is the chunks' gradients weighted by their share.
struct ParallelBatch {
  struct Chunk {
    std::size_t first = 0;  // window within the batch
    std::size_t count = 0;
    std::vector<Eigen::MatrixXf> masks;
    LstmNetwork grads;
    TrainScratchPtr scratch = make_train_scratch();
    double loss = 0.0;
  };
  std::vector<Chunk> chunks;
  std::size_t active = 0;  // chunks used by the last batch (fewer when it has fewer windows)

  ParallelBatch(std::size_t threads, const LstmNetwork& net) : chunks(threads) {
    for (Chunk& c : chunks) c.grads = zeros_like(net);
  }

  // The batch's mean loss; `grads` receives its gradient.
  double run(const LstmNetwork& net, Eigen::Index frames, const float* windows, const int* classes,
             const float* seconds, std::size_t count, std::size_t row, double dropout,
             const LossWeighting& weighting, Rng& rng, LstmNetwork& grads) {
    const std::size_t n = std::min(chunks.size(), count);
    active = n;
    const auto b = static_cast<Eigen::Index>(count);
    std::vector<Eigen::MatrixXf> batch_masks;
    if (dropout > 0.0) batch_masks = draw_dropout_masks(net, frames, b, dropout, rng);
    std::size_t first = 0;
    for (std::size_t k = 0; k < n; ++k) {
      Chunk& c = chunks[k];
      c.first = first;
      c.count = count / n + (k < count % n ? 1 : 0);
      first += c.count;
      c.masks.resize(batch_masks.size());
      for (std::size_t l = 0; l < batch_masks.size(); ++l) {  // its windows' columns, every step
        const auto cn = static_cast<Eigen::Index>(c.count);
        c.masks[l].resize(batch_masks[l].rows(), frames * cn);
        for (Eigen::Index t = 0; t < frames; ++t) {
          c.masks[l].middleCols(t * cn, cn) =
              batch_masks[l].middleCols(t * b + static_cast<Eigen::Index>(c.first), cn);
        }
      }
    }
    const auto work = [&](std::size_t k) {
      Chunk& c = chunks[k];
      c.loss = loss_and_gradients(net, frames, windows + c.first * row, classes + c.first,
                                  static_cast<Eigen::Index>(c.count), dropout, nullptr, &c.grads,
                                  *c.scratch, dropout > 0.0 ? &c.masks : nullptr, weighting,
                                  seconds != nullptr ? seconds + c.first : nullptr);
    };
    {
      std::vector<std::jthread> helpers;
      for (std::size_t k = 1; k < n; ++k) helpers.emplace_back(work, k);
      work(0);
    }  // joined
    double loss = 0.0;
    auto out = tensors(grads);
    for (std::size_t k = 0; k < n; ++k) {
      Chunk& c = chunks[k];
      const double share = static_cast<double>(c.count) / static_cast<double>(count);
      loss += c.loss * share;
      auto part = tensors(c.grads);
      for (std::size_t t = 0; t < out.size(); ++t) {
        Eigen::Map<Eigen::ArrayXf> g(out[t].first, out[t].second);
        const Eigen::Map<Eigen::ArrayXf> p(part[t].first, part[t].second);
        if (k == 0) {
          g = static_cast<float>(share) * p;
        } else {
          g += static_cast<float>(share) * p;
        }
      }
    }
    return loss;
  }

  // The probabilities of window `w` of the last batch.
  const Eigen::MatrixXf& probs_of(std::size_t w, Eigen::Index& column) const {
    for (std::size_t k = 0; k < active; ++k) {
      const Chunk& c = chunks[k];
      if (w >= c.first && w < c.first + c.count) {
        column = static_cast<Eigen::Index>(w - c.first);
        return c.scratch->probs;
      }
    }
    assert(false);
    column = 0;
    return chunks.front().scratch->probs;
  }
};

}  // namespace

namespace {

// A set's windows normalised, its classes and (for a time output) the seconds to the crossing of
// its lane-change windows (NaN for the others), as the training loop takes them.
struct PreparedSet {
  std::vector<float> x;
  std::vector<int> y;
  std::vector<float> t;
};

PreparedSet prepare(const SampleSet& set, const Normalisation& normalisation, OutputKind output) {
  PreparedSet p{set.features, {}, {}};
  normalise(normalisation, p.x);
  for (const SampleInfo& info : set.info) {
    p.y.push_back(sample_class(info, output));
    if (output == OutputKind::kThreeClassTime) p.t.push_back(sample_seconds_to_crossing(info));
  }
  return p;
}

// RMSprop (Keras): v = rho v + (1 - rho) g^2; w -= lr g / (sqrt(v) + eps), after clipping the
// gradient's norm when asked.
void rmsprop_step(LstmNetwork& net, LstmNetwork& grads, LstmNetwork& mean_square,
                  const TrainOptions& options) {
  const auto lr = static_cast<float>(options.learning_rate);
  const auto rho = static_cast<float>(options.rho);
  const auto eps = static_cast<float>(options.epsilon);
  auto weights = tensors(net);
  auto gradients = tensors(grads);
  auto squares = tensors(mean_square);
  if (options.clip_norm > 0.0) clip_to_norm(gradients, options.clip_norm);
  for (std::size_t t = 0; t < weights.size(); ++t) {
    Eigen::Map<Eigen::ArrayXf> wv(weights[t].first, weights[t].second);
    Eigen::Map<Eigen::ArrayXf> gv(gradients[t].first, gradients[t].second);
    Eigen::Map<Eigen::ArrayXf> sv(squares[t].first, squares[t].second);
    sv = rho * sv + (1.0F - rho) * gv.square();
    wv -= lr * gv / (sv.sqrt() + eps);
  }
}

// One epoch of minibatches over `order` (shuffled first, from `rng`): its summed loss and the
// windows the network classified right as it went.
class EpochRunner {
 public:
  EpochRunner(const SampleSet& train, const TrainOptions& options, LstmNetwork& net)
      : options_(options),
        frames_(train.spec.frames),
        row_(train.row_size()),
        grads_(zeros_like(net)),
        mean_square_(zeros_like(net)),
        scratch_(make_train_scratch()) {
    if (options.threads > 1) parallel_.emplace(static_cast<std::size_t>(options.threads), net);
  }

  void run(const PreparedSet& data, std::vector<std::size_t>& order, Rng& rng, LstmNetwork& net,
           double& loss_sum, std::size_t& correct) {
    rng.shuffle(order);
    loss_sum = 0.0;
    correct = 0;
    const auto batch = static_cast<std::size_t>(options_.batch);
    for (std::size_t start = 0; start < order.size(); start += batch) {
      const std::size_t count = std::min(batch, order.size() - start);
      batch_x_.resize(count * row_);
      batch_y_.resize(count);
      batch_t_.resize(data.t.empty() ? 0 : count);
      for (std::size_t k = 0; k < count; ++k) {
        const std::size_t i = order[start + k];
        std::copy_n(data.x.data() + i * row_, row_, batch_x_.data() + k * row_);
        batch_y_[k] = data.y[i];
        if (!data.t.empty()) batch_t_[k] = data.t[i];
      }
      const float* seconds = batch_t_.empty() ? nullptr : batch_t_.data();
      const double loss =
          parallel_ ? parallel_->run(net, frames_, batch_x_.data(), batch_y_.data(), seconds, count,
                                     row_, options_.dropout, options_.loss, rng, grads_)
                    : loss_and_gradients(net, frames_, batch_x_.data(), batch_y_.data(),
                                         static_cast<Eigen::Index>(count), options_.dropout, &rng,
                                         &grads_, *scratch_, nullptr, options_.loss, seconds);
      loss_sum += loss * static_cast<double>(count);
      correct += count_correct(count);
      rmsprop_step(net, grads_, mean_square_, options_);
    }
  }

  TrainScratch& scratch() { return *scratch_; }

 private:
  std::size_t count_correct(std::size_t count) const {
    std::size_t correct = 0;
    for (std::size_t w = 0; w < count; ++w) {
      Eigen::Index column = static_cast<Eigen::Index>(w);
      const Eigen::MatrixXf& probs = parallel_ ? parallel_->probs_of(w, column) : scratch_->probs;
      correct += predicted_class(options_.output, probs, column) == batch_y_[w] ? 1U : 0U;
    }
    return correct;
  }

  const TrainOptions& options_;
  const Eigen::Index frames_;
  const std::size_t row_;
  LstmNetwork grads_;
  LstmNetwork mean_square_;
  TrainScratchPtr scratch_;
  std::optional<ParallelBatch> parallel_;
  std::vector<float> batch_x_;
  std::vector<int> batch_y_;
  std::vector<float> batch_t_;
};

}  // namespace

Result<TrainResult> train_network(const SampleSet& train, const SampleSet* validation,
                                  const TrainOptions& options,
                                  const std::function<void(const EpochReport&)>& on_epoch,
                                  const EpochScore& score) {
  LANECAST_RETURN_IF_ERROR(options.validate());
  if (train.size() == 0) return Status::failed_precondition("the training split is empty");
  use_one_blas_thread();
  TrainResult result;
  result.normalisation = fit_normalisation(train);
  const PreparedSet train_set = prepare(train, result.normalisation, options.output);
  const bool has_validation = validation != nullptr && validation->size() > 0;
  const PreparedSet val_set =
      has_validation ? prepare(*validation, result.normalisation, options.output) : PreparedSet{};

  Rng rng(options.seed);
  LstmNetwork net = initial_network(train.spec.features_per_frame(), options, rng);
  EpochRunner runner(train, options, net);
  std::vector<std::size_t> order(train.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  double best_loss = std::numeric_limits<double>::infinity();
  double best_score = -std::numeric_limits<double>::infinity();
  int since_best = 0;
  for (int epoch = 1; epoch <= options.epochs; ++epoch) {
    double loss_sum = 0.0;
    std::size_t correct = 0;
    runner.run(train_set, order, rng, net, loss_sum, correct);
    EpochReport report;
    report.epoch = epoch;
    report.epochs = options.epochs;
    report.windows = order.size();
    report.train_loss = loss_sum / static_cast<double>(order.size());
    report.train_accuracy = static_cast<double>(correct) / static_cast<double>(order.size());
    report.validation_loss = kNaN;
    report.validation_accuracy = kNaN;
    report.score = kNaN;
    // The best epoch: the highest score, else the lowest validation loss, else the last.
    bool best = !has_validation && !score;
    if (has_validation) {
      const Evaluation v = evaluate_set(net, train.spec.frames, val_set.x, val_set.y, val_set.t,
                                        options.loss, runner.scratch());
      report.validation_loss = v.loss;
      report.validation_accuracy = v.accuracy;
      best = !score && v.loss < best_loss;
      if (best) best_loss = v.loss;
    }
    if (score) {
      report.score = score(net, result.normalisation);
      // (The first epoch is kept whatever its score, so that a NaN never leaves none.)
      best = report.score > best_score || result.best_epoch == 0;
      if (best && report.score > best_score) best_score = report.score;
    }
    since_best = best ? 0 : since_best + 1;
    if (best) {
      result.network = net;
      result.best_epoch = epoch;
      report.best = true;
    }
    result.history.push_back(report);
    if (on_epoch) on_epoch(report);
    if (!std::isfinite(report.train_loss)) {
      return Status::failed_precondition("training diverged at epoch " + std::to_string(epoch) +
                                         " (the loss is not finite): lower the learning rate");
    }
    if (options.patience > 0 && since_best >= options.patience) {
      result.stopped_early = true;
      break;
    }
  }
  return result;
}

}  // namespace lanecast::core
