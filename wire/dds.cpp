#include "wire/dds.hpp"

#include "core/data/number_text.hpp"

namespace lanecast::wire {

DdsError::DdsError(const std::string& what, dds_return_t code)
    : std::runtime_error(what + ": " + error_text(code)), code_(code) {}

std::string error_text(dds_return_t rc) { return dds_strretcode(rc < 0 ? -rc : rc); }

dds_return_t check(dds_return_t rc, const char* what) {
  if (rc < 0) throw DdsError(what, rc);
  return rc;
}

void Entity::reset() {
  if (handle_ > 0) dds_delete(handle_);  // fails harmlessly when a parent already deleted it
  handle_ = 0;
}

Qos& Qos::reliable(dds_duration_t max_blocking) {
  dds_qset_reliability(qos_, DDS_RELIABILITY_RELIABLE, max_blocking);
  return *this;
}
Qos& Qos::best_effort() {
  dds_qset_reliability(qos_, DDS_RELIABILITY_BEST_EFFORT, 0);
  return *this;
}
Qos& Qos::keep_last(int depth) {
  dds_qset_history(qos_, DDS_HISTORY_KEEP_LAST, depth);
  return *this;
}
Qos& Qos::keep_all() {
  dds_qset_history(qos_, DDS_HISTORY_KEEP_ALL, 0);
  return *this;
}
Qos& Qos::transient_local() {
  dds_qset_durability(qos_, DDS_DURABILITY_TRANSIENT_LOCAL);
  return *this;
}
Qos& Qos::deadline(dds_duration_t period) {
  dds_qset_deadline(qos_, period);
  return *this;
}
Qos& Qos::liveliness_automatic(dds_duration_t lease) {
  dds_qset_liveliness(qos_, DDS_LIVELINESS_AUTOMATIC, lease);
  return *this;
}
Qos& Qos::lifespan(dds_duration_t duration) {
  dds_qset_lifespan(qos_, duration);
  return *this;
}
Qos& Qos::exclusive_ownership(int strength) {
  dds_qset_ownership(qos_, DDS_OWNERSHIP_EXCLUSIVE);
  dds_qset_ownership_strength(qos_, strength);
  return *this;
}
Qos& Qos::partitions(const std::vector<std::string>& names) {
  std::vector<const char*> pointers;
  pointers.reserve(names.size());
  for (const std::string& n : names) pointers.push_back(n.c_str());
  dds_qset_partition(qos_, static_cast<uint32_t>(pointers.size()), pointers.data());
  return *this;
}

std::string guid_text(dds_entity_t entity) {
  dds_guid_t guid{};
  if (dds_get_guid(entity, &guid) < 0) return "?";
  return core::hex_text(guid.v, sizeof(guid.v));
}

bool wait_for_reader(dds_entity_t writer, std::chrono::nanoseconds timeout) {
  const auto matched = [writer] {
    dds_publication_matched_status_t st{};
    return dds_get_publication_matched_status(writer, &st) >= 0 && st.current_count > 0;
  };
  if (matched()) return true;
  const dds_entity_t participant = dds_get_participant(writer);
  Entity waitset(dds_create_waitset(participant), "create waitset");
  uint32_t mask = 0;
  check(dds_get_status_mask(writer, &mask), "get writer status mask");
  check(dds_set_status_mask(writer, mask | DDS_PUBLICATION_MATCHED_STATUS),
        "set writer status mask");
  check(dds_waitset_attach(waitset.get(), writer, 0), "attach writer");
  const dds_time_t end = dds_time() + timeout.count();
  bool found = matched();  // a match between the first look and the attach
  while (!found && dds_time() < end) {
    dds_waitset_wait_until(waitset.get(), nullptr, 0, end);
    found = matched();  // reading the status resets it, so the next wait blocks again
  }
  dds_waitset_detach(waitset.get(), writer);
  dds_set_status_mask(writer, mask);
  return found;
}

}  // namespace lanecast::wire
