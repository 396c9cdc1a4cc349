// Memory of a Cyclone DDS writer that writes and unregisters many distinct instances, as
// lanecastd's intent writer does when vehicles come and go (bench/README.md, "Soak"). Prints the
// process's RSS after every 20,000 distinct keys, with and without the intent writer's DEADLINE,
// and how many of the unregistered keys Cyclone's key map (tkmap) still holds.
//   writer_instance_growth [deadline_ms (0: none)] [rounds] [history depth (0: KEEP_ALL)]
// Run it with a remote intent reader (e.g. `lanecast monitor`) to see the case of a live service.
// The reading side of VehicleState, in two processes:
//   writer_instance_growth state-reader [seconds] & writer_instance_growth state-writer [rounds]
#include <dds/dds.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <unordered_map>
#include <vector>

#include "lanecast.h"

namespace {

long rss_kib() {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmRSS:", 0) == 0) return std::atol(line.c_str() + 6);
  }
  return -1;
}

// A participant on the default domain, a topic of `type` and one reader or writer on it with
// `qos` (deleted here). Returns the participant (deleting it deletes the rest) and the endpoint,
// or {-1, -1} after printing why.
struct Endpoint {
  dds_entity_t participant = -1;
  dds_entity_t entity = -1;
};
Endpoint make_endpoint(const dds_topic_descriptor_t* type, const char* topic_name, bool reader,
                       dds_qos_t* qos) {
  const dds_entity_t participant = dds_create_participant(DDS_DOMAIN_DEFAULT, nullptr, nullptr);
  const dds_entity_t topic = dds_create_topic(participant, type, topic_name, nullptr, nullptr);
  const dds_entity_t entity = reader ? dds_create_reader(participant, topic, qos, nullptr)
                                     : dds_create_writer(participant, topic, qos, nullptr);
  dds_delete_qos(qos);
  if (participant < 0 || topic < 0 || entity < 0) {
    std::fprintf(stderr, "writer_instance_growth: cannot create the DDS entities\n");
    return {};
  }
  return {participant, entity};
}

// The reading side, as lanecastd's VehicleState reader: reliable, KEEP_LAST 8, everything taken.
// Every 5 s: RSS, the vehicles seen leaving (unregistered) and how many of them the key map still
// holds. Fed by `writer_instance_growth state-writer` in another process.
int state_reader(int seconds) {
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 8);
  const auto [participant, reader] =
      make_endpoint(&lanecast_VehicleState_desc, "lanecast/VehicleState", true, qos);
  if (reader < 0) return 1;
  constexpr int kMax = 512;
  std::vector<void*> samples(kMax, nullptr);
  std::vector<dds_sample_info_t> infos(kMax);
  std::unordered_map<dds_instance_handle_t, std::int32_t> ids;
  std::vector<std::int32_t> left;
  const dds_time_t end = dds_time() + DDS_SECS(seconds);
  dds_time_t next_report = dds_time() + DDS_SECS(5);
  while (dds_time() < end) {
    samples[0] = nullptr;
    const int n = dds_take(reader, samples.data(), infos.data(), kMax, kMax);
    if (n <= 0) {
      dds_sleepfor(DDS_MSECS(5));
    }
    for (int k = 0; k < n; ++k) {
      const auto i = static_cast<std::size_t>(k);
      if (infos[i].valid_data) {
        ids.try_emplace(infos[i].instance_handle,
                        static_cast<const lanecast_VehicleState*>(samples[i])->vehicle_id);
      }
      if (infos[i].instance_state != DDS_IST_ALIVE) {
        const auto it = ids.find(infos[i].instance_handle);
        if (it != ids.end()) {
          left.push_back(it->second);
          ids.erase(it);
        }
      }
    }
    if (n > 0) dds_return_loan(reader, samples.data(), n);
    if (dds_time() >= next_report) {
      next_report += DDS_SECS(5);
      lanecast_VehicleState key{};
      std::size_t still_known = 0;
      for (const std::int32_t id : left) {
        key.vehicle_id = id;
        if (dds_lookup_instance(reader, &key) != DDS_HANDLE_NIL) ++still_known;
      }
      std::printf(
          "state reader: RSS %ld KiB; %zu vehicles left, %zu of them still in the key map\n",
          rss_kib(), left.size(), still_known);
      std::fflush(stdout);
    }
  }
  dds_delete(participant);
  return 0;
}

// The feeding side for state_reader: 20,000 distinct vehicles per round, 5 states each, then
// unregistered, as a fleet's vehicles come and go.
int state_writer(int rounds) {
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(10));
  dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0);
  const auto [participant, writer] =
      make_endpoint(&lanecast_VehicleState_desc, "lanecast/VehicleState", false, qos);
  if (writer < 0) return 1;
  dds_sleepfor(DDS_SECS(2));  // discovery of the reader
  lanecast_VehicleState state{};
  for (int round = 0; round < rounds; ++round) {
    for (int i = 0; i < 20000; ++i) {
      state.vehicle_id = round * 20000 + i + 1;
      for (int k = 0; k < 5; ++k) dds_write(writer, &state);
      dds_unregister_instance(writer, &state);
    }
    dds_wait_for_acks(writer, DDS_SECS(10));
    std::printf("state writer: %d distinct vehicles written and unregistered\n",
                (round + 1) * 20000);
    std::fflush(stdout);
  }
  dds_delete(participant);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string mode = argc > 1 ? argv[1] : "";
  if (mode == "state-reader") return state_reader(argc > 2 ? std::atoi(argv[2]) : 60);
  if (mode == "state-writer") return state_writer(argc > 2 ? std::atoi(argv[2]) : 6);
  const long deadline_ms = argc > 1 ? std::atol(argv[1]) : 200;
  const int rounds = argc > 2 ? std::atoi(argv[2]) : 6;
  const int depth = argc > 3 ? std::atoi(argv[3]) : 1;
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  if (depth > 0) {
    dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, depth);
  } else {
    dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0);
  }
  if (deadline_ms > 0) dds_qset_deadline(qos, DDS_MSECS(deadline_ms));
  const auto [participant, writer] =
      make_endpoint(&lanecast_LaneChangeIntent_desc, "lanecast/LaneChangeIntent", false, qos);
  if (writer < 0) return 1;
  lanecast_LaneChangeIntent intent{};
  std::printf("deadline %ld ms: RSS %ld KiB at the start\n", deadline_ms, rss_kib());
  for (int round = 0; round < rounds; ++round) {
    for (int i = 0; i < 20000; ++i) {
      intent.ego_id = round * 20000 + i + 1;
      for (int k = 0; k < 5; ++k) dds_write(writer, &intent);
      dds_unregister_instance(writer, &intent);
    }
    dds_wait_for_acks(writer, DDS_SECS(5));  // nothing unacknowledged is held when measuring
    dds_sleepfor(DDS_MSECS(300));
    // An unregistered instance that nothing holds any more leaves Cyclone's key map
    // (dds_lookup_instance then returns 0): count the keys of this round still known there.
    int still_known = 0;
    for (int i = 0; i < 20000; ++i) {
      intent.ego_id = round * 20000 + i + 1;
      if (dds_lookup_instance(writer, &intent) != DDS_HANDLE_NIL) ++still_known;
    }
    std::printf(
        "deadline %ld ms: RSS %ld KiB after %d distinct instances; %d of this round's 20000 "
        "unregistered keys still in the key map\n",
        deadline_ms, rss_kib(), (round + 1) * 20000, still_known);
  }
  dds_delete(participant);
  return 0;
}
