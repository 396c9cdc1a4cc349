#include "clients/loadgen.hpp"

#include <pthread.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <iterator>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <unordered_map>

#include "clients/latency_histogram.hpp"
#include "core/sim/simulator.hpp"
#include "wire/conversions.hpp"
#include "wire/topics.hpp"

namespace lanecast::clients {

namespace {

using Clock = std::chrono::steady_clock;

constexpr std::int64_t kFramePeriodNs = 40'000'000;  // the simulator's and the models' 25 Hz
constexpr std::int32_t kIdsPerSegment = 10'000'000;  // vehicle id = (segment + 1) * this + sim id
// With reidentify_s: id = (segment + 1) * kIdsPerSegment + epoch * kSimIdSpan + sim id mod span.
constexpr std::int32_t kSimIdSpan = 10'000;

struct Segment {
  std::unique_ptr<core::Simulator> sim;
  std::size_t partition = 0;
  std::uint32_t segment_id = 0;
  double start_s = 0.0;                   // wall time after the start at which it begins publishing
  std::vector<std::int32_t> present;      // ids published in the last frame, ascending
  std::vector<std::int32_t> seen_now;     // ids of the simulator's vehicles now, in its order
  std::vector<std::int32_t> seen_sorted;  // the same, ascending
  std::vector<std::int32_t> left;
  // Which of the segment's ids (less its base) have been published: one bit each, so that a
  // soak's millions of ids cost the sender a bit test per state, not a hash set's growth.
  std::vector<bool> ids_seen;
};

// What the receiving side keeps per ego.
struct EgoSeen {
  std::int64_t last_frame = -1;
};

// The receiver: takes intents and statuses on its own thread.
class Receiver {
 public:
  Receiver(dds_entity_t intent_reader, dds_entity_t status_reader, dds_entity_t participant,
           const LoadgenOptions& options)
      : intents_(intent_reader), statuses_(status_reader), options_(options) {
    waitset_ = wire::Entity(dds_create_waitset(participant), "create waitset");
    guard_ = wire::Entity(dds_create_guardcondition(participant), "create guard");
    wire::check(dds_waitset_attach(waitset_.get(), guard_.get(), 0), "attach guard");
    wire::check(dds_set_status_mask(intents_, DDS_DATA_AVAILABLE_STATUS), "status mask");
    wire::check(dds_waitset_attach(waitset_.get(), intents_, 1), "attach intents");
    thread_ = std::thread([this] {
      pthread_setname_np(pthread_self(), "lg-receive");  // as top -H and perf show it
      run();
    });
  }
  ~Receiver() { stop(); }
  void stop() {
    if (!thread_.joinable()) return;
    stop_.store(true);
    dds_set_guardcondition(guard_.get(), true);
    thread_.join();
  }
  // The measured frame range: intents for frames in it count.
  void set_window(std::int64_t first, std::int64_t last) {
    first_frame_.store(first);
    last_frame_.store(last);
  }
  void set_start(Clock::time_point start) {
    std::lock_guard lock(mutex_);
    start_ = start;
  }

  // One second of receipts (by the time they came), as the timeline reports it.
  struct ReceivedSecond {
    std::uint64_t intents = 0;
    double p50_ms = 0.0;
    double p99_ms = 0.0;
    double transit_p99_ms = 0.0;
    double service_p99_ms = 0.0;  // the highest p99 a ServiceStatus reported
  };
  // Second s's figures as far as they have come in. mutex_ held.
  ReceivedSecond second(int s) {
    ReceivedSecond r = seconds_[s];
    if (s == open_second_) summarise_open_second(r);
    return r;
  }
  std::vector<int> seconds_received() const {  // mutex_ held
    std::vector<int> out;
    for (const auto& entry : seconds_) out.push_back(entry.first);
    return out;
  }

  std::mutex mutex_;
  LatencyHistogram total;
  std::uint64_t predicted = 0;
  std::uint64_t late = 0;
  std::uint64_t out_of_order = 0;
  std::uint64_t duplicates = 0;
  nlohmann::json last_status;
  std::uint64_t status_deadline_missed = 0;
  std::uint64_t status_superseded = 0;

