#include "core/metrics/metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace lanecast::core {
namespace {

TEST(Metrics, HandComputedBinaryCase) {
  // 4 positives, 6 negatives; at 0.5: TP 3, FN 1, FP 1, TN 5.
  const std::vector<int> labels = {1, 1, 1, 1, 0, 0, 0, 0, 0, 0};
  const std::vector<float> scores = {0.9F, 0.8F, 0.6F, 0.3F, 0.7F, 0.4F, 0.2F, 0.1F, 0.05F, 0.45F};
  const BinaryMetrics m = binary_metrics(labels, scores, 0.5);
  EXPECT_EQ(m.confusion, (ConfusionMatrix{3, 1, 5, 1}));
  EXPECT_DOUBLE_EQ(m.accuracy, 0.8);
  EXPECT_DOUBLE_EQ(m.precision, 0.75);
  EXPECT_DOUBLE_EQ(m.recall, 0.75);
  EXPECT_DOUBLE_EQ(m.specificity, 5.0 / 6.0);
  EXPECT_DOUBLE_EQ(m.f1, 0.75);
  EXPECT_DOUBLE_EQ(m.balanced_accuracy, (0.75 + 5.0 / 6.0) / 2.0);
  // Pairs (positive above negative): 0.9, 0.8 beat all 6; 0.6 beats 5; 0.3 beats 3 -> 20 of 24.
  EXPECT_DOUBLE_EQ(m.roc_auc, 20.0 / 24.0);
}

TEST(Metrics, TiesCountOneHalfAndUndefinedIsNaN) {
  EXPECT_DOUBLE_EQ(roc_auc(std::vector<int>{1, 0}, std::vector<float>{0.5F, 0.5F}), 0.5);
  EXPECT_DOUBLE_EQ(roc_auc(std::vector<int>{1, 0, 1}, std::vector<float>{0.9F, 0.1F, 0.2F}), 1.0);
  EXPECT_TRUE(std::isnan(roc_auc(std::vector<int>{1, 1}, std::vector<float>{0.2F, 0.3F})));
  const BinaryMetrics none =
      binary_metrics(std::vector<int>{0, 0}, std::vector<float>{0.1F, 0.2F}, 0.5);
  EXPECT_TRUE(std::isnan(none.precision));
  EXPECT_TRUE(std::isnan(none.recall));
  EXPECT_DOUBLE_EQ(none.accuracy, 1.0);
}

TEST(Metrics, RocCurveGoesFromOriginToOneOne) {
  const std::vector<int> labels = {1, 0, 1, 0};
  const std::vector<float> scores = {0.9F, 0.8F, 0.7F, 0.1F};
  const std::vector<RocPoint> curve = roc_curve(labels, scores);
  ASSERT_EQ(curve.size(), 5U);
  EXPECT_DOUBLE_EQ(curve[1].true_positive_rate, 0.5);
  EXPECT_DOUBLE_EQ(curve[1].false_positive_rate, 0.0);
  EXPECT_DOUBLE_EQ(curve[2].false_positive_rate, 0.5);
  EXPECT_DOUBLE_EQ(curve.back().true_positive_rate, 1.0);
  EXPECT_DOUBLE_EQ(curve.back().false_positive_rate, 1.0);
}

TEST(Metrics, HandComputedThreeClassCase) {
  const std::vector<int> labels = {0, 0, 0, 1, 1, 2, 2, 2};
  const std::vector<int> predicted = {0, 0, 1, 1, 2, 2, 2, 0};
  const MultiClassMetrics m = multiclass_metrics(labels, predicted, 3);
  EXPECT_EQ(m.confusion[0], (std::vector<std::int64_t>{2, 1, 0}));
  EXPECT_EQ(m.confusion[2], (std::vector<std::int64_t>{1, 0, 2}));
  EXPECT_DOUBLE_EQ(m.accuracy, 5.0 / 8.0);
  EXPECT_DOUBLE_EQ(m.precision[0], 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(m.recall[1], 0.5);
  EXPECT_DOUBLE_EQ(m.f1[2], 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(m.macro_f1, (2.0 / 3.0 + 0.5 + 2.0 / 3.0) / 3.0);
}

}  // namespace
}  // namespace lanecast::core
