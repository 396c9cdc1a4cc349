#include "service/service.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>
#include <span>
#include <unordered_map>
#include <vector>

#include "service/dds/instance_peers.hpp"
#include "service/inference/model_loader.hpp"
#include "service/inference/model_watcher.hpp"
#include "service/inference/worker_pool.hpp"
#include "service/ops/cpus.hpp"
#include "service/ops/http_server.hpp"
#include "service/ops/logging.hpp"
#include "service/ops/memory.hpp"
#include "service/ops/metrics.hpp"
#include "service/ops/scheduling.hpp"
#include "service/ops/thread_name.hpp"
#include "service/session/session_manager.hpp"
#include "wire/conversions.hpp"
#include "wire/topics.hpp"

static_assert(lanecast::service::kMaxReaderDepth == lanecast::wire::kMaxQueuedStatesPerVehicle,
              "a KEEP_LAST reader queues no more of a vehicle's states than a KEEP_ALL one");

namespace lanecast::service {
namespace {

using Clock = std::chrono::steady_clock;

template <typename Duration>
dds_duration_t to_ns(Duration d) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(d).count();
}

// The CPUs a CPU-positions option names among those the process may run on.
core::Result<std::vector<int>> configured_cpus(const std::string& text, const char* option,
                                               std::span<const int> allowed) {
  core::Result<std::vector<int>> positions = parse_cpu_positions(text, option);
  if (!positions) return positions.status();
  return cpus_at_positions(positions.value(), allowed, option);
}

core::Status pin_error(const char* option, std::span<const int> cpus, int error) {
  return core::Status::io_error(std::string(option) + ": cannot run threads on CPU(s) " +
                                cpu_list_text(cpus) + ": " + std::strerror(error));
}

// The service's metrics, registered once.
struct Metrics {
  explicit Metrics(MetricsRegistry& r)
      : received(r.counter("lanecast_samples_received_total", "VehicleState samples taken")),
        accepted(r.counter("lanecast_samples_accepted_total", "samples that passed validation")),
        decimated(r.counter("lanecast_samples_decimated_total",
                            "samples faster than the frame rate (neighbour states only)")),
        geometry_rejected(r.counter("lanecast_geometry_rejected_total",
                                    "RoadGeometry samples with invalid markings")),
        windows(r.counter("lanecast_windows_total", "windows built by the session manager")),
        window_resets(r.counter("lanecast_window_resets_total",
                                "ego windows restarted after a gap in its samples")),
        histories_grown(r.counter("lanecast_histories_grown_total",
                                  "vehicle histories enlarged to hold a backlog's states")),
        history_overflows(r.counter("lanecast_history_overflows_total",
                                    "states still needed, dropped from a history at its bound")),
        steps_timed_out(
            r.counter("lanecast_steps_timed_out_total", "time steps closed by the alignment wait")),
        newcomers_missed(r.counter("lanecast_steps_without_newcomers_total",
                                   "time steps closed by the newcomer wait without the state "
                                   "of a vehicle that had sent one")),
        role_disagreements(r.counter("lanecast_role_disagreements_total",
                                     "reported neighbour ids differing from computed roles")),
        superseded(r.counter("lanecast_windows_superseded_total",
                             "windows replaced by a newer one of the same ego before inference")),
        recomputed_fp32(
            r.counter("lanecast_windows_recomputed_fp32_total",
                      "uncertain windows the BF16 or INT8 path computed again in FP32")),
        unbuildable(r.counter("lanecast_windows_unbuildable_total",
                              "windows the current model could not be given")),
        no_model(r.counter("lanecast_windows_without_model_total",
                           "windows that arrived before any model was loaded")),
        published(r.counter("lanecast_intents_published_total", "intents written")),
        publish_errors(r.counter("lanecast_intent_write_errors_total", "failed intent writes")),
        unregistered(r.counter("lanecast_intent_instances_unregistered_total",
                               "intent instances unregistered (egos gone)")),
        evicted(
            r.counter("lanecast_vehicles_evicted_total", "vehicles removed (silent or disposed)")),
        deadline_missed(r.counter("lanecast_intent_deadline_missed_total",
                                  "offered-deadline misses of the intent writer")),
        incompatible(r.counter("lanecast_intent_incompatible_qos_total",
                               "intent readers refused for incompatible QoS")),
        model_swaps(r.counter("lanecast_model_swaps_total", "models swapped in")),
        model_rejects(r.counter("lanecast_model_rejects_total", "model files rejected")),
        duplicates_seen(r.counter("lanecast_duplicate_instances_seen_total",
                                  "services seen publishing this instance name on these "
                                  "partitions, not as a primary/standby pair")),
        batches(r.counter("lanecast_batches_total", "batched forwards")),
        vehicles(r.gauge("lanecast_active_vehicles", "vehicles held")),
        egos(r.gauge("lanecast_active_egos", "vehicles with a full window")),
        queue_depth(r.gauge("lanecast_queue_depth", "windows waiting for a worker")),
        queue_backlog(r.gauge("lanecast_queue_backlog_seconds",
                              "the longest worker queue's estimated time to serve (entries times "
                              "their recent CPU time, at the worker's share of a CPU; compared "
                              "with service.supersede_backlog_ms)")),
        pending_steps(r.gauge("lanecast_pending_steps", "time steps waiting for vehicles")),
        readers(r.gauge("lanecast_intent_readers", "matched intent readers")),
        duplicates(r.gauge("lanecast_duplicate_instances",
                           "services publishing this instance name on these partitions now, not "
                           "as a primary/standby pair (clients get their intents too)")),
        overloaded(r.gauge("lanecast_overloaded",
                           "1 when windows were shed (superseded) in the last status period")),
        model_loaded(r.gauge("lanecast_model_loaded_timestamp_seconds",
                             "wall clock of the current model's load")),
        latency(r.histogram("lanecast_receive_to_publish_seconds",
                            "receipt of an ego's state to the write of its intent")),
        end_to_end(r.histogram("lanecast_state_write_to_publish_seconds",
                               "DDS source timestamp of the ego's state to the write of its "
                               "intent (writer clock; meaningful with synchronised clocks)")),
        step_wait(r.histogram("lanecast_step_wait_seconds",
                              "receipt of an ego's state to its window joining a worker's queue "
                              "(the wait for the segment's other vehicles, and the window's "
                              "assembly)")),
        queue_wait(r.histogram("lanecast_queue_wait_seconds",
                               "a window's wait in its worker's queue until its batch is taken")),
        batch_inference(r.histogram("lanecast_batch_inference_seconds",
                                    "a batch's feature encoding and forward, per batch")),
        batch_publish(r.histogram("lanecast_batch_publish_seconds",
                                  "the end of a batch's forward to its intents written and "
                                  "flushed, per batch")) {
    for (int i = 1; i < kNumRejectReasons; ++i) {
      rejected[static_cast<std::size_t>(i)] = &r.counter(
          "lanecast_samples_rejected_total", "samples dropped, by reason",
          "reason=\"" + std::string(reject_reason_name(static_cast<RejectReason>(i))) + "\"");
    }
    // Read at each scrape (update_memory); registered only where they can be read, so that a
    // figure the platform does not give never shows as a zero.
    if (resident_bytes()) {
      resident = &r.gauge("process_resident_memory_bytes", "resident set size of the process");
    }
    if (heap_figures()) {
      heap_in_use = &r.gauge("lanecast_heap_in_use_bytes",
                             "glibc heap: allocated and not freed, over every arena (mallinfo2)");
      heap_free = &r.gauge("lanecast_heap_free_bytes",
                           "glibc heap: free inside the arenas, resident until trimmed");
      heap_mmapped =
          &r.gauge("lanecast_heap_mmapped_bytes", "glibc heap: large blocks mapped on their own");
    }
  }
  // A read that fails keeps the last figure rather than showing a zero.
  void update_memory() {
    if (const std::optional<double> rss = resident_bytes(); resident && rss) resident->set(*rss);
    if (const std::optional<HeapFigures> h = heap_figures(); heap_in_use && h) {
      heap_in_use->set(h->in_use_bytes);
      heap_free->set(h->free_bytes);
      heap_mmapped->set(h->mmapped_bytes);
    }
  }
  Counter& received;
  Counter& accepted;
  Counter& decimated;
  Counter& geometry_rejected;
  Counter& windows;
  Counter& window_resets;
  Counter& histories_grown;
  Counter& history_overflows;
  Counter& steps_timed_out;
  Counter& newcomers_missed;
  Counter& role_disagreements;
  Counter& superseded;
  Counter& recomputed_fp32;
  Counter& unbuildable;
  Counter& no_model;
  Counter& published;
  Counter& publish_errors;
  Counter& unregistered;
  Counter& evicted;
  Counter& deadline_missed;
  Counter& incompatible;
  Counter& model_swaps;
  Counter& model_rejects;
  Counter& duplicates_seen;
  Counter& batches;
  Gauge& vehicles;
  Gauge& egos;
  Gauge& queue_depth;
  Gauge& queue_backlog;
  Gauge& pending_steps;
  Gauge& readers;
  Gauge& duplicates;
  Gauge& overloaded;
  Gauge& model_loaded;
  Histogram& latency;
  Histogram& end_to_end;
  Histogram& step_wait;
  Histogram& queue_wait;
  Histogram& batch_inference;
  Histogram& batch_publish;
  std::array<Counter*, kNumRejectReasons> rejected{};
  Gauge* resident = nullptr;
  Gauge* heap_in_use = nullptr;
  Gauge* heap_free = nullptr;
  Gauge* heap_mmapped = nullptr;
};

// Writes intents to DDS; called from the workers, each with an intent writer of its own (an ego
// always goes through the same worker, so through the same writer, and its intents stay in
// order), so no worker waits for another's write and flush. A batch is written and flushed
// under its writer's lock: only that worker takes it (uncontended), and it keeps a batch's
// samples together should two threads ever share a worker index.
class DdsIntentSink : public IntentSink {
 public:
  DdsIntentSink(const std::vector<wire::Entity>& writers, Metrics& metrics) : metrics_(metrics) {
    for (const wire::Entity& w : writers) writers_.push_back(std::make_unique<Writer>(w.get()));
  }
  void publish(std::size_t worker, std::span<const Intent> intents) override {
    Writer& w = *writers_[worker % writers_.size()];
    std::lock_guard lock(w.mutex);
    lanecast_LaneChangeIntent message{};
    std::uint64_t errors = 0;
    for (const Intent& intent : intents) {
      const std::int64_t now = steady_now_ns();
      wire::intent_to_wire(intent, now - intent.receive_ns, message);
      if (dds_write_ts(w.writer, &message, intent.source_time_ns) < 0) ++errors;
    }
    dds_write_flush(w.writer);
    // Latency up to the flush: when the batch left the process.
    const std::int64_t sent = steady_now_ns();
    const std::int64_t sent_wall = dds_time();  // the wall clock of DDS source timestamps
    const auto seconds = [](std::int64_t from_ns, std::int64_t to_ns) {
      return static_cast<double>(to_ns - from_ns) * 1e-9;
    };
    // The metrics are shared by the workers: added once per batch.
    for (const Intent& intent : intents) {
      w.latency.observe(seconds(intent.receive_ns, sent));
      if (intent.written_ns > 0) {
        w.end_to_end.observe(static_cast<double>(sent_wall - intent.written_ns) * 1e-9);
      }
      w.step_wait.observe(seconds(intent.receive_ns, intent.queued_ns));
      w.queue_wait.observe(seconds(intent.queued_ns, intent.batch_taken_ns));
    }
    w.latency.add_to(metrics_.latency);
    w.end_to_end.add_to(metrics_.end_to_end);
    w.step_wait.add_to(metrics_.step_wait);
    w.queue_wait.add_to(metrics_.queue_wait);
    if (errors > 0) metrics_.publish_errors.add(errors);
    if (intents.size() > errors) metrics_.published.add(intents.size() - errors);
    if (!intents.empty()) {
      const Intent& first = intents.front();
      metrics_.batch_inference.observe(seconds(first.batch_taken_ns, first.batch_inferred_ns));
      metrics_.batch_publish.observe(seconds(first.batch_inferred_ns, sent));
    }
  }
  void unregister(std::size_t worker, std::int32_t ego_id, std::uint32_t segment_id) override {
    Writer& w = *writers_[worker % writers_.size()];
    lanecast_LaneChangeIntent key{};
    key.ego_id = ego_id;
    key.segment_id = segment_id;
    std::lock_guard lock(w.mutex);
    if (dds_unregister_instance(w.writer, &key) >= 0) metrics_.unregistered.add();
    dds_write_flush(w.writer);
  }

