#include "clients/loadgen.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "clients/id_flood.hpp"
#include "clients/latency_histogram.hpp"
#include "clients/loadgen_fleet.hpp"
#include "clients/loadgen_receiver.hpp"
#include "wire/topics.hpp"

namespace lanecast::clients {

namespace {

using Clock = std::chrono::steady_clock;

constexpr std::int64_t kFramePeriodNs = 40'000'000;  // the simulator's and the models' 25 Hz
// After the fleet leaves, the intents of its last frames still come within the deadline, and a
// ServiceStatus within its period (lanecastd's default 1 s) brings the service's final counters.
constexpr double kStatusWait_s = 1.2;

core::Status validate(const LoadgenOptions& o) {
  if (o.vehicles < 1 || o.vehicles > 200'000) {
    return core::Status::invalid_argument("vehicles: expected 1..200000");
  }
  if (!(o.rate_hz >= 1.0 && o.rate_hz <= 1000.0)) {
    return core::Status::invalid_argument("rate: expected 1..1000 Hz");
  }
  if (!(o.duration_s > 0.0 && o.duration_s <= 86400.0)) {
    return core::Status::invalid_argument("duration: expected 0..86400 s");
  }
  if (!(o.warmup_s >= 0.0 && o.warmup_s < o.duration_s)) {
    return core::Status::invalid_argument("warmup: expected 0 <= warmup < duration");
  }
  if (o.partitions < 1 || o.partitions > 200) {
    return core::Status::invalid_argument("partitions: expected 1..200");
  }
  if (!(o.segment_length_m >= 1000.0 && o.segment_length_m <= 20000.0)) {
    return core::Status::invalid_argument("segment length: expected 1000..20000 m");
  }
  if (!(o.deadline_ms > 0.0)) return core::Status::invalid_argument("deadline: expected > 0 ms");
  if (o.take_coalesce_us < 0 || o.take_coalesce_us > 10000) {
    return core::Status::invalid_argument("take coalesce: expected 0..10000 us");
  }
  if (!(o.reidentify_s == 0.0 || o.reidentify_s >= 0.5)) {
    return core::Status::invalid_argument(
        "reidentify: expected 0 or >= 0.5 s (an id must live long enough for a window)");
  }
  if (!(o.flood.ids_per_s >= 0.0 && o.flood.ids_per_s <= 1e6)) {
    return core::Status::invalid_argument("flood: expected 0..1000000 ids per second");
  }
  if (!(o.flood.start_s >= 0.0 && o.flood.duration_s >= 0.0)) {
    return core::Status::invalid_argument("flood start and duration: expected >= 0 s");
  }
  if (!(o.ramp_s >= 0.0 && o.ramp_s < o.duration_s)) {
    return core::Status::invalid_argument("ramp: expected 0 <= ramp < duration");
  }
  return core::Status::ok();
}

}  // namespace

nlohmann::json LoadgenReport::to_json() const {
  nlohmann::json timeline_json = nlohmann::json::array();
  for (const LoadgenSecond& s : timeline) {
    timeline_json.push_back({{"t_s", s.t_s},
                             {"sent_per_s", s.sent_per_s},
                             {"intents_per_s", s.intents_per_s},
                             {"p50_ms", s.p50_ms},
                             {"p99_ms", s.p99_ms},
                             {"service_p99_ms", s.service_p99_ms},
                             {"transit_p99_ms", s.transit_p99_ms},
                             {"publish_lag_ms", s.publish_lag_ms},
                             {"vehicles", s.vehicles}});
  }
  return {
      {"segments", segments},
      {"mean_vehicles", mean_vehicles},
      {"distinct_vehicles", distinct_vehicles},
      {"sent", sent},
      {"expected", expected},
      {"predicted", predicted},
      {"late", late},
      {"lost", lost},
      {"out_of_order", out_of_order},
      {"duplicates", duplicates},
      {"flood_sent", flood_sent},
      {"seconds", seconds},
      {"start_unix_s", start_unix_s},
      {"achieved_rate", achieved_rate},
      {"latency_ms",
       {{"p50", p50_ms}, {"p90", p90_ms}, {"p99", p99_ms}, {"p99.9", p999_ms}, {"max", max_ms}}},
      {"publish_lag_max_ms", publish_lag_max_ms},
      {"service_deadline_missed", service_deadline_missed},
      {"service_superseded", service_superseded},
      {"service_status", service_status},
      {"timeline", timeline_json}};
}

namespace {

// The load generator's DDS entities: per partition a publisher with a VehicleState and a
// RoadGeometry writer; one subscriber on every partition for the intents and statuses.
struct LoadgenEntities {
  explicit LoadgenEntities(const LoadgenOptions& options)
      // Write batching: a segment's frame goes out in few packets (flushed per frame).
      : topics(wire::create_topics(options.domain_id, wire::kAllTopics, true)) {
    const dds_entity_t participant = topics.participant.get();
    if (options.partitions == 1 && options.partition_prefix.empty()) {
      names.emplace_back();
    } else {
      for (int i = 0; i < options.partitions; ++i) {
        names.push_back(options.partition_prefix + "-" + std::to_string(i));
      }
    }
    for (const std::string& name : names) add_partition(participant, name);
    wire::Qos sq;
    sq.partitions(names);
    subscriber = wire::Entity(dds_create_subscriber(participant, sq.get(), nullptr), "subscriber");
    wire::Qos iq;
    wire::intent_reader_qos(iq, 4, 0);
    intent_reader =
        wire::Entity(dds_create_reader(subscriber.get(), topics.intent.get(), iq.get(), nullptr),
                     "intent reader");
    wire::Qos stq;
    wire::status_qos(stq);
    status_reader =
        wire::Entity(dds_create_reader(subscriber.get(), topics.status.get(), stq.get(), nullptr),
                     "status reader");
  }
  void add_partition(dds_entity_t participant, const std::string& name) {
    wire::Qos pq;
    pq.partitions({name});
    publishers.emplace_back(dds_create_publisher(participant, pq.get(), nullptr), "publisher");
    wire::Qos wq;
    wire::vehicle_state_writer_qos(wq, 1);
    writers.emplace_back(
        dds_create_writer(publishers.back().get(), topics.vehicle_state.get(), wq.get(), nullptr),
        "VehicleState writer");
    state_writers.push_back(writers.back().get());
    wire::Qos gq;
    wire::road_geometry_qos(gq);
    geometry_writers.emplace_back(
        dds_create_writer(publishers.back().get(), topics.road_geometry.get(), gq.get(), nullptr),
        "RoadGeometry writer");
    geometry_handles.push_back(geometry_writers.back().get());
  }
  // A service on every partition.
  core::Status wait_for_service(double seconds) const {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    for (std::size_t p = 0; p < writers.size(); ++p) {
      const auto left = std::chrono::duration_cast<std::chrono::nanoseconds>(
          end - std::chrono::steady_clock::now());
      if (!wire::wait_for_reader(writers[p].get(), std::max(left, std::chrono::nanoseconds(0)))) {
        return core::Status::failed_precondition("no VehicleState subscriber on partition '" +
                                                 names[p] + "' within " + std::to_string(seconds) +
                                                 " s (is lanecastd serving it?)");
      }
    }
    return core::Status::ok();
  }

