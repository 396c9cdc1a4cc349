#include "clients/latency_histogram.hpp"

#include <algorithm>

namespace lanecast::clients {

namespace {
constexpr std::size_t kFine = 1000;      // [0, 1 ms) by 1 us
constexpr std::size_t kMedium = 900;     // [1, 10 ms) by 10 us
constexpr std::size_t kCoarse = 900;     // [10, 100 ms) by 100 us
constexpr std::size_t kCoarsest = 9900;  // [100 ms, 10 s) by 1 ms
constexpr std::size_t kBuckets = kFine + kMedium + kCoarse + kCoarsest + 1;
}  // namespace

LatencyHistogram::LatencyHistogram() : counts_(kBuckets, 0) {}

std::size_t LatencyHistogram::bucket_of(std::int64_t ns) {
  const std::int64_t us = std::max<std::int64_t>(ns, 0) / 1000;
  if (us < 1000) return static_cast<std::size_t>(us);
  if (us < 10'000) return kFine + static_cast<std::size_t>((us - 1000) / 10);
  if (us < 100'000) return kFine + kMedium + static_cast<std::size_t>((us - 10'000) / 100);
  if (us < 10'000'000) {
    return kFine + kMedium + kCoarse + static_cast<std::size_t>((us - 100'000) / 1000);
  }
  return kBuckets - 1;
}

double LatencyHistogram::upper_ms(std::size_t b) {
  if (b < kFine) return static_cast<double>(b + 1) / 1000.0;
  b -= kFine;
  if (b < kMedium) return 1.0 + static_cast<double>(b + 1) / 100.0;
  b -= kMedium;
  if (b < kCoarse) return 10.0 + static_cast<double>(b + 1) / 10.0;
  b -= kCoarse;
  if (b < kCoarsest) return 100.0 + static_cast<double>(b + 1);
  return 1e9;
}

void LatencyHistogram::record_ns(std::int64_t ns) {
  ++counts_[bucket_of(ns)];
  ++count_;
  max_ns_ = std::max(max_ns_, ns);
  sum_ns_ += static_cast<double>(ns);
}

void LatencyHistogram::merge(const LatencyHistogram& other) {
  for (std::size_t i = 0; i < counts_.size(); ++i) counts_[i] += other.counts_[i];
  count_ += other.count_;
  max_ns_ = std::max(max_ns_, other.max_ns_);
  sum_ns_ += other.sum_ns_;
}

void LatencyHistogram::clear() {
  std::fill(counts_.begin(), counts_.end(), 0);
  count_ = 0;
  max_ns_ = 0;
  sum_ns_ = 0.0;
}

double LatencyHistogram::quantile_ms(double q) const {
  if (count_ == 0) return 0.0;
  const auto rank =
      static_cast<std::uint64_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(count_));
  std::uint64_t seen = 0;
  for (std::size_t b = 0; b < counts_.size(); ++b) {
    seen += counts_[b];
    if (seen > rank || (seen == count_ && seen > 0)) return std::min(upper_ms(b), max_ms());
  }
  return max_ms();
}

double LatencyHistogram::mean_ms() const {
  return count_ == 0 ? 0.0 : sum_ns_ / static_cast<double>(count_) / 1e6;
}

}  // namespace lanecast::clients
