// The specification of lstm_forward: a plain scalar implementation in double precision, one window
// at a time, written for reading rather than speed. The fast kernel must match it.
#pragma once

#include <cmath>
#include <vector>

#include "core/model/lstm.hpp"

namespace lanecast::testing {

inline double naive_sigmoid(double x) { return 1.0 / (1.0 + std::exp(-x)); }

inline std::vector<double> naive_forward(const core::LstmNetwork& net, int frames,
                                         const float* window) {
  const auto f = static_cast<std::size_t>(net.input_size());
  const auto h = static_cast<std::size_t>(net.hidden_size());
  auto act = [&](double x) {
    return net.cell_activation == core::Activation::kTanh ? std::tanh(x) : std::max(0.0, x);
  };
  // Inputs of the first layer, one vector per frame.
  std::vector<std::vector<double>> seq(static_cast<std::size_t>(frames));
  for (std::size_t t = 0; t < seq.size(); ++t) {
    for (std::size_t i = 0; i < f; ++i) seq[t].push_back(static_cast<double>(window[t * f + i]));
  }
  for (const core::LstmLayerWeights& layer : net.lstm) {
    std::vector<double> hs(h, 0.0);
    std::vector<double> cs(h, 0.0);
    std::vector<std::vector<double>> out;
    for (const std::vector<double>& x : seq) {
      std::vector<double> z(4 * h);
      for (std::size_t r = 0; r < 4 * h; ++r) {
        auto sum = static_cast<double>(layer.bias(static_cast<Eigen::Index>(r)));
        for (std::size_t i = 0; i < x.size(); ++i) {
          sum += static_cast<double>(
                     layer.w_ih(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(i))) *
                 x[i];
        }
        for (std::size_t i = 0; i < h; ++i) {
          sum += static_cast<double>(
                     layer.w_hh(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(i))) *
                 hs[i];
        }
        z[r] = sum;
      }
      for (std::size_t u = 0; u < h; ++u) {  // gates in the order i, f, g, o
        const double in_gate = naive_sigmoid(z[u]);
        const double forget = naive_sigmoid(z[h + u]);
        const double cand = act(z[2 * h + u]);
        const double out_gate = naive_sigmoid(z[3 * h + u]);
        cs[u] = forget * cs[u] + in_gate * cand;
        hs[u] = out_gate * act(cs[u]);
      }
      out.push_back(hs);
    }
    seq = out;
  }
  const std::vector<double>& last = seq.back();
  auto dense = [](const core::DenseWeights& w, const std::vector<double>& x) {
    std::vector<double> y(static_cast<std::size_t>(w.w.rows()));
    for (std::size_t r = 0; r < y.size(); ++r) {
      auto sum = static_cast<double>(w.bias(static_cast<Eigen::Index>(r)));
      for (std::size_t i = 0; i < x.size(); ++i) {
        sum +=
            static_cast<double>(w.w(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(i))) *
            x[i];
      }
      y[r] = sum;
    }
    return y;
  };
  std::vector<double> hidden = dense(net.dense, last);
  for (double& v : hidden) v = std::max(0.0, v);
  std::vector<double> logits = dense(net.output, hidden);
  if (net.output_kind == core::OutputKind::kBinary) return {naive_sigmoid(logits[0])};
  // Softmax over keep, left, right; a time output after them stays linear.
  const std::size_t classes = 3;
  double m = logits[0];
  for (std::size_t c = 0; c < classes; ++c) m = std::max(m, logits[c]);
  double sum = 0.0;
  for (std::size_t c = 0; c < classes; ++c) sum += (logits[c] = std::exp(logits[c] - m));
  for (std::size_t c = 0; c < classes; ++c) logits[c] /= sum;
  return logits;
}

}  // namespace lanecast::testing
