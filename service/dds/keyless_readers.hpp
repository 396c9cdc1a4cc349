// Readers of the intent topic whose type has no key: what a plain ROS 2 message, or an IDL copied
// without its @key, gives. They ask for the topic by name but cannot match the service's keyed
// writers, so they receive nothing and nothing tells their user why. DDS discovery announces
// every reader (the built-in DCPSSubscription topic) and the last byte of a reader's GUID is its
// entity kind, which says whether its topic is keyed (DDSI-RTPS 9.3.1.2: 0x07 with a key, 0x04
// without): that is how the service sees them.
#pragma once

#include <string>
#include <unordered_map>
#include <vector>

#include "wire/dds.hpp"

namespace lanecast::wire {

struct KeylessReader {
  std::string reader;      // GUID, for the logs
  std::string type_name;   // the type it asked for
  std::string partitions;  // comma-separated, as it asked
};

// Whether a reader's partitions meet `ours` (DDS partition matching: names equal, or one side a
// wildcard pattern the other matches; no partitions = the default partition "").
bool partitions_meet(const std::vector<std::string>& theirs, const std::vector<std::string>& ours);

class KeylessIntentReaders {
 public:
  // Watches the readers of `topic_name` that could meet the service's `partitions`.
  KeylessIntentReaders(dds_entity_t participant, std::string topic_name,
                       std::vector<std::string> partitions);

  // Takes the discovery samples that arrived; forgets readers that have gone. Returns the keyless
  // readers seen for the first time.
  std::vector<KeylessReader> poll();
  std::size_t current() const { return readers_.size(); }

 private:
  std::string topic_name_;
  std::vector<std::string> partitions_;
  Entity reader_;  // of DCPSSubscription
  std::unordered_map<dds_instance_handle_t, KeylessReader> readers_;
};

}  // namespace lanecast::wire
