#include "service/config/config.hpp"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <sstream>

#include "core/data/file_read.hpp"
#include "core/data/number_text.hpp"
#include "service/ops/cpus.hpp"

namespace lanecast::service {

using nlohmann::json;

SessionOptions ServiceConfig::session_options() const {
  SessionOptions o;
  o.frame_period_s = session.frame_period_ms / 1000.0;
  o.max_window_frames = session.max_window_frames;
  o.staleness_s = session.staleness_ms / 1000.0;
  o.alignment_wait_s = session.alignment_wait_ms / 1000.0;
  o.newcomer_wait_s = session.newcomer_wait_ms / 1000.0;
  o.vehicle_timeout_s = session.vehicle_timeout_ms / 1000.0;
  o.max_vehicles = static_cast<std::size_t>(session.max_vehicles);
  o.new_vehicles_per_s = session.new_vehicles_per_s;
  o.new_vehicle_burst = session.new_vehicle_burst;
  o.predict_every = session.predict_every;
  o.shard_count = session.shard_count;
  o.shard_index = session.shard_index;
  o.limits = validation;
  return o;
}

const std::map<std::string, std::string>& config_documentation() {
  static const std::map<std::string, std::string> docs = {
      {"service.instance", "name of this instance (key of its ServiceStatus)"},
      {"service.model",
       "model file, or directory whose newest valid *.json is served (default: the shipped "
       "early warning, models/default.json from the working directory)"},
      {"service.watch_model", "reload the model when its file or directory changes (inotify)"},
      {"service.workers",
       "inference worker threads; 0: one per service.worker_cpus entry if set, else one per CPU "
       "the process may run on (its affinity)"},
      {"service.ingest_cpus",
       "CPUs of the ingestion thread and of Cyclone's threads, as positions among the CPUs the "
       "process may run on (0: its first; taskset's list syntax, e.g. 1 or 0-1); empty: all"},
      {"service.worker_cpus",
       "CPUs of the workers, as positions as for ingest_cpus: worker i runs on the i-th listed "
       "(cycling), e.g. 1,0; empty: all"},
      {"service.time_slice_ms",
       "time slice the kernel gives the serving threads (ingestion, workers, Cyclone's) under the "
       "normal policy: shorter runs a woken one sooner beside busy threads, with no larger CPU "
       "share (Linux >= 6.12; no privilege needed); 0.1..100, or 0: the kernel's default"},
      {"service.max_batch", "most windows per batched forward"},
      {"service.max_delay_ms", "longest a window waits for its batch to fill"},
      {"service.precision",
       "fp32, bf16 (where the CPU has AVX512-BF16) or int8 (AVX512-VNNI, models with ReLU cells); "
       "otherwise fp32"},
      {"service.supersede",
       "a newer window of an ego replaces its queued one (false: all queue, unbounded)"},
      {"service.supersede_backlog_ms",
       "an ego's queued window is replaced only while its worker's queue holds this much work "
       "(estimated from its recent batches); with less, the newer one queues behind it (up to 4 "
       "per ego: a pause's backlog is served instead of shed); 0: always, at most one per ego "
       "waits"},
      {"service.status_period_ms", "period of ServiceStatus samples"},
      {"service.duplicate_check_ms",
       "at start, how long to listen for another service publishing its ServiceStatus under "
       "this service.instance on these partitions (found: the start is refused unless both are "
       "a primary/standby pair, EXCLUSIVE with distinct dds.ownership_strength); 0: no wait, "
       "a duplicate is still detected while serving"},
      {"service.max_model_mib", "model files larger than this many MiB are refused unread"},
      {"service.heap_trim_period_s",
       "period of freeing the buffers a past backlog left unused and handing the heap's free "
       "pages back to the kernel (malloc_trim; each model load does it too); 0: only after "
       "loads"},
      {"service.heap_arenas",
       "heaps glibc's malloc may use, for the whole process (M_ARENA_MAX): with one, memory a "
       "thread frees is there for every thread; 0: glibc's default, eight per CPU"},
      {"service.housekeeping_period_ms", "ingestion wake-up period (alignment waits, eviction)"},
      {"dds.domain_id", "DDS domain; -1 takes CYCLONEDDS_URI's (else 0)"},
      {"dds.partitions", "input partitions served (road segments; wildcards allowed)"},
      {"dds.intent_partitions", "partitions of the intents; empty: the input partitions"},
      {"dds.intent_deadline_ms", "DEADLINE offered on LaneChangeIntent, per ego"},
      {"dds.liveliness_lease_ms", "AUTOMATIC liveliness lease of the intent writer"},
      {"dds.ownership_strength", ">= 0: EXCLUSIVE ownership of intents with this strength"},
      {"dds.reader_depth",
       "VehicleState reader history per vehicle (KEEP_LAST, up to 128); 0: KEEP_ALL (up to 128 "
       "per vehicle, 100,000 in all)"},
      {"dds.max_samples_per_take", "samples taken per dds_take"},
      {"dds.take_coalesce_us",
       "wait after a wake-up for states before taking them, so a packet's samples are taken "
       "together; 0: take at once"},
      {"dds.write_batch", "pack each batch of intents into few packets (Cyclone write batching)"},
      {"dds.heartbeat_interval_ms",
       "Cyclone's writer heartbeat interval, over CYCLONEDDS_URI's (a writer is acknowledged once "
       "it pauses 0.8 of it); 0: as CYCLONEDDS_URI says"},
      {"session.frame_period_ms", "frame period the models were trained at"},
      {"session.max_window_frames",
       "longest history a model may need: frames from a window's first to its last"},
      {"session.staleness_ms", "oldest neighbour state extrapolated to an ego's time"},
      {"session.alignment_wait_ms", "longest a time step waits for late vehicles"},
      {"session.newcomer_wait_ms",
       "longest a time step waits, once every other vehicle is in, for a newcomer (a vehicle "
       "with one state so far): a new id that fell silent holds the segment's steps no longer"},
      {"session.vehicle_timeout_ms", "silence after which a vehicle is evicted"},
      {"session.max_vehicles", "vehicles held at most; new ones beyond are rejected"},
      {"session.new_vehicles_per_s",
       "budget of new vehicle ids per second (beyond it they are rejected, reason "
       "\"admission\", and admitted once the budget refills): a flood of new ids cannot crowd "
       "out the known fleet; 0: no budget"},
      {"session.new_vehicle_burst",
       "new ids admitted at once before the per-second budget applies (a restart with a whole "
       "fleet at once: set it to the fleet's size)"},
      {"session.predict_every", "a prediction every k-th frame of an ego"},
      {"session.shard_count", "ego shards inside the partitions (hash of the id)"},
      {"session.shard_index", "the shard this instance predicts, 0..shard_count-1"},
      {"validation.max_abs_position_m", "largest |x| or |y| accepted"},
      {"validation.max_speed_mps", "largest speed accepted"},
      {"validation.max_acceleration_mps2", "largest acceleration accepted"},
      {"validation.max_length_m", "longest vehicle accepted"},
      {"validation.max_width_m", "widest vehicle accepted"},
      {"validation.max_lane_id", "largest lane id accepted on segments without geometry"},
      {"sensor_view.enabled", "limit the neighbours of listed presets to on-board sensor view"},
      {"sensor_view.range_m", "sensor range ahead"},
      {"sensor_view.field_of_view_deg", "sensor opening angle"},
      {"sensor_view.presets", "feature presets the sensor view applies to"},
      {"trust.public_key",
       "PEM public key (Ed25519 or ECDSA P-256); set: only models whose <file>.sig verifies"},
      {"trust.pinned_sha256", "set: only models whose file's SHA-256 is one of these"},
      {"http.address", "address of /healthz, /readyz, /metrics (loopback unless configured)"},
      {"http.port", "port of the HTTP endpoints; 0 disables them, -1 takes any free port"},
      {"log.level", "trace, debug, info, warn, error, critical or off"},
      {"log.json", "log JSON lines instead of text"},
      {"log.reject_log_period_ms", "at most one log line per reject reason per period"},
  };
  return docs;
}

json config_to_json(const ServiceConfig& c) {
  return json{
      {"service",
       {{"instance", c.service.instance},
        {"model", c.service.model},
        {"watch_model", c.service.watch_model},
        {"workers", c.service.workers},
        {"ingest_cpus", c.service.ingest_cpus},
        {"worker_cpus", c.service.worker_cpus},
        {"time_slice_ms", c.service.time_slice_ms},
        {"max_batch", c.service.max_batch},
        {"max_delay_ms", c.service.max_delay_ms},
        {"precision", c.service.precision},
        {"supersede", c.service.supersede},
        {"supersede_backlog_ms", c.service.supersede_backlog_ms},
        {"status_period_ms", c.service.status_period_ms},
        {"duplicate_check_ms", c.service.duplicate_check_ms},
        {"housekeeping_period_ms", c.service.housekeeping_period_ms},
        {"heap_trim_period_s", c.service.heap_trim_period_s},
        {"max_model_mib", c.service.max_model_mib},
        {"heap_arenas", c.service.heap_arenas}}},
      {"dds",
       {{"domain_id", c.dds.domain_id},
        {"partitions", c.dds.partitions},
        {"intent_partitions", c.dds.intent_partitions},
        {"intent_deadline_ms", c.dds.intent_deadline_ms},
        {"liveliness_lease_ms", c.dds.liveliness_lease_ms},
        {"ownership_strength", c.dds.ownership_strength},
        {"reader_depth", c.dds.reader_depth},
        {"max_samples_per_take", c.dds.max_samples_per_take},
        {"take_coalesce_us", c.dds.take_coalesce_us},
        {"write_batch", c.dds.write_batch},
        {"heartbeat_interval_ms", c.dds.heartbeat_interval_ms}}},
      {"session",
       {{"frame_period_ms", c.session.frame_period_ms},
        {"max_window_frames", c.session.max_window_frames},
        {"staleness_ms", c.session.staleness_ms},
        {"alignment_wait_ms", c.session.alignment_wait_ms},
        {"newcomer_wait_ms", c.session.newcomer_wait_ms},
        {"vehicle_timeout_ms", c.session.vehicle_timeout_ms},
        {"max_vehicles", c.session.max_vehicles},
        {"new_vehicles_per_s", c.session.new_vehicles_per_s},
        {"new_vehicle_burst", c.session.new_vehicle_burst},
        {"predict_every", c.session.predict_every},
        {"shard_count", c.session.shard_count},
        {"shard_index", c.session.shard_index}}},
      {"validation",
       {{"max_abs_position_m", c.validation.max_abs_position_m},
        {"max_speed_mps", c.validation.max_speed_mps},
        {"max_acceleration_mps2", c.validation.max_acceleration_mps2},
        {"max_length_m", c.validation.max_length_m},
        {"max_width_m", c.validation.max_width_m},
        {"max_lane_id", c.validation.max_lane_id}}},
      {"sensor_view",
       {{"enabled", c.sensor_view.enabled},
        {"range_m", c.sensor_view.range_m},
        {"field_of_view_deg", c.sensor_view.field_of_view_deg},
        {"presets", c.sensor_view.presets}}},
      {"trust", {{"public_key", c.trust.public_key}, {"pinned_sha256", c.trust.pinned_sha256}}},
      {"http", {{"address", c.http.address}, {"port", c.http.port}}},
      {"log",
       {{"level", c.log.level},
        {"json", c.log.json},
        {"reject_log_period_ms", c.log.reject_log_period_ms}}},
  };
}

namespace {

// Reads typed values out of a JSON object, collecting the first error with its key.
class Reader {
 public:
  explicit Reader(const json& root) : root_(root) {}

