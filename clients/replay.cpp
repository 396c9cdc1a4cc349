#include "clients/replay.hpp"

#include <chrono>
#include <cmath>
#include <thread>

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

}  // namespace

core::Result<ReplayReport> replay_recording(const core::Recording& recording,
                                            const ReplayOptions& options,
                                            const std::function<void(int)>& progress) {
  if (!(options.speed >= 0.0) || options.speed > 10000.0) {
    return core::Status::invalid_argument("speed: expected 0 (max) or a factor up to 10000");
  }
  const int last = options.last_frame > 0 ? std::min(options.last_frame, recording.num_frames())
                                          : recording.num_frames();
  if (options.first_frame < 1 || options.first_frame > last) {
    return core::Status::invalid_argument("frames: expected 1 <= first <= last <= " +
                                          std::to_string(recording.num_frames()));
  }
  ReplayReport report;
  try {
    // Write batching: a frame goes out in few packets (flushed below).
    wire::Topics topics = wire::create_topics(options.domain_id, wire::kInputTopics, true);
    wire::Qos pq;
    pq.partitions(options.partitions);
    wire::Entity publisher(dds_create_publisher(topics.participant.get(), pq.get(), nullptr),
                           "create publisher");
    wire::Qos sq;
    wire::vehicle_state_writer_qos(sq, 0);  // KEEP_ALL: every frame reaches the service
    wire::Entity writer(
        dds_create_writer(publisher.get(), topics.vehicle_state.get(), sq.get(), nullptr),
        "create VehicleState writer");
    wire::Qos gq;
    wire::road_geometry_qos(gq);
    wire::Entity geometry_writer(
        dds_create_writer(publisher.get(), topics.road_geometry.get(), gq.get(), nullptr),
        "create RoadGeometry writer");

    lanecast_RoadGeometry geometry{};
    if (!wire::geometry_to_wire(options.segment_id, recording.meta, geometry)) {
      return core::Status::invalid_argument(
          "the recording has more than 8 lane markings per carriageway");
    }
    wire::check(dds_write(geometry_writer.get(), &geometry), "write RoadGeometry");
    dds_write_flush(geometry_writer.get());
    if (options.wait_for_reader_s > 0.0 &&
        !wait_for_match(writer.get(), options.wait_for_reader_s)) {
      return core::Status::failed_precondition(
          "no VehicleState subscriber matched within " + std::to_string(options.wait_for_reader_s) +
          " s (is lanecastd running on this domain and partition?)");
    }
    // Give the geometry time to arrive before the first state (it is TRANSIENT_LOCAL).
    std::this_thread::sleep_for(std::chrono::milliseconds(100));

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
    auto start = began;  // of the schedule; moved on by the time `progress` takes
    auto last_progress = start;
    lanecast_VehicleState state{};
    std::vector<std::uint32_t> ordered;
    for (int f = options.first_frame; f <= last; ++f) {
      if (options.speed > 0.0) {
        const auto due =
            start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
                        (f - options.first_frame) * period_s / options.speed));
        const auto now = Clock::now();
        if (due > now) {
          std::this_thread::sleep_until(due);
        } else {
          report.max_lag_s =
              std::max(report.max_lag_s, std::chrono::duration<double>(now - due).count());
        }
      }
      for (int id : ending[static_cast<std::size_t>(f - 1)]) {
        state = lanecast_VehicleState{};
        state.vehicle_id = id;
        dds_unregister_instance(writer.get(), &state);
      }
      // Vehicles new in this frame go first: the service closes a time step once every vehicle
      // it knows has reported, so one it does not know yet must already be there.
      ordered.clear();
      for (const std::uint32_t index : recording.frame_row_indexes(f)) {
        if (recording.track(recording.rows[index].id).initial_frame == f) ordered.push_back(index);
      }
      for (const std::uint32_t index : recording.frame_row_indexes(f)) {
        if (recording.track(recording.rows[index].id).initial_frame != f) ordered.push_back(index);
      }
      for (const std::uint32_t index : ordered) {
        const core::TrackRow& row = recording.rows[index];
        wire::sample_to_wire(
            wire::sample_from_track_row(recording, row,
                                        report.t0_ns + static_cast<std::int64_t>(f) * period_ns,
                                        options.segment_id),
            state);
        wire::check(dds_write(writer.get(), &state), "write VehicleState");
        ++report.samples;
      }
      dds_write_flush(writer.get());
      ++report.frames;
      if (progress && Clock::now() - last_progress > std::chrono::seconds(1)) {
        last_progress = Clock::now();
        progress(report.frames);
        // Not made up afterwards in a burst: the schedule resumes where it stood.
        start += Clock::now() - last_progress;
      }
    }
    for (int id : ending[static_cast<std::size_t>(last)]) {
      state = lanecast_VehicleState{};
      state.vehicle_id = id;
      dds_unregister_instance(writer.get(), &state);
    }
    dds_write_flush(writer.get());
    report.seconds = std::chrono::duration<double>(Clock::now() - began).count();
    report.samples_per_s = static_cast<double>(report.samples) / std::max(report.seconds, 1e-9);
    if (options.linger_s > 0.0) {
      dds_wait_for_acks(writer.get(), static_cast<dds_duration_t>(options.linger_s * 1e9));
    }
  } catch (const wire::DdsError& e) {
    return core::Status::io_error(std::string("DDS: ") + e.what());
  }
  return report;
}

}  // namespace lanecast::clients
