// Names the calling thread (as `top -H`, `ps -L` and perf show it); Linux keeps 15 characters.
#pragma once

#include <pthread.h>

namespace lanecast::service {

inline void name_this_thread(const char* name) { pthread_setname_np(pthread_self(), name); }

}  // namespace lanecast::service
