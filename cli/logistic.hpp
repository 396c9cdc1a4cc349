// Logistic regression on the last frame of feature windows: the plain learnt baseline beside the
// LSTMs (the horizon and early-warning experiments).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "core/features/samples.hpp"

namespace lanecast::cli {

// Full-batch gradient descent with L2, on features normalised with the training part's
// statistics.
struct Logistic {
  Eigen::VectorXd mean, std, w;
  double b = 0.0;
  // P(change) of one frame's raw features (spec.features_per_frame() values).
  double probability(const float* frame) const;
  // Of the last frame of every window of `s`.
  std::vector<float> scores(const core::SampleSet& s) const;
};
Logistic fit_logistic(const core::SampleSet& train);

}  // namespace lanecast::cli
