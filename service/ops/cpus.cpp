#include "service/ops/cpus.hpp"

#include <sched.h>

#include <algorithm>
#include <thread>

#include "core/data/number_text.hpp"

namespace lanecast::service {

namespace {

bool calling_thread_mask(cpu_set_t& set) {
  CPU_ZERO(&set);
  return sched_getaffinity(0, sizeof set, &set) == 0 && CPU_COUNT(&set) > 0;
}

}  // namespace

int usable_cpus() {
  cpu_set_t set;
  if (calling_thread_mask(set)) return CPU_COUNT(&set);
  return static_cast<int>(std::max(1U, std::thread::hardware_concurrency()));  // > 1024 CPUs
}

std::vector<int> allowed_cpus() {
  std::vector<int> cpus;
  cpu_set_t set;
  if (!calling_thread_mask(set)) {
    const int count = usable_cpus();
    for (int i = 0; i < count; ++i) cpus.push_back(i);
    return cpus;
  }
  for (std::size_t cpu = 0; cpu < CPU_SETSIZE; ++cpu) {
    if (CPU_ISSET(cpu, &set)) cpus.push_back(static_cast<int>(cpu));
  }
  return cpus;
}

core::Result<std::vector<int>> parse_cpu_positions(std::string_view text, std::string_view option) {
  std::vector<int> positions;
  const auto bad = [&](std::string_view item) -> core::Result<std::vector<int>> {
    return core::Status::invalid_argument(std::string(option) +
                                          ": expected CPU positions such as 1, 1,0 or 0-3 (0.." +
                                          std::to_string(CPU_SETSIZE - 1) + "), got '" +
                                          std::string(item) + "' in '" + std::string(text) + "'");
  };
  std::size_t start = 0;
  while (start < text.size()) {
    const std::size_t comma = std::min(text.find(',', start), text.size());
    const std::string_view item = text.substr(start, comma - start);
    start = comma + 1;
    const std::size_t dash = item.find('-');
    int first = 0;
    int last = 0;
    if (!core::parse_int(item.substr(0, dash), first)) return bad(item);
    last = first;
    if (dash != std::string_view::npos && !core::parse_int(item.substr(dash + 1), last)) {
      return bad(item);
    }
    if (first < 0 || last < first || last >= CPU_SETSIZE) return bad(item);
    // At most one entry per CPU there can be: a list is never longer than the mask.
    if (positions.size() + static_cast<std::size_t>(last - first) >= CPU_SETSIZE) return bad(item);
    for (int p = first; p <= last; ++p) positions.push_back(p);
  }
  if (!text.empty() && text.back() == ',') return bad(text);
  return positions;
}

core::Result<std::vector<int>> cpus_at_positions(std::span<const int> positions,
                                                 std::span<const int> allowed,
                                                 std::string_view option) {
  std::vector<int> cpus;
  for (const int p : positions) {
    if (p < 0 || static_cast<std::size_t>(p) >= allowed.size()) {
      return core::Status::invalid_argument(
          std::string(option) + ": position " + std::to_string(p) + " is beyond the " +
          std::to_string(allowed.size()) + " CPU(s) lanecastd may run on (" +
          cpu_list_text(allowed) + "; positions count from 0)");
    }
    cpus.push_back(allowed[static_cast<std::size_t>(p)]);
  }
  return cpus;
}

int pin_thread(pthread_t thread, std::span<const int> cpus) {
  if (cpus.empty()) return 0;
  cpu_set_t set;
  CPU_ZERO(&set);
  for (const int cpu : cpus) CPU_SET(static_cast<std::size_t>(cpu), &set);
  return pthread_setaffinity_np(thread, sizeof set, &set);
}

std::string cpu_list_text(std::span<const int> cpus) {
  std::string text;
  for (std::size_t i = 0; i < cpus.size(); ++i) {
    std::size_t j = i;
    while (j + 1 < cpus.size() && cpus[j + 1] == cpus[j] + 1) ++j;
    if (!text.empty()) text += ',';
    text += std::to_string(cpus[i]);
    if (j > i) text += '-' + std::to_string(cpus[j]);
    i = j;
  }
  return text;
}

}  // namespace lanecast::service
