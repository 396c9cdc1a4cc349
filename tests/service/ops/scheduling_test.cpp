#include "service/ops/scheduling.hpp"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <thread>

#include "service/inference/model_watcher.hpp"

namespace lanecast::service {
namespace {

int policy_of_this_thread() {
  int policy = -1;
  sched_param param{};
  pthread_getschedparam(pthread_self(), &policy, &param);
  return policy;
}

// The calling thread's own nice value (Linux: per thread).
int nice_of_this_thread() {
  errno = 0;
  return getpriority(PRIO_PROCESS, static_cast<id_t>(gettid()));
}

// Runs the test's thread at SCHED_FIFO 1 while it lives (as under `chrt -f 1`), then restores
// its policy. Threads started meanwhile inherit it.
class RealTimeScope {
 public:
  RealTimeScope() {
    pthread_getschedparam(pthread_self(), &old_policy_, &old_param_);
    sched_param fifo{};
    fifo.sched_priority = 1;
    entered_ = pthread_setschedparam(pthread_self(), SCHED_FIFO, &fifo) == 0;
  }
  ~RealTimeScope() {
    if (entered_) pthread_setschedparam(pthread_self(), old_policy_, &old_param_);
  }
  RealTimeScope(const RealTimeScope&) = delete;
  RealTimeScope& operator=(const RealTimeScope&) = delete;
  bool entered() const { return entered_; }

 private:
  int old_policy_ = SCHED_OTHER;
  sched_param old_param_{};
  bool entered_ = false;
};

TEST(Scheduling, ARealTimeThreadLeavesForTheNormalPolicyAndANormalOneStays) {
  ASSERT_EQ(policy_of_this_thread(), SCHED_OTHER);
  EXPECT_FALSE(leave_real_time_scheduling());
  EXPECT_EQ(policy_of_this_thread(), SCHED_OTHER);

  RealTimeScope real_time;
  if (!real_time.entered()) GTEST_SKIP() << "setting SCHED_FIFO needs CAP_SYS_NICE here";
  ASSERT_EQ(policy_of_this_thread(), SCHED_FIFO);
  EXPECT_TRUE(leave_real_time_scheduling());
  EXPECT_EQ(policy_of_this_thread(), SCHED_OTHER);
  EXPECT_FALSE(leave_real_time_scheduling());
}

TEST(Scheduling, ABackgroundThreadRunsAtALowerPriorityAndTheOthersKeepTheirs) {
  const int before = nice_of_this_thread();
  ASSERT_LT(before, kBackgroundNice) << "the test needs a process below nice 10";
  int background_nice = 0;
  int background_policy = -1;
  bool set = false;
  std::thread([&] {
    set = make_this_a_background_thread();
    background_nice = nice_of_this_thread();
    background_policy = policy_of_this_thread();
  }).join();
  EXPECT_TRUE(set);
  EXPECT_EQ(background_nice, kBackgroundNice);
  EXPECT_EQ(background_policy, SCHED_OTHER);
  EXPECT_EQ(nice_of_this_thread(), before);
}

constexpr std::uint64_t kSliceNs = 300'000;  // below any kernel's default (0.7 ms and up)

// Runs `body` on a thread of its own, so that what it asks of the scheduler ends with it.
void on_a_new_thread(const std::function<void()>& body) { std::thread(body).join(); }

TEST(TimeSlice, AThreadGetsTheSliceItAsksForKeepsItsNiceAndPassesTheSliceOn) {
  on_a_new_thread([] {
    const std::uint64_t before = time_slice_ns();
    if (before == 0) GTEST_SKIP() << "this kernel does not report time slices (before 6.12)";
    ASSERT_NE(before, kSliceNs);
    ASSERT_EQ(setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), 3), 0);
    ASSERT_EQ(set_time_slice(kSliceNs), 0);
    EXPECT_EQ(time_slice_ns(), kSliceNs);
    EXPECT_EQ(nice_of_this_thread(), 3);
    std::uint64_t child = 0;
    on_a_new_thread([&] { child = time_slice_ns(); });
    EXPECT_EQ(child, kSliceNs);
    ASSERT_EQ(set_time_slice(0), 0);
    EXPECT_EQ(time_slice_ns(), before);
  });
}

TEST(TimeSlice, AScopeAsksForTheSliceWhileItLives) {
  on_a_new_thread([] {
    const std::uint64_t before = time_slice_ns();
    if (before == 0) GTEST_SKIP() << "this kernel does not report time slices (before 6.12)";
    {
      TimeSliceScope none(0);
      EXPECT_EQ(none.error(), 0);
      EXPECT_EQ(time_slice_ns(), before);
    }
    {
      TimeSliceScope scope(kSliceNs);
      EXPECT_EQ(scope.error(), 0);
      EXPECT_EQ(time_slice_ns(), kSliceNs);
      scope.end();
      EXPECT_EQ(time_slice_ns(), before);
      TimeSliceScope again(kSliceNs);
    }
    EXPECT_EQ(time_slice_ns(), before);
  });
}

TEST(TimeSlice, ARealTimeThreadIsLeftAlone) {
  on_a_new_thread([] {
    RealTimeScope real_time;
    if (!real_time.entered()) GTEST_SKIP() << "setting SCHED_FIFO needs CAP_SYS_NICE here";
    EXPECT_TRUE(this_thread_is_real_time());
    EXPECT_EQ(set_time_slice(kSliceNs), 0);
    EXPECT_EQ(policy_of_this_thread(), SCHED_FIFO);
    EXPECT_EQ(time_slice_ns(), 0U);  // none reported for a real-time thread
  });
  EXPECT_FALSE(this_thread_is_real_time());
}

constexpr int kNotSeen = -1000;

// Starts a model watcher (without inotify), asks it for one reload, and returns what `probe` saw
// on the thread the load ran on; kNotSeen when no load ran within 5 s.
int seen_by_a_load(const std::function<int()>& probe) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("lanecast_scheduling_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "model.json") << "{}";
  std::atomic<int> seen{kNotSeen};
  {
    ModelWatcher watcher;
    if (watcher
            .start(dir / "model.json", false, std::chrono::milliseconds(1),
                   [&] { seen.store(probe()); })
            .ok()) {
      watcher.reload();
      const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(5);
      while (seen.load() == kNotSeen && std::chrono::steady_clock::now() < give_up) {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
      watcher.stop();
    }
  }
  std::filesystem::remove_all(dir);
  return seen.load();
}

// A model is loaded, self-tested and packed on the watcher's thread: at background priority, so
// that a load takes only the time the serving threads leave.
TEST(Scheduling, ModelLoadsRunAtBackgroundPriority) {
  EXPECT_EQ(seen_by_a_load(nice_of_this_thread), kBackgroundNice);
}

// Started from a real-time process, the watcher's thread must not keep the serving threads'
// real-time policy.
TEST(Scheduling, ModelLoadsRunUnderTheNormalPolicyInARealTimeProcess) {
  RealTimeScope real_time;
  if (!real_time.entered()) GTEST_SKIP() << "setting SCHED_FIFO needs CAP_SYS_NICE here";
  EXPECT_EQ(seen_by_a_load(policy_of_this_thread), SCHED_OTHER);
}

}  // namespace
}  // namespace lanecast::service