  wire::Topics topics;
  std::vector<std::string> names;
  std::vector<wire::Entity> publishers;
  std::vector<wire::Entity> writers;
  std::vector<wire::Entity> geometry_writers;
  std::vector<dds_entity_t> state_writers;
  std::vector<dds_entity_t> geometry_handles;
  wire::Entity subscriber;
  wire::Entity intent_reader;
  wire::Entity status_reader;
};

// One run: frames published on schedule, the timeline reported second by second, the report.
class LoadgenRun {
 public:
  LoadgenRun(const LoadgenOptions& options, LoadgenEntities& dds, LoadgenFleet& fleet,
             LoadgenReceiver& receiver, IdFlood& flood,
             const std::function<void(const LoadgenSecond&)>& on_second)
      : options_(options),
        dds_(dds),
        fleet_(fleet),
        receiver_(receiver),
        flood_(flood),
        on_second_(on_second),
        period_s_(1.0 / options.rate_hz),
        total_frames_(static_cast<std::int64_t>(std::ceil(options.duration_s * options.rate_hz))),
        warm_frames_(static_cast<std::int64_t>(std::ceil(options.warmup_s * options.rate_hz))) {}

  LoadgenReport run() {
    report_.segments = static_cast<int>(fleet_.num_segments());
    start_ = Clock::now();
    report_.start_unix_s =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    receiver_.measure(warm_frames_ + 1, total_frames_, start_);
    for (std::int64_t f = 1; f <= total_frames_; ++f) frame(f);
    report_.seconds =
        std::chrono::duration<double>(Clock::now() - start_).count() - options_.warmup_s;
    fleet_.leave(dds_.state_writers);
    wait_for_last_intents();
    receiver_.stop();
    return finish();
  }

