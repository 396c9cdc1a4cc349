#include "service/ops/cpus.hpp"

#include <sched.h>

#include <gtest/gtest.h>

#include <future>
#include <thread>

namespace lanecast::service {
namespace {

TEST(UsableCpus, CountsTheAffinityMaskNotTheHost) {
  cpu_set_t all;
  ASSERT_EQ(sched_getaffinity(0, sizeof all, &all), 0);
  EXPECT_EQ(usable_cpus(), CPU_COUNT(&all));
  EXPECT_LE(usable_cpus(), static_cast<int>(std::thread::hardware_concurrency()));
  EXPECT_EQ(static_cast<int>(allowed_cpus().size()), CPU_COUNT(&all));

  // On the first CPU of the mask alone (as under `taskset -c N`), one.
  std::size_t first = 0;
  while (!CPU_ISSET(first, &all)) ++first;
  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(first, &one);
  ASSERT_EQ(sched_setaffinity(0, sizeof one, &one), 0);
  EXPECT_EQ(usable_cpus(), 1);
  EXPECT_EQ(allowed_cpus(), std::vector<int>{static_cast<int>(first)});
  ASSERT_EQ(sched_setaffinity(0, sizeof all, &all), 0);
  EXPECT_EQ(usable_cpus(), CPU_COUNT(&all));
}

TEST(CpuPositions, ParseTasksetsListSyntaxInTheOrderWritten) {
  const auto parse = [](std::string_view text) {
    core::Result<std::vector<int>> r = parse_cpu_positions(text, "opt");
    return r.is_ok() ? r.value() : std::vector<int>{-1};
  };
  EXPECT_EQ(parse(""), std::vector<int>{});
  EXPECT_EQ(parse("1"), std::vector<int>{1});
  EXPECT_EQ(parse("1,0"), (std::vector<int>{1, 0}));
  EXPECT_EQ(parse("0-3,6"), (std::vector<int>{0, 1, 2, 3, 6}));
  EXPECT_EQ(parse("2-2"), std::vector<int>{2});
  EXPECT_EQ(parse("0-1023").size(), 1024U);
  for (const char* bad :
       {"x", "1,", ",1", "1,,2", "3-1", "-1", "1-", " 1", "1024", "0-1024", "0-1023,0"}) {
    const core::Result<std::vector<int>> r = parse_cpu_positions(bad, "service.worker_cpus");
    ASSERT_FALSE(r.is_ok()) << bad;
    EXPECT_NE(r.status().message().find("service.worker_cpus: expected CPU positions"),
              std::string::npos)
        << r.status().message();
  }
}

TEST(CpuPositions, MapToTheAllowedCpusAndNameTheOptionWhenBeyondThem) {
  const std::vector<int> allowed = {4, 5, 7};
  core::Result<std::vector<int>> cpus = cpus_at_positions(std::vector<int>{1, 0, 2}, allowed, "o");
  ASSERT_TRUE(cpus.is_ok());
  EXPECT_EQ(cpus.value(), (std::vector<int>{5, 4, 7}));
  const core::Result<std::vector<int>> beyond =
      cpus_at_positions(std::vector<int>{3}, allowed, "service.ingest_cpus");
  ASSERT_FALSE(beyond.is_ok());
  EXPECT_NE(beyond.status().message().find(
                "service.ingest_cpus: position 3 is beyond the 3 CPU(s) lanecastd may run on "
                "(4-5,7;"),
            std::string::npos)
      << beyond.status().message();
  EXPECT_EQ(cpu_list_text(std::vector<int>{0, 1, 2, 5, 7, 8}), "0-2,5,7-8");
  EXPECT_EQ(cpu_list_text(std::vector<int>{1, 0}), "1,0");
}

TEST(PinThread, RestrictsTheThreadToTheGivenCpus) {
  const std::vector<int> allowed = allowed_cpus();
  ASSERT_FALSE(allowed.empty());
  const int last = allowed.back();
  std::vector<int> seen;
  std::promise<void> pinned;
  std::thread thread([&seen, done = pinned.get_future()] {
    done.wait();  // pinned from outside, then it reads its own mask
    seen = allowed_cpus();
  });
  EXPECT_EQ(pin_thread(thread.native_handle(), std::vector<int>{last}), 0);
  pinned.set_value();
  thread.join();
  EXPECT_EQ(seen, std::vector<int>{last});
  EXPECT_EQ(pin_thread(pthread_self(), {}), 0);  // none: left as it is
  EXPECT_EQ(allowed_cpus(), allowed);
}

}  // namespace
}  // namespace lanecast::service