 private:
  void run() {
    constexpr int kMax = 512;
    std::vector<void*> samples(kMax, nullptr);
    std::vector<dds_sample_info_t> infos(kMax);
    // By intent instance (one per ego), dropped when lanecastd unregisters it: over a long run
    // of churning ids the map holds the live egos, not every id ever seen.
    std::unordered_map<dds_instance_handle_t, EgoSeen> egos;
    const auto deadline_ns = static_cast<std::int64_t>(options_.deadline_ms * 1e6);
    const std::chrono::microseconds coalesce(options_.take_coalesce_us);
    while (!stop_.load()) {
      const dds_return_t woke = dds_waitset_wait(waitset_.get(), nullptr, 0, DDS_MSECS(100));
      if (woke > 0 && coalesce.count() > 0) std::this_thread::sleep_for(coalesce);
      for (;;) {
        samples[0] = nullptr;
        const int n = dds_take(intents_, samples.data(), infos.data(), kMax, kMax);
        if (n <= 0) break;
        const std::int64_t now = dds_time();
        const auto now_steady = Clock::now();
        std::lock_guard lock(mutex_);
        const int second =
            static_cast<int>(std::chrono::duration<double>(now_steady - start_).count());
        for (int k = 0; k < n; ++k) {
          const auto i = static_cast<std::size_t>(k);
          const bool gone = infos[i].instance_state != DDS_IST_ALIVE;
          if (!infos[i].valid_data) {
            if (gone) egos.erase(infos[i].instance_handle);
            continue;
          }
          const auto* intent = static_cast<const lanecast_LaneChangeIntent*>(samples[i]);
          // Its last intent, with the unregistration folded in: checked, then forgotten.
          const auto seen = egos.try_emplace(infos[i].instance_handle).first;
          const std::int64_t last_frame = seen->second.last_frame;
          if (gone) {
            egos.erase(seen);
          } else {
            seen->second.last_frame = std::max(last_frame, intent->frame);
          }
          if (intent->frame == last_frame) {
            ++duplicates;
            continue;
          }
          if (intent->frame < last_frame) ++out_of_order;
          if (intent->frame < first_frame_.load() || intent->frame > last_frame_.load()) continue;
          const std::int64_t latency = now - intent->state_written_ns;
          if (latency > deadline_ns) {
            ++late;
            continue;
          }
          ++predicted;
          total.record_ns(latency);
          record(second, latency, latency - intent->service_time_ns);
        }
        dds_return_loan(intents_, samples.data(), n);
      }
      samples[0] = nullptr;
      const int n = dds_take(statuses_, samples.data(), infos.data(), kMax, kMax);
      if (n > 0) {
        std::lock_guard lock(mutex_);
        const int second =
            static_cast<int>(std::chrono::duration<double>(Clock::now() - start_).count());
        for (int k = 0; k < n; ++k) {
          const auto i = static_cast<std::size_t>(k);
          if (!infos[i].valid_data) continue;
          const auto* s = static_cast<const lanecast_ServiceStatus*>(samples[i]);
          double& p99 = seconds_[second].service_p99_ms;
          p99 = std::max(p99, s->latency_p99_ms);
          last_status = wire::status_to_json(*s);
          status_deadline_missed = s->deadline_missed;
          status_superseded = s->superseded;
        }
        dds_return_loan(statuses_, samples.data(), n);
      }
    }
  }

  // mutex_ held. Receipt seconds only move on: the open second's histograms are summarised into
  // its figures when the next begins and reused, so an hour's run holds a few numbers a second
  // rather than two histograms (~100 KB each) a second.
  void record(int second, std::int64_t latency_ns, std::int64_t transit_ns) {
    if (second > open_second_) {
      if (open_second_ >= 0) summarise_open_second(seconds_[open_second_]);
      open_latency_.clear();
      open_transit_.clear();
      open_second_ = second;
    }
    open_latency_.record_ns(latency_ns);
    open_transit_.record_ns(transit_ns);
    ++seconds_[open_second_].intents;
  }
  void summarise_open_second(ReceivedSecond& r) const {
    r.p50_ms = open_latency_.quantile_ms(0.5);
    r.p99_ms = open_latency_.quantile_ms(0.99);
    r.transit_p99_ms = open_transit_.quantile_ms(0.99);
  }

