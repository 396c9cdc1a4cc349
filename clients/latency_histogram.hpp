// Latencies with HDR-style resolution: 1 us steps below 1 ms, 10 us below 10 ms, 100 us below
// 100 ms, 1 ms up to 10 s (and a last bucket above). Exact counts, quantiles to a bucket's width.
#pragma once

#include <cstdint>
#include <vector>

namespace lanecast::clients {

class LatencyHistogram {
 public:
  LatencyHistogram();
  void record_ns(std::int64_t ns);
  void merge(const LatencyHistogram& other);
  void clear();
  std::uint64_t count() const { return count_; }
  // The q-quantile (0..1) in milliseconds, the bucket's upper bound; 0 when empty.
  double quantile_ms(double q) const;
  double max_ms() const { return static_cast<double>(max_ns_) / 1e6; }
  double mean_ms() const;

 private:
  static std::size_t bucket_of(std::int64_t ns);
  static double upper_ms(std::size_t bucket);
  std::vector<std::uint64_t> counts_;
  std::uint64_t count_ = 0;
  std::int64_t max_ns_ = 0;
  double sum_ns_ = 0.0;
};

}  // namespace lanecast::clients
