#include "service/ingestion/instance_lifecycle.hpp"

namespace lanecast::service {

void InstanceLifecycle::begin_take(dds_instance_handle_t first,
                                   std::vector<std::int32_t>& leaving) {
  for (const Pending& p : pending_) {
    if (p.instance != first) leaving.push_back(p.vehicle_id);
  }
  pending_.clear();  // one the take starts with: its states decide
}

void InstanceLifecycle::on_invalid(const dds_sample_info_t& info,
                                   std::vector<std::int32_t>& leaving) {
  if (info.instance_state == DDS_IST_ALIVE) return;
  const auto it = vehicles_.find(info.instance_handle);
  if (it == vehicles_.end()) return;
  leaving.push_back(it->second);
  vehicles_.erase(it);
}

void InstanceLifecycle::on_valid(const dds_sample_info_t& info, std::int32_t vehicle_id) {
  if (info.instance_state != DDS_IST_ALIVE) {
    // One of its last samples, the unregister folded in: ingested, then it leaves.
    vehicles_.erase(info.instance_handle);
  } else {
    vehicles_.try_emplace(info.instance_handle, vehicle_id);
  }
}

void InstanceLifecycle::after_ingest(const dds_sample_info_t& info, std::int32_t vehicle_id,
                                     bool held, bool more_follow, bool ends_full_take,
                                     std::vector<std::int32_t>& leaving) {
  if (!held) vehicles_.erase(info.instance_handle);
  if (info.instance_state == DDS_IST_ALIVE) return;
  if (ends_full_take) {
    pending_.push_back({info.instance_handle, vehicle_id});
  } else if (!more_follow) {
    leaving.push_back(vehicle_id);
  }
}

void InstanceLifecycle::reader_drained(std::vector<std::int32_t>& leaving) {
  for (const Pending& p : pending_) leaving.push_back(p.vehicle_id);
  pending_.clear();
}

}  // namespace lanecast::service