 private:
  void frame(std::int64_t f) {
    const double t_s = static_cast<double>(f - 1) * period_s_;
    const int second = static_cast<int>(t_s);
    const bool measured = f > warm_frames_;
    if (f == warm_frames_ + 1) {
      // The service's counters are totals since it started: the report gives their increase
      // over the measured period (to a status period, ~1 s, at either end).
      at_start_ = receiver_.totals();
    }
    const std::uint64_t sent_before = fleet_.sent();
    int vehicles = 0;
    const auto segments = static_cast<double>(fleet_.num_segments());
    for (std::size_t k = 0; k < fleet_.num_segments(); ++k) {
      // Segments publish at evenly spread phases of the frame period, as independent sources
      // do; a segment's vehicles share their frame's source time.
      const double phase = static_cast<double>(k) / segments;
      pace(f, phase, second);
      if (t_s < fleet_.start_s(k)) continue;
      const std::int64_t source_time_ns =
          t0_ns_ + f * kFramePeriodNs +
          static_cast<std::int64_t>(phase * static_cast<double>(kFramePeriodNs));
      vehicles += fleet_.publish_frame(k, f, t_s, source_time_ns, measured,
                                       dds_.state_writers[fleet_.partition(k)]);
      if (k == 0) {
        flood_.write_frame(t_s, source_time_ns, kFramePeriodNs, fleet_.segment_id(k),
                           fleet_.vehicles(k));
      }
    }
    sent_per_second_[second] += fleet_.sent() - sent_before;
    vehicles_per_second_[second] = vehicles;
    if (measured) {
      vehicle_frames_ += vehicles;
      ++measured_frames_;
    }
    if (on_second_ && second != last_reported_second_ && second > 0) {
      last_reported_second_ = second;
      on_second_(second_of(second - 1));
    }
  }

  // Sleeps until the segment at `phase` of frame f is due; when late, records by how much.
  void pace(std::int64_t f, double phase, int second) {
    const auto due =
        start_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
                     (static_cast<double>(f - 1) + phase) * period_s_));
    const auto now = Clock::now();
    if (due > now) {
      std::this_thread::sleep_until(due);
      return;
    }
    const double lag_ms = std::chrono::duration<double, std::milli>(now - due).count();
    report_.publish_lag_max_ms = std::max(report_.publish_lag_max_ms, lag_ms);
    double& lag_this_second = publish_lag_per_second_[second];
    lag_this_second = std::max(lag_this_second, lag_ms);
  }

  // Every expected intent in (or the deadline passed), then the service's next status.
  void wait_for_last_intents() {
    const std::uint64_t expected = fleet_.expected();
    receiver_.wait_until(
        [expected](const LoadgenReceiver::Totals& t) { return t.predicted + t.late >= expected; },
        std::chrono::duration<double, std::milli>(options_.deadline_ms));
    const std::uint64_t statuses = receiver_.totals().statuses;
    receiver_.wait_until(
        [statuses](const LoadgenReceiver::Totals& t) { return t.statuses > statuses; },
        std::chrono::duration<double>(kStatusWait_s));
  }

  LoadgenSecond second_of(int s) const {
    const LoadgenReceiver::Second received = receiver_.second(s);
    const auto value = [s](const auto& map) {
      const auto it = map.find(s);
      return it == map.end() ? typename std::decay_t<decltype(map)>::mapped_type{} : it->second;
    };
    LoadgenSecond line;
    line.t_s = s;
    line.sent_per_s = static_cast<double>(value(sent_per_second_));
    line.intents_per_s = static_cast<double>(received.intents);
    line.p50_ms = received.p50_ms;
    line.p99_ms = received.p99_ms;
    line.transit_p99_ms = received.transit_p99_ms;
    line.service_p99_ms = received.service_p99_ms;
    line.publish_lag_ms = value(publish_lag_per_second_);
    line.vehicles = value(vehicles_per_second_);
    return line;
  }

