// lanecastd's configuration: one struct, filled once at start-up from (lowest to highest
// precedence) the defaults, a JSON file (--config), environment variables and command-line flags.
// Every option is one line of the tables below: X(key, type, default, bounds, doc). From that line
// come the member, its default, its JSON key "section.key", its environment variable
// LANECAST_SECTION_KEY, its flag --section.key=VALUE, its range check and its line in --help.
// Durations are std::chrono durations in the unit the key names (its JSON value is a number in
// that unit); choices are enums.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/status.hpp"
#include "service/config/bounds.hpp"
#include "service/inference/sensor_view.hpp"
#include "service/inference/worker_pool.hpp"
#include "service/session/session_manager.hpp"

namespace lanecast::service {

using Millis = std::chrono::duration<double, std::milli>;
using Micros = std::chrono::duration<double, std::micro>;
using Seconds = std::chrono::duration<double>;
// A duration option in whole nanoseconds, as DDS and the clocks take it.
template <typename Duration>
std::int64_t to_ns(Duration d) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(d).count();
}
using Strings = std::vector<std::string>;
enum class LogLevel : std::uint8_t { kTrace, kDebug, kInfo, kWarn, kError, kCritical, kOff };
std::string_view log_level_name(LogLevel level);  // "trace" ... "off", as spdlog names them
// A vehicle's queued states must fit in its history (service/session): the reader's depth too.
inline constexpr int kMaxReaderDepth = 128;

// clang-format off
#define LANECAST_SERVICE_OPTIONS(X)                                                               \
  X(instance, std::string, "lanecastd", length(1, 63), "name of this instance (key of its ServiceStatus)") \
  X(model, std::string, "models/default.json", anything(), "model file, or directory whose newest valid *.json is served (default: the shipped early warning, models/default.json from the working directory)") \
  X(watch_model, bool, true, anything(), "reload the model when its file or directory changes (inotify)") \
  X(workers, int, 0, between(0, 64), "inference worker threads; 0: one per service.worker_cpus entry if set, else one per CPU the process may run on (its affinity)") \
  X(ingest_cpus, std::string, "", cpu_positions(), "CPUs of the ingestion thread and of Cyclone's threads, as positions among the CPUs the process may run on (0: its first; taskset's list syntax, e.g. 1 or 0-1); empty: all") \
  X(worker_cpus, std::string, "", cpu_positions(), "CPUs of the workers, as positions as for ingest_cpus: worker i runs on the i-th listed (cycling), e.g. 1,0; empty: all") \
  X(time_slice_ms, Millis, Millis(0), zero_or(0.1, 100), "time slice the kernel gives the serving threads (ingestion, workers, Cyclone's) under the normal policy: shorter runs a woken one sooner beside busy threads, with no larger CPU share (Linux >= 6.12; no privilege needed); 0: the kernel's default") \
  X(max_batch, int, 64, between(1, 4096), "most windows per batched forward") \
  X(max_delay_ms, Millis, Millis(1), between(0, 1000), "longest a window waits for its batch to fill") \
  X(precision, Precision, Precision::kFp32, anything(), "fp32, bf16 (where the CPU has AVX512-BF16) or int8 (AVX512-VNNI, models with ReLU cells); otherwise fp32") \
  X(supersede, bool, true, anything(), "a newer window of an ego replaces its queued one (false: all queue, unbounded)") \
  X(supersede_backlog_ms, Millis, Millis(100), between(0, 1000), "an ego's queued window is replaced only while its worker's queue holds this much work (estimated from its recent batches); with less, the newer one queues behind it (up to 4 per ego: a pause's backlog is served instead of shed); 0: always, at most one per ego waits") \
  X(status_period_ms, Millis, Millis(1000), between(10, 3.6e6), "period of ServiceStatus samples") \
  X(duplicate_check_ms, Millis, Millis(1000), between(0, 60000), "at start, how long to listen for another service publishing its ServiceStatus under this service.instance on these partitions (found: the start is refused unless both are a primary/standby pair, EXCLUSIVE with distinct dds.ownership_strength); 0: no wait, a duplicate is still detected while serving") \
  X(housekeeping_period_ms, Millis, Millis(5), between(0.1, 1000), "ingestion wake-up period (alignment waits, eviction)") \
  X(heap_trim_period_s, Seconds, Seconds(60), zero_or(1, 86400), "period of freeing the buffers a past backlog left unused and handing the heap's free pages back to the kernel (malloc_trim; each model load does it too); 0: only after loads") \
  X(max_model_mib, int, 64, between(1, 4096), "model files larger than this many MiB are refused unread") \
  X(heap_arenas, int, 1, between(0, 64), "heaps glibc's malloc may use, for the whole process (M_ARENA_MAX): with one, memory a thread frees is there for every thread; 0: glibc's default, eight per CPU")

