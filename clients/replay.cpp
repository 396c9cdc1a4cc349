#include "clients/replay.hpp"

#include <chrono>
#include <cmath>
#include <thread>

#include "core/random.hpp"
#include "wire/conversions.hpp"
#include "wire/topics.hpp"

namespace lanecast::clients {

namespace {

using Clock = std::chrono::steady_clock;

// Waits until `writer` has matched a reader, or `timeout_s` passed.
bool wait_for_match(dds_entity_t writer, double timeout_s) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (Clock::now() < deadline) {
    dds_publication_matched_status_t st{};
    if (dds_get_publication_matched_status(writer, &st) >= 0 && st.current_count > 0) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

// The replay's writers: VehicleState (KEEP_ALL: every frame reaches the service) and the
// segment's RoadGeometry, with write batching (a frame goes out in few packets, flushed per frame).
struct ReplayEntities {
  wire::Topics topics;
  wire::Entity publisher;
  wire::Entity states;
  wire::Entity geometry;

  explicit ReplayEntities(const ReplayOptions& o)
      : topics(wire::create_topics(o.domain_id, wire::kInputTopics, true)) {
    wire::Qos pq;
    pq.partitions(o.partitions);
    publisher = wire::Entity(dds_create_publisher(topics.participant.get(), pq.get(), nullptr),
                             "create publisher");
    wire::Qos sq;
    wire::vehicle_state_writer_qos(sq, 0);
    states = wire::Entity(
        dds_create_writer(publisher.get(), topics.vehicle_state.get(), sq.get(), nullptr),
        "create VehicleState writer");
    wire::Qos gq;
    wire::road_geometry_qos(gq);
    geometry = wire::Entity(
        dds_create_writer(publisher.get(), topics.road_geometry.get(), gq.get(), nullptr),
        "create RoadGeometry writer");
  }
};

// Publishes the segment's lane markings; when asked to wait, until the service has matched and
// acknowledged them, so that they arrive before the first state (they are TRANSIENT_LOCAL for
// services that join later).
core::Status publish_geometry(const ReplayEntities& dds, const core::Recording& recording,
                              const ReplayOptions& options) {
  lanecast_RoadGeometry geometry{};
  if (!wire::geometry_to_wire(options.segment_id, recording.meta, geometry)) {
    return core::Status::invalid_argument(
        "the recording has more than 8 lane markings per carriageway");
  }
  wire::check(dds_write(dds.geometry.get(), &geometry), "write RoadGeometry");
  dds_write_flush(dds.geometry.get());
  if (options.wait_for_reader_s <= 0.0) return core::Status::ok();
  if (!wait_for_match(dds.states.get(), options.wait_for_reader_s) ||
      !wait_for_match(dds.geometry.get(), options.wait_for_reader_s)) {
    return core::Status::failed_precondition(
        "no VehicleState subscriber matched within " + std::to_string(options.wait_for_reader_s) +
        " s (is lanecastd running on this domain and partition?)");
  }
  dds_wait_for_acks(dds.geometry.get(), DDS_SECS(1));
  return core::Status::ok();
}

void unregister_vehicles(dds_entity_t writer, const std::vector<int>& ids) {
  for (int id : ids) {
    lanecast_VehicleState state{};
    state.vehicle_id = id;
    dds_unregister_instance(writer, &state);
  }
}

// Writes frame `f`'s states at `time_ns`: vehicles new in the frame first, since the service
// closes a time step once every vehicle it knows has reported, so one it does not know yet must
// already be there.
void write_frame(dds_entity_t writer, const core::Recording& recording, int f, std::int64_t time_ns,
                 const ReplayOptions& options, core::Rng& drops, ReplayReport& report) {
  const auto write = [&](std::uint32_t index) {
    lanecast_VehicleState state{};
    wire::sample_to_wire(
        wire::sample_from_track_row(recording, recording.rows[index], time_ns, options.segment_id),
        state);
    wire::check(dds_write(writer, &state), "write VehicleState");
    ++report.samples;
  };
  const auto is_new = [&](std::uint32_t index) {
    return recording.track(recording.rows[index].id).initial_frame == f;
  };
  for (const std::uint32_t index : recording.frame_row_indexes(f)) {
    if (is_new(index)) write(index);
  }
  // A lost state (ReplayOptions::drop_share) is never a vehicle's first.
  const auto lost = [&] {
    const bool drop = options.drop_share > 0.0 && drops.uniform() < options.drop_share;
    if (drop) ++report.dropped;
    return drop;
  };
  for (const std::uint32_t index : recording.frame_row_indexes(f)) {
    if (!is_new(index) && !lost()) write(index);
  }
  dds_write_flush(writer);
}

// Keeps frames on the recording's schedule at `speed` (0: as fast as possible), noting how far
// behind it fell; time taken out (by a progress callback) moves the schedule on instead of being
// made up in a burst.
class FramePacer {
 public:
  FramePacer(double period_s, double speed) : period_s_(period_s), speed_(speed) {}
  void wait_for(int frames_done, double& max_lag_s) const {
    if (speed_ <= 0.0) return;
    const auto due = start_ + std::chrono::duration_cast<Clock::duration>(
                                  std::chrono::duration<double>(frames_done * period_s_ / speed_));
    const auto now = Clock::now();
    if (due > now) {
      std::this_thread::sleep_until(due);
    } else {
      max_lag_s = std::max(max_lag_s, std::chrono::duration<double>(now - due).count());
    }
  }
  void pause(Clock::duration taken) { start_ += taken; }

 private:
  double period_s_;
  double speed_;
  Clock::time_point start_ = Clock::now();
};

}  // namespace

core::Result<ReplayReport> replay_recording(const core::Recording& recording,
                                            const ReplayOptions& options,
                                            const std::function<void(int)>& progress) {
  if (!(options.speed >= 0.0) || options.speed > 10000.0) {
    return core::Status::invalid_argument("speed: expected 0 (max) or a factor up to 10000");
  }
  if (!(options.drop_share >= 0.0 && options.drop_share <= 0.5)) {
    return core::Status::invalid_argument("drop share: expected a share in 0..0.5");
  }
  const int last = options.last_frame > 0 ? std::min(options.last_frame, recording.num_frames())
                                          : recording.num_frames();
  if (options.first_frame < 1 || options.first_frame > last) {
    return core::Status::invalid_argument("frames: expected 1 <= first <= last <= " +
                                          std::to_string(recording.num_frames()));
  }
  ReplayReport report;
  try {
    const ReplayEntities dds(options);
    if (core::Status s = publish_geometry(dds, recording, options); !s.is_ok()) return s;
    const double period_s = 1.0 / recording.meta.frame_rate;
    const auto period_ns = static_cast<std::int64_t>(std::llround(1e9 * period_s));
    report.t0_ns = dds_time();
    // Vehicles whose track ends at frame f are unregistered before frame f + 1.
    std::vector<std::vector<int>> ending(static_cast<std::size_t>(recording.num_frames()) + 2);
    for (const core::TrackMeta& t : recording.tracks) {
      if (t.final_frame >= options.first_frame && t.initial_frame <= last) {
        ending[static_cast<std::size_t>(std::min(t.final_frame, last))].push_back(t.id);
        ++report.vehicles;
      }
    }
    const auto began = Clock::now();
    FramePacer pacer(period_s, options.speed);
    core::Rng drops(options.drop_seed);
    auto last_progress = began;
    for (int f = options.first_frame; f <= last; ++f) {
      pacer.wait_for(f - options.first_frame, report.max_lag_s);
      unregister_vehicles(dds.states.get(), ending[static_cast<std::size_t>(f - 1)]);
      write_frame(dds.states.get(), recording, f, report.t0_ns + f * period_ns, options, drops,
                  report);
      ++report.frames;
      if (progress && Clock::now() - last_progress > std::chrono::seconds(1)) {
        last_progress = Clock::now();
        progress(report.frames);
        pacer.pause(Clock::now() - last_progress);
      }
    }
    unregister_vehicles(dds.states.get(), ending[static_cast<std::size_t>(last)]);
    dds_write_flush(dds.states.get());
    report.seconds = std::chrono::duration<double>(Clock::now() - began).count();
    report.samples_per_s = static_cast<double>(report.samples) / std::max(report.seconds, 1e-9);
    if (options.linger_s > 0.0) {
      dds_wait_for_acks(dds.states.get(), static_cast<dds_duration_t>(options.linger_s * 1e9));
    }
  } catch (const wire::DdsError& e) {
    return core::Status::io_error(std::string("DDS: ") + e.what());
  }
  return report;
}

}  // namespace lanecast::clients
