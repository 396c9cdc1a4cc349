#include "service/service.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>
#include <span>
#include <vector>

#include "service/dds/instance_peers.hpp"
#include "service/dds/keyless_readers.hpp"
#include "service/inference/model_loader.hpp"
#include "service/inference/model_watcher.hpp"
#include "service/inference/worker_pool.hpp"
#include "service/ingestion/ingestion.hpp"
#include "service/intent_writer.hpp"
#include "service/ops/cpus.hpp"
#include "service/ops/http_server.hpp"
#include "service/ops/logging.hpp"
#include "service/ops/memory.hpp"
#include "service/ops/metrics.hpp"
#include "service/ops/scheduling.hpp"
#include "service/ops/service_metrics.hpp"
#include "service/ops/thread_name.hpp"
#include "service/session/session_manager.hpp"
#include "wire/conversions.hpp"
#include "wire/topics.hpp"

static_assert(lanecast::service::kMaxReaderDepth == lanecast::wire::kMaxQueuedStatesPerVehicle,
              "a KEEP_LAST reader queues no more of a vehicle's states than a KEEP_ALL one");

namespace lanecast::service {
namespace {

using Clock = std::chrono::steady_clock;

// The CPUs a CPU-positions option names among those the process may run on.
core::Result<std::vector<int>> configured_cpus(const std::string& text, const char* option,
                                               std::span<const int> allowed) {
  core::Result<std::vector<int>> positions = parse_cpu_positions(text, option);
  if (!positions) return positions.status();
  return cpus_at_positions(positions.value(), allowed, option);
}

void warn_unless_applied(const TimeSliceScope& slice, Millis asked) {
  const auto slice_ns = static_cast<std::uint64_t>(to_ns(asked));
  if (slice.error() != 0) {
    log(spdlog::level::warn,
        "service.time_slice_ms: the kernel refused {} ms ({}); serving with its default",
        asked.count(), std::strerror(slice.error()));
  } else if (slice_ns != 0 && !this_thread_is_real_time() && time_slice_ns() != slice_ns) {
    log(spdlog::level::warn,
        "service.time_slice_ms: this kernel does not report custom time slices (Linux 6.12 "
        "and later do): {} ms has no effect",
        asked.count());
  }
}

core::Status pin_error(const char* option, std::span<const int> cpus, int error) {
  return core::Status::io_error(std::string(option) + ": cannot run threads on CPU(s) " +
                                cpu_list_text(cpus) + ": " + std::strerror(error));
}

// Where lanecastd's threads run: the CPUs it may use, the ingestion's and the workers' (empty:
// any), and how many workers (service.workers, else one per worker CPU, else per usable CPU).
struct Placement {
  std::vector<int> allowed;
  std::vector<int> ingest_cpus;
  std::vector<int> worker_cpus;
  int workers = 0;
};

core::Result<Placement> placement_of(const ServiceConfig& c) {
  Placement p;
  p.allowed = allowed_cpus();
  core::Result<std::vector<int>> ingest =
      configured_cpus(c.service.ingest_cpus, "service.ingest_cpus", p.allowed);
  if (!ingest) return ingest.status();
  core::Result<std::vector<int>> workers =
      configured_cpus(c.service.worker_cpus, "service.worker_cpus", p.allowed);
  if (!workers) return workers.status();
  p.ingest_cpus = std::move(*ingest);
  p.worker_cpus = std::move(*workers);
  p.workers = c.service.workers > 0    ? c.service.workers
              : !p.worker_cpus.empty() ? static_cast<int>(p.worker_cpus.size())
                                       : usable_cpus();
  return p;
}

}  // namespace

struct Service::Impl {
  explicit Impl(ServiceConfig c) : config(std::move(c)), metrics(registry) {}

  ServiceConfig config;
  Precision precision = config.service.precision;
  MetricsRegistry registry;
  ServiceMetrics metrics;
  ModelStore models;
  ModelTrust trust;  // from trust.*, read once at start
  // The current model's window shape, frames and stride packed (ingestion reads): a plain
  // integer, lock-free with every compiler (a struct may need libatomic).
  std::atomic<std::uint64_t> model_window{Ingestion::pack_window(WindowShape{})};
  // Model files passed over and counted (path, modification time): loads run on the watcher's
  // thread, the first before it starts.
  std::set<std::pair<std::string, std::int64_t>> counted_rejects;
  ModelWatcher watcher;
  HttpServer http;