 private:
  struct Writer {
    explicit Writer(dds_entity_t w) : writer(w) {}
    dds_entity_t writer;
    std::mutex mutex;
    // A batch's latencies, with mutex held.
    HistogramTally latency, end_to_end, step_wait, queue_wait;
  };
  std::vector<std::unique_ptr<Writer>> writers_;
  Metrics& metrics_;
};

}  // namespace

struct Service::Impl {
  explicit Impl(ServiceConfig c) : config(std::move(c)), metrics(registry) {}

  ServiceConfig config;
  Precision precision = config.service.precision;
  MetricsRegistry registry;
  Metrics metrics;
  ModelStore models;
  ModelTrust trust;  // from trust.*, read once at start
  // The current model's window shape, frames and stride packed (ingestion reads): a plain
  // integer, lock-free with every compiler (a struct may need libatomic).
  std::atomic<std::uint64_t> model_window{pack(WindowShape{})};
  static std::uint64_t pack(WindowShape w) {
    return static_cast<std::uint32_t>(w.frames) |
           (std::uint64_t{static_cast<std::uint32_t>(w.stride)} << 32U);
  }
  static WindowShape unpack(std::uint64_t v) {
    return {static_cast<int>(v & 0xFFFFFFFFU), static_cast<int>(v >> 32U)};
  }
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
  std::unique_ptr<wire::InstancePeers> peers;  // status thread, once started
  wire::Entity waitset;
  wire::Entity guard;
  std::unique_ptr<DdsIntentSink> sink;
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
  model_window.store(pack({m.spec().frames, m.spec().frame_stride}));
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
    metrics.duplicates_seen.add();
    log(spdlog::level::err,
        "service.instance '{}' is also published by participant {} (model '{}', ownership "
        "strength {}, this one {}): clients get intents from both",
        config.service.instance, peer.participant, peer.model_name, peer.ownership_strength, own);
  }
  const std::vector<wire::InstancePeer> now = peers->current();
  metrics.duplicates.set(static_cast<double>(
      std::count_if(now.begin(), now.end(), [own](const wire::InstancePeer& peer) {
        return !wire::may_share_instance_name(own, peer.ownership_strength);
      })));
}

