// lanecastd's configuration: one struct, filled once at start-up from (lowest to highest
// precedence) the defaults below, a JSON file (--config), environment variables and command-line
// flags. Every option has one default (the member initialisers), one documentation line
// (config_documentation()), a JSON key "section.key", an environment variable
// LANECAST_SECTION_KEY and a flag --section.key=VALUE.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/status.hpp"
#include "service/inference/sensor_view.hpp"
#include "service/session/session_manager.hpp"

namespace lanecast::service {

struct ServiceConfig {
  struct Service {
    std::string instance = "lanecastd";
    // A model file, or a directory whose newest valid model is served; by default the shipped
    // early warning, relative to the working directory (the image's is /, its models /models).
    std::string model = "models/default.json";
    bool watch_model = true;
    int workers = 0;  // 0: one per worker_cpus entry, else per CPU the process may run on
    // CPU positions among those the process may run on (service/ops/cpus.hpp), empty: all.
    std::string ingest_cpus;     // the ingestion thread's and Cyclone's threads'
    std::string worker_cpus;     // worker i on the i-th listed (cycling)
    double time_slice_ms = 0.0;  // the serving threads' time slice (EEVDF); 0: the kernel's
    int max_batch = 64;
    double max_delay_ms = 1.0;
    std::string precision = "fp32";       // fp32, bf16 or int8 (where the CPU and the model allow)
    bool supersede = true;                // a newer window of an ego replaces its queued one...
    double supersede_backlog_ms = 100.0;  // ...while this much work is queued (Batcher)
    double status_period_ms = 1000.0;
    // At start, how long to listen for another service's ServiceStatus under this name.
    double duplicate_check_ms = 1000.0;
    double housekeeping_period_ms = 5.0;
    double heap_trim_period_s = 60.0;  // 0: only after model loads
    int max_model_mib = 64;            // a model file larger than this is not read
    int heap_arenas = 1;               // allocator heaps (glibc M_ARENA_MAX); 0: its default
  } service;
  struct Dds {
    int domain_id = -1;                          // -1: CYCLONEDDS_URI's domain, else 0
    std::vector<std::string> partitions;         // input partitions (wildcards allowed)
    std::vector<std::string> intent_partitions;  // empty: the input partitions
    double intent_deadline_ms = 200.0;
    double liveliness_lease_ms = 1000.0;
    int ownership_strength = -1;  // >= 0: EXCLUSIVE ownership with this strength
    // KEEP_LAST depth per vehicle; 0: KEEP_ALL, up to wire::kMaxQueuedStatesPerVehicle. At most
    // that many too: a vehicle's queued states must fit in its history (service/session).
    int reader_depth = 8;
    static constexpr int kMaxReaderDepth = 128;
    int max_samples_per_take = 256;
    // After waking for new states, the ingestion thread waits this long before taking them, so a
    // packet's samples are taken together rather than one by one as Cyclone's receive thread
    // delivers them (each take re-arms the wake-up: a futex hand-off per few samples).
    int take_coalesce_us = 100;
    bool write_batch = true;  // pack a batch's intents into few packets (flushed per batch)
    // Cyclone's writer heartbeat interval, set by lanecastd over CYCLONEDDS_URI (0: leave it as
    // configured): a writer that never pauses this long is never acknowledged (dds/topics.hpp).
    double heartbeat_interval_ms = 2.0;
  } dds;
  struct Session {
    double frame_period_ms = 40.0;
    int max_window_frames = 32;
    double staleness_ms = 200.0;
    double alignment_wait_ms = 20.0;
    double newcomer_wait_ms = 2.0;
    double vehicle_timeout_ms = 2000.0;
    int max_vehicles = 20000;
    double new_vehicles_per_s = 1000.0;
    double new_vehicle_burst = 2000.0;
    int predict_every = 1;
    int shard_count = 1;
    int shard_index = 0;
  } session;
  ValidationLimits validation;
  SensorView sensor_view;
  // Which model files may be served (service/inference/model_trust.hpp).
  struct Trust {
    std::string public_key;                  // PEM public key: models need a verifying .sig
    std::vector<std::string> pinned_sha256;  // non-empty: a model's sha256 must be listed
  } trust;
  struct Http {
    std::string address = "127.0.0.1";
    int port = 9464;  // 0: no HTTP endpoints; -1: any free port (tests)
  } http;
  struct Log {
    std::string level = "info";  // trace, debug, info, warn, error, critical, off
    bool json = false;
    double reject_log_period_ms = 1000.0;  // at most one log line per reject reason per period
  } log;

  SessionOptions session_options() const;
};

// "section.key" -> what it means.
const std::map<std::string, std::string>& config_documentation();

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
