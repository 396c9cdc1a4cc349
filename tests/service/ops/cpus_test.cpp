#include "service/ops/cpus.hpp"

#include <gtest/gtest.h>

namespace lanecast::service {
namespace {

TEST(UsableCpus, CountsTheAffinityMaskNotTheHost) {
  cpu_set_t all;
  ASSERT_EQ(sched_getaffinity(0, sizeof all, &all), 0);
  EXPECT_EQ(usable_cpus(), CPU_COUNT(&all));
  EXPECT_LE(usable_cpus(), static_cast<int>(std::thread::hardware_concurrency()));

  // On the first CPU of the mask alone (as under `taskset -c N`), one.
  std::size_t first = 0;
  while (!CPU_ISSET(first, &all)) ++first;
  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(first, &one);
  ASSERT_EQ(sched_setaffinity(0, sizeof one, &one), 0);
  EXPECT_EQ(usable_cpus(), 1);
  ASSERT_EQ(sched_setaffinity(0, sizeof all, &all), 0);
  EXPECT_EQ(usable_cpus(), CPU_COUNT(&all));
}

}  // namespace
}  // namespace lanecast::service