  LoadgenReport finish() {
    const LoadgenReceiver::Totals t = receiver_.totals();
    const LatencyHistogram latency = receiver_.latency();
    report_.sent = fleet_.sent();
    report_.expected = fleet_.expected();
    report_.distinct_vehicles = fleet_.distinct();
    report_.predicted = t.predicted;
    report_.late = t.late;
    report_.lost = report_.expected > t.predicted ? report_.expected - t.predicted : 0;
    report_.out_of_order = t.out_of_order;
    report_.duplicates = t.duplicates;
    report_.flood_sent = flood_.sent();
    report_.mean_vehicles =
        measured_frames_ > 0 ? vehicle_frames_ / static_cast<double>(measured_frames_) : 0.0;
    report_.achieved_rate =
        static_cast<double>(report_.predicted) / std::max(report_.seconds, 1e-9);
    report_.p50_ms = latency.quantile_ms(0.5);
    report_.p90_ms = latency.quantile_ms(0.9);
    report_.p99_ms = latency.quantile_ms(0.99);
    report_.p999_ms = latency.quantile_ms(0.999);
    report_.max_ms = latency.max_ms();
    report_.service_status = t.last_status;
    const auto increase = [](std::uint64_t end, std::uint64_t begin) {
      return end > begin ? end - begin : 0;  // a restarted service counts from 0 again
    };
    report_.service_deadline_missed =
        increase(t.status_deadline_missed, at_start_.status_deadline_missed);
    report_.service_superseded = increase(t.status_superseded, at_start_.status_superseded);
    for (const int s : receiver_.seconds_received()) {
      if (s >= static_cast<int>(options_.warmup_s)) report_.timeline.push_back(second_of(s));
    }
    return report_;
  }

  const LoadgenOptions& options_;
  LoadgenEntities& dds_;
  LoadgenFleet& fleet_;
  LoadgenReceiver& receiver_;
  IdFlood& flood_;
  const std::function<void(const LoadgenSecond&)>& on_second_;
  const double period_s_;
  const std::int64_t total_frames_;
  const std::int64_t warm_frames_;
  const std::int64_t t0_ns_ = dds_time();
  Clock::time_point start_;
  LoadgenReport report_;
  LoadgenReceiver::Totals at_start_;
  std::map<int, std::uint64_t> sent_per_second_;
  std::map<int, int> vehicles_per_second_;
  std::map<int, double> publish_lag_per_second_;
  double vehicle_frames_ = 0.0;
  std::int64_t measured_frames_ = 0;
  int last_reported_second_ = -1;
};

}  // namespace

core::Result<LoadgenReport> run_loadgen(
    const LoadgenOptions& options, const std::function<void(const LoadgenSecond&)>& on_second) {
  LANECAST_RETURN_IF_ERROR(validate(options));
  try {
    LoadgenEntities dds(options);
    IdFlood flood(options.flood, dds.publishers.front().get(), dds.topics.vehicle_state.get());
    LANECAST_RETURN_IF_ERROR(dds.wait_for_service(options.wait_for_service_s));
    core::Result<LoadgenFleet> fleet = LoadgenFleet::create(options, dds.writers.size());
    if (!fleet) return fleet.status();
    fleet->publish_geometry(dds.geometry_handles);
    // The geometry before the states: the service validates lanes against it.
    for (const dds_entity_t w : dds.geometry_handles) dds_wait_for_acks(w, DDS_SECS(2));
    LoadgenReceiver receiver(dds.intent_reader.get(), dds.status_reader.get(),
                             dds.topics.participant.get(), options);
    return LoadgenRun(options, dds, *fleet, receiver, flood, on_second).run();
  } catch (const wire::DdsError& e) {
    return core::Status::io_error(std::string("DDS: ") + e.what());
  }
}

}  // namespace lanecast::clients