core::Status Service::start() {
  Impl& s = *impl_;
  const ServiceConfig& c = s.config;
  if (c.service.model.empty()) {
    return core::Status::invalid_argument("service.model: a model file or directory is required");
  }
  core::Result<ModelTrust> trust = ModelTrust::create(c.trust.public_key, c.trust.pinned_sha256);
  if (!trust) return trust.status();
  s.trust = std::move(trust.value());
  s.load_model(true);
  if (!s.models.current().model) {
    return core::Status::failed_precondition("no valid model at " + c.service.model);
  }
  const std::vector<int> allowed = allowed_cpus();
  core::Result<std::vector<int>> ingest_cpus =
      configured_cpus(c.service.ingest_cpus, "service.ingest_cpus", allowed);
  if (!ingest_cpus) return ingest_cpus.status();
  core::Result<std::vector<int>> worker_cpus =
      configured_cpus(c.service.worker_cpus, "service.worker_cpus", allowed);
  if (!worker_cpus) return worker_cpus.status();
  const int workers = c.service.workers > 0          ? c.service.workers
                      : !worker_cpus.value().empty() ? static_cast<int>(worker_cpus.value().size())
                                                     : usable_cpus();
  // The serving threads (Cyclone's, the workers, the ingestion) inherit the time slice of the
  // thread that starts them: this one's, until they run.
  const auto slice_ns = static_cast<std::uint64_t>(to_ns(c.service.time_slice_ms));
  TimeSliceScope slice(slice_ns);
  if (slice.error() != 0) {
    log(spdlog::level::warn,
        "service.time_slice_ms: the kernel refused {} ms ({}); serving with its default",
        c.service.time_slice_ms.count(), std::strerror(slice.error()));
  } else if (slice_ns != 0 && !this_thread_is_real_time() && time_slice_ns() != slice_ns) {
    log(spdlog::level::warn,
        "service.time_slice_ms: this kernel does not report custom time slices (Linux 6.12 "
        "and later do): {} ms has no effect",
        c.service.time_slice_ms.count());
  }
  try {
    // Cyclone's threads start with the domain, the first participant, on the creating thread's
    // CPUs: this thread's, on the ingestion's CPUs for the while.
    if (const int error = pin_thread(pthread_self(), ingest_cpus.value())) {
      return pin_error("service.ingest_cpus", ingest_cpus.value(), error);
    }
    struct RestoreCpus {
      const std::vector<int>& cpus;
      ~RestoreCpus() { pin_thread(pthread_self(), cpus); }
    } restore{allowed};
    // With write batching the workers flush after each batch, the status thread after each
    // status.
    s.topics = wire::create_topics(c.dds.domain_id, wire::kAllTopics, c.dds.write_batch);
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
    if (core::Status st = s.check_instance_name(); !st) {
      stop();
      return st;
    }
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
  } catch (const wire::DdsError& e) {
    return core::Status::io_error(std::string("DDS: ") + e.what());
  }
  s.dds_up.store(true);

  s.sink = std::make_unique<DdsIntentSink>(s.intent_writers, s.metrics);
  WorkerOptions w;
  w.workers = workers;
  w.max_batch = static_cast<std::size_t>(c.service.max_batch);
  w.max_delay = std::chrono::duration_cast<std::chrono::microseconds>(c.service.max_delay_ms);
  w.sensor_view = c.sensor_view_options();
  w.precision = s.precision;
  w.supersede = c.service.supersede;
  w.supersede_backlog =
      std::chrono::duration_cast<std::chrono::microseconds>(c.service.supersede_backlog_ms);
  s.pool = std::make_unique<WorkerPool>(w, s.models, *s.sink);
  if (const int error = s.pool->pin_workers(worker_cpus.value())) {
    stop();
    return pin_error("service.worker_cpus", worker_cpus.value(), error);
  }

  s.heartbeat_ns.store(steady_now_ns());
  s.ingestion = std::thread([&s] {
    name_this_thread("lc-ingest");
    s.ingestion_loop();
  });
  if (const int error = pin_thread(s.ingestion.native_handle(), ingest_cpus.value())) {
    stop();
    return pin_error("service.ingest_cpus", ingest_cpus.value(), error);
  }
  slice.end();  // the status thread, the model watcher's and the HTTP server's: the default
  s.status = std::thread([&s] {
    name_this_thread("lc-status");
    s.status_loop();
  });
  if (core::Status st =
          s.watcher.start(c.service.model, c.service.watch_model, std::chrono::milliseconds(200),
                          [&s] { s.load_model(false); });
      !st) {
    stop();
    return st.with_context("model watcher");
  }
  if (c.http.port != 0) {
    HttpHandlers handlers;
    handlers.healthy = [this](std::string& reason) { return healthy(reason); };
    handlers.ready = [this](std::string& reason) { return ready(reason); };
    handlers.metrics = [this] { return metrics_text(); };
    if (core::Status st = s.http.start(c.http.address, c.http.port, std::move(handlers)); !st) {
      stop();
      return st;
    }
  }
  log(spdlog::level::info,
      "lanecastd '{}' up: domain {}, partitions [{}], {} worker(s), max batch {}, intent deadline "
      "{} ms, http {}, participant {}, CPUs {} (ingestion {}, workers {}), time slice {}",
      c.service.instance, c.dds.domain_id, fmt::join(c.dds.partitions, ","), w.workers,
      c.service.max_batch, c.dds.intent_deadline_ms.count(),
      c.http.port != 0 ? c.http.address + ":" + std::to_string(s.http.port()) : "off",
      wire::guid_text(s.topics.participant.get()), cpu_list_text(allowed),
      ingest_cpus.value().empty() ? "any" : cpu_list_text(ingest_cpus.value()),
      worker_cpus.value().empty() ? "any" : cpu_list_text(worker_cpus.value()),
      slice_ns == 0 ? std::string("the kernel's")
                    : fmt::format("{} ms", c.service.time_slice_ms.count()));
  return core::Status::ok();
}