// DDS durations end at 1e9 ms: beyond ~24 days they overflow Cyclone's nanosecond times.
#define LANECAST_DDS_OPTIONS(X)                                                                   \
  X(domain_id, int, -1, between(-1, 230), "DDS domain; -1 takes CYCLONEDDS_URI's (else 0)") \
  X(partitions, Strings, Strings(), anything(), "input partitions served (road segments; wildcards allowed)") \
  X(intent_partitions, Strings, Strings(), anything(), "partitions of the intents; empty: the input partitions") \
  X(intent_deadline_ms, Millis, Millis(200), above(0, 1e9), "DEADLINE offered on LaneChangeIntent, per ego") \
  X(liveliness_lease_ms, Millis, Millis(1000), above(0, 1e9), "AUTOMATIC liveliness lease of the intent writer") \
  X(ownership_strength, int, -1, between(-1, 2147483647), ">= 0: EXCLUSIVE ownership of intents with this strength") \
  X(reader_depth, int, 8, between(0, kMaxReaderDepth), "VehicleState reader history per vehicle (KEEP_LAST; at most what a vehicle's history holds); 0: KEEP_ALL (as many per vehicle, 100,000 in all)") \
  X(max_samples_per_take, int, 256, between(1, 65536), "samples taken per dds_take") \
  X(take_coalesce_us, Micros, Micros(100), between(0, 10000), "wait after a wake-up for states before taking them, so a packet's samples are taken together rather than one by one as Cyclone's receive thread delivers them; 0: take at once") \
  X(write_batch, bool, true, anything(), "pack each batch of intents into few packets (Cyclone write batching)") \
  X(ros2_names, bool, false, anything(), "speak ROS 2 too, keyless and in the default partition: also write the intents and status as lanecast_msgs/msg/LaneChangeIntent and ServiceStatus on /lanecast/lane_change_intent and /lanecast/service_status, and read states and geometry from /lanecast/vehicle_state and /lanecast/road_geometry (docs/clients.md)") \
  X(heartbeat_interval_ms, Millis, Millis(2), zero_or(0.2, 10000), "Cyclone's writer heartbeat interval, over CYCLONEDDS_URI's (a writer is acknowledged once it pauses 0.8 of it); 0: as CYCLONEDDS_URI says")

#define LANECAST_SESSION_OPTIONS(X)                                                               \
  X(frame_period_ms, Millis, Millis(40), between(1, 1000), "frame period the models were trained at (highD: 40)") \
  X(max_window_frames, int, kDefaultMaxWindowFrames, between(1, 256), "longest history a model may need: frames from a window's first to its last") \
  X(staleness_ms, Millis, Millis(200), between(0, 60000), "oldest neighbour state extrapolated to an ego's time") \
  X(alignment_wait_ms, Millis, Millis(20), between(0, 60000), "longest a time step waits for late vehicles") \
  X(newcomer_wait_ms, Millis, Millis(2), between(0, 60000), "longest a time step waits, once every other vehicle is in, for a newcomer (a vehicle with one state so far): a new id that fell silent holds the segment's steps no longer") \
  X(vehicle_timeout_ms, Millis, Millis(2000), above(0, 3.6e6), "silence after which a vehicle is evicted") \
  X(max_vehicles, int, 20000, between(1, 10000000), "vehicles held at most; new ones beyond are rejected") \
  X(new_vehicles_per_s, double, 1000.0, between(0, 1e7), "budget of new vehicle ids per second (beyond it they are rejected, reason \"admission\", and admitted once the budget refills): a flood of new ids cannot crowd out the known fleet; 0: no budget") \
  X(new_vehicle_burst, double, 2000.0, between(1, 1e7), "new ids admitted at once before the per-second budget applies (a restart with a whole fleet at once: set it to the fleet's size)") \
  X(predict_every, int, 1, between(1, 1000), "a prediction every k-th frame of an ego") \
  X(shard_count, int, 1, between(1, 65536), "ego shards inside the partitions (hash of the id)") \
  X(shard_index, int, 0, between(0, 65535), "the shard this instance predicts, 0..shard_count-1")

// Sample validation: a limit below a plausible highway vehicle's would reject every sample.
#define LANECAST_VALIDATION_OPTIONS(X)                                                            \
  X(max_abs_position_m, double, 100000.0, between(100, 1e7), "largest |x| or |y| accepted") \
  X(max_speed_mps, double, 100.0, between(10, 200), "largest speed accepted") \
  X(max_acceleration_mps2, double, 30.0, between(5, 200), "largest acceleration accepted") \
  X(max_length_m, double, 30.0, between(5, 100), "longest vehicle accepted") \
  X(max_width_m, double, 5.0, between(2, 10), "widest vehicle accepted") \
  X(max_lane_id, int, 32, between(1, 255), "largest lane id accepted on segments without geometry")