  wire::Topics topics;
  wire::Entity subscriber;
  wire::Entity publisher;
  wire::Entity state_reader;
  wire::Entity geometry_reader;
  std::vector<wire::Entity> intent_writers;  // one per worker
  wire::Entity status_writer;
  // dds.ros2_names: the ROS 2 mirrors, in the default partition.
  wire::Entity ros2_subscriber;
  wire::Entity ros2_state_reader;
  wire::Entity ros2_geometry_reader;
  wire::Entity ros2_publisher;
  std::vector<wire::Entity> ros2_intent_writers;  // one per worker
  wire::Entity ros2_status_writer;
  std::unique_ptr<wire::InstancePeers> peers;                   // status thread, once started
  std::unique_ptr<wire::KeylessIntentReaders> keyless_readers;  // status thread
  wire::Entity waitset;
  wire::Entity guard;
  std::unique_ptr<IntentWriter> sink;
  std::unique_ptr<WorkerPool> pool;

  std::thread ingestion;
  std::thread status;
  std::atomic<bool> stopping{false};
  std::atomic<bool> stopped{false};
  std::atomic<bool> dds_up{false};
  std::atomic<std::int64_t> heartbeat_ns{0};
  std::mutex status_mutex;
  std::condition_variable status_wake;
  std::mutex stop_mutex;
  std::uint64_t last_superseded = 0;  // status thread only

