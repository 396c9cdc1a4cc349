// lanecastd's pipeline, assembled. Threads and what each owns:
//  - ingestion (one, the service's own): the VehicleState/RoadGeometry readers, the waitset and
//    the SessionManager; validates samples, builds windows, submits them to the workers, evicts
//    silent vehicles.
//  - workers (service.workers): their Batcher queues, workspaces and feature buffers; they take
//    the current model per batch and write intents (Cyclone writers are thread-safe).
//  - status (one): ServiceStatus samples, the DDS status polls and the watch for other services
//    under this instance name.
//  - model watcher (one): reads, checks and swaps in new model files.
//  - HTTP (one, service/ops/http_server): /healthz, /readyz, /metrics, reading atomics only.
#pragma once

#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "core/status.hpp"
#include "service/config/config.hpp"
#include "service/ops/service_metrics.hpp"

namespace lanecast::service {

class Service {
 public:
  explicit Service(ServiceConfig config);
  ~Service();
  Service(const Service&) = delete;
  Service& operator=(const Service&) = delete;

  // Loads the model (it must be valid), creates the DDS entities and starts every thread.
  core::Status start();
  // Re-reads the model path now (SIGHUP). Async-signal-safe.
  void reload_model();
  // Graceful stop: intake stops, pending steps are closed, queued windows are predicted and
  // published, intent instances are unregistered. Idempotent.
  void stop();

  bool healthy(std::string& reason) const;
  bool ready(std::string& reason) const;
  std::string metrics_text() const;
  int http_port() const;

  // Every counter and gauge (service/ops/service_metrics.hpp), and the model served.
  struct Figures : MetricValues {
    std::string model_name;
    std::string model_version;
  };
  // A consistent-enough read of the counters (for tests and the shutdown summary).
  Figures figures() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lanecast::service
