// Memory of a Cyclone DDS writer that writes and unregisters many distinct instances, as
// lanecastd's intent writer does when vehicles come and go (bench/README.md, "Soak"). Prints the
// process's RSS after every 20,000 distinct keys, with and without the intent writer's DEADLINE.
//   writer_instance_growth [deadline_ms (0: none)] [rounds] [history depth (0: KEEP_ALL)]
// Run it with a remote intent reader (e.g. `lanecast monitor`) to see the case of a live service.
#include <dds/dds.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "lanecast.h"

namespace {

long rss_kib() {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmRSS:", 0) == 0) return std::atol(line.c_str() + 6);
  }
  return -1;
}

}  // namespace

int main(int argc, char** argv) {
  const long deadline_ms = argc > 1 ? std::atol(argv[1]) : 200;
  const int rounds = argc > 2 ? std::atoi(argv[2]) : 6;
  const int depth = argc > 3 ? std::atoi(argv[3]) : 1;
  const dds_entity_t participant = dds_create_participant(DDS_DOMAIN_DEFAULT, nullptr, nullptr);
  const dds_entity_t topic = dds_create_topic(participant, &lanecast_LaneChangeIntent_desc,
                                              "lanecast/LaneChangeIntent", nullptr, nullptr);
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  if (depth > 0) {
    dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, depth);
  } else {
    dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0);
  }
  if (deadline_ms > 0) dds_qset_deadline(qos, DDS_MSECS(deadline_ms));
  const dds_entity_t writer = dds_create_writer(participant, topic, qos, nullptr);
  dds_delete_qos(qos);
  if (participant < 0 || topic < 0 || writer < 0) {
    std::fprintf(stderr, "writer_instance_growth: cannot create the DDS entities\n");
    return 1;
  }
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
    std::printf("deadline %ld ms: RSS %ld KiB after %d distinct instances\n", deadline_ms,
                rss_kib(), (round + 1) * 20000);
  }
  dds_delete(participant);
  return 0;
}