  template <typename T>
  void get(const char* section, const char* key, T& out) {
    if (!status_.is_ok()) return;
    const auto s = root_.find(section);
    if (s == root_.end()) return;
    const auto v = s->find(key);
    if (v == s->end()) return;
    const std::string path = std::string(section) + "." + key;
    if constexpr (std::is_same_v<T, bool>) {
      if (!v->is_boolean()) return fail(path, "a boolean", *v);
      out = v->get<bool>();
    } else if constexpr (std::is_integral_v<T>) {
      if (!v->is_number_integer()) return fail(path, "an integer", *v);
      out = v->get<T>();
    } else if constexpr (std::is_floating_point_v<T>) {
      if (!v->is_number()) return fail(path, "a number", *v);
      out = v->get<T>();
    } else if constexpr (std::is_same_v<T, std::string>) {
      if (!v->is_string()) return fail(path, "a string", *v);
      out = v->get<std::string>();
    } else {
      if (!v->is_array()) return fail(path, "an array of strings", *v);
      out.clear();
      for (const json& e : *v) {
        if (!e.is_string()) return fail(path, "an array of strings", *v);
        out.push_back(e.get<std::string>());
      }
    }
  }
  void check(bool ok, const std::string& path, const std::string& expected) {
    if (status_.is_ok() && !ok)
      status_ = core::Status::invalid_argument(path + ": expected " + expected);
  }
  // Keeps a check's own error (its message names the option), unless one came first.
  void keep(const core::Status& s) {
    if (status_.is_ok() && !s.is_ok()) status_ = s;
  }
  const core::Status& status() const { return status_; }