#define LANECAST_SENSOR_VIEW_OPTIONS(X)                                                           \
  X(enabled, bool, false, anything(), "limit the neighbours of listed models to on-board sensor view") \
  X(range_m, double, 150.0, above(0, 1e4), "sensor range ahead") \
  X(field_of_view_deg, double, 20.0, above(0, 360), "sensor opening angle, centred on the ego's heading") \
  X(presets, Strings, Strings({"acc"}), anything(), "feature presets the sensor view applies to") \
  X(sensing, Strings, Strings({"radar"}), anything(), "and sensing profiles (provenance.sensing.profile) of models it applies to")

// Which model files may be served (service/inference/model_trust.hpp).
#define LANECAST_TRUST_OPTIONS(X)                                                                 \
  X(public_key, std::string, "", anything(), "PEM public key (Ed25519 or ECDSA P-256); set: only models whose <file>.sig verifies") \
  X(pinned_sha256, Strings, Strings(), anything(), "set: only models whose file's SHA-256 is one of these")

#define LANECAST_HTTP_OPTIONS(X)                                                                  \
  X(address, std::string, "127.0.0.1", anything(), "address of /healthz, /readyz, /metrics (loopback unless configured)") \
  X(port, int, 9464, between(-1, 65535), "port of the HTTP endpoints; 0 disables them, -1 takes any free port")

#define LANECAST_LOG_OPTIONS(X)                                                                   \
  X(level, LogLevel, LogLevel::kInfo, anything(), "trace, debug, info, warn, error, critical or off") \
  X(json, bool, false, anything(), "log JSON lines instead of text") \
  X(reject_log_period_ms, Millis, Millis(1000), between(0, 3.6e6), "at most one log line per reject reason per period")

// The sections: S(section, Struct, OPTIONS).
#define LANECAST_CONFIG_SECTIONS(S)                                                               \
  S(service, Service, LANECAST_SERVICE_OPTIONS) \
  S(dds, Dds, LANECAST_DDS_OPTIONS) \
  S(session, Session, LANECAST_SESSION_OPTIONS) \
  S(validation, Validation, LANECAST_VALIDATION_OPTIONS) \
  S(sensor_view, SensorViewOptions, LANECAST_SENSOR_VIEW_OPTIONS) \
  S(trust, Trust, LANECAST_TRUST_OPTIONS) \
  S(http, Http, LANECAST_HTTP_OPTIONS) \
  S(log, Log, LANECAST_LOG_OPTIONS)
// clang-format on

#define LANECAST_CONFIG_MEMBER(key, type, default_value, bounds, doc) type key = default_value;
#define LANECAST_CONFIG_SECTION(section, Struct, OPTIONS) \
  struct Struct {                                         \
    OPTIONS(LANECAST_CONFIG_MEMBER)                       \
  } section;

struct ServiceConfig {
  LANECAST_CONFIG_SECTIONS(LANECAST_CONFIG_SECTION)

  // The sub-components' options, from these.
  SessionOptions session_options() const;
  ValidationLimits validation_limits() const;
  SensorView sensor_view_options() const;
};

#undef LANECAST_CONFIG_SECTION
#undef LANECAST_CONFIG_MEMBER

// An option as the tables declare it, for --help and the tests.
struct OptionInfo {
  std::string path;  // "section.key"
  std::string doc;
  Bounds bounds;
  nlohmann::json default_value;
};
const std::vector<OptionInfo>& config_options();

nlohmann::json config_to_json(const ServiceConfig& config);
// Reads a config from JSON; unknown keys and wrong types are errors naming the key.
core::Result<ServiceConfig> config_from_json(const nlohmann::json& json);
// A config file's text as JSON (its sections and keys known, nested at most
// core::kJsonDepthLimit deep); errors name `name`.
core::Result<nlohmann::json> parse_config_text(std::string_view text, const std::string& name);

struct ConfigRequest {
  ServiceConfig config;
  bool print_config = false;
  bool help = false;
};
// Parses flags (argv without the program name) and the environment (`environment` lists
// "NAME=VALUE" entries, as environ does), reading the --config file if given.
core::Result<ConfigRequest> load_config(const std::vector<std::string>& args,
                                        const std::vector<std::string>& environment);
std::string config_help();

}  // namespace lanecast::service
