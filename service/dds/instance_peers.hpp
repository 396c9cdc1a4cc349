// Other services that publish their ServiceStatus under this service's instance name, on its
// partitions: a second lanecastd started by mistake (clients then get every intent twice, from
// two models) or, legitimately, the other half of a primary/standby pair with EXCLUSIVE ownership.
// A ServiceStatus says which: it carries the writer's ownership strength.
#pragma once

#include <chrono>
#include <string>
#include <unordered_map>
#include <vector>

#include "wire/topics.hpp"

namespace lanecast::wire {

struct InstancePeer {
  dds_instance_handle_t writer = 0;  // its ServiceStatus writer
  int ownership_strength = -1;       // of its intents; < 0: SHARED
  std::string model_name;
  std::string participant;  // GUID, for the logs
};

// Two services may share an instance name only as a primary/standby pair: both EXCLUSIVE, with
// distinct strengths (the stronger one's intents are the ones readers see).
bool may_share_instance_name(int own_strength, int peer_strength);

class InstancePeers {
 public:
  // A ServiceStatus reader in `partitions` (the partitions this service's status goes to).
  InstancePeers(dds_entity_t participant, dds_entity_t status_topic,
                const std::vector<std::string>& partitions, std::string instance);

  // This service's own status writer, whose samples are not a peer's.
  void ignore_writer(dds_entity_t writer);
  // Takes the ServiceStatus samples that arrived and forgets peers whose writer is no longer
  // matched. Returns the peers seen for the first time.
  std::vector<InstancePeer> poll();
  // Polls until a peer is seen or `timeout` has passed (discovery and the peer's last status,
  // TRANSIENT_LOCAL, take a moment to arrive). Returns the peers seen.
  std::vector<InstancePeer> wait_for_peers(std::chrono::milliseconds timeout);
  // The peers whose writers are matched now.
  std::vector<InstancePeer> current() const;

 private:
  std::string instance_;
  Entity subscriber_;
  Entity reader_;
  Entity waitset_;
  dds_instance_handle_t own_writer_ = 0;
  std::unordered_map<dds_instance_handle_t, InstancePeer> peers_;
};

}  // namespace lanecast::wire
