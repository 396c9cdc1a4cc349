#include "core/model/decision.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace lanecast::core {
namespace {

std::vector<bool> decide(const DecisionRule& rule, const std::vector<double>& p) {
  DecisionState state;
  std::vector<bool> out;
  for (double v : p) out.push_back(state.update(rule, v));
  return out;
}

TEST(DecisionRule, APlainThresholdFollowsEachFrame) {
  const DecisionRule rule = DecisionRule::threshold(0.5);
  EXPECT_TRUE(rule.is_plain_threshold());
  EXPECT_EQ(decide(rule, {0.2, 0.5, 0.49, 0.9}), (std::vector<bool>{false, true, false, true}));
}

TEST(DecisionRule, HysteresisHoldsTheAlarmUntilTheLowerThreshold) {
  const DecisionRule rule{0.7, 0.3, 1, 1};
  EXPECT_EQ(decide(rule, {0.5, 0.8, 0.5, 0.31, 0.29, 0.5, 0.7}),
            (std::vector<bool>{false, true, true, true, false, false, true}));
}

TEST(DecisionRule, KOfTheLastNFramesDebouncesASingleHighFrame) {
  const DecisionRule rule{0.5, 0.5, 3, 4};
  EXPECT_EQ(decide(rule, {0.9, 0.1, 0.9, 0.1, 0.9, 0.9, 0.2}),
            (std::vector<bool>{false, false, false, false, false, true, false}));
  // The full window of 32 frames.
  const DecisionRule wide{0.5, 0.5, 32, 32};
  std::vector<double> high(32, 0.9);
  const std::vector<bool> d = decide(wide, high);
  EXPECT_FALSE(d[30]);
  EXPECT_TRUE(d[31]);
}

TEST(DecisionRule, ReleaseKeepsTheAlarmThroughShortDips) {
  const DecisionRule rule{0.7, 0.5, 1, 1, 3};
  EXPECT_FALSE(rule.is_plain_threshold());
  // Two frames below off do not end it, a frame above restarts the count, three in a row do.
  EXPECT_EQ(decide(rule, {0.8, 0.1, 0.2, 0.6, 0.1, 0.1, 0.1, 0.6, 0.9}),
            (std::vector<bool>{true, true, true, true, true, true, false, false, true}));
  // Once ended, it starts again only through the on threshold.
  EXPECT_EQ(decide(rule, {0.8, 0.1, 0.1, 0.1, 0.6, 0.6}),
            (std::vector<bool>{true, true, true, false, false, false}));
}

TEST(DecisionRule, ReleaseOfOneFrameIsTheHysteresisAlone) {
  const std::vector<double> p = {0.5, 0.8, 0.5, 0.31, 0.29, 0.5, 0.7, 0.2};
  EXPECT_EQ(decide(DecisionRule{0.7, 0.3, 1, 1, 1}, p), decide(DecisionRule{0.7, 0.3, 1, 1}, p));
}

TEST(DecisionRule, ValidationNamesTheField) {
  EXPECT_TRUE(DecisionRule::threshold(0.5).validate().is_ok());
  EXPECT_EQ(DecisionRule::threshold(1.0).validate().message(),
            "decision.threshold: expected a probability in (0, 1)");
  EXPECT_EQ((DecisionRule{0.5, 0.6, 1, 1}).validate().message(),
            "decision.off_threshold: expected a probability in (0, threshold]");
  EXPECT_EQ((DecisionRule{0.5, 0.5, 1, 33}).validate().message(),
            "decision.n: expected 1..32 frames, got 33");
  EXPECT_EQ((DecisionRule{0.5, 0.5, 4, 3}).validate().message(),
            "decision.k: expected 1..n (3), got 4");
  EXPECT_EQ((DecisionRule{0.5, 0.5, 1, 1, 0}).validate().message(),
            "decision.release: expected 1..1000 frames, got 0");
  EXPECT_EQ((DecisionRule{0.5, 0.5, 1, 1, 1001}).validate().message(),
            "decision.release: expected 1..1000 frames, got 1001");
}

}  // namespace
}  // namespace lanecast::core