  // The first model, checked against the trust settings (read here, once).
  core::Status load_first_model();
  core::Status create_entities(int workers);
  void create_ros2_entities(int workers);
  // The model watcher and the HTTP endpoints (answered by `service`'s health and metrics).
  core::Status start_watcher_and_http(Service& service);
  WorkerOptions worker_options(int workers) const;
  void ingestion_loop();
  void status_loop();
  void load_model(bool initial);
  // Reads the intent writers' DDS statuses (deadline misses, incompatible readers, matches) into
  // the metrics.
  void poll_intent_writer() const;
  // At start: another service under this instance name, on these partitions, refuses the start
  // unless the two are a primary/standby pair.
  core::Status check_instance_name();
  // While serving: such services are logged once each, counted and shown as a gauge.
  void watch_instance_name();
  void watch_keyless_readers();
  void publish_status(double period_s, Histogram::Snapshot& last_latency,
                      std::uint64_t& last_accepted, std::uint64_t& last_published,
                      std::uint64_t& last_windows, std::uint64_t& last_batches);
};

Service::Service(ServiceConfig config) : impl_(std::make_unique<Impl>(std::move(config))) {}
Service::~Service() { stop(); }

void Service::Impl::load_model(bool initial) {
  // A load parses a JSON file of several MiB into a tree and frees it again (and the model the
  // last swap replaced is gone by now): give those pages back, or the heap keeps each swap's
  // high-water mark as resident memory.
  struct TrimAfterLoad {
    ~TrimAfterLoad() { return_free_memory(); }
  } trim;
  // A stop cancels a load in progress: at background priority on a saturated host, one takes
  // seconds.
  const ModelRequirements requirements{
      config.session.max_window_frames,
      static_cast<std::uint64_t>(config.service.max_model_mib) * core::kMiB, trust, &stopping};
  std::vector<RejectedFile> passed_over;
  core::Result<ServedModel> next =
      load_served_model(config.service.model, requirements, dds_time(), &passed_over);
  // A file passed over is counted and logged once, not again at every later load.
  for (const RejectedFile& file : passed_over) {
    if (!counted_rejects.insert({file.path.string(), file.modified.time_since_epoch().count()})
             .second) {
      continue;
    }
    metrics.model_rejects.add();
    log(spdlog::level::warn, "model file passed over: {}", file.status.message());
  }
  if (!next && next.status().code() == core::StatusCode::kCancelled) {
    log(spdlog::level::info, "model load cancelled, lanecastd is stopping: {}",
        next.status().message());
    return;
  }
  if (!next) {
    metrics.model_rejects.add();
    log(spdlog::level::warn, "model rejected, {}: {}",
        initial ? "nothing to serve" : "the current model serves on", next.status().message());
    return;
  }
  const ServedModel current = models.current();
  if (current.model && current.sha256 == next.value().sha256) {
    log(spdlog::level::debug, "model unchanged ({})", next.value().path.string());
    return;
  }
  const core::Model& m = *next.value().model;
  // The session builds windows of the new length before the workers switch, so windows in
  // flight stay readable by either model where they can be.
  model_window.store(Ingestion::pack_window(window_shape(m.spec())));
  metrics.model_loaded.set(static_cast<double>(next.value().loaded_unix_ns) * 1e-9);
  const std::string fallback = precision_fallback_reason(m, precision);
  log(spdlog::level::info, "{} model {} {} ({}, {} frames, sha256 {}, inference in {}{}) from {}",
      current.model ? "swapped in" : "serving", m.name(), m.version(), m.spec().preset,
      m.spec().frames, next.value().sha256.substr(0, 12),
      precision_name(served_precision(m, precision)), fallback.empty() ? "" : ": " + fallback,
      next.value().path.string());
  models.swap(std::move(next.value()));
  if (current.model) metrics.model_swaps.add();
}

namespace {
// The partitions of this service's intents and status.
const std::vector<std::string>& output_partitions(const ServiceConfig& c) {
  return c.dds.intent_partitions.empty() ? c.dds.partitions : c.dds.intent_partitions;
}
}  // namespace

core::Status Service::Impl::check_instance_name() {
  const ServiceConfig& c = config;
  peers = std::make_unique<wire::InstancePeers>(topics.participant.get(), topics.status.get(),
                                                output_partitions(c), c.service.instance);
  const auto wait =
      std::chrono::duration_cast<std::chrono::milliseconds>(c.service.duplicate_check_ms);
  for (const wire::InstancePeer& peer : peers->wait_for_peers(wait)) {
    if (wire::may_share_instance_name(c.dds.ownership_strength, peer.ownership_strength)) {
      log(spdlog::level::info,
          "service.instance '{}' is also served by participant {} (ownership strength {}, this "
          "one {}): a primary/standby pair",
          c.service.instance, peer.participant, peer.ownership_strength, c.dds.ownership_strength);
      continue;
    }
    return core::Status::failed_precondition(fmt::format(
        "service.instance: another service named '{}' already publishes on partitions [{}] "
        "(participant {}, model '{}', ownership strength {}, this one {}): its clients would "
        "get every intent twice. Give this one another name, or run the two as primary and "
        "standby with distinct dds.ownership_strength values >= 0",
        c.service.instance, fmt::join(output_partitions(c), ","), peer.participant, peer.model_name,
        peer.ownership_strength, c.dds.ownership_strength));
  }
  return core::Status::ok();
}

void Service::Impl::watch_instance_name() {
  const int own = config.dds.ownership_strength;
  for (const wire::InstancePeer& peer : peers->poll()) {
    if (wire::may_share_instance_name(own, peer.ownership_strength)) continue;
    metrics.duplicate_instances_seen.add();
    log(spdlog::level::err,
        "service.instance '{}' is also published by participant {} (model '{}', ownership "
        "strength {}, this one {}): clients get intents from both",
        config.service.instance, peer.participant, peer.model_name, peer.ownership_strength, own);
  }
  const std::vector<wire::InstancePeer> now = peers->current();
  metrics.duplicate_instances.set(static_cast<double>(
      std::count_if(now.begin(), now.end(), [own](const wire::InstancePeer& peer) {
        return !wire::may_share_instance_name(own, peer.ownership_strength);
      })));
}

void Service::Impl::watch_keyless_readers() {
  for (const wire::KeylessReader& r : keyless_readers->poll()) {
    metrics.keyless_readers_seen.add();
    log(spdlog::level::warn,
        "a reader {} of topic {} asks for type '{}' without a key (partitions '{}'): it cannot "
        "match, since intents are keyed by ego_id (a plain ROS 2 message, or an IDL without its "
        "@key, gives this; docs/clients.md)",
        r.reader, wire::kIntentTopic, r.type_name, r.partitions);
  }
  metrics.keyless_readers.set(static_cast<double>(keyless_readers->current()));
}

core::Status Service::Impl::load_first_model() {
  if (config.service.model.empty()) {
    return core::Status::invalid_argument("service.model: a model file or directory is required");
  }
  core::Result<ModelTrust> made =
      ModelTrust::create(config.trust.public_key, config.trust.pinned_sha256);
  if (!made) return made.status();
  trust = std::move(made.value());
  load_model(true);
  if (!models.current().model) {
    return core::Status::failed_precondition("no valid model at " + config.service.model);
  }
  return core::Status::ok();
}

// The DDS entities: topics, the subscriber and publisher on their partitions, the readers, an
// intent writer per worker, the status writer and the ingestion's waitset. A service already
// serving under this instance name refuses the start first.
core::Status Service::Impl::create_entities(int workers) {
  const ServiceConfig& c = config;
  Impl& s = *this;
  try {
    // With write batching the workers flush after each batch, the status thread after each
    // status.
    const unsigned which =
        wire::kAllTopics |
        (c.dds.ros2_names ? wire::kRos2OutputTopics | wire::kRos2InputTopics : 0U);
    s.topics = wire::create_topics(c.dds.domain_id, which, c.dds.write_batch);
    const dds_entity_t p = s.topics.participant.get();
    {
      wire::Qos q;
      q.partitions(c.dds.partitions);
      s.subscriber = wire::Entity(dds_create_subscriber(p, q.get(), nullptr), "create subscriber");
    }
    {
      wire::Qos q;
      q.partitions(output_partitions(c));
      s.publisher = wire::Entity(dds_create_publisher(p, q.get(), nullptr), "create publisher");
    }
    LANECAST_RETURN_IF_ERROR(s.check_instance_name());
    {
      wire::Qos q;
      wire::vehicle_state_reader_qos(q, c.dds.reader_depth);  // 0: KEEP_ALL, bounded
      s.state_reader = wire::Entity(
          dds_create_reader(s.subscriber.get(), s.topics.vehicle_state.get(), q.get(), nullptr),
          "create VehicleState reader");
    }
    {
      wire::Qos q;
      wire::road_geometry_qos(q);
      s.geometry_reader = wire::Entity(
          dds_create_reader(s.subscriber.get(), s.topics.road_geometry.get(), q.get(), nullptr),
          "create RoadGeometry reader");
    }
    {
      wire::Qos q;
      wire::IntentQos intent;
      intent.deadline_ns = to_ns(c.dds.intent_deadline_ms);
      intent.liveliness_lease_ns = to_ns(c.dds.liveliness_lease_ms);
      intent.ownership_strength = c.dds.ownership_strength;
      wire::intent_writer_qos(q, intent);
      for (int i = 0; i < workers; ++i) {
        s.intent_writers.emplace_back(
            dds_create_writer(s.publisher.get(), s.topics.intent.get(), q.get(), nullptr),
            "create LaneChangeIntent writer");
      }
    }
    {
      wire::Qos q;
      wire::status_qos(q);
      s.status_writer = wire::Entity(
          dds_create_writer(s.publisher.get(), s.topics.status.get(), q.get(), nullptr),
          "create ServiceStatus writer");
      s.peers->ignore_writer(s.status_writer.get());
    }
    s.keyless_readers =
        std::make_unique<wire::KeylessIntentReaders>(p, wire::kIntentTopic, output_partitions(c));
    s.waitset = wire::Entity(dds_create_waitset(p), "create waitset");
    s.guard = wire::Entity(dds_create_guardcondition(p), "create guard condition");
    wire::check(dds_waitset_attach(s.waitset.get(), s.guard.get(), 0), "attach guard condition");
    wire::check(dds_waitset_attach(s.waitset.get(), s.state_reader.get(), 0), "attach reader");
    wire::check(dds_set_status_mask(s.state_reader.get(), DDS_DATA_AVAILABLE_STATUS),
                "set reader status mask");
    wire::check(dds_waitset_attach(s.waitset.get(), s.geometry_reader.get(), 0),
                "attach geometry reader");
    wire::check(dds_set_status_mask(s.geometry_reader.get(), DDS_DATA_AVAILABLE_STATUS),
                "set geometry reader status mask");
    if (c.dds.ros2_names) s.create_ros2_entities(workers);
  } catch (const wire::DdsError& e) {
    return core::Status::io_error(std::string("DDS: ") + e.what());
  }
  return core::Status::ok();
}

WorkerOptions Service::Impl::worker_options(int workers) const {
  const ServiceConfig& c = config;
  WorkerOptions w;
  w.workers = workers;
  w.max_batch = static_cast<std::size_t>(c.service.max_batch);
  w.max_delay = std::chrono::duration_cast<std::chrono::microseconds>(c.service.max_delay_ms);
  w.sensor_view = c.sensor_view_options();
  w.precision = precision;
  w.supersede = c.service.supersede;
  w.supersede_backlog =
      std::chrono::duration_cast<std::chrono::microseconds>(c.service.supersede_backlog_ms);
  return w;
}

core::Status Service::Impl::start_watcher_and_http(Service& service) {
  if (core::Status st =
          watcher.start(config.service.model, config.service.watch_model,
                        std::chrono::milliseconds(200), [this] { load_model(false); });
      !st) {
    return st.with_context("model watcher");
  }
  if (config.http.port == 0) return core::Status::ok();
  HttpHandlers handlers;
  handlers.healthy = [&service](std::string& reason) { return service.healthy(reason); };
  handlers.ready = [&service](std::string& reason) { return service.ready(reason); };
  handlers.metrics = [&service] { return service.metrics_text(); };
  return http.start(config.http.address, config.http.port, std::move(handlers));
}

core::Status Service::start() {
  Impl& s = *impl_;
  const ServiceConfig& c = s.config;
  LANECAST_RETURN_IF_ERROR(s.load_first_model());
  core::Result<Placement> placement = placement_of(c);
  if (!placement) return placement.status();
  const Placement& p = *placement;
  // The serving threads (Cyclone's, the workers, the ingestion) inherit the time slice of the
  // thread that starts them: this one's, until they run.
  const auto slice_ns = static_cast<std::uint64_t>(to_ns(c.service.time_slice_ms));
  TimeSliceScope slice(slice_ns);
  warn_unless_applied(slice, c.service.time_slice_ms);
  {
    // Cyclone's threads start with the domain, the first participant, on the creating thread's
    // CPUs: this thread's, on the ingestion's CPUs for the while.
    if (const int error = pin_thread(pthread_self(), p.ingest_cpus)) {
      return pin_error("service.ingest_cpus", p.ingest_cpus, error);
    }
    struct RestoreCpus {
      const std::vector<int>& cpus;
      ~RestoreCpus() { pin_thread(pthread_self(), cpus); }
    } restore{p.allowed};
    if (core::Status st = s.create_entities(p.workers); !st) {
      stop();
      return st;
    }
  }
  s.dds_up.store(true);

  s.sink = std::make_unique<IntentWriter>(s.intent_writers, s.ros2_intent_writers, s.metrics);
  s.pool = std::make_unique<WorkerPool>(s.worker_options(p.workers), s.models, *s.sink);
  if (const int error = s.pool->pin_workers(p.worker_cpus)) {
    stop();
    return pin_error("service.worker_cpus", p.worker_cpus, error);
  }
  s.heartbeat_ns.store(steady_now_ns());
  s.ingestion = std::thread([&s] {
    name_this_thread("lc-ingest");
    s.ingestion_loop();
  });
  if (const int error = pin_thread(s.ingestion.native_handle(), p.ingest_cpus)) {
    stop();
    return pin_error("service.ingest_cpus", p.ingest_cpus, error);
  }
  slice.end();  // the status thread, the model watcher's and the HTTP server's: the default
  s.status = std::thread([&s] {
    name_this_thread("lc-status");
    s.status_loop();
  });
  if (core::Status st = s.start_watcher_and_http(*this); !st) {
    stop();
    return st;
  }
  log(spdlog::level::info,
      "lanecastd '{}' up: domain {}, partitions [{}], {} worker(s), max batch {}, intent deadline "
      "{} ms, http {}, participant {}, CPUs {} (ingestion {}, workers {}), time slice {}",
      c.service.instance, c.dds.domain_id, fmt::join(c.dds.partitions, ","), p.workers,
      c.service.max_batch, c.dds.intent_deadline_ms.count(),
      c.http.port != 0 ? c.http.address + ":" + std::to_string(s.http.port()) : "off",
      wire::guid_text(s.topics.participant.get()), cpu_list_text(p.allowed),
      p.ingest_cpus.empty() ? "any" : cpu_list_text(p.ingest_cpus),
      p.worker_cpus.empty() ? "any" : cpu_list_text(p.worker_cpus),
      slice_ns == 0 ? std::string("the kernel's")
                    : fmt::format("{} ms", c.service.time_slice_ms.count()));
  return core::Status::ok();
}

void Service::Impl::ingestion_loop() {
  Ingestion work(config,
                 {waitset.get(), state_reader.get(), geometry_reader.get(), ros2_state_reader.get(),
                  ros2_geometry_reader.get()},
                 *pool, metrics);
  work.run(stopping, heartbeat_ns, model_window);
}

// The ROS 2 mirrors' readers (attached to the waitset) and writers, in the default partition.
void Service::Impl::create_ros2_entities(int workers) {
  const dds_entity_t p = topics.participant.get();
  ros2_subscriber =
      wire::Entity(dds_create_subscriber(p, nullptr, nullptr), "create ROS 2 subscriber");
  wire::Qos state_q;
  wire::ros2_vehicle_state_reader_qos(state_q);
  ros2_state_reader =
      wire::Entity(dds_create_reader(ros2_subscriber.get(), topics.ros2_vehicle_state.get(),
                                     state_q.get(), nullptr),
                   "create rt/lanecast/vehicle_state reader");
  wire::Qos geometry_q;
  wire::ros2_road_geometry_reader_qos(geometry_q);
  ros2_geometry_reader =
      wire::Entity(dds_create_reader(ros2_subscriber.get(), topics.ros2_road_geometry.get(),
                                     geometry_q.get(), nullptr),
                   "create rt/lanecast/road_geometry reader");
  for (const wire::Entity* reader : {&ros2_state_reader, &ros2_geometry_reader}) {
    wire::check(dds_waitset_attach(waitset.get(), reader->get(), 0), "attach ROS 2 reader");
    wire::check(dds_set_status_mask(reader->get(), DDS_DATA_AVAILABLE_STATUS),
                "set ROS 2 reader status mask");
  }
  ros2_publisher =
      wire::Entity(dds_create_publisher(p, nullptr, nullptr), "create ROS 2 publisher");
  wire::Qos q;
  wire::ros2_intent_writer_qos(q, to_ns(config.dds.liveliness_lease_ms));
  for (int i = 0; i < workers; ++i) {
    ros2_intent_writers.emplace_back(
        dds_create_writer(ros2_publisher.get(), topics.ros2_intent.get(), q.get(), nullptr),
        "create rt/lanecast/lane_change_intent writer");
  }
  wire::Qos status_q;
  wire::status_qos(status_q);
  ros2_status_writer = wire::Entity(
      dds_create_writer(ros2_publisher.get(), topics.ros2_status.get(), status_q.get(), nullptr),
      "create rt/lanecast/service_status writer");
}

void Service::Impl::publish_status(double period_s, Histogram::Snapshot& last_latency,
                                   std::uint64_t& last_accepted, std::uint64_t& last_published,
                                   std::uint64_t& last_windows, std::uint64_t& last_batches) {
  poll_intent_writer();
  watch_instance_name();
  watch_keyless_readers();
  const WorkerCounters& wc = pool->counters();
  metrics.copy(wc);
  metrics.queue_depth.set(static_cast<double>(pool->queue_depth()));
  metrics.queue_backlog.set(std::chrono::duration<double>(pool->queue_backlog()).count());

  const Histogram::Snapshot latency_now = metrics.latency.snapshot();
  const Histogram::Snapshot window = latency_now.minus(last_latency);
  last_latency = latency_now;
  const ServedModel served = models.current();

  StatusFields st{};
  metrics.copy_to(st);  // every figure the metrics table publishes in the status
  wire::copy_text(config.service.instance, st.instance);
  st.time_ns = dds_time();
  const std::uint64_t accepted = metrics.accepted.value();
  const std::uint64_t published = metrics.published.value();
  st.input_rate_hz = static_cast<double>(accepted - last_accepted) / period_s;
  st.output_rate_hz = static_cast<double>(published - last_published) / period_s;
  last_accepted = accepted;
  last_published = published;
  const std::uint64_t windows = wc.windows.load();
  const std::uint64_t batches = wc.batches.load();
  st.mean_batch_size = batches > last_batches ? static_cast<double>(windows - last_windows) /
                                                    static_cast<double>(batches - last_batches)
                                              : 0.0;
  last_windows = windows;
  last_batches = batches;
  st.latency_p50_ms = window.quantile(0.5) * 1e3;
  st.latency_p99_ms = window.quantile(0.99) * 1e3;
  st.latency_max_ms = window.max_bound_s() * 1e3;
  const auto rejected = [this](RejectReason r) {
    return metrics.rejected[static_cast<std::size_t>(r)]->value();
  };
  st.rejected_zero_id = rejected(RejectReason::kZeroId);
  st.rejected_non_finite = rejected(RejectReason::kNonFinite);
  st.rejected_out_of_range = rejected(RejectReason::kOutOfRange);
  st.rejected_unknown_lane = rejected(RejectReason::kUnknownLane);
  st.rejected_bad_direction = rejected(RejectReason::kBadDirection);
  st.rejected_time_backwards = rejected(RejectReason::kTimeBackwards);
  st.rejected_time_duplicate = rejected(RejectReason::kTimeDuplicate);
  st.rejected_capacity = rejected(RejectReason::kCapacity);
  st.rejected_admission = rejected(RejectReason::kAdmission);
  st.superseded_rate_hz = static_cast<double>(st.superseded - last_superseded) / period_s;
  st.overloaded = st.superseded > last_superseded;
  last_superseded = st.superseded;
  metrics.overloaded.set(st.overloaded ? 1.0 : 0.0);
  st.windows_unbuildable = metrics.unbuildable.value() + metrics.no_model.value();
  if (served.model) {
    wire::copy_text(served.model->name(), st.model_name);
    wire::copy_text(served.model->version(), st.model_version);
  }
  st.model_loaded_ns = served.loaded_unix_ns;
  st.ownership_strength = config.dds.ownership_strength;
  const lanecast_ServiceStatus& wire_status = st;
  dds_write(status_writer.get(), &wire_status);
  dds_write_flush(status_writer.get());
  if (ros2_status_writer) {
    const auto ros2 = wire::mirror<lanecast_msgs_msg_dds__ServiceStatus_>(wire_status);
    dds_write(ros2_status_writer.get(), &ros2);
    dds_write_flush(ros2_status_writer.get());
  }
}

void Service::Impl::poll_intent_writer() const {
  // Deadlines are per instance, and each instance has one writer: their misses add up. A reader
  // is matched (or refused) by every writer alike: the figure of one writer is the service's.
  std::uint64_t missed = 0;
  std::uint32_t refused = 0;
  std::optional<std::uint32_t> readers;
  for (const wire::Entity& writer : intent_writers) {
    dds_offered_deadline_missed_status_t deadline{};
    if (dds_get_offered_deadline_missed_status(writer.get(), &deadline) >= 0) {
      missed += deadline.total_count;
    }
    dds_offered_incompatible_qos_status_t incompatible{};
    if (dds_get_offered_incompatible_qos_status(writer.get(), &incompatible) >= 0) {
      refused = std::max(refused, incompatible.total_count);
    }
    dds_publication_matched_status_t matched{};
    if (dds_get_publication_matched_status(writer.get(), &matched) >= 0) {
      readers = std::min(readers.value_or(matched.current_count), matched.current_count);
    }
  }
  metrics.deadline_missed.set(missed);
  metrics.incompatible_readers.set(refused);
  if (readers) metrics.readers.set(*readers);
  if (!ros2_intent_writers.empty()) {
    dds_publication_matched_status_t matched{};
    if (dds_get_publication_matched_status(ros2_intent_writers.front().get(), &matched) >= 0) {
      metrics.ros2_readers.set(matched.current_count);
    }
  }
}

void Service::Impl::status_loop() {
  const auto period =
      std::chrono::duration_cast<std::chrono::microseconds>(config.service.status_period_ms);
  Histogram::Snapshot last_latency;
  std::uint64_t last_accepted = 0;
  std::uint64_t last_published = 0;
  std::uint64_t last_windows = 0;
  std::uint64_t last_batches = 0;
  auto last = Clock::now();
  auto last_trim = last;
  const Seconds trim_period = config.service.heap_trim_period_s;
  std::unique_lock lock(status_mutex);
  while (!stopping.load()) {
    status_wake.wait_for(lock, period, [this] { return stopping.load(); });
    const auto now = Clock::now();
    const double period_s = std::chrono::duration<double>(now - last).count();
    last = now;
    if (period_s > 0.0) {
      publish_status(period_s, last_latency, last_accepted, last_published, last_windows,
                     last_batches);
    }
    // Vehicles come and go, and the memory freed with them stays resident in the heap; a model
    // load trims it, but a service may never load another model (bench/soak.sh with HEAP=1).
    if (trim_period.count() > 0.0 && now - last_trim >= trim_period) {
      last_trim = now;
      return_free_memory();
    }
  }
}

void Service::reload_model() { impl_->watcher.reload(); }

void Service::stop() {
  Impl& s = *impl_;
  std::lock_guard stop_lock(s.stop_mutex);
  if (s.stopped.exchange(true)) return;
  const auto started = Clock::now();
  s.stopping.store(true);
  if (s.guard) dds_set_guardcondition(s.guard.get(), true);
  if (s.ingestion.joinable()) s.ingestion.join();
  if (s.pool) s.pool->stop();  // drains: every queued window is predicted and published
  // After the drain: a load in progress sees `stopping` and gives up (on a saturated host, at its
  // background priority, after up to ~0.1 s).
  s.watcher.stop();
  { std::lock_guard lock(s.status_mutex); }
  s.status_wake.notify_all();
  if (s.status.joinable()) s.status.join();
  s.http.stop();
  if (s.dds_up.load()) {
    s.poll_intent_writer();  // the final figures
    // Deleting a writer unregisters every intent instance it still has.
    s.intent_writers.clear();
    s.ros2_intent_writers.clear();
    s.topics.participant.reset();
    s.dds_up.store(false);
  }
  log(spdlog::level::info,
      "lanecastd stopped in {:.0f} ms: {} samples accepted, {} intents published",
      std::chrono::duration<double, std::milli>(Clock::now() - started).count(),
      s.metrics.accepted.value(), s.metrics.published.value());
}

bool Service::healthy(std::string& reason) const {
  const std::int64_t age = steady_now_ns() - impl_->heartbeat_ns.load();
  if (impl_->stopping.load()) {
    reason = "stopping";
    return false;
  }
  if (age > 5'000'000'000) {
    reason = "the ingestion loop has not turned for " + std::to_string(age / 1'000'000) + " ms";
    return false;
  }
  return true;
}

bool Service::ready(std::string& reason) const {
  if (!impl_->models.current().model) {
    reason = "no model loaded";
    return false;
  }
  if (!impl_->dds_up.load()) {
    reason = "DDS is not up";
    return false;
  }
  return healthy(reason);
}

std::string Service::metrics_text() const {
  impl_->metrics.update_memory();
  return impl_->registry.render_prometheus();
}
int Service::http_port() const { return impl_->http.port(); }

Service::Figures Service::figures() const {
  Impl& s = *impl_;
  if (s.pool) s.metrics.copy(s.pool->counters());  // else: the status thread's last copy
  if (s.dds_up.load()) s.poll_intent_writer();     // else: the last figures polled
  Figures f;
  static_cast<MetricValues&>(f) = s.metrics.values();
  const ServedModel served = s.models.current();
  if (served.model) {
    f.model_name = served.model->name();
    f.model_version = served.model->version();
  }
  return f;
}

}  // namespace lanecast::service