  std::map<int, ReceivedSecond> seconds_;  // by second since the start
  LatencyHistogram open_latency_;
  LatencyHistogram open_transit_;
  int open_second_ = -1;
  dds_entity_t intents_;
  dds_entity_t statuses_;
  LoadgenOptions options_;
  wire::Entity waitset_;
  wire::Entity guard_;
  std::atomic<bool> stop_{false};
  std::atomic<std::int64_t> first_frame_{std::numeric_limits<std::int64_t>::max()};
  std::atomic<std::int64_t> last_frame_{std::numeric_limits<std::int64_t>::max()};
  Clock::time_point start_ = Clock::now();
  std::thread thread_;
};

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

core::Result<LoadgenReport> run_loadgen(
    const LoadgenOptions& options, const std::function<void(const LoadgenSecond&)>& on_second) {
  LANECAST_RETURN_IF_ERROR(validate(options));
  LoadgenReport report;
  try {
    // Write batching: a segment's frame goes out in few packets (flushed per frame).
    wire::Topics topics = wire::create_topics(options.domain_id, wire::kAllTopics, true);
    const dds_entity_t participant = topics.participant.get();
    std::vector<std::string> names;
    if (options.partitions == 1 && options.partition_prefix.empty()) {
      names.emplace_back();
    } else {
      for (int i = 0; i < options.partitions; ++i) {
        names.push_back(options.partition_prefix + "-" + std::to_string(i));
      }
    }
    std::vector<wire::Entity> publishers;
    std::vector<wire::Entity> writers;
    std::vector<wire::Entity> geometry_writers;
    for (const std::string& name : names) {
      wire::Qos pq;
      pq.partitions({name});
      publishers.emplace_back(dds_create_publisher(participant, pq.get(), nullptr), "publisher");
      wire::Qos wq;
      wire::vehicle_state_writer_qos(wq, 1);
      writers.emplace_back(
          dds_create_writer(publishers.back().get(), topics.vehicle_state.get(), wq.get(), nullptr),
          "VehicleState writer");
      wire::Qos gq;
      wire::road_geometry_qos(gq);
      geometry_writers.emplace_back(
          dds_create_writer(publishers.back().get(), topics.road_geometry.get(), gq.get(), nullptr),
          "RoadGeometry writer");
    }
    IdFlood flood(options.flood, publishers.front().get(), topics.vehicle_state.get());
    wire::Qos sq;
    sq.partitions(names);
    wire::Entity subscriber(dds_create_subscriber(participant, sq.get(), nullptr), "subscriber");
    wire::Qos iq;
    wire::intent_reader_qos(iq, 4, 0);
    wire::Entity intent_reader(
        dds_create_reader(subscriber.get(), topics.intent.get(), iq.get(), nullptr),
        "intent reader");
    wire::Qos stq;
    wire::status_qos(stq);
    wire::Entity status_reader(
        dds_create_reader(subscriber.get(), topics.status.get(), stq.get(), nullptr),
        "status reader");

    // Wait for the service on every partition, and for its intents.
    const auto wait_end = Clock::now() + std::chrono::duration<double>(options.wait_for_service_s);
    for (std::size_t p = 0; p < writers.size(); ++p) {
      for (;;) {
        dds_publication_matched_status_t st{};
        dds_get_publication_matched_status(writers[p].get(), &st);
        if (st.current_count > 0) break;
        if (Clock::now() > wait_end) {
          return core::Status::failed_precondition(
              "no VehicleState subscriber on partition '" + names[p] + "' within " +
              std::to_string(options.wait_for_service_s) + " s (is lanecastd serving it?)");
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    }

    // Segments, warmed up, until the fleet is large enough.
    std::vector<Segment> segments;
    int fleet = 0;
    while (fleet < options.vehicles) {
      core::SimulationConfig config;
      config.lanes_per_direction = 3;
      config.flow_veh_per_hour = options.flow_veh_per_hour;
      config.road_length_m = options.segment_length_m;
      // Positions are published for the whole road; the "window" only sets the x origin.
      config.window_start_m = 200.0;
      config.window_length_m = options.segment_length_m - 400.0;
      config.seed = options.seed * 1000 + segments.size();
      LANECAST_RETURN_IF_ERROR(config.validate().with_context("segment simulation"));
      Segment segment;
      segment.sim = std::make_unique<core::Simulator>(config);
      const int warm_steps = static_cast<int>(1.3 * options.segment_length_m / 30.0 * 25.0);
      for (int i = 0; i < warm_steps; ++i) segment.sim->step();
      segment.partition = segments.size() % writers.size();
      segment.segment_id = static_cast<std::uint32_t>(segments.size() + 1);
      fleet += static_cast<int>(segment.sim->vehicles().size());
      if (segment.sim->vehicles().empty()) {
        return core::Status::failed_precondition("a segment holds no vehicles after its warm-up");
      }
      segments.push_back(std::move(segment));
      if (segments.size() > 213) {
        return core::Status::invalid_argument("vehicles: more segments than vehicle ids allow");
      }
    }
    for (std::size_t k = 0; k < segments.size(); ++k) {
      segments[k].start_s =
          options.ramp_s * static_cast<double>(k) / static_cast<double>(segments.size());
      const core::Simulator& sim = *segments[k].sim;
      core::RecordingMeta meta;
      meta.upper_lane_markings_m = sim.upper_markings_m();
      meta.lower_lane_markings_m = sim.lower_markings_m();
      lanecast_RoadGeometry g{};
      if (wire::geometry_to_wire(segments[k].segment_id, meta, g)) {
        dds_write(geometry_writers[segments[k].partition].get(), &g);
        dds_write_flush(geometry_writers[segments[k].partition].get());
      }
    }
    report.segments = static_cast<int>(segments.size());

    Receiver receiver(intent_reader.get(), status_reader.get(), participant, options);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // geometry before states

    const double period_s = 1.0 / options.rate_hz;
    const auto total_frames =
        static_cast<std::int64_t>(std::ceil(options.duration_s * options.rate_hz));
    const auto warm_frames =
        static_cast<std::int64_t>(std::ceil(options.warmup_s * options.rate_hz));
    const std::int64_t t0_ns = dds_time();
    // Per vehicle: consecutive frames published (windows become due once it has window_frames).
    std::unordered_map<std::int32_t, int> frames_of;
    std::uint64_t distinct = 0;
    std::map<int, std::uint64_t> sent_per_second;
    std::map<int, int> vehicles_per_second;
    std::map<int, double> publish_lag_per_second;
    double vehicle_frames = 0.0;
    std::int64_t measured_frames = 0;
    std::uint64_t deadline_missed_at_start = 0;
    std::uint64_t superseded_at_start = 0;
    const auto start = Clock::now();
    report.start_unix_s =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    receiver.set_start(start);
    receiver.set_window(warm_frames + 1, total_frames);
    lanecast_VehicleState state{};
    std::vector<std::size_t> order;
    int last_reported_second = -1;
    // Second s of the run, as far as it is known; receiver.mutex_ held.
    const auto second_of = [&](int s) {
      const Receiver::ReceivedSecond received = receiver.second(s);
      LoadgenSecond line;
      line.t_s = s;
      line.sent_per_s = static_cast<double>(sent_per_second[s]);
      line.intents_per_s = static_cast<double>(received.intents);
      line.p50_ms = received.p50_ms;
      line.p99_ms = received.p99_ms;
      line.transit_p99_ms = received.transit_p99_ms;
      line.service_p99_ms = received.service_p99_ms;
      line.publish_lag_ms = publish_lag_per_second[s];
      line.vehicles = vehicles_per_second[s];
      return line;
    };
    const auto num_segments = static_cast<double>(segments.size());
    for (std::int64_t f = 1; f <= total_frames; ++f) {
      const double t_s = static_cast<double>(f - 1) * period_s;
      const int second = static_cast<int>(t_s);
      const bool measured = f > warm_frames;
      if (f == warm_frames + 1) {
        // The service's counters are totals since it started: the report gives their increase
        // over the measured period (to a status period, ~1 s, at either end).
        std::lock_guard lock(receiver.mutex_);
        deadline_missed_at_start = receiver.status_deadline_missed;
        superseded_at_start = receiver.status_superseded;
      }
      int vehicles_now = 0;
      for (std::size_t k = 0; k < segments.size(); ++k) {
        Segment& seg = segments[k];
        // Segments publish at evenly spread phases of the frame period, as independent sources
        // do; a segment's vehicles share their frame's source time.
        const double phase = static_cast<double>(k) / num_segments;
        const auto due =
            start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
                        (static_cast<double>(f - 1) + phase) * period_s));
        const auto now = Clock::now();
        if (due > now) {
          std::this_thread::sleep_until(due);
        } else {
          const double lag_ms = std::chrono::duration<double, std::milli>(now - due).count();
          report.publish_lag_max_ms = std::max(report.publish_lag_max_ms, lag_ms);
          double& lag_this_second = publish_lag_per_second[second];
          lag_this_second = std::max(lag_this_second, lag_ms);
        }
        const std::int64_t phase_ns =
            static_cast<std::int64_t>(phase * static_cast<double>(kFramePeriodNs));
        if (t_s < seg.start_s) continue;
        seg.sim->step();
        const std::vector<core::SimVehicle>& vs = seg.sim->vehicles();
        const dds_entity_t writer = writers[seg.partition].get();
        const std::int32_t base = static_cast<std::int32_t>(seg.segment_id) * kIdsPerSegment;
        // Vehicles that left the road: unregistered before this frame.
        seg.seen_now.clear();
        for (const core::SimVehicle& v : vs) {
          if (options.reidentify_s <= 0.0) {
            seg.seen_now.push_back(base + static_cast<std::int32_t>(v.id));
            continue;
          }
          // Staggered by the golden ratio so that ids change a few at a time.
          const double stagger = std::fmod(static_cast<double>(v.id) * 0.6180339887, 1.0);
          const auto epoch = static_cast<std::int32_t>(t_s / options.reidentify_s + stagger);
          seg.seen_now.push_back(base + (epoch % (kIdsPerSegment / kSimIdSpan)) * kSimIdSpan +
                                 static_cast<std::int32_t>(v.id % kSimIdSpan));
        }
        seg.seen_sorted = seg.seen_now;  // already ascending unless ids are reassigned
        if (options.reidentify_s > 0.0) std::sort(seg.seen_sorted.begin(), seg.seen_sorted.end());
        seg.left.clear();
        std::set_difference(seg.present.begin(), seg.present.end(), seg.seen_sorted.begin(),
                            seg.seen_sorted.end(), std::back_inserter(seg.left));
        for (const std::int32_t id : seg.left) {
          state = lanecast_VehicleState{};
          state.vehicle_id = id;
          dds_unregister_instance(writer, &state);
          frames_of.erase(id);
        }
        // New vehicles first (see the service's time alignment).
        const auto is_new = [&seg](std::int32_t id) {
          return !std::binary_search(seg.present.begin(), seg.present.end(), id);
        };
        order.clear();
        for (std::size_t i = 0; i < vs.size(); ++i) {
          if (is_new(seg.seen_now[i])) order.push_back(i);
        }
        for (std::size_t i = 0; i < vs.size(); ++i) {
          if (!is_new(seg.seen_now[i])) order.push_back(i);
        }
        for (const std::size_t i : order) {
          const core::SimVehicle& v = vs[i];
          const std::int32_t id = seg.seen_now[i];
          wire::VehicleSample s;
          s.vehicle_id = id;
          s.source_time_ns = t0_ns + f * kFramePeriodNs + phase_ns;
          s.frame = f;
          s.segment_id = seg.segment_id;
          s.x_m = v.x_m;
          s.y_m = v.y_m;
          s.vx_mps = v.vx_mps;
          s.vy_mps = v.vy_mps;
          s.ax_mps2 = v.ax_mps2;
          s.ay_mps2 = v.ay_mps2;
          s.length_m = v.length_m;
          s.width_m = v.width_m;
          s.lane_id = v.lane_id;
          s.driving_direction = v.direction;
          wire::sample_to_wire(s, state);
          if (dds_write(writer, &state) < 0) continue;
          const auto bit = static_cast<std::size_t>(id - base);
          if (bit >= seg.ids_seen.size())
            seg.ids_seen.resize(std::max(2 * seg.ids_seen.size(), bit + 1));
          if (!seg.ids_seen[bit]) {
            seg.ids_seen[bit] = true;
            ++distinct;
          }
          const int frames = ++frames_of[id];
          if (measured) {
            ++report.sent;
            ++sent_per_second[second];
            if (frames >= options.window_frames) ++report.expected;
          }
        }
        dds_write_flush(writer);
        if (k == 0) {
          flood.write_frame(t_s, t0_ns + f * kFramePeriodNs + phase_ns, kFramePeriodNs,
                            seg.segment_id, vs);
        }
        seg.present.swap(seg.seen_sorted);
        vehicles_now += static_cast<int>(vs.size());
      }
      vehicles_per_second[second] = vehicles_now;
      if (measured) {
        vehicle_frames += vehicles_now;
        ++measured_frames;
      }
      if (on_second && second != last_reported_second && second > 0) {
        last_reported_second = second;
        std::lock_guard lock(receiver.mutex_);
        const int s = second - 1;
        on_second(second_of(s));
      }
    }
    report.seconds = std::chrono::duration<double>(Clock::now() - start).count() - options.warmup_s;
    // The fleet leaves at once (so no intent deadline is left to expire); the intents of its last
    // frames still come, within the deadline.
    for (Segment& seg : segments) {
      for (std::int32_t id : seg.present) {
        state = lanecast_VehicleState{};
        state.vehicle_id = id;
        dds_unregister_instance(writers[seg.partition].get(), &state);
      }
    }
    for (const wire::Entity& w : writers) dds_write_flush(w.get());
    std::this_thread::sleep_for(
        std::chrono::duration<double, std::milli>(options.deadline_ms + 1200.0));
    receiver.stop();

    std::lock_guard lock(receiver.mutex_);
    report.predicted = receiver.predicted;
    report.late = receiver.late;
    report.lost = report.expected > report.predicted ? report.expected - report.predicted : 0;
    report.out_of_order = receiver.out_of_order;
    report.duplicates = receiver.duplicates;
    report.flood_sent = flood.sent();
    report.distinct_vehicles = distinct;
    report.mean_vehicles =
        measured_frames > 0 ? vehicle_frames / static_cast<double>(measured_frames) : 0.0;
    report.achieved_rate = static_cast<double>(report.predicted) / std::max(report.seconds, 1e-9);
    report.p50_ms = receiver.total.quantile_ms(0.5);
    report.p90_ms = receiver.total.quantile_ms(0.9);
    report.p99_ms = receiver.total.quantile_ms(0.99);
    report.p999_ms = receiver.total.quantile_ms(0.999);
    report.max_ms = receiver.total.max_ms();
    report.service_status = receiver.last_status;
    const auto increase = [](std::uint64_t end, std::uint64_t begin) {
      return end > begin ? end - begin : 0;  // a restarted service counts from 0 again
    };
    report.service_deadline_missed =
        increase(receiver.status_deadline_missed, deadline_missed_at_start);
    report.service_superseded = increase(receiver.status_superseded, superseded_at_start);
    for (const int s : receiver.seconds_received()) {
      if (s >= static_cast<int>(options.warmup_s)) report.timeline.push_back(second_of(s));
    }
  } catch (const wire::DdsError& e) {
    return core::Status::io_error(std::string("DDS: ") + e.what());
  }
  return report;
}

}  // namespace lanecast::clients