void Service::Impl::ingestion_loop() {
  SessionManager session(config.session_options());
  session.set_window(unpack(model_window.load()));
  const auto max_take = static_cast<std::size_t>(config.dds.max_samples_per_take);
  std::vector<void*> samples(max_take, nullptr);
  std::vector<dds_sample_info_t> infos(max_take);
  std::vector<std::int32_t> evicted;
  std::vector<std::int32_t> departed;
  std::unordered_map<dds_instance_handle_t, std::int32_t> instance_ids;
  // A vehicle whose writer unregistered it leaves after the last of its queued states: in a
  // backlog every one of them reports the instance as no longer alive (one that left at the
  // first came back as a new vehicle at the next, its window lost). When a full take ended on
  // its states, more may wait. A take starts at the oldest instance that holds samples, which is
  // then the one it was cut short in: the vehicle leaves unless the next take starts with it.
  // (Waiting for the reader to drain instead held a step open, and the vehicles' histories
  // overflowed, for as long as a backlog lasted.)
  struct Unregistered {
    dds_instance_handle_t instance = 0;
    std::int32_t vehicle_id = 0;
  };
  std::vector<Unregistered> unregistered;
  // A step's windows go to the workers together, once the session manager has built them all.
  std::vector<WindowRequest> windows;
  const auto submit = [&windows](WindowRequest&& r) { windows.push_back(std::move(r)); };
  // Hands the step's windows to the workers; their buffers come back for the next windows.
  // `drained`: the input is drained for now, so no window waits for a fuller batch.
  const auto submit_windows = [&](bool drained) {
    pool->submit_all(windows, drained);
    for (WindowRequest& spent : windows) session.recycle(std::move(spent.scenes));
    windows.clear();
  };
  const auto period = to_ns(config.service.housekeeping_period_ms);
  std::vector<RateLimitedLog> reject_logs(
      kNumRejectReasons,
      RateLimitedLog(std::chrono::nanoseconds(to_ns(config.log.reject_log_period_ms))));
  std::uint64_t received = 0;
  std::int64_t last_eviction = steady_now_ns();
  std::int64_t last_release = last_eviction;
  const auto release_period_ns = to_ns(config.service.heap_trim_period_s);
  std::vector<dds_attach_t> triggered(3);
  const auto coalesce =
      std::chrono::duration_cast<std::chrono::microseconds>(config.dds.take_coalesce_us);

  while (!stopping.load(std::memory_order_relaxed)) {
    const dds_return_t woke =
        dds_waitset_wait(waitset.get(), triggered.data(), triggered.size(), period);
    if (stopping.load(std::memory_order_relaxed)) break;
    // Let the receive thread finish delivering the packet before the take (config.hpp).
    if (woke > 0 && coalesce.count() > 0) std::this_thread::sleep_for(coalesce);
    heartbeat_ns.store(steady_now_ns(), std::memory_order_relaxed);
    session.set_window(unpack(model_window.load(std::memory_order_relaxed)));

    // Road geometry (rare).
    for (;;) {
      samples[0] = nullptr;
      const int n = dds_take(geometry_reader.get(), samples.data(), infos.data(), max_take,
                             static_cast<uint32_t>(max_take));
      if (n <= 0) break;
      for (int i = 0; i < n; ++i) {
        if (!infos[static_cast<std::size_t>(i)].valid_data) continue;
        const auto* g =
            static_cast<const lanecast_RoadGeometry*>(samples[static_cast<std::size_t>(i)]);
        core::Result<core::LaneGeometry> lanes = wire::geometry_from_wire(*g);
        if (!lanes) {
          metrics.geometry_rejected.add();
          log(spdlog::level::warn, "RoadGeometry of segment {} rejected: {}", g->segment_id,
              lanes.status().message());
          continue;
        }
        log(spdlog::level::info, "geometry of segment {}: {} + {} lanes", g->segment_id,
            lanes.value().lanes_per_direction(1), lanes.value().lanes_per_direction(2));
        session.set_geometry(g->segment_id, std::move(lanes.value()));
      }
      dds_return_loan(geometry_reader.get(), samples.data(), n);
    }

    // Vehicle states, in bounded takes so housekeeping keeps its period.
    bool reader_drained = false;
    for (int round = 0; round < 64; ++round) {
      samples[0] = nullptr;
      const int n = dds_take(state_reader.get(), samples.data(), infos.data(), max_take,
                             static_cast<uint32_t>(max_take));
      if (n <= 0) {
        reader_drained = true;
        break;
      }
      const std::int64_t now = steady_now_ns();
      for (const Unregistered& u : unregistered) {
        if (u.instance != infos[0].instance_handle) session.mark_leaving(u.vehicle_id);
      }
      unregistered.clear();  // one the take starts with: its states below decide
      for (int k = 0; k < n; ++k) {
        const auto i = static_cast<std::size_t>(k);
        const auto* state = static_cast<const lanecast_VehicleState*>(samples[i]);
        if (!infos[i].valid_data) {
          // The vehicle's writer disposed or unregistered it: it has left. (Invalid samples do
          // not carry the key reliably: the instance handle tells which vehicle it was.)
          if (infos[i].instance_state != DDS_IST_ALIVE) {
            const auto it = instance_ids.find(infos[i].instance_handle);
            if (it != instance_ids.end()) {
              session.mark_leaving(it->second);
              instance_ids.erase(it);
            }
          }
          continue;
        }
        ++received;
        if (infos[i].instance_state != DDS_IST_ALIVE) {
          // One of its last samples, the unregister folded in: ingested, then it leaves (below).
          instance_ids.erase(infos[i].instance_handle);
        } else {
          instance_ids.try_emplace(infos[i].instance_handle, state->vehicle_id);
        }
        const VehicleSample sample = wire::sample_from_wire(*state, now, infos[i].source_timestamp);
        const RejectReason reason = session.ingest(sample, now);
        // A refused new id is not kept (a flood of them would stay in the map for good).
        if (reason != RejectReason::kNone && !session.holds(state->vehicle_id)) {
          instance_ids.erase(infos[i].instance_handle);
        }
        if (infos[i].instance_state != DDS_IST_ALIVE) {
          // A take returns an instance's samples together: its last one in the take is its last
          // queued one, unless the take ended there, full.
          const bool more_follow =
              k + 1 < n && infos[i + 1].instance_handle == infos[i].instance_handle;
          const bool cut_short = k + 1 == n && static_cast<std::size_t>(n) == max_take;
          if (cut_short) {
            unregistered.push_back({infos[i].instance_handle, state->vehicle_id});
          } else if (!more_follow) {
            session.mark_leaving(state->vehicle_id);
          }
        }
        if (reason != RejectReason::kNone) {
          std::uint64_t suppressed = 0;
          if (reject_logs[static_cast<std::size_t>(reason)].allow(Clock::now(), suppressed)) {
            log(spdlog::level::warn,
                "dropped VehicleState of vehicle {} (segment {}, source time {} ns): {}{}",
                state->vehicle_id, state->segment_id, state->source_time_ns,
                reject_reason_name(reason),
                suppressed > 0 ? fmt::format(" ({} more since the last line)", suppressed) : "");
          }
        }
      }
      dds_return_loan(state_reader.get(), samples.data(), n);
      const bool drained = static_cast<std::size_t>(n) < max_take;
      session.advance(now, submit);
      submit_windows(drained);
      if (drained) {
        reader_drained = true;
        break;
      }
    }
    if (reader_drained) {
      for (const Unregistered& u : unregistered) session.mark_leaving(u.vehicle_id);
      unregistered.clear();
    }

    const std::int64_t now = steady_now_ns();
    session.advance(now, submit);
    submit_windows(true);
    departed.clear();
    session.take_departed(departed);
    for (std::int32_t id : departed) pool->submit_unregister(id, 0);
    pool->release();  // the unregisters too
    if (now - last_eviction > 100'000'000) {
      last_eviction = now;
      evicted.clear();
      session.evict_silent(now, evicted);
      for (std::int32_t id : evicted) pool->submit_unregister(id, 0);
      // Vehicles evicted while their writers keep them registered (silent ones).
      if (instance_ids.size() > session.num_vehicles() + 64) {
        std::erase_if(instance_ids,
                      [&session](const auto& entry) { return !session.holds(entry.second); });
        shrink_if_sparse(instance_ids);
      }
      metrics.egos.set(static_cast<double>(session.num_active_egos()));
    }
    // What a backlog's peak left in the buffer pools goes back to the heap, which the status
    // loop's trim of the same period hands back to the system.
    if (release_period_ns > 0 && now - last_release >= release_period_ns) {
      last_release = now;
      session.release_idle_spares();
      pool->release_idle();
      windows.shrink_to_fit();  // empty here
    }

    const SessionCounters& sc = session.counters();
    metrics.received.set(received);
    metrics.accepted.set(sc.accepted);
    for (int r = 1; r < kNumRejectReasons; ++r)
      metrics.rejected[static_cast<std::size_t>(r)]->set(sc.rejected[r]);
    metrics.decimated.set(sc.decimated);
    metrics.windows.set(sc.windows);
    metrics.window_resets.set(sc.window_resets);
    metrics.histories_grown.set(sc.history_grown);
    metrics.history_overflows.set(sc.history_overflows);
    metrics.steps_timed_out.set(sc.steps_timed_out);
    metrics.newcomers_missed.set(sc.newcomers_missed);
    metrics.role_disagreements.set(sc.role_disagreements);
    metrics.evicted.set(sc.evicted);
    metrics.vehicles.set(static_cast<double>(session.num_vehicles()));
    metrics.pending_steps.set(static_cast<double>(session.num_pending_steps()));
  }
  // Intake has stopped: close what is pending so its windows are predicted too.
  session.flush(submit);
  submit_windows(true);
  departed.clear();
  session.take_departed(departed);
  for (std::int32_t id : departed) pool->submit_unregister(id, 0);
  metrics.windows.set(session.counters().windows);
}