 private:
  void fail(const std::string& path, const char* expected, const json& got) {
    status_ =
        core::Status::invalid_argument(path + ": expected " + expected + ", got " + got.dump());
  }
  const json& root_;
  core::Status status_;
};

// Unknown sections or keys are errors (a typo must not silently keep a default).
core::Status check_known_keys(const json& j) {
  if (!j.is_object()) return core::Status::invalid_argument("config: expected a JSON object");
  const json known = config_to_json(ServiceConfig{});
  for (const auto& [section, values] : j.items()) {
    if (!known.contains(section)) {
      return core::Status::invalid_argument("config: unknown section '" + section + "'");
    }
    if (!values.is_object()) {
      return core::Status::invalid_argument(section + ": expected an object");
    }
    for (const auto& [key, value] : values.items()) {
      if (!known[section].contains(key)) {
        return core::Status::invalid_argument("config: unknown option '" + section + "." + key +
                                              "'");
      }
    }
  }
  return core::Status::ok();
}

}  // namespace

core::Result<ServiceConfig> config_from_json(const json& j) {
  LANECAST_RETURN_IF_ERROR(check_known_keys(j));
  ServiceConfig c;
  Reader r(j);
  r.get("service", "instance", c.service.instance);
  r.get("service", "model", c.service.model);
  r.get("service", "watch_model", c.service.watch_model);
  r.get("service", "workers", c.service.workers);
  r.get("service", "ingest_cpus", c.service.ingest_cpus);
  r.get("service", "worker_cpus", c.service.worker_cpus);
  r.get("service", "time_slice_ms", c.service.time_slice_ms);
  r.get("service", "max_batch", c.service.max_batch);
  r.get("service", "max_delay_ms", c.service.max_delay_ms);
  r.get("service", "precision", c.service.precision);
  r.get("service", "supersede", c.service.supersede);
  r.get("service", "supersede_backlog_ms", c.service.supersede_backlog_ms);
  r.get("service", "status_period_ms", c.service.status_period_ms);
  r.get("service", "duplicate_check_ms", c.service.duplicate_check_ms);
  r.get("service", "housekeeping_period_ms", c.service.housekeeping_period_ms);
  r.get("service", "heap_trim_period_s", c.service.heap_trim_period_s);
  r.get("service", "max_model_mib", c.service.max_model_mib);
  r.get("service", "heap_arenas", c.service.heap_arenas);
  r.get("dds", "domain_id", c.dds.domain_id);
  r.get("dds", "partitions", c.dds.partitions);
  r.get("dds", "intent_partitions", c.dds.intent_partitions);
  r.get("dds", "intent_deadline_ms", c.dds.intent_deadline_ms);
  r.get("dds", "liveliness_lease_ms", c.dds.liveliness_lease_ms);
  r.get("dds", "ownership_strength", c.dds.ownership_strength);
  r.get("dds", "reader_depth", c.dds.reader_depth);
  r.get("dds", "max_samples_per_take", c.dds.max_samples_per_take);
  r.get("dds", "take_coalesce_us", c.dds.take_coalesce_us);
  r.get("dds", "write_batch", c.dds.write_batch);
  r.get("dds", "heartbeat_interval_ms", c.dds.heartbeat_interval_ms);
  r.get("session", "frame_period_ms", c.session.frame_period_ms);
  r.get("session", "max_window_frames", c.session.max_window_frames);
  r.get("session", "staleness_ms", c.session.staleness_ms);
  r.get("session", "alignment_wait_ms", c.session.alignment_wait_ms);
  r.get("session", "newcomer_wait_ms", c.session.newcomer_wait_ms);
  r.get("session", "vehicle_timeout_ms", c.session.vehicle_timeout_ms);
  r.get("session", "max_vehicles", c.session.max_vehicles);
  r.get("session", "new_vehicles_per_s", c.session.new_vehicles_per_s);
  r.get("session", "new_vehicle_burst", c.session.new_vehicle_burst);
  r.get("session", "predict_every", c.session.predict_every);
  r.get("session", "shard_count", c.session.shard_count);
  r.get("session", "shard_index", c.session.shard_index);
  r.get("validation", "max_abs_position_m", c.validation.max_abs_position_m);
  r.get("validation", "max_speed_mps", c.validation.max_speed_mps);
  r.get("validation", "max_acceleration_mps2", c.validation.max_acceleration_mps2);
  r.get("validation", "max_length_m", c.validation.max_length_m);
  r.get("validation", "max_width_m", c.validation.max_width_m);
  r.get("validation", "max_lane_id", c.validation.max_lane_id);
  r.get("sensor_view", "enabled", c.sensor_view.enabled);
  r.get("sensor_view", "range_m", c.sensor_view.range_m);
  r.get("sensor_view", "field_of_view_deg", c.sensor_view.field_of_view_deg);
  r.get("sensor_view", "presets", c.sensor_view.presets);
  r.get("trust", "public_key", c.trust.public_key);
  r.get("trust", "pinned_sha256", c.trust.pinned_sha256);
  r.get("http", "address", c.http.address);
  r.get("http", "port", c.http.port);
  r.get("log", "level", c.log.level);
  r.get("log", "json", c.log.json);
  r.get("log", "reject_log_period_ms", c.log.reject_log_period_ms);

  r.check(!c.service.instance.empty() && c.service.instance.size() <= 63, "service.instance",
          "1..63 characters");
  r.check(c.service.workers >= 0 && c.service.workers <= 64, "service.workers", "0..64");
  r.keep(parse_cpu_positions(c.service.ingest_cpus, "service.ingest_cpus").status());
  r.keep(parse_cpu_positions(c.service.worker_cpus, "service.worker_cpus").status());
  r.check(c.service.time_slice_ms == 0.0 ||
              (c.service.time_slice_ms >= 0.1 && c.service.time_slice_ms <= 100.0),
          "service.time_slice_ms", "0, or 0.1..100");
  r.check(c.service.max_batch >= 1 && c.service.max_batch <= 4096, "service.max_batch", "1..4096");
  r.check(c.service.max_delay_ms >= 0.0 && c.service.max_delay_ms <= 1000.0, "service.max_delay_ms",
          "0..1000");
  r.check(c.service.supersede_backlog_ms >= 0.0 && c.service.supersede_backlog_ms <= 1000.0,
          "service.supersede_backlog_ms", "0..1000");
  r.check(c.service.status_period_ms >= 10.0, "service.status_period_ms", ">= 10");
  r.check(c.service.duplicate_check_ms >= 0.0 && c.service.duplicate_check_ms <= 60000.0,
          "service.duplicate_check_ms", "0..60000");
  r.check(c.service.housekeeping_period_ms >= 0.1 && c.service.housekeeping_period_ms <= 1000.0,
          "service.housekeeping_period_ms", "0.1..1000");
  r.check(c.service.heap_trim_period_s == 0.0 ||
              (c.service.heap_trim_period_s >= 1.0 && c.service.heap_trim_period_s <= 86400.0),
          "service.heap_trim_period_s", "0, or 1..86400");
  r.check(c.service.max_model_mib >= 1 && c.service.max_model_mib <= 4096, "service.max_model_mib",
          "1..4096");
  r.check(c.service.heap_arenas >= 0 && c.service.heap_arenas <= 64, "service.heap_arenas",
          "0..64");
  r.check(c.dds.domain_id >= -1 && c.dds.domain_id <= 230, "dds.domain_id", "-1..230");
  // DDS durations: beyond ~24 days they overflow Cyclone's nanosecond times ("Bad Parameter").
  r.check(c.dds.intent_deadline_ms > 0.0 && c.dds.intent_deadline_ms <= 1e9,
          "dds.intent_deadline_ms", "0..1e9 (exclusive of 0)");
  r.check(c.dds.liveliness_lease_ms > 0.0 && c.dds.liveliness_lease_ms <= 1e9,
          "dds.liveliness_lease_ms", "0..1e9 (exclusive of 0)");
  r.check(c.dds.reader_depth >= 0 && c.dds.reader_depth <= ServiceConfig::Dds::kMaxReaderDepth,
          "dds.reader_depth", "0..128");
  r.check(c.dds.max_samples_per_take >= 1 && c.dds.max_samples_per_take <= 65536,
          "dds.max_samples_per_take", "1..65536");
  r.check(c.dds.take_coalesce_us >= 0 && c.dds.take_coalesce_us <= 10000, "dds.take_coalesce_us",
          "0..10000");
  r.check(c.dds.heartbeat_interval_ms == 0.0 ||
              (c.dds.heartbeat_interval_ms >= 0.2 && c.dds.heartbeat_interval_ms <= 10000.0),
          "dds.heartbeat_interval_ms", "0, or 0.2..10000");
  // The models' frame period: 1 ms (1 kHz) to 1 s; highD's is 40 ms.
  r.check(c.session.frame_period_ms >= 1.0 && c.session.frame_period_ms <= 1000.0,
          "session.frame_period_ms", "1..1000");
  r.check(c.session.max_window_frames >= 1 && c.session.max_window_frames <= 256,
          "session.max_window_frames", "1..256");
  r.check(c.session.staleness_ms >= 0.0 && c.session.staleness_ms <= 60000.0,
          "session.staleness_ms", "0..60000");
  r.check(c.session.alignment_wait_ms >= 0.0 && c.session.alignment_wait_ms <= 60000.0,
          "session.alignment_wait_ms", "0..60000");
  r.check(c.session.vehicle_timeout_ms > 0.0 && c.session.vehicle_timeout_ms <= 3.6e6,
          "session.vehicle_timeout_ms", "0..3600000 (exclusive of 0)");
  r.check(c.session.newcomer_wait_ms >= 0.0 && c.session.newcomer_wait_ms <= 60000.0,
          "session.newcomer_wait_ms", "0..60000");
  r.check(c.session.max_vehicles >= 1, "session.max_vehicles", ">= 1");
  r.check(c.session.new_vehicles_per_s >= 0.0 && c.session.new_vehicles_per_s <= 1e7,
          "session.new_vehicles_per_s", "0..10000000");
  r.check(c.session.new_vehicle_burst >= 1.0 && c.session.new_vehicle_burst <= 1e7,
          "session.new_vehicle_burst", "1..10000000");
  r.check(c.session.predict_every >= 1, "session.predict_every", ">= 1");
  r.check(c.session.shard_count >= 1, "session.shard_count", ">= 1");
  r.check(c.session.shard_index >= 0 && c.session.shard_index < c.session.shard_count,
          "session.shard_index", "0..shard_count-1");
  // Sample validation: a limit below a plausible highway vehicle's would reject every sample.
  const ValidationLimits& v = c.validation;
  r.check(v.max_abs_position_m >= 100.0 && v.max_abs_position_m <= 1e7,
          "validation.max_abs_position_m", "100..1e7");
  r.check(v.max_speed_mps >= 10.0 && v.max_speed_mps <= 200.0, "validation.max_speed_mps",
          "10..200");
  r.check(v.max_acceleration_mps2 >= 5.0 && v.max_acceleration_mps2 <= 200.0,
          "validation.max_acceleration_mps2", "5..200");
  r.check(v.max_length_m >= 5.0 && v.max_length_m <= 100.0, "validation.max_length_m", "5..100");
  r.check(v.max_width_m >= 2.0 && v.max_width_m <= 10.0, "validation.max_width_m", "2..10");
  r.check(v.max_lane_id >= 1 && v.max_lane_id <= 255, "validation.max_lane_id", "1..255");
  r.check(c.sensor_view.range_m > 0.0, "sensor_view.range_m", "> 0");
  r.check(c.sensor_view.field_of_view_deg > 0.0 && c.sensor_view.field_of_view_deg <= 360.0,
          "sensor_view.field_of_view_deg", "0..360");
  r.check(c.http.port >= -1 && c.http.port <= 65535, "http.port", "-1..65535");
  r.check(c.service.precision == "fp32" || c.service.precision == "bf16" ||
              c.service.precision == "int8",
          "service.precision", "one of fp32, bf16, int8");
  const std::vector<std::string> levels = {"trace", "debug",    "info", "warn",
                                           "error", "critical", "off"};
  r.check(std::find(levels.begin(), levels.end(), c.log.level) != levels.end(), "log.level",
          "one of trace, debug, info, warn, error, critical, off");
  LANECAST_RETURN_IF_ERROR(r.status());
  return c;
}

namespace {

// Converts text (from a flag or the environment) to the JSON type of the option's default.
core::Result<json> value_from_text(const std::string& path, const std::string& text,
                                   const json& default_value) {
  const auto bad = [&](const char* expected) -> core::Result<json> {
    return core::Status::invalid_argument(path + ": expected " + expected + ", got '" + text + "'");
  };
  if (default_value.is_boolean()) {
    if (text == "true" || text == "1") return json(true);
    if (text == "false" || text == "0") return json(false);
    return bad("true or false");
  }
  if (default_value.is_number_integer()) {
    int v = 0;
    if (!core::parse_int(text, v)) return bad("an integer");
    return json(v);
  }
  if (default_value.is_number()) {
    double v = 0;
    if (!core::parse_double(text, v)) return bad("a number");
    return json(v);
  }
  if (default_value.is_array()) {
    json list = json::array();
    std::stringstream stream(text);
    std::string item;
    while (std::getline(stream, item, ',')) {
      if (!item.empty()) list.push_back(item);
    }
    return list;
  }
  return json(text);
}

std::string env_name(const std::string& path) {
  std::string name = "LANECAST_";
  for (char c : path) {
    name += c == '.' ? '_' : static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  }
  return name;
}

// Short forms of the flags used most.
const std::map<std::string, std::string>& flag_aliases() {
  static const std::map<std::string, std::string> aliases = {
      {"model", "service.model"},  {"instance", "service.instance"}, {"workers", "service.workers"},
      {"domain", "dds.domain_id"}, {"partition", "dds.partitions"},  {"http-port", "http.port"},
      {"log-level", "log.level"},
  };
  return aliases;
}

core::Status set_option(json& merged, const std::string& path, const std::string& text,
                        const std::string& source, bool append) {
  const auto dot = path.find('.');
  const json defaults = config_to_json(ServiceConfig{});
  if (dot == std::string::npos || !defaults.contains(path.substr(0, dot)) ||
      !defaults[path.substr(0, dot)].contains(path.substr(dot + 1))) {
    return core::Status::invalid_argument(source + ": unknown option '" + path + "'");
  }
  const std::string section = path.substr(0, dot);
  const std::string key = path.substr(dot + 1);
  core::Result<json> value = value_from_text(path, text, defaults[section][key]);
  if (!value) return value.status().with_context(source);
  json& slot = merged[section][key];
  if (append && slot.is_array()) {
    for (const json& v : value.value()) slot.push_back(v);
  } else {
    slot = value.value();
  }
  return core::Status::ok();
}

}  // namespace

namespace {

// The options' LANECAST_* variables. One named like an option of a known section but matching
// none (a misspelling, or an option that no longer exists) is refused as an unknown key is;
// other LANECAST_* variables belong to other tools and are left alone.
core::Status apply_environment(const std::vector<std::string>& environment, json& merged) {
  const json defaults = config_to_json(ServiceConfig{});
  std::map<std::string, std::string> options;  // variable name -> option path
  for (const auto& [section, values] : defaults.items()) {
    for (const auto& [key, value] : values.items()) {
      options[env_name(section + "." + key)] = section + "." + key;
    }
  }
  for (const std::string& entry : environment) {
    const std::string name = entry.substr(0, entry.find('='));
    if (entry.find('=') == std::string::npos) continue;
    const auto it = options.find(name);
    if (it == options.end()) {
      for (const auto& [section, values] : defaults.items()) {
        if (name.rfind(env_name(section) + "_", 0) == 0) {
          return core::Status::invalid_argument("environment variable " + name +
                                                ": no such option (the " + section +
                                                " section's are listed by --help)");
        }
      }
      continue;
    }
    LANECAST_RETURN_IF_ERROR(
        set_option(merged, it->second, entry.substr(name.size() + 1), name, false));
  }
  return core::Status::ok();
}

}  // namespace

core::Result<json> parse_config_text(std::string_view text, const std::string& name) {
  // A merge of a deep tree recurses: refuse one before parsing it.
  if (core::Status s = core::check_json_depth(text); !s) return s.with_context(name);
  json parsed = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (parsed.is_discarded()) return core::Status::parse_error(name + ": not valid JSON");
  if (core::Status s = check_known_keys(parsed); !s) return s.with_context(name);
  return parsed;
}

core::Result<ConfigRequest> load_config(const std::vector<std::string>& args,
                                        const std::vector<std::string>& environment) {
  ConfigRequest request;
  json merged = config_to_json(ServiceConfig{});
  // The file first (wherever --config appears), then the environment, then the other flags.
  for (std::size_t i = 0; i < args.size(); ++i) {
    std::string file;
    if (args[i] == "--config" && i + 1 < args.size()) file = args[i + 1];
    if (args[i].rfind("--config=", 0) == 0) file = args[i].substr(9);
    if (args[i] == "--config" && i + 1 >= args.size()) {
      return core::Status::invalid_argument("--config: expected a file name");
    }
    if (file.empty()) continue;
    const core::Result<std::string> text = core::read_regular_file(file, core::kConfigFileLimit);
    if (!text) return text.status().with_context("the config file");
    const core::Result<json> parsed = parse_config_text(*text, file);
    if (!parsed) return parsed.status();
    merged.merge_patch(*parsed);
  }
  LANECAST_RETURN_IF_ERROR(apply_environment(environment, merged));
  std::map<std::string, bool> appended;  // list flags given several times accumulate
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "--config") {
      ++i;
      continue;
    }
    if (arg.rfind("--config=", 0) == 0) continue;
    if (arg == "--print-config") {
      request.print_config = true;
      continue;
    }
    if (arg == "--help" || arg == "-h") {
      request.help = true;
      continue;
    }
    if (arg.rfind("--", 0) != 0) {
      return core::Status::invalid_argument("unexpected argument '" + arg + "' (see --help)");
    }
    std::string name = arg.substr(2);
    std::string value;
    if (const auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
    } else if (i + 1 < args.size()) {
      value = args[++i];
    } else {
      return core::Status::invalid_argument("--" + name + ": expected a value");
    }
    if (const auto alias = flag_aliases().find(name); alias != flag_aliases().end()) {
      name = alias->second;
    }
    // The first time a list flag is given it replaces the file's or environment's list; later
    // ones append.
    LANECAST_RETURN_IF_ERROR(set_option(merged, name, value, "--" + name, appended[name]));
    appended[name] = true;
  }
  core::Result<ServiceConfig> config = config_from_json(merged);
  if (!config) return config.status();
  request.config = std::move(config.value());
  return request;
}

std::string config_help() {
  std::ostringstream out;
  out << "usage: lanecastd [--model PATH] [--config FILE] [--section.key=VALUE ...] "
         "[--print-config]\n"
         "\nOptions (JSON key / flag --key=VALUE / environment variable, default):\n";
  const json defaults = config_to_json(ServiceConfig{});
  for (const auto& [path, doc] : config_documentation()) {
    const std::string section = path.substr(0, path.find('.'));
    const std::string key = path.substr(path.find('.') + 1);
    out << "  " << path << " / " << env_name(path) << " (default " << defaults[section][key].dump()
        << ")\n      " << doc << "\n";
  }
  out << "\nShort flags: --model, --instance, --workers, --domain, --partition (repeatable),\n"
         "--http-port, --log-level. Precedence: flags > environment > --config file > defaults.\n";
  return out.str();
}

}  // namespace lanecast::service
