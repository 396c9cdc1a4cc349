// How many CPUs the calling thread may run on: its affinity mask, which taskset, a container's
// cpuset and Kubernetes' static CPU manager set, where std::thread::hardware_concurrency counts
// the host's. A CPU quota without a cpuset (a Kubernetes limit alone) does not show here: set
// service.workers for it.
#pragma once

#include <sched.h>

#include <algorithm>
#include <thread>

namespace lanecast::service {

inline int usable_cpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0 && CPU_COUNT(&set) > 0) return CPU_COUNT(&set);
  return static_cast<int>(std::max(1U, std::thread::hardware_concurrency()));  // > 1024 CPUs
}

}  // namespace lanecast::service
