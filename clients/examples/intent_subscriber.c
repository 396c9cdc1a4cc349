/* A minimal lanecast client in C: subscribes to LaneChangeIntent and prints each intent.
 *
 *   intent_subscriber [DOMAIN] [PARTITION] [COUNT]
 *
 * Build: against libddsc and the types idlc generates from idl/lanecast.idl (see
 * clients/examples/CMakeLists.txt). QoS: RELIABLE, KEEP_LAST 1 per ego; a requested deadline, if
 * you set one, must not be tighter than the service's offered one (default 200 ms) or the reader
 * does not match. */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>

#include "dds/dds.h"
#include "lanecast.h"

int main(int argc, char** argv) {
  const dds_domainid_t domain = argc > 1 ? (dds_domainid_t)atoi(argv[1]) : DDS_DOMAIN_DEFAULT;
  const char* partition = argc > 2 ? argv[2] : "";
  const long count = argc > 3 ? atol(argv[3]) : -1; /* -1: forever */

  dds_entity_t participant = dds_create_participant(domain, NULL, NULL);
  if (participant < 0) {
    fprintf(stderr, "dds_create_participant: %s\n", dds_strretcode(-participant));
    return 1;
  }
  dds_entity_t topic = dds_create_topic(participant, &lanecast_LaneChangeIntent_desc,
                                        "lanecast/LaneChangeIntent", NULL, NULL);
  dds_qos_t* qos = dds_create_qos();
  dds_qset_partition1(qos, partition);
  dds_entity_t subscriber = dds_create_subscriber(participant, qos, NULL);
  dds_delete_qos(qos);
  qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
  dds_entity_t reader = dds_create_reader(subscriber, topic, qos, NULL);
  dds_delete_qos(qos);
  if (topic < 0 || subscriber < 0 || reader < 0) {
    fprintf(stderr, "cannot create the reader\n");
    dds_delete(participant);
    return 1;
  }

  dds_entity_t waitset = dds_create_waitset(participant);
  dds_entity_t readable = dds_create_readcondition(reader, DDS_ANY_STATE);
  dds_waitset_attach(waitset, readable, 0);

  long seen = 0;
  while (count < 0 || seen < count) {
    if (dds_waitset_wait(waitset, NULL, 0, DDS_SECS(10)) == 0) {
      fprintf(stderr, "no intent for 10 s\n");
      continue;
    }
    void* samples[64] = {NULL};
    dds_sample_info_t infos[64];
    const int n = dds_take(reader, samples, infos, 64, 64);
    for (int i = 0; i < n && (count < 0 || seen < count); ++i) {
      if (!infos[i].valid_data) continue; /* an ego left: its instance was unregistered */
      const lanecast_LaneChangeIntent* intent = samples[i];
      printf("ego %" PRId32 " frame %" PRId64
             ": P(change) %.3f -> %s (model %s %s, %.2f ms in the "
             "service)\n",
             intent->ego_id, intent->frame, intent->change_probability,
             intent->change ? "CHANGE" : "keep", intent->model_name, intent->model_version,
             (double)intent->service_time_ns / 1e6);
      ++seen;
    }
    if (n > 0) dds_return_loan(reader, samples, n);
  }
  dds_delete(participant);
  return 0;
}
