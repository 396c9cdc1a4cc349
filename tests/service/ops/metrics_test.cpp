#include "service/ops/metrics.hpp"

#include <algorithm>

#include <gtest/gtest.h>

namespace lanecast::service {
namespace {

Histogram::Snapshot observed(std::initializer_list<double> seconds) {
  Histogram h;
  for (double s : seconds) h.observe(s);
  return h.snapshot();
}

TEST(Histogram, CountsEachObservationInTheBucketOfItsUpperBound) {
  const Histogram::Snapshot s = observed({0.5e-6, 1e-6, 1.2e-6, 4e-3, 11.0});
  EXPECT_EQ(s.count, 5U);
  EXPECT_EQ(s.counts[0], 2U);  // <= 1 us
  EXPECT_EQ(s.counts[1], 1U);  // <= 1.5 us
  const auto& bounds = Histogram::bounds_s();
  const auto ms5 = static_cast<std::size_t>(
      std::find_if(bounds.begin(), bounds.end(), [](double b) { return b >= 5e-3 - 1e-12; }) -
      bounds.begin());
  EXPECT_EQ(s.counts[ms5], 1U);                  // 4 ms: the (3 ms, 5 ms] bucket
  EXPECT_EQ(s.counts[Histogram::kBuckets], 1U);  // above 10 s
  EXPECT_NEAR(s.sum_s, 0.5e-6 + 1e-6 + 1.2e-6 + 4e-3 + 11.0, 1e-9);
  EXPECT_EQ(s.max_bound_s(), bounds.back());
}

TEST(Histogram, QuantilesFallInTheBucketThatHoldsThem) {
  Histogram h;
  for (int i = 0; i < 99; ++i) h.observe(2.5e-3);  // (2 ms, 3 ms]
  h.observe(40e-3);                                // (30 ms, 50 ms]
  const Histogram::Snapshot s = h.snapshot();
  EXPECT_GT(s.quantile(0.5), 2e-3);
  EXPECT_LE(s.quantile(0.5), 3e-3);
  EXPECT_GT(s.quantile(0.999), 30e-3);
  EXPECT_LE(s.quantile(0.999), 50e-3);
  EXPECT_EQ(Histogram().snapshot().quantile(0.99), 0.0);
}

// A tally added at once is the same histogram as its observations one by one, and starts again.
TEST(HistogramTally, AddsTheSameAsObservingEachAndStartsAgain) {
  const std::initializer_list<double> seconds = {3e-6, 3e-6, 0.8e-3, 2.2e-3, 2.9e-3, 15.0, -1.0};
  const Histogram::Snapshot one_by_one = observed(seconds);
  Histogram h;
  HistogramTally tally;
  for (double s : seconds) tally.observe(s);
  tally.add_to(h);
  const Histogram::Snapshot at_once = h.snapshot();
  EXPECT_EQ(at_once.counts, one_by_one.counts);
  EXPECT_EQ(at_once.count, one_by_one.count);
  EXPECT_DOUBLE_EQ(at_once.sum_s, one_by_one.sum_s);
  tally.add_to(h);  // nothing new
  EXPECT_EQ(h.snapshot().count, seconds.size());
  tally.observe(1e-3);
  tally.add_to(h);
  EXPECT_EQ(h.snapshot().count, seconds.size() + 1);
}

TEST(MetricsRegistry, RendersCountersGaugesAndHistogramsInPrometheusText) {
  MetricsRegistry r;
  r.counter("lanecast_x_total", "x things", "reason=\"a\"").add(3);
  r.gauge("lanecast_y", "y level").set(1.5);
  r.histogram("lanecast_z_seconds", "z time").observe(2e-3);
  const std::string text = r.render_prometheus();
  EXPECT_NE(text.find("# TYPE lanecast_x_total counter"), std::string::npos) << text;
  EXPECT_NE(text.find("lanecast_x_total{reason=\"a\"} 3"), std::string::npos) << text;
  EXPECT_NE(text.find("lanecast_y 1.5"), std::string::npos) << text;
  EXPECT_NE(text.find("# TYPE lanecast_z_seconds histogram"), std::string::npos) << text;
  EXPECT_NE(text.find("lanecast_z_seconds_count 1"), std::string::npos) << text;
  EXPECT_NE(text.find("lanecast_z_seconds_bucket{le=\"+Inf\"} 1"), std::string::npos) << text;
}

}  // namespace
}  // namespace lanecast::service
