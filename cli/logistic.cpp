#include "cli/logistic.hpp"

#include <cmath>

namespace lanecast::cli {

double Logistic::probability(const float* frame) const {
  double z = b;
  for (Eigen::Index k = 0; k < w.size(); ++k) {
    z += w(k) * (static_cast<double>(frame[k]) - mean(k)) / std(k);
  }
  return 1.0 / (1.0 + std::exp(-z));
}

std::vector<float> Logistic::scores(const core::SampleSet& s) const {
  const Eigen::Index f = s.spec.features_per_frame();
  std::vector<float> out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    out.push_back(static_cast<float>(probability(s.row(i) + (s.spec.frames - 1) * f)));
  }
  return out;
}

Logistic fit_logistic(const core::SampleSet& train) {
  const Eigen::Index f = train.spec.features_per_frame();
  Logistic m;
  m.mean = Eigen::VectorXd::Zero(f);
  m.std = Eigen::VectorXd::Ones(f);
  m.w = Eigen::VectorXd::Zero(f);
  Eigen::MatrixXd x(f, static_cast<Eigen::Index>(train.size()));
  for (std::size_t i = 0; i < train.size(); ++i) {
    const float* last = train.row(i) + (train.spec.frames - 1) * f;
    for (Eigen::Index k = 0; k < f; ++k)
      x(k, static_cast<Eigen::Index>(i)) = static_cast<double>(last[k]);
  }
  m.mean = x.rowwise().mean();
  m.std = ((x.colwise() - m.mean).array().square().rowwise().mean()).sqrt().matrix();
  for (Eigen::Index k = 0; k < f; ++k) {
    if (m.std(k) < 1e-9) m.std(k) = 1.0;
  }
  x = (x.colwise() - m.mean).array().colwise() / m.std.array();
  Eigen::VectorXd y(x.cols());
  for (std::size_t i = 0; i < train.size(); ++i)
    y(static_cast<Eigen::Index>(i)) = train.info[i].label;
  const double n = static_cast<double>(x.cols());
  for (int iter = 0; iter < 500; ++iter) {
    const Eigen::VectorXd z = (m.w.transpose() * x).transpose().array() + m.b;
    const Eigen::VectorXd p = (1.0 / (1.0 + (-z.array()).exp())).matrix();
    const Eigen::VectorXd r = p - y;
    m.w -= 0.5 * (x * r / n + 1e-4 * m.w);
    m.b -= 0.5 * r.mean();
  }
  return m;
}

}  // namespace lanecast::cli
