// Test helper: subscribes to LaneChangeIntent (and ServiceStatus) on a partition and keeps
// everything it receives, taken on its own thread.
#pragma once

#include <atomic>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include "service/session/reject_reason.hpp"
#include "wire/topics.hpp"

namespace lanecast::testing {

struct ReceivedIntent {
  lanecast_LaneChangeIntent intent;
  std::int64_t received_wall_ns = 0;
  dds_instance_handle_t writer = 0;       // the publication that wrote it
  dds_instance_handle_t participant = 0;  // the participant (a lanecastd process) of that writer
};

// Writes VehicleState samples on a partition, as a source would (flushed per write: the service
// under test enables write batching process-wide).
class StateWriter {
 public:
  // depth: the writer's KEEP_LAST depth (0: KEEP_ALL), as wire::vehicle_state_writer_qos.
  StateWriter(int domain_id, const std::string& partition, int depth);
  bool wait_for_reader(double timeout_s);
  dds_return_t write(const wire::VehicleSample& sample);

 private:
  wire::Topics topics_;
  wire::Entity publisher_;
  wire::Entity writer_;
};

class IntentCollector {
 public:
  // requested_deadline_ns > 0 asks for a deadline (it must not be tighter than the offered one).
  IntentCollector(int domain_id, const std::string& partition,
                  std::int64_t requested_deadline_ns = 0, bool exclusive = false);
  ~IntentCollector();

  bool wait_for_writer(double timeout_s);
  // Waits until writers of `n` participants (lanecastd processes) are matched.
  bool wait_for_participants(std::size_t n, double timeout_s);
  // Waits until no intent has arrived for `quiet_s` (the ones in flight are in), at most
  // `timeout_s`.
  bool wait_until_quiet(double quiet_s, double timeout_s);
  std::vector<ReceivedIntent> intents();
  std::size_t count();
  // Waits until `n` intents arrived or `timeout_s` passed.
  bool wait_for(std::size_t n, double timeout_s);
  // Invalid samples seen (instances the service unregistered).
  std::size_t unregistered();
  std::vector<lanecast_ServiceStatus> statuses();
  std::uint32_t requested_incompatible();

 private:
  void run();
  wire::Topics topics_;
  wire::Entity subscriber_;
  wire::Entity reader_;
  wire::Entity status_reader_;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::vector<ReceivedIntent> intents_;
  std::map<dds_instance_handle_t, dds_instance_handle_t> participant_of_;  // collector thread only
  std::vector<lanecast_ServiceStatus> statuses_;
  std::size_t unregistered_ = 0;
  std::thread thread_;
};

}  // namespace lanecast::testing