void Service::Impl::publish_status(double period_s, Histogram::Snapshot& last_latency,
                                   std::uint64_t& last_accepted, std::uint64_t& last_published,
                                   std::uint64_t& last_windows, std::uint64_t& last_batches) {
  poll_intent_writer();
  watch_instance_name();
  const WorkerCounters& wc = pool->counters();
  metrics.superseded.set(wc.superseded.load());
  metrics.recomputed_fp32.set(wc.recomputed_fp32.load());
  metrics.unbuildable.set(wc.unbuildable.load());
  metrics.no_model.set(wc.no_model.load());
  metrics.batches.set(wc.batches.load());
  metrics.queue_depth.set(static_cast<double>(pool->queue_depth()));
  metrics.queue_backlog.set(std::chrono::duration<double>(pool->queue_backlog()).count());

  const Histogram::Snapshot latency_now = metrics.latency.snapshot();
  const Histogram::Snapshot window = latency_now.minus(last_latency);
  last_latency = latency_now;
  const ServedModel served = models.current();

  lanecast_ServiceStatus st{};
  wire::copy_text(config.service.instance, st.instance);
  st.time_ns = dds_time();
  st.active_vehicles = static_cast<std::uint32_t>(metrics.vehicles.value());
  st.active_egos = static_cast<std::uint32_t>(metrics.egos.value());
  const std::uint64_t accepted = metrics.accepted.value();
  const std::uint64_t published = metrics.published.value();
  st.input_rate_hz = static_cast<double>(accepted - last_accepted) / period_s;
  st.output_rate_hz = static_cast<double>(published - last_published) / period_s;
  last_accepted = accepted;
  last_published = published;
  st.queue_depth = static_cast<std::uint32_t>(metrics.queue_depth.value());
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
  st.samples_received = metrics.received.value();
  st.samples_accepted = accepted;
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
  st.superseded = metrics.superseded.value();
  st.superseded_rate_hz = static_cast<double>(st.superseded - last_superseded) / period_s;
  st.overloaded = st.superseded > last_superseded;
  last_superseded = st.superseded;
  metrics.overloaded.set(st.overloaded ? 1.0 : 0.0);
  st.intents_published = published;
  st.deadline_missed = metrics.deadline_missed.value();
  st.role_disagreements = metrics.role_disagreements.value();
  st.evicted = metrics.evicted.value();
  st.windows_unbuildable = metrics.unbuildable.value() + metrics.no_model.value();
  st.intent_readers = static_cast<std::uint32_t>(metrics.readers.value());
  st.incompatible_intent_readers = static_cast<std::uint32_t>(metrics.incompatible.value());
  if (served.model) {
    wire::copy_text(served.model->name(), st.model_name);
    wire::copy_text(served.model->version(), st.model_version);
  }
  st.model_loaded_ns = served.loaded_unix_ns;
  st.model_swaps = metrics.model_swaps.value();
  st.model_rejects = metrics.model_rejects.value();
  st.ownership_strength = config.dds.ownership_strength;
  st.duplicate_instances = static_cast<std::uint32_t>(metrics.duplicates.value());
  dds_write(status_writer.get(), &st);
  dds_write_flush(status_writer.get());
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
  metrics.incompatible.set(refused);
  if (readers) metrics.readers.set(*readers);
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
    // load trims it, but a service may never load another model (bench/README.md, "Soak").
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
  const Impl& s = *impl_;
  Figures f;
  f.accepted = s.metrics.accepted.value();
  for (int r = 1; r < kNumRejectReasons; ++r) {
    f.rejected[r] = s.metrics.rejected[static_cast<std::size_t>(r)]->value();
  }
  f.windows = s.metrics.windows.value();
  f.published = s.metrics.published.value();
  f.steps_timed_out = s.metrics.steps_timed_out.value();
  if (s.pool) f.superseded = s.pool->counters().superseded.load();
  if (s.pool) f.unbuildable = s.pool->counters().unbuildable.load();
  f.model_swaps = s.metrics.model_swaps.value();
  f.model_rejects = s.metrics.model_rejects.value();
  f.evicted = s.metrics.evicted.value();
  f.unregistered = s.metrics.unregistered.value();
  f.role_disagreements = s.metrics.role_disagreements.value();
  f.vehicles = static_cast<std::size_t>(s.metrics.vehicles.value());
  f.duplicate_instances = static_cast<std::size_t>(s.metrics.duplicates.value());
  f.duplicate_instances_seen = s.metrics.duplicates_seen.value();
  if (s.dds_up.load()) s.poll_intent_writer();  // else: the last figures polled
  f.deadline_missed = s.metrics.deadline_missed.value();
  f.incompatible_readers = s.metrics.incompatible.value();
  const ServedModel served = s.models.current();
  if (served.model) {
    f.model_name = served.model->name();
    f.model_version = served.model->version();
  }
  return f;
}

}  // namespace lanecast::service
