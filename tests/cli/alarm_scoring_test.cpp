#include "cli/alarm_scoring.hpp"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

namespace lanecast::cli {
namespace {

TEST(AlarmCurve, TheBestLeadWithinABudgetIsTheLongestOfThePointsThatKeepItAndTheRecall) {
  // threshold, recall, median lead, false alarms per vehicle-hour (a higher threshold: later
  // and fewer alarms, with one point that splits an episode and raises more).
  const std::vector<CurvePoint> curve = {{0.1, 1.00, 3.40, 9.0},
                                         {0.3, 1.00, 2.80, 3.9},
                                         {0.5, 0.99, 2.40, 4.2},
                                         {0.7, 0.95, 2.10, 1.9},
                                         {0.9, 0.80, 1.20, 0.5}};
  EXPECT_DOUBLE_EQ(best_lead_within(curve, 4.0, 0.9), 2.80);
  EXPECT_DOUBLE_EQ(best_lead_within(curve, 3.0, 0.9), 2.10);  // 4.2 at 2.40 s is over it
  EXPECT_DOUBLE_EQ(best_lead_within(curve, 2.0, 0.9), 2.10);
  // 0.5 per vehicle-hour only at a recall of 0.80, under the goal's 0.9.
  EXPECT_TRUE(std::isnan(best_lead_within(curve, 1.0, 0.9)));
  EXPECT_DOUBLE_EQ(best_lead_within(curve, 1.0, 0.8), 1.20);
  EXPECT_TRUE(std::isnan(best_lead_within({}, 4.0, 0.9)));
}

}  // namespace
}  // namespace lanecast::cli
