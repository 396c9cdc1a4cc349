#include "service/ops/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

namespace lanecast::service {

const std::array<double, Histogram::kBuckets>& Histogram::bounds_s() {
  static const std::array<double, kBuckets> bounds = [] {
    std::array<double, kBuckets> b{};
    const double steps[] = {1.0, 1.5, 2.0, 3.0, 5.0, 7.0};
    std::size_t i = 0;
    double decade = 1e-6;
    for (int d = 0; d < 7; ++d, decade *= 10.0) {
      for (double s : steps) b[i++] = s * decade;
    }
    b[i] = 10.0;
    return b;
  }();
  return bounds;
}

std::size_t Histogram::bucket(double seconds) {
  const auto& bounds = bounds_s();
  return static_cast<std::size_t>(std::lower_bound(bounds.begin(), bounds.end(), seconds) -
                                  bounds.begin());
}

std::uint64_t Histogram::sum_ns(double seconds) {
  const double ns = std::max(seconds, 0.0) * 1e9;
  return static_cast<std::uint64_t>(std::min(ns, 1e18));
}

void Histogram::observe(double seconds) {
  counts_[bucket(seconds)].fetch_add(1, std::memory_order_relaxed);
  count_.fetch_add(1, std::memory_order_relaxed);
  sum_ns_.fetch_add(sum_ns(seconds), std::memory_order_relaxed);
}

void HistogramTally::observe(double seconds) {
  ++counts_[Histogram::bucket(seconds)];
  ++count_;
  sum_ns_ += Histogram::sum_ns(seconds);
}

void HistogramTally::add_to(Histogram& h) {
  if (count_ == 0) return;
  for (std::size_t i = 0; i < counts_.size(); ++i) {
    if (counts_[i] == 0) continue;
    h.counts_[i].fetch_add(counts_[i], std::memory_order_relaxed);
    counts_[i] = 0;
  }
  h.count_.fetch_add(count_, std::memory_order_relaxed);
  h.sum_ns_.fetch_add(sum_ns_, std::memory_order_relaxed);
  count_ = 0;
  sum_ns_ = 0;
}

Histogram::Snapshot Histogram::snapshot() const {
  Snapshot s;
  for (std::size_t i = 0; i < counts_.size(); ++i) {
    s.counts[i] = counts_[i].load(std::memory_order_relaxed);
  }
  s.count = count_.load(std::memory_order_relaxed);
  s.sum_s = static_cast<double>(sum_ns_.load(std::memory_order_relaxed)) * 1e-9;
  return s;
}

Histogram::Snapshot Histogram::Snapshot::minus(const Snapshot& earlier) const {
  Snapshot d;
  for (std::size_t i = 0; i < counts.size(); ++i) d.counts[i] = counts[i] - earlier.counts[i];
  d.count = count - earlier.count;
  d.sum_s = sum_s - earlier.sum_s;
  return d;
}

double Histogram::Snapshot::quantile(double q) const {
  std::uint64_t total = 0;
  for (std::uint64_t c : counts) total += c;
  if (total == 0) return 0.0;
  const double rank = std::clamp(q, 0.0, 1.0) * static_cast<double>(total);
  const auto& bounds = bounds_s();
  double seen = 0.0;
  for (std::size_t i = 0; i < counts.size(); ++i) {
    const auto c = static_cast<double>(counts[i]);
    if (c > 0.0 && seen + c >= rank) {
      const double lower = i == 0 ? 0.0 : bounds[i - 1];
      const double upper = i < bounds.size() ? bounds[i] : bounds.back();
      return lower + (upper - lower) * std::clamp((rank - seen) / c, 0.0, 1.0);
    }
    seen += c;
  }
  return bounds.back();
}

double Histogram::Snapshot::max_bound_s() const {
  const auto& bounds = bounds_s();
  for (std::size_t i = counts.size(); i-- > 0;) {
    if (counts[i] > 0) return i < bounds.size() ? bounds[i] : bounds.back();
  }
  return 0.0;
}

Counter& MetricsRegistry::counter(const std::string& name, const std::string& help,
                                  const std::string& labels) {
  std::lock_guard lock(mutex_);
  Counter& c = counters_.emplace_back();
  entries_.push_back({Kind::kCounter, name, help, labels, &c, nullptr, nullptr});
  return c;
}

Gauge& MetricsRegistry::gauge(const std::string& name, const std::string& help,
                              const std::string& labels) {
  std::lock_guard lock(mutex_);
  Gauge& g = gauges_.emplace_back();
  entries_.push_back({Kind::kGauge, name, help, labels, nullptr, &g, nullptr});
  return g;
}

Histogram& MetricsRegistry::histogram(const std::string& name, const std::string& help) {
  std::lock_guard lock(mutex_);
  Histogram& h = histograms_.emplace_back();
  entries_.push_back({Kind::kHistogram, name, help, "", nullptr, nullptr, &h});
  return h;
}

namespace {

std::string number(double v) {
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  std::ostringstream out;
  out.precision(9);
  out << v;
  return out.str();
}

std::string with_labels(const std::string& name, const std::string& labels) {
  return labels.empty() ? name : name + "{" + labels + "}";
}

}  // namespace

std::string MetricsRegistry::render_prometheus() const {
  std::lock_guard lock(mutex_);
  std::ostringstream out;
  std::map<std::string, bool> described;
  for (const Entry& e : entries_) {
    if (!described[e.name]) {
      described[e.name] = true;
      const char* type = e.kind == Kind::kCounter ? "counter"
                         : e.kind == Kind::kGauge ? "gauge"
                                                  : "histogram";
      out << "# HELP " << e.name << ' ' << e.help << "\n# TYPE " << e.name << ' ' << type << '\n';
    }
    switch (e.kind) {
      case Kind::kCounter:
        out << with_labels(e.name, e.labels) << ' ' << e.counter->value() << '\n';
        break;
      case Kind::kGauge:
        out << with_labels(e.name, e.labels) << ' ' << number(e.gauge->value()) << '\n';
        break;
      case Kind::kHistogram: {
        const Histogram::Snapshot s = e.histogram->snapshot();
        const auto& bounds = Histogram::bounds_s();
        std::uint64_t cumulative = 0;
        for (std::size_t i = 0; i < bounds.size(); ++i) {
          cumulative += s.counts[i];
          out << e.name << "_bucket{le=\"" << number(bounds[i]) << "\"} " << cumulative << '\n';
        }
        cumulative += s.counts[bounds.size()];
        out << e.name << "_bucket{le=\"+Inf\"} " << cumulative << '\n';
        out << e.name << "_sum " << number(s.sum_s) << '\n';
        out << e.name << "_count " << cumulative << '\n';
        break;
      }
    }
  }
  return out.str();
}

}  // namespace lanecast::service
