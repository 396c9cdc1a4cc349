// The CPUs lanecastd's threads may run on. A thread's affinity mask (which taskset, a container's
// cpuset and Kubernetes' static CPU manager set) counts here, not the host's CPUs, which
// std::thread::hardware_concurrency counts. A CPU quota without a cpuset (a Kubernetes limit
// alone) does not show in the mask: set service.workers for it.
#pragma once

#include <pthread.h>

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.hpp"

namespace lanecast::service {

// How many CPUs the calling thread may run on.
int usable_cpus();

// The CPUs the calling thread may run on, in increasing order.
std::vector<int> allowed_cpus();

// Parses a list of CPU positions in taskset's list syntax, "1", "1,0", "0-3,6", kept in the order
// written (a range ascending), at most 1024 of them. Empty text: an empty list. Errors name
// `option`.
core::Result<std::vector<int>> parse_cpu_positions(std::string_view text, std::string_view option);

// The CPUs at `positions` among `allowed` (0: the first allowed CPU). Positions rather than CPU
// numbers, so that one configuration serves wherever the container's cpuset puts it. A position
// beyond the allowed CPUs is an error naming `option` and the CPUs there are.
core::Result<std::vector<int>> cpus_at_positions(std::span<const int> positions,
                                                 std::span<const int> allowed,
                                                 std::string_view option);

// Restricts `thread` to `cpus` (none: left as it is). Returns 0 or the error number.
int pin_thread(pthread_t thread, std::span<const int> cpus);

// "0-1,3": CPUs for a log line.
std::string cpu_list_text(std::span<const int> cpus);

}  // namespace lanecast::service
