// The DDS set-up the service and the clients share (wire/topics.hpp), across processes.
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "wire/topics.hpp"

extern char** environ;

namespace lanecast::wire {
namespace {

constexpr int kHoldMs = 600;

// Starts write_batch_probe with batching on or off, takes its 20 states, and returns how long
// after its source time each one arrived (ms); empty when they did not all arrive.
std::vector<double> arrival_delays_ms(bool batch) {
  const int domain = 100 + static_cast<int>(getpid() % 100);
  const std::string partition =
      "write-batch-" + std::to_string(getpid()) + (batch ? "-on" : "-off");
  const Topics topics = create_topics(domain, kInputTopics);
  Qos sq;
  sq.partitions({partition});
  const Entity subscriber(dds_create_subscriber(topics.participant.get(), sq.get(), nullptr),
                          "create subscriber");
  Qos rq;
  vehicle_state_reader_qos(rq, 0);
  const Entity reader(
      dds_create_reader(subscriber.get(), topics.vehicle_state.get(), rq.get(), nullptr),
      "create reader");

  std::vector<std::string> args = {WRITE_BATCH_PROBE, std::to_string(domain), partition,
                                   batch ? "1" : "0", std::to_string(kHoldMs)};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) return {};

  std::vector<double> delays;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (delays.size() < 20 && std::chrono::steady_clock::now() < give_up) {
    void* samples[20] = {};
    dds_sample_info_t infos[20];
    const int n = dds_take(reader.get(), samples, infos, 20, 20);
    const dds_time_t now = dds_time();
    for (int i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      const auto* s = static_cast<const lanecast_VehicleState*>(samples[i]);
      delays.push_back(static_cast<double>(now - s->source_time_ns) * 1e-6);
    }
    if (n > 0) dds_return_loan(reader.get(), samples, n);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || delays.size() != 20) return {};
  return delays;
}

TEST(Topics, WriteBatchingHoldsAProcesssSamplesUntilItsWriterFlushes) {
  // Cyclone 0.10 applies the batching switch only to domains that exist: set before the
  // participant, it has no effect, and every sample goes out in a packet of its own.
  const std::vector<double> batched = arrival_delays_ms(true);
  ASSERT_EQ(batched.size(), 20U) << "the probe's states did not all arrive";
  // Cyclone sends a writer's very first sample at once, with its first heartbeat; the other 19
  // wait for the flush.
  int held = 0;
  for (double ms : batched) held += ms >= kHoldMs * 0.9 ? 1 : 0;
  EXPECT_GE(held, 19) << "batched states left before the flush";

  // The same probe without batching: its states arrive at once, so the test tells the two apart.
  const std::vector<double> unbatched = arrival_delays_ms(false);
  ASSERT_EQ(unbatched.size(), 20U);
  for (double ms : unbatched) EXPECT_LT(ms, kHoldMs * 0.5);
}

TEST(Topics, TheHeartbeatIntervalIsAppendedToCyclonesConfigurationAndWins) {
  EXPECT_EQ(with_heartbeat_interval("", 0.0), "");
  EXPECT_EQ(with_heartbeat_interval("file:///etc/dds.xml", 0.0), "file:///etc/dds.xml");
  const std::string uri = with_heartbeat_interval("file:///etc/dds.xml", 2.0);
  EXPECT_EQ(uri.rfind("file:///etc/dds.xml,<CycloneDDS>", 0), 0U) << uri;
  EXPECT_NE(uri.find(R"(min="1000 us" minsched="1000 us">2000 us</HeartbeatInterval>)"),
            std::string::npos)
      << uri;
  EXPECT_EQ(with_heartbeat_interval("", 2.0).rfind("<CycloneDDS>", 0), 0U);

  // Cyclone reads it: a domain made from the test's own configuration (loopback.xml, whose
  // interval is 2 ms) with 3 ms appended logs the appended values as the effective ones.
  const std::string log_path =
      ::testing::TempDir() + "heartbeat-config-" + std::to_string(getpid()) + ".log";
  const char* env_uri = std::getenv("CYCLONEDDS_URI");
  const std::string with_log =
      std::string(env_uri != nullptr ? env_uri : "") + (env_uri != nullptr ? "," : "") +
      "<CycloneDDS><Domain Id=\"any\"><Tracing><Category>config</Category><OutputFile>" + log_path +
      "</OutputFile></Tracing></Domain></CycloneDDS>";
  const dds_domainid_t domain = 200 + static_cast<dds_domainid_t>(getpid() % 30);
  const dds_entity_t d = dds_create_domain(domain, with_heartbeat_interval(with_log, 3.0).c_str());
  ASSERT_GE(d, 0) << error_text(d);
  dds_delete(d);
  std::ifstream log(log_path);
  std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("Domain/Internal/HeartbeatInterval/#text: 3 ms"), std::string::npos) << text;
  EXPECT_NE(text.find("Domain/Internal/HeartbeatInterval[@min]: 1500 us"), std::string::npos);
  EXPECT_NE(text.find("Domain/Internal/HeartbeatInterval[@minsched]: 1500 us"), std::string::npos);
  std::remove(log_path.c_str());
}

}  // namespace
}  // namespace lanecast::wire
