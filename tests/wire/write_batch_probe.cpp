// A VehicleState writer in a process of its own, for topics_test: writes 20 states, waits
// HOLD_MS, then flushes. With write batching the states leave the process only at the flush; a
// reader in another process sees them HOLD_MS after their source times.
//   write_batch_probe DOMAIN PARTITION BATCH(0|1) HOLD_MS
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

#include "wire/topics.hpp"

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: write_batch_probe DOMAIN PARTITION BATCH(0|1) HOLD_MS\n");
    return 2;
  }
  namespace wire = lanecast::wire;
  // Cyclone's default heartbeat interval (100 ms) over the configuration's (2 ms in the shipped
  // ones): a write that comes 0.8 of the interval after the previous one carries a heartbeat that
  // asks for acknowledgements and leaves at once, batching or not. At 2 ms a loaded machine that
  // preempts this loop for 1.6 ms would send a state early; this probe tests the batching alone.
  wire::set_heartbeat_interval_in_environment(100.0);
  try {
    const wire::Topics topics =
        wire::create_topics(std::stoi(argv[1]), wire::kInputTopics, std::string(argv[3]) == "1");
    wire::Qos pq;
    pq.partitions({argv[2]});
    const wire::Entity publisher(dds_create_publisher(topics.participant.get(), pq.get(), nullptr),
                                 "create publisher");
    wire::Qos wq;
    wire::vehicle_state_writer_qos(wq, 0);
    const wire::Entity writer(
        dds_create_writer(publisher.get(), topics.vehicle_state.get(), wq.get(), nullptr),
        "create writer");
    // Until the test's reader has matched (it is started first).
    for (int i = 0; i < 1000; ++i) {
      dds_publication_matched_status_t matched{};
      wire::check(dds_get_publication_matched_status(writer.get(), &matched), "matched status");
      if (matched.current_count > 0) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    for (int i = 0; i < 20; ++i) {
      lanecast_VehicleState state{};
      state.vehicle_id = i + 1;
      state.source_time_ns = dds_time();
      wire::check(dds_write_ts(writer.get(), &state, state.source_time_ns), "write");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(std::stoi(argv[4])));
    dds_write_flush(writer.get());
    wire::check(dds_wait_for_acks(writer.get(), DDS_SECS(10)), "wait for acknowledgements");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "write_batch_probe: %s\n", e.what());
    return 1;
  }
  return 0;
}
