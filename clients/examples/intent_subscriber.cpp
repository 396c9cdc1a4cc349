// A minimal lanecast client in C++ (the C API behind a few lines of RAII): counts intents per
// decision and prints a line a second.
//
//   intent_subscriber_cpp [DOMAIN] [PARTITION] [SECONDS]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>

#include "dds/dds.h"
#include "lanecast.h"

namespace {

// Deletes a DDS entity (and its children) when it goes out of scope.
struct Entity {
  explicit Entity(dds_entity_t h) : handle(h) {}
  ~Entity() {
    if (handle > 0) dds_delete(handle);
  }
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  dds_entity_t handle;
};

}  // namespace

int main(int argc, char** argv) {
  const dds_domainid_t domain =
      argc > 1 ? static_cast<dds_domainid_t>(std::atoi(argv[1])) : DDS_DOMAIN_DEFAULT;
  const char* partition = argc > 2 ? argv[2] : "";
  const int seconds = argc > 3 ? std::atoi(argv[3]) : 10;

  Entity participant(dds_create_participant(domain, nullptr, nullptr));
  if (participant.handle < 0) {
    std::fprintf(stderr, "dds_create_participant: %s\n", dds_strretcode(-participant.handle));
    return 1;
  }
  const dds_entity_t topic = dds_create_topic(participant.handle, &lanecast_LaneChangeIntent_desc,
                                              "lanecast/LaneChangeIntent", nullptr, nullptr);
  std::unique_ptr<dds_qos_t, decltype(&dds_delete_qos)> qos(dds_create_qos(), dds_delete_qos);
  dds_qset_partition1(qos.get(), partition);
  const dds_entity_t subscriber = dds_create_subscriber(participant.handle, qos.get(), nullptr);
  qos.reset(dds_create_qos());
  dds_qset_reliability(qos.get(), DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, 1);
  const dds_entity_t reader = dds_create_reader(subscriber, topic, qos.get(), nullptr);
  if (topic < 0 || subscriber < 0 || reader < 0) {
    std::fprintf(stderr, "cannot create the reader\n");
    return 1;
  }

  long keep = 0;
  long change = 0;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
  auto next_line = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  while (std::chrono::steady_clock::now() < end) {
    void* samples[256] = {nullptr};
    dds_sample_info_t infos[256];
    const int n = dds_take(reader, samples, infos, 256, 256);
    for (int i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      const auto* intent = static_cast<const lanecast_LaneChangeIntent*>(samples[i]);
      (intent->change ? change : keep) += 1;
    }
    if (n > 0) dds_return_loan(reader, samples, n);
    if (n <= 0) dds_sleepfor(DDS_MSECS(5));
    if (std::chrono::steady_clock::now() >= next_line) {
      next_line += std::chrono::seconds(1);
      std::printf("intents: %ld keep, %ld change\n", keep, change);
      std::fflush(stdout);
    }
  }
  return 0;
}
