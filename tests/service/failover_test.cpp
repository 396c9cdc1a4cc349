// Failover with DDS ownership: two lanecastd processes serve one partition as primary (strength
// 10) and standby (strength 5) with EXCLUSIVE ownership, so a reader sees one stream. The primary
// is killed with SIGKILL under load, then restarted. Measured: the longest silence of any ego as
// the reader sees it, which must stay within the offered deadline plus the liveliness lease.
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <map>
#include <thread>

#include <gtest/gtest.h>

#include "clients/replay.hpp"
#include "core/sim/recorder.hpp"
#include "tests/service/intent_collector.hpp"

extern char** environ;

namespace lanecast::service {
namespace {

constexpr double kDeadlineMs = 200.0;
constexpr double kLeaseMs = 500.0;

pid_t start_lanecastd(int domain, const std::string& partition, int strength) {
  std::vector<std::string> args = {LANECASTD_BINARY,
                                   "--model",
                                   std::string(LANECAST_MODELS_DIR) + "/cacc.json",
                                   "--domain",
                                   std::to_string(domain),
                                   "--partition",
                                   partition,
                                   "--http-port",
                                   "0",
                                   "--log-level",
                                   "warn",
                                   "--dds.ownership_strength=" + std::to_string(strength),
                                   "--dds.intent_deadline_ms=" + std::to_string(kDeadlineMs),
                                   "--dds.liveliness_lease_ms=" + std::to_string(kLeaseMs)};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) return -1;
  return pid;
}

std::int64_t wall_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// The primary killed 4 s into the replay and restarted 3 s later, on a thread of its own.
struct Chaos {
  std::int64_t kill_ns = 0;
  std::int64_t restart_ns = 0;
  pid_t restarted = -1;
};
std::thread kill_and_restart(pid_t primary, int domain, const std::string& partition,
                             Chaos& chaos) {
  return std::thread([primary, domain, partition, &chaos] {
    std::this_thread::sleep_for(std::chrono::seconds(4));
    chaos.kill_ns = wall_ns();
    kill(primary, SIGKILL);
    waitpid(primary, nullptr, 0);
    std::this_thread::sleep_for(std::chrono::seconds(3));
    chaos.restart_ns = wall_ns();
    chaos.restarted = start_lanecastd(domain, partition, 10);
  });
}

// The longest time between two intents of one ego (egos present throughout).
struct Gap {
  std::int64_t ns = 0;
  std::int64_t end_ns = 0;
  std::int32_t ego = 0;
};
Gap worst_gap(const std::vector<testing::ReceivedIntent>& intents) {
  std::map<std::int32_t, std::int64_t> last_receipt;
  Gap worst;
  for (const testing::ReceivedIntent& r : intents) {
    auto [it, inserted] = last_receipt.try_emplace(r.intent.ego_id, r.received_wall_ns);
    if (inserted) continue;
    if (r.received_wall_ns - it->second > worst.ns) {
      worst = {r.received_wall_ns - it->second, r.received_wall_ns, r.intent.ego_id};
    }
    it->second = r.received_wall_ns;
  }
  return worst;
}

// The participant (lanecastd process) that carried most of `counts`, and its share.
std::pair<dds_instance_handle_t, double> majority(
    const std::map<dds_instance_handle_t, std::size_t>& counts) {
  std::pair<dds_instance_handle_t, std::size_t> best{0, 0};
  std::size_t total = 0;
  for (const auto& [p, n] : counts) {
    total += n;
    if (n > best.second) best = {p, n};
  }
  return {best.first,
          total == 0 ? 0.0 : static_cast<double>(best.second) / static_cast<double>(total)};
}

// Where a gap came from: when each writer was heard from, and which writer the reader followed
// for the gap's ego around it (times in ms from the kill).
void print_writers_and_timeline(const std::vector<testing::ReceivedIntent>& intents, const Gap& gap,
                                std::int64_t kill_ns) {
  std::map<dds_instance_handle_t, int> ordinal;
  const auto rel_ms = [&](std::int64_t ns) { return static_cast<double>(ns - kill_ns) / 1e6; };
  for (const testing::ReceivedIntent& r : intents) {
    ordinal.try_emplace(r.writer, static_cast<int>(ordinal.size()));
  }
  for (const auto& [w, k] : ordinal) {
    std::int64_t first = 0;
    std::int64_t last = 0;
    std::size_t n = 0;
    for (const testing::ReceivedIntent& r : intents) {
      if (r.writer != w) continue;
      if (n++ == 0) first = r.received_wall_ns;
      last = r.received_wall_ns;
    }
    std::printf("failover: writer %d: %zu intents from %.0f to %.0f ms\n", k, n, rel_ms(first),
                rel_ms(last));
  }
  std::string timeline;
  int run_writer = -1;
  for (const testing::ReceivedIntent& r : intents) {
    if (r.intent.ego_id != gap.ego) continue;
    const int k = ordinal[r.writer];
    // Appended piece by piece: GCC 12 at -O2 warns (-Wrestrict, falsely) on `" " + to_string(n)`.
    if (k != run_writer) {
      timeline += " | w";
      timeline += std::to_string(k);
      timeline += " from";
    }
    if (k != run_writer || r.received_wall_ns == gap.end_ns) {
      timeline += ' ';
      timeline += std::to_string(static_cast<long>(rel_ms(r.received_wall_ns)));
    }
    run_writer = k;
  }
  std::printf("failover: ego %d timeline (ms from the kill):%s\n", gap.ego, timeline.c_str());
}

TEST(Failover, TheStandbyTakesOverWithinDeadlinePlusLeaseAndTheRestartedPrimaryTakesBack) {
  // The shipped loopback configuration, for this process and the daemons it starts: its 2 s
  // participant lease is part of what is tested (docs/service.md, "Failover").
  const std::string config = "file://" LANECAST_SOURCE_DIR "/deploy/cyclonedds/loopback.xml";
  ASSERT_EQ(setenv("CYCLONEDDS_URI", config.c_str(), 1), 0);
  const int domain = 100 + static_cast<int>(getpid() % 100);
  const std::string partition = "failover-" + std::to_string(getpid());
  const pid_t primary = start_lanecastd(domain, partition, 10);
  const pid_t standby = start_lanecastd(domain, partition, 5);
  ASSERT_GT(primary, 0);
  ASSERT_GT(standby, 0);
  testing::IntentCollector collector(domain, partition, 0, /*exclusive=*/true);
  ASSERT_TRUE(collector.wait_for_participants(2, 15.0)) << "both services' writers matched";

  core::RecordingPlan plan = core::default_recording_plan(4, 3);
  plan.minutes = 0.25;
  plan.warmup_s = 60.0;
  const core::Recording rec = core::simulate_recording(plan).value();
  Chaos chaos;
  std::thread chaos_thread = kill_and_restart(primary, domain, partition, chaos);
  clients::ReplayOptions o;
  o.speed = 1.0;
  o.domain_id = domain;
  o.partitions = {partition};
  const auto report = clients::replay_recording(rec, o);
  chaos_thread.join();
  ASSERT_TRUE(report.is_ok()) << report.status().message();
  std::printf("failover: the replay wrote %llu samples in %.1f s, at worst %.0f ms behind\n",
              static_cast<unsigned long long>(report.value().samples), report.value().seconds,
              1e3 * report.value().max_lag_s);
  EXPECT_TRUE(collector.wait_until_quiet(0.3, 5.0));

  const std::vector<testing::ReceivedIntent> intents = collector.intents();
  const Gap gap = worst_gap(intents);
  // Which lanecastd the reader followed, before the kill and after the restart (a new ego's first
  // intent may come from whichever instance writes it first; the stronger one then owns it).
  std::map<dds_instance_handle_t, std::size_t> before;
  std::map<dds_instance_handle_t, std::size_t> after;
  for (const testing::ReceivedIntent& r : intents) {
    if (r.received_wall_ns < chaos.kill_ns) ++before[r.participant];
    if (r.received_wall_ns > chaos.restart_ns + 2'000'000'000LL) ++after[r.participant];
  }
  const auto [primary_process, primary_share] = majority(before);
  const auto [new_process, new_share] = majority(after);
  std::printf(
      "failover: %zu intents, worst per-ego gap %.0f ms (deadline %.0f + lease %.0f ms); one "
      "lanecastd carried %.1f%% before the kill and %.1f%% after the restart\n",
      intents.size(), static_cast<double>(gap.ns) / 1e6, kDeadlineMs, kLeaseMs,
      100.0 * primary_share, 100.0 * new_share);
  std::printf(
      "failover: domain %d; the worst gap (ego %d) ended %.0f ms after the kill, %.0f ms "
      "after the restart\n",
      domain, gap.ego, static_cast<double>(gap.end_ns - chaos.kill_ns) / 1e6,
      static_cast<double>(gap.end_ns - chaos.restart_ns) / 1e6);
  print_writers_and_timeline(intents, gap, chaos.kill_ns);
  EXPECT_LT(report.value().max_lag_s, 0.5) << "the feeder's writes were throttled";
  EXPECT_GT(intents.size(), 1000U);
  EXPECT_LE(static_cast<double>(gap.ns) / 1e6, kDeadlineMs + kLeaseMs + 100.0);
  EXPECT_GE(primary_share, 0.95) << "one stream (the primary's) before the kill";
  EXPECT_GE(new_share, 0.95) << "one stream again after the restart";
  EXPECT_NE(primary_process, 0U) << "the primary's writers were not resolved to a participant";
  EXPECT_NE(new_process, 0U) << "the restarted primary's writers were not resolved";
  EXPECT_NE(new_process, primary_process) << "the restarted primary is a new participant";
  EXPECT_EQ(before.count(new_process), 0U) << "the standby did not carry the stream before";

  kill(standby, SIGTERM);
  if (chaos.restarted > 0) kill(chaos.restarted, SIGTERM);
  int status = 0;
  waitpid(standby, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "graceful stop of the standby";
  if (chaos.restarted > 0) waitpid(chaos.restarted, &status, 0);
}

}  // namespace
}  // namespace lanecast::service
