// Counters, gauges and latency histograms, rendered in Prometheus' text format for /metrics.
// Metrics are registered once at start-up; updating one is a relaxed atomic operation, safe from
// any thread.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <vector>

namespace lanecast::service {

class Counter {
 public:
  void add(std::uint64_t n = 1) { value_.fetch_add(n, std::memory_order_relaxed); }
  // For counts kept elsewhere (single-threaded owners mirror theirs here).
  void set(std::uint64_t n) { value_.store(n, std::memory_order_relaxed); }
  std::uint64_t value() const { return value_.load(std::memory_order_relaxed); }

 private:
  std::atomic<std::uint64_t> value_{0};
};

class Gauge {
 public:
  void set(double v) { value_.store(v, std::memory_order_relaxed); }
  double value() const { return value_.load(std::memory_order_relaxed); }

 private:
  std::atomic<double> value_{0.0};
};

// Buckets on a 1-1.5-2-3-5-7 series per decade from 1 us to 10 s (plus +Inf): quantiles are
// interpolated within a bucket, so they are accurate to a bucket's width (<= 50%).
class Histogram {
 public:
  static constexpr std::size_t kBuckets = 43;  // 7 decades x 6 + the 10 s bound
  static const std::array<double, kBuckets>& bounds_s();

  void observe(double seconds);
  struct Snapshot {
    std::array<std::uint64_t, kBuckets + 1> counts{};  // last one: above the largest bound
    std::uint64_t count = 0;
    double sum_s = 0.0;
    // Quantile q (0..1) of the observations, in seconds; 0 when there are none.
    double quantile(double q) const;
    double max_bound_s() const;  // upper bound of the highest non-empty bucket
    Snapshot minus(const Snapshot& earlier) const;
  };
  Snapshot snapshot() const;

 private:
  friend class HistogramTally;
  // The bucket of an observation, and its contribution to the sum.
  static std::size_t bucket(double seconds);
  static std::uint64_t sum_ns(double seconds);

  std::array<std::atomic<std::uint64_t>, kBuckets + 1> counts_{};
  std::atomic<std::uint64_t> count_{0};
  std::atomic<std::uint64_t> sum_ns_{0};
};

// Observations one thread gathers and adds to a Histogram at once: a publish batch's latencies
// become a few atomic additions instead of three per observation.
class HistogramTally {
 public:
  void observe(double seconds);
  // Adds what was observed to `h` and starts again from nothing.
  void add_to(Histogram& h);

 private:
  std::array<std::uint64_t, Histogram::kBuckets + 1> counts_{};
  std::uint64_t count_ = 0;
  std::uint64_t sum_ns_ = 0;
};

class MetricsRegistry {
 public:
  // `labels` like `reason="non_finite"` (without braces); same name, different labels = one
  // family.
  Counter& counter(const std::string& name, const std::string& help,
                   const std::string& labels = "");
  Gauge& gauge(const std::string& name, const std::string& help, const std::string& labels = "");
  Histogram& histogram(const std::string& name, const std::string& help);
  std::string render_prometheus() const;

 private:
  enum class Kind : std::uint8_t { kCounter, kGauge, kHistogram };
  struct Entry {
    Kind kind;
    std::string name;
    std::string help;
    std::string labels;
    Counter* counter = nullptr;
    Gauge* gauge = nullptr;
    Histogram* histogram = nullptr;
  };
  mutable std::mutex mutex_;
  std::deque<Counter> counters_;  // deques: stable addresses
  std::deque<Gauge> gauges_;
  std::deque<Histogram> histograms_;
  std::vector<Entry> entries_;
};

}  // namespace lanecast::service
