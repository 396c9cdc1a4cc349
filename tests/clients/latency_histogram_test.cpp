#include "clients/latency_histogram.hpp"

#include <gtest/gtest.h>

namespace lanecast::clients {
namespace {

TEST(LatencyHistogram, QuantilesAreExactToTheBucketWidth) {
  LatencyHistogram h;
  for (int i = 1; i <= 1000; ++i) h.record_ns(i * 1000LL);  // 1 us .. 1 ms
  EXPECT_EQ(h.count(), 1000U);
  EXPECT_NEAR(h.quantile_ms(0.5), 0.501, 0.002);
  EXPECT_NEAR(h.quantile_ms(0.99), 0.991, 0.011);
  EXPECT_DOUBLE_EQ(h.max_ms(), 1.0);
  EXPECT_NEAR(h.mean_ms(), 0.5005, 1e-9);
}

TEST(LatencyHistogram, CoarserBucketsAboveAMillisecondAndMerge) {
  LatencyHistogram a;
  LatencyHistogram b;
  a.record_ns(2'345'000);    // 2.345 ms -> 10 us buckets
  b.record_ns(150'000'000);  // 150 ms -> 1 ms buckets
  a.merge(b);
  EXPECT_EQ(a.count(), 2U);
  EXPECT_NEAR(a.quantile_ms(0.0), 2.35, 0.011);
  EXPECT_NEAR(a.quantile_ms(1.0), 150.0, 1.0);
  a.clear();
  EXPECT_EQ(a.quantile_ms(0.5), 0.0);
}

}  // namespace
}  // namespace lanecast::clients
