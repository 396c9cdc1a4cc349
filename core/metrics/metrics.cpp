#include "core/metrics/metrics.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <numeric>

namespace lanecast::core {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
double ratio(double num, double den) { return den > 0.0 ? num / den : kNaN; }
double harmonic(double p, double r) {
  if (std::isnan(p) || std::isnan(r)) return kNaN;
  return p + r > 0.0 ? 2.0 * p * r / (p + r) : 0.0;
}
}  // namespace

ConfusionMatrix confusion_matrix(std::span<const int> labels, std::span<const float> scores,
                                 double threshold) {
  assert(labels.size() == scores.size());
  ConfusionMatrix m;
  for (std::size_t i = 0; i < labels.size(); ++i) {
    const bool predicted = static_cast<double>(scores[i]) >= threshold;
    if (labels[i] == 1) {
      (predicted ? m.tp : m.fn)++;
    } else {
      (predicted ? m.fp : m.tn)++;
    }
  }
  return m;
}

double roc_auc(std::span<const int> labels, std::span<const float> scores) {
  assert(labels.size() == scores.size());
  std::vector<std::size_t> order(labels.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return scores[a] < scores[b]; });
  // Sum of the (average, for ties) ranks of the positives.
  double rank_sum = 0.0;
  double positives = 0.0;
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    while (j < order.size() && scores[order[j]] == scores[order[i]]) ++j;
    const double average_rank = (static_cast<double>(i + 1) + static_cast<double>(j)) / 2.0;
    for (std::size_t k = i; k < j; ++k) {
      if (labels[order[k]] == 1) {
        rank_sum += average_rank;
        positives += 1.0;
      }
    }
    i = j;
  }
  const double negatives = static_cast<double>(labels.size()) - positives;
  if (positives == 0.0 || negatives == 0.0) return kNaN;
  return (rank_sum - positives * (positives + 1.0) / 2.0) / (positives * negatives);
}

BinaryMetrics binary_metrics(std::span<const int> labels, std::span<const float> scores,
                             double threshold) {
  BinaryMetrics m;
  m.confusion = confusion_matrix(labels, scores, threshold);
  const auto& c = m.confusion;
  const auto tp = static_cast<double>(c.tp);
  const auto fp = static_cast<double>(c.fp);
  const auto tn = static_cast<double>(c.tn);
  const auto fn = static_cast<double>(c.fn);
  m.accuracy = ratio(tp + tn, tp + tn + fp + fn);
  m.precision = ratio(tp, tp + fp);
  m.recall = ratio(tp, tp + fn);
  m.specificity = ratio(tn, tn + fp);
  m.f1 = harmonic(m.precision, m.recall);
  m.balanced_accuracy = (m.recall + m.specificity) / 2.0;
  m.roc_auc = roc_auc(labels, scores);
  return m;
}

std::vector<RocPoint> roc_curve(std::span<const int> labels, std::span<const float> scores) {
  std::vector<std::size_t> order(labels.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return scores[a] > scores[b]; });
  const auto positives = static_cast<double>(std::count(labels.begin(), labels.end(), 1));
  const double negatives = static_cast<double>(labels.size()) - positives;
  std::vector<RocPoint> curve{{0.0, 0.0, std::numeric_limits<double>::infinity()}};
  double tp = 0.0;
  double fp = 0.0;
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    while (j < order.size() && scores[order[j]] == scores[order[i]]) {
      (labels[order[j]] == 1 ? tp : fp) += 1.0;
      ++j;
    }
    curve.push_back(
        {ratio(fp, negatives), ratio(tp, positives), static_cast<double>(scores[order[i]])});
    i = j;
  }
  return curve;
}

MultiClassMetrics multiclass_metrics(std::span<const int> labels, std::span<const int> predictions,
                                     int num_classes) {
  assert(labels.size() == predictions.size());
  const auto k = static_cast<std::size_t>(num_classes);
  MultiClassMetrics m;
  m.confusion.assign(k, std::vector<std::int64_t>(k, 0));
  std::int64_t correct = 0;
  for (std::size_t i = 0; i < labels.size(); ++i) {
    const auto t = static_cast<std::size_t>(labels[i]);
    const auto p = static_cast<std::size_t>(predictions[i]);
    assert(t < k && p < k);
    m.confusion[t][p]++;
    correct += t == p ? 1 : 0;
  }
  m.accuracy = ratio(static_cast<double>(correct), static_cast<double>(labels.size()));
  double f1_sum = 0.0;
  for (std::size_t c = 0; c < k; ++c) {
    double predicted = 0.0;
    double actual = 0.0;
    for (std::size_t o = 0; o < k; ++o) {
      predicted += static_cast<double>(m.confusion[o][c]);
      actual += static_cast<double>(m.confusion[c][o]);
    }
    const auto tp = static_cast<double>(m.confusion[c][c]);
    m.precision.push_back(ratio(tp, predicted));
    m.recall.push_back(ratio(tp, actual));
    m.f1.push_back(harmonic(m.precision.back(), m.recall.back()));
    f1_sum += m.f1.back();
  }
  m.macro_f1 = f1_sum / static_cast<double>(k);
  return m;
}

}  // namespace lanecast::core
