#include "service/inference/ego_decisions.hpp"

#include <gtest/gtest.h>

namespace lanecast::service {
namespace {

TEST(EgoDecisions, KeepsAStatePerEgoAndForgetsEndedOnes) {
  EgoDecisions d;
  const core::DecisionRule rule{0.7, 0.3, 1, 1};
  EXPECT_TRUE(d.decide(1, rule, 0.8));
  EXPECT_FALSE(d.decide(2, rule, 0.5));
  EXPECT_TRUE(d.decide(1, rule, 0.5));  // ego 1 holds its alarm (hysteresis), ego 2 has none
  EXPECT_FALSE(d.decide(2, rule, 0.5));
  EXPECT_EQ(d.egos(), 2U);
  d.forget(1);
  EXPECT_EQ(d.egos(), 1U);
  EXPECT_FALSE(d.decide(1, rule, 0.5));  // a new stream of ego 1 starts afresh
  d.forget(42);                          // unknown: nothing happens
  EXPECT_EQ(d.egos(), 2U);
}

TEST(EgoDecisions, ANewRuleRestartsEveryEgo) {
  EgoDecisions d;
  EXPECT_TRUE(d.decide(1, {0.7, 0.3, 1, 1}, 0.8));
  EXPECT_TRUE(d.decide(1, {0.7, 0.3, 1, 1}, 0.5));
  EXPECT_FALSE(d.decide(1, {0.7, 0.2, 1, 1}, 0.5));  // the swapped-in model's rule: no alarm yet
  // A rule that differs only in its release is a new rule too.
  EXPECT_TRUE(d.decide(2, {0.7, 0.3, 1, 1, 50}, 0.8));
  EXPECT_TRUE(d.decide(2, {0.7, 0.3, 1, 1, 50}, 0.1));  // released only after 50 frames below
  EXPECT_FALSE(d.decide(2, {0.7, 0.3, 1, 1, 49}, 0.1));
}

}  // namespace
}  // namespace lanecast::service
