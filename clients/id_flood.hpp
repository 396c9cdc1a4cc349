// New vehicle ids that each send one state and fall silent, written beside the load generator's
// fleet into one of its segments: what a faulty or hostile source does to a service, for testing
// its budget of new ids (session.new_vehicles_per_s) under a fleet it must keep serving.
#pragma once

#include <cstdint>
#include <span>

#include "core/sim/simulator.hpp"
#include "wire/topics.hpp"

namespace lanecast::clients {

struct IdFloodOptions {
  double ids_per_s = 0.0;  // 0: no flood
  double start_s = 0.0;    // after the load generator's start
  double duration_s = 0.0;
};

class IdFlood {
 public:
  // Its own writer on `publisher` (the segment's partition), so the fleet's writer is untouched.
  IdFlood(const IdFloodOptions& options, dds_entity_t publisher, dds_entity_t topic);

  // The flood's share of one frame at `t_s`: new ids, each at its own source time spread over
  // the frame period after `frame_time_ns` (so each opens a time step of its own), with the
  // kinematics of the segment's vehicles in turn (plausible states in its lanes).
  void write_frame(double t_s, std::int64_t frame_time_ns, std::int64_t frame_period_ns,
                   std::uint32_t segment_id, std::span<const core::SimVehicle> vehicles);
  std::uint64_t sent() const { return sent_; }

 private:
  IdFloodOptions options_;
  wire::Entity writer_;
  double owed_ = 0.0;  // ids due but not yet written (a frame's share is fractional)
  std::uint64_t sent_ = 0;
};

}  // namespace lanecast::clients
