#include "service/dds/keyless_readers.hpp"

#include <fnmatch.h>

#include "core/data/number_text.hpp"

namespace lanecast::wire {
namespace {

// DDSI-RTPS 9.3.1.2: the entity kind of a user-defined reader whose topic has no key.
constexpr std::uint8_t kReaderWithoutKey = 0x04;

std::vector<std::string> partitions_of(const dds_qos_t* qos) {
  std::vector<std::string> names;
  uint32_t n = 0;
  char** ps = nullptr;
  if (qos != nullptr && dds_qget_partition(qos, &n, &ps)) {
    for (uint32_t i = 0; i < n; ++i) {
      names.emplace_back(ps[i]);
      dds_free(ps[i]);
    }
    dds_free(ps);
  }
  if (names.empty()) names.emplace_back();  // the default partition
  return names;
}

bool partition_matches(const std::string& a, const std::string& b) {
  return a == b || fnmatch(a.c_str(), b.c_str(), 0) == 0 || fnmatch(b.c_str(), a.c_str(), 0) == 0;
}

std::string joined(const std::vector<std::string>& names) {
  std::string text;
  for (const std::string& n : names) text += (text.empty() ? "" : ",") + n;
  return text;
}

}  // namespace

bool partitions_meet(const std::vector<std::string>& theirs, const std::vector<std::string>& ours) {
  const std::vector<std::string> mine = ours.empty() ? std::vector<std::string>{""} : ours;
  const std::vector<std::string> other = theirs.empty() ? std::vector<std::string>{""} : theirs;
  for (const std::string& a : other) {
    for (const std::string& b : mine) {
      if (partition_matches(a, b)) return true;
    }
  }
  return false;
}

KeylessIntentReaders::KeylessIntentReaders(dds_entity_t participant, std::string topic_name,
                                           std::vector<std::string> partitions)
    : topic_name_(std::move(topic_name)), partitions_(std::move(partitions)) {
  reader_ =
      Entity(dds_create_reader(participant, DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION, nullptr, nullptr),
             "create DCPSSubscription reader");
}

std::vector<KeylessReader> KeylessIntentReaders::poll() {
  std::vector<KeylessReader> appeared;
  take_each<dds_builtintopic_endpoint_t>(
      reader_.get(),
      [&](const dds_builtintopic_endpoint_t* endpoint, const dds_sample_info_t& info) {
        const dds_instance_handle_t handle = info.instance_handle;
        if (info.instance_state != DDS_IST_ALIVE) {
          readers_.erase(handle);
          return;
        }
        if (!info.valid_data || endpoint->topic_name == nullptr ||
            topic_name_ != endpoint->topic_name || endpoint->key.v[15] != kReaderWithoutKey) {
          return;
        }
        const std::vector<std::string> theirs = partitions_of(endpoint->qos);
        if (!partitions_meet(theirs, partitions_) || readers_.count(handle) != 0) return;
        KeylessReader r{core::hex_text(endpoint->key.v, sizeof endpoint->key.v),
                        endpoint->type_name != nullptr ? endpoint->type_name : "?", joined(theirs)};
        appeared.push_back(r);
        readers_.emplace(handle, std::move(r));
      });
  return appeared;
}

}  // namespace lanecast::wire
