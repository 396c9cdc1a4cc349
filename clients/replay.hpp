// Publishes a highD-format recording (real or simulated) as VehicleState samples, frame by frame,
// with the recording's lane markings as RoadGeometry. highD's top-left box corners become box
// centres; a vehicle's instance is unregistered right after its last frame, so a service forgets
// it at once, as it leaves the drone's view. Within a frame, vehicles that first appear in it are
// written first (the service closes a time step when every vehicle it knows has reported: one
// it does not know yet must already be there for the step to equal the recording's frame).
//
// Source times are the recording's time axis anchored at the wall clock of the replay's start
// (t0 + frame / frame_rate), whatever the speed: a model sees frames 40 ms apart at 10x too. The
// DDS source timestamp of each write is the wall clock of the write, so a client can measure the
// latency from it (LaneChangeIntent.state_written_ns).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "core/data/recording.hpp"
#include "core/status.hpp"

namespace lanecast::clients {

struct ReplayOptions {
  double speed = 1.0;  // 0: as fast as the service takes it (reliable, KEEP_ALL)
  int domain_id = -1;
  std::vector<std::string> partitions;
  std::uint32_t segment_id = 1;
  double wait_for_reader_s = 10.0;  // for a matching VehicleState reader before frame 1
  double linger_s = 0.5;            // after the last frame, so reliable delivery completes
  int first_frame = 1;
  int last_frame = 0;  // 0: to the end
  // Share of states not written, drawn per state from `drop_seed` (a lossy source, to test how a
  // service bears it); a vehicle's first state is always written, so that it is known.
  double drop_share = 0.0;
  std::uint64_t drop_seed = 1;
};

struct ReplayReport {
  int frames = 0;
  std::uint64_t samples = 0;
  std::uint64_t dropped = 0;  // states not written (ReplayOptions::drop_share)
  std::uint64_t vehicles = 0;
  double seconds = 0.0;
  double samples_per_s = 0.0;
  std::int64_t t0_ns = 0;  // source time of frame 0
  double max_lag_s = 0.0;  // how far behind the schedule the replay fell at worst
};

// `progress` (optional) is called about once a second with the frames done so far. The time it
// takes pauses the replay: the schedule resumes where it stood (source times stay those of the
// recording's frames, t0_ns + frame x period), rather than catching up in a burst.
core::Result<ReplayReport> replay_recording(const core::Recording& recording,
                                            const ReplayOptions& options,
                                            const std::function<void(int)>& progress = {});

}  // namespace lanecast::clients
