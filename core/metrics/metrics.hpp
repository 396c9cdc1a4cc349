// Classification metrics for lane-change prediction. Undefined ratios (e.g. precision with no
// positive prediction) are NaN, never a made-up 0 or 1.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace lanecast::core {

struct ConfusionMatrix {
  std::int64_t tp = 0;
  std::int64_t fp = 0;
  std::int64_t tn = 0;
  std::int64_t fn = 0;
  std::int64_t total() const { return tp + fp + tn + fn; }
  bool operator==(const ConfusionMatrix&) const = default;
};

struct BinaryMetrics {
  ConfusionMatrix confusion;
  double accuracy = 0.0;
  double precision = 0.0;
  double recall = 0.0;       // true positive rate
  double specificity = 0.0;  // true negative rate
  double f1 = 0.0;
  double balanced_accuracy = 0.0;
  double roc_auc = 0.0;
};

// labels: 0 or 1; scores: P(positive). A score at or above `threshold` predicts positive.
ConfusionMatrix confusion_matrix(std::span<const int> labels, std::span<const float> scores,
                                 double threshold);
// Area under the ROC curve (the Mann-Whitney statistic; tied scores count one half). NaN when one
// class is absent.
double roc_auc(std::span<const int> labels, std::span<const float> scores);
BinaryMetrics binary_metrics(std::span<const int> labels, std::span<const float> scores,
                             double threshold);

struct RocPoint {
  double false_positive_rate = 0.0;
  double true_positive_rate = 0.0;
  double threshold = 0.0;
};
// The ROC curve, from (0, 0) to (1, 1), one point per distinct score.
std::vector<RocPoint> roc_curve(std::span<const int> labels, std::span<const float> scores);

// Multi-class: labels and predictions in 0..num_classes-1.
struct MultiClassMetrics {
  std::vector<std::vector<std::int64_t>> confusion;  // [true][predicted]
  std::vector<double> precision, recall, f1;         // per class
  double accuracy = 0.0;
  double macro_f1 = 0.0;
};
MultiClassMetrics multiclass_metrics(std::span<const int> labels, std::span<const int> predictions,
                                     int num_classes);

}  // namespace lanecast::core
