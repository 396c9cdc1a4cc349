// Which vehicle each VehicleState instance is, and when a vehicle whose writer unregistered or
// disposed it leaves: after the last of its queued states. In a backlog every one of them reports
// the instance as no longer alive, and a vehicle that left at the first came back as a new one at
// the next, its window lost. A take returns an instance's samples together; when a full take ends
// on a leaving instance's states, more may wait. The next take starts at the oldest instance that
// holds samples, which is then that one: the vehicle leaves unless the next take starts with it.
// (Waiting for the reader to drain instead held a step open, and the vehicles' histories
// overflowed, for as long as a backlog lasted.)
//
// The calls follow a take's samples in order; vehicles that leave are appended to `leaving`.
#pragma once

#include <cstddef>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include <dds/dds.h>

#include "service/session/session_manager.hpp"

namespace lanecast::service {

class InstanceLifecycle {
 public:
  // A take of samples begins; `first` is its first sample's instance.
  void begin_take(dds_instance_handle_t first, std::vector<std::int32_t>& leaving);
  // A sample without data: if its instance was disposed or unregistered, its vehicle leaves.
  // (Such samples do not carry the key reliably: the instance handle tells which vehicle it was.)
  void on_invalid(const dds_sample_info_t& info, std::vector<std::int32_t>& leaving);
  // A sample with data, before the session manager ingests it.
  void on_valid(const dds_sample_info_t& info, std::int32_t vehicle_id);
  // The same sample after it: `held`, whether the session manager holds the vehicle now (a
  // refused new id is forgotten: a flood of them would stay in the map for good); `more_follow`,
  // whether the take's next sample is of the same instance; `ends_full_take`, whether it is the
  // last of a take that filled its buffer.
  void after_ingest(const dds_sample_info_t& info, std::int32_t vehicle_id, bool held,
                    bool more_follow, bool ends_full_take, std::vector<std::int32_t>& leaving);
  // The reader is drained: a vehicle that waited for the next take leaves.
  void reader_drained(std::vector<std::int32_t>& leaving);
  // Forgets the instances of vehicles no longer held (evicted while their writers keep them
  // registered), once they outnumber the vehicles held by more than a little.
  template <typename Holds>
  void prune(std::size_t vehicles_held, Holds holds);
  std::size_t size() const { return vehicles_.size(); }

 private:
  static constexpr std::size_t kPruneSlack = 64;  // instances beyond the vehicles held
  struct Pending {
    dds_instance_handle_t instance = 0;
    std::int32_t vehicle_id = 0;
  };
  std::unordered_map<dds_instance_handle_t, std::int32_t> vehicles_;
  std::vector<Pending> pending_;  // leaving, cut short by a full take
};

template <typename Holds>
void InstanceLifecycle::prune(std::size_t vehicles_held, Holds holds) {
  if (vehicles_.size() <= vehicles_held + kPruneSlack) return;
  std::erase_if(vehicles_, [&holds](const auto& entry) { return !holds(entry.second); });
  shrink_if_sparse(vehicles_);
}

}  // namespace lanecast::service
