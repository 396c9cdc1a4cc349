#include "service/ops/service_metrics.hpp"

#include <optional>
#include <string>

#include "service/ops/memory.hpp"

namespace lanecast::service {

ServiceMetrics::ServiceMetrics(MetricsRegistry& r) : registry(r) {
  for (int i = 1; i < kNumRejectReasons; ++i) {
    rejected[static_cast<std::size_t>(i)] = &r.counter(
        "lanecast_samples_rejected_total", "samples dropped, by reason",
        "reason=\"" + std::string(reject_reason_name(static_cast<RejectReason>(i))) + "\"");
  }
  if (resident_bytes()) {
    resident = &r.gauge("process_resident_memory_bytes", "resident set size of the process");
  }
  if (heap_figures()) {
    heap_in_use = &r.gauge("lanecast_heap_in_use_bytes",
                           "glibc heap: allocated and not freed, over every arena (mallinfo2)");
    heap_free = &r.gauge("lanecast_heap_free_bytes",
                         "glibc heap: free inside the arenas, resident until trimmed");
    heap_mmapped =
        &r.gauge("lanecast_heap_mmapped_bytes", "glibc heap: large blocks mapped on their own");
  }
}

void ServiceMetrics::copy(const SessionCounters& c) {
#define LANECAST_COPY(member, name, help, status) member.set(c.member);
  LANECAST_SESSION_COUNTERS(LANECAST_COPY)
#undef LANECAST_COPY
  for (int i = 1; i < kNumRejectReasons; ++i) {
    rejected[static_cast<std::size_t>(i)]->set(c.rejected[i]);
  }
}

void ServiceMetrics::copy(const WorkerCounters& c) {
#define LANECAST_COPY(member, name, help, status) \
  member.set(c.member.load(std::memory_order_relaxed));
  LANECAST_WORKER_COUNTERS(LANECAST_COPY)
#undef LANECAST_COPY
}

void ServiceMetrics::update_memory() {
  if (const std::optional<double> rss = resident_bytes(); resident && rss) resident->set(*rss);
  if (const std::optional<HeapFigures> h = heap_figures(); heap_in_use && h) {
    heap_in_use->set(h->in_use_bytes);
    heap_free->set(h->free_bytes);
    heap_mmapped->set(h->mmapped_bytes);
  }
}

void ServiceMetrics::copy_to(StatusFields& status) const {
#define LANECAST_TO_STATUS(member, name, help, field) \
  status.field = static_cast<decltype(status.field)>(member.value());
  LANECAST_ALL_COUNTERS(LANECAST_TO_STATUS)
  LANECAST_GAUGES(LANECAST_TO_STATUS)
#undef LANECAST_TO_STATUS
}

MetricValues ServiceMetrics::values() const {
  MetricValues v;
#define LANECAST_READ(member, name, help, status) v.member = member.value();
  LANECAST_ALL_COUNTERS(LANECAST_READ)
  LANECAST_GAUGES(LANECAST_READ)
#undef LANECAST_READ
  for (int i = 1; i < kNumRejectReasons; ++i) {
    v.rejected[i] = rejected[static_cast<std::size_t>(i)]->value();
  }
  return v;
}

}  // namespace lanecast::service
