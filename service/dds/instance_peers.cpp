#include "service/dds/instance_peers.hpp"

#include <algorithm>
#include <array>
#include <cstring>

#include "core/data/number_text.hpp"

namespace lanecast::wire {
namespace {

// The GUID of the participant of a matched writer, or "?".
std::string writer_participant(dds_entity_t reader, dds_instance_handle_t writer) {
  dds_builtintopic_endpoint_t* endpoint = dds_get_matched_publication_data(reader, writer);
  if (endpoint == nullptr) return "?";
  std::string text =
      core::hex_text(endpoint->participant_key.v, sizeof endpoint->participant_key.v);
  dds_builtintopic_free_endpoint(endpoint);
  return text;
}

}  // namespace

bool may_share_instance_name(int own_strength, int peer_strength) {
  return own_strength >= 0 && peer_strength >= 0 && own_strength != peer_strength;
}

InstancePeers::InstancePeers(dds_entity_t participant, dds_entity_t status_topic,
                             const std::vector<std::string>& partitions, std::string instance)
    : instance_(std::move(instance)) {
  Qos sub;
  sub.partitions(partitions);
  subscriber_ = Entity(dds_create_subscriber(participant, sub.get(), nullptr),
                       "create ServiceStatus subscriber");
  Qos q;
  status_qos(q);
  reader_ = Entity(dds_create_reader(subscriber_.get(), status_topic, q.get(), nullptr),
                   "create ServiceStatus reader");
  waitset_ = Entity(dds_create_waitset(participant), "create ServiceStatus waitset");
  check(dds_set_status_mask(reader_.get(), DDS_DATA_AVAILABLE_STATUS),
        "set ServiceStatus reader status mask");
  check(dds_waitset_attach(waitset_.get(), reader_.get(), 0), "attach ServiceStatus reader");
}

void InstancePeers::ignore_writer(dds_entity_t writer) {
  dds_instance_handle_t handle = 0;
  if (dds_get_instance_handle(writer, &handle) >= 0) own_writer_ = handle;
  peers_.erase(own_writer_);
}

std::vector<InstancePeer> InstancePeers::poll() {
  std::vector<InstancePeer> appeared;
  take_each<lanecast_ServiceStatus>(
      reader_.get(), [&](const lanecast_ServiceStatus* status, const dds_sample_info_t& info) {
        const dds_instance_handle_t writer = info.publication_handle;
        if (!info.valid_data || writer == own_writer_ ||
            std::strncmp(status->instance, instance_.c_str(), sizeof status->instance) != 0) {
          return;
        }
        InstancePeer peer;
        peer.writer = writer;
        peer.ownership_strength = status->ownership_strength;
        peer.model_name.assign(status->model_name,
                               strnlen(status->model_name, sizeof status->model_name));
        const auto [it, added] = peers_.try_emplace(writer, peer);
        if (added) {
          it->second.participant = writer_participant(reader_.get(), writer);
          appeared.push_back(it->second);
        } else {
          it->second.ownership_strength = peer.ownership_strength;
          it->second.model_name = std::move(peer.model_name);
        }
      });
  // A peer that stopped, or whose lease expired, is no longer matched.
  // (Every service on the partitions is matched: the count may exceed the first guess.)
  std::vector<dds_instance_handle_t> matched(16);
  dds_return_t count = 0;
  for (;;) {
    count = dds_get_matched_publications(reader_.get(), matched.data(), matched.size());
    if (count < 0 || static_cast<std::size_t>(count) <= matched.size()) break;
    matched.resize(static_cast<std::size_t>(count) + 16);
  }
  if (count >= 0) {
    matched.resize(static_cast<std::size_t>(count));
    std::erase_if(peers_, [&matched](const auto& entry) {
      return std::find(matched.begin(), matched.end(), entry.first) == matched.end();
    });
  }
  return appeared;
}

std::vector<InstancePeer> InstancePeers::wait_for_peers(std::chrono::milliseconds timeout) {
  const dds_time_t until = dds_time() + DDS_MSECS(timeout.count());
  std::vector<InstancePeer> seen = poll();
  while (seen.empty()) {
    const dds_time_t now = dds_time();
    if (now >= until) break;
    dds_waitset_wait(waitset_.get(), nullptr, 0, until - now);
    seen = poll();
  }
  return seen;
}

std::vector<InstancePeer> InstancePeers::current() const {
  std::vector<InstancePeer> out;
  out.reserve(peers_.size());
  for (const auto& [writer, peer] : peers_) out.push_back(peer);
  return out;
}

}  // namespace lanecast::wire
