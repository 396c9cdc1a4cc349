// Scheduling of lanecastd's background threads.
#pragma once

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <unistd.h>

namespace lanecast::service {

// Puts the calling thread under the kernel's normal time-sharing policy when it runs at a
// real-time one (lanecastd started with `chrt -f` or `chrt -r`, as docs/service.md advises).
// Threads of equal real-time priority do not share a core by time slices: a CPU-heavy
// background job at the serving threads' priority, such as a model load, would hold their core
// until it finished. Under the normal policy it runs only in the time they leave. Lowering a
// thread's own policy needs no privilege. Returns whether the thread was real-time.
inline bool leave_real_time_scheduling() {
  int policy = 0;
  sched_param param{};
  if (pthread_getschedparam(pthread_self(), &policy, &param) != 0) return false;
  if (policy != SCHED_FIFO && policy != SCHED_RR) return false;
  param.sched_priority = 0;
  return pthread_setschedparam(pthread_self(), SCHED_OTHER, &param) == 0;
}

// The nice value of lanecastd's background jobs (model loads).
inline constexpr int kBackgroundNice = 10;

// Makes the calling thread a background one: the normal policy (leaving a real-time one) at
// nice 10. A model load takes ~40-85 ms of CPU; at nice 10 its weight is 110 against the serving
// threads' 1024, so on a saturated host it takes a small share of their time. Not nice 19
// (weight 15): beside busy threads that starved a load for seconds, and a stop with it
// (bench/README.md, "A stop during a starved model load"). Not SCHED_IDLE, which starves worse.
// On Linux a thread's nice value is its own (setpriority on its thread id); lowering it back
// needs privilege, so the thread stays there. Returns whether the nice value was set.
inline bool make_this_a_background_thread() {
  leave_real_time_scheduling();
  return setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), kBackgroundNice) == 0;
}

}  // namespace lanecast::service
