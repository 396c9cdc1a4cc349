// What the machine charges for the kernel's help, which every DDS send, receive and wake-up pays:
// one system call (getppid, which does nothing), and one hand-over between two threads through
// a futex (a wake-up and a wait on each side; on a virtual machine the wake of a halted vCPU may
// go through the host). The service's own costs per sample are read against these
// (bench/README.md, "The service under load").
#include <benchmark/benchmark.h>
#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <thread>

namespace {

void BM_Syscall(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(syscall(SYS_getppid));
}
BENCHMARK(BM_Syscall);

// Waits until `turn` holds `want`, sleeping in the kernel meanwhile.
void wait_for(std::atomic<int>& turn, int want) {
  for (int seen = turn.load(); seen != want; seen = turn.load())
    syscall(SYS_futex, &turn, FUTEX_WAIT_PRIVATE, seen, nullptr, nullptr, 0);
}

void hand_to(std::atomic<int>& turn, int who) {
  turn.store(who);
  syscall(SYS_futex, &turn, FUTEX_WAKE_PRIVATE, 1, nullptr, nullptr, 0);
}

// One iteration: the main thread wakes the other and waits to be woken back. Process CPU time
// (both threads) per round trip is the counter cpu_us_per_round_trip.
void BM_FutexRoundTrip(benchmark::State& state) {
  std::atomic<int> turn{0};
  std::atomic<bool> done{false};
  std::thread other([&] {
    for (;;) {
      wait_for(turn, 1);
      if (done.load()) return;
      hand_to(turn, 0);
    }
  });
  timespec cpu0{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu0);
  for (auto _ : state) {
    hand_to(turn, 1);
    wait_for(turn, 0);
  }
  timespec cpu1{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu1);
  done.store(true);
  hand_to(turn, 1);
  other.join();
  const double cpu_ns = static_cast<double>(cpu1.tv_sec - cpu0.tv_sec) * 1e9 +
                        static_cast<double>(cpu1.tv_nsec - cpu0.tv_nsec);
  state.counters["cpu_us_per_round_trip"] = cpu_ns * 1e-3 / static_cast<double>(state.iterations());
}
BENCHMARK(BM_FutexRoundTrip)->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
