// Scheduling of lanecastd's background threads.
#pragma once

#include <pthread.h>
#include <sched.h>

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

}  // namespace lanecast::service
