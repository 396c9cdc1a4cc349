// Inference workers. Each owns a Batcher (its queue), a workspace and a feature buffer; egos are
// assigned to workers by id, so one ego's intents leave in order. A worker takes a batch, takes
// the current model once for the whole batch, encodes the windows with that model's spec, runs
// one batched forward and hands the intents to the sink.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "service/inference/batcher.hpp"
#include "service/inference/ego_decisions.hpp"
#include "service/inference/model_store.hpp"
#include "service/inference/sensor_view.hpp"
#include "wire/intent.hpp"

namespace lanecast::service {

using wire::Intent;

// Where intents go (DDS in the service, a vector in tests). Called from worker threads, each
// passing its index (0..workers-1; an ego's intents and its unregistration always come from the
// same worker): must be thread-safe.
class IntentSink {
 public:
  virtual ~IntentSink() = default;
  virtual void publish(std::size_t worker, std::span<const Intent> intents) = 0;
  virtual void unregister(std::size_t worker, std::int32_t ego_id, std::uint32_t segment_id) = 0;
};

// The arithmetic of the forward: FP32, or a reduced-precision path (core/model/lstm.hpp) with the
// uncertain windows recomputed in FP32.
enum class Precision : std::uint8_t { kFp32, kBf16, kInt8 };
std::string_view precision_name(Precision p);  // "fp32", "bf16", "int8"
bool parse_precision(std::string_view name, Precision& out);
// The path `model` runs on when `wanted` is configured: `wanted`, or FP32 where this CPU or the
// model's network does not allow it (BF16 needs AVX512-BF16; INT8 needs AVX512-VNNI and ReLU
// cells).
Precision served_precision(const core::Model& model, Precision wanted);
// Why `model` is not served in `wanted` ("" when it is).
std::string precision_fallback_reason(const core::Model& model, Precision wanted);

struct WorkerOptions {
  int workers = 1;
  std::size_t max_batch = 64;
  std::chrono::microseconds max_delay{1000};
  SensorView sensor_view;
  Precision precision = Precision::kFp32;                // where the CPU and the model allow it
  bool supersede = true;                                 // see Batcher
  std::chrono::microseconds supersede_backlog{100'000};  // service.supersede_backlog_ms
};

struct WorkerCounters {
  std::atomic<std::uint64_t> batches{0};
  std::atomic<std::uint64_t> windows{0};  // predicted
  std::atomic<std::uint64_t> superseded{0};
  std::atomic<std::uint64_t> recomputed_fp32{0};  // reduced precision: uncertain windows redone
  std::atomic<std::uint64_t> unbuildable{0};      // windows the current model could not be given
  std::atomic<std::uint64_t> no_model{0};         // windows that arrived before any model
};

class WorkerPool {
 public:
  WorkerPool(WorkerOptions options, const ModelStore& models, IntentSink& sink);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  void submit(WindowRequest&& request);
  // Submits several windows, each worker's share under one lock. `requests` is left holding
  // spent requests, in any order, whose scenes buffers the producer may fill again
  // (Batcher::push_all). With `release`, as submit_all() then release(), waking each worker
  // once. Producer thread only (it reuses the pool's staging buffers).
  void submit_all(std::vector<WindowRequest>& requests, bool release = false);
  void submit_unregister(std::int32_t ego_id, std::uint32_t segment_id);
  // The producer's input is drained for now: workers take what is queued without waiting.
  void release();
  // Frees what the queues and the staging buffers kept for a past peak (Batcher::release_idle).
  // Producer thread only.
  void release_idle();
  // Drains every queue, then joins the workers. Idempotent.
  void stop();
  // Worker i runs on cpus[i % cpus.size()] (none: where the process may). Returns 0 or the first
  // error number.
  int pin_workers(std::span<const int> cpus);

  std::size_t queue_depth() const;
  std::chrono::nanoseconds queue_backlog() const;  // the longest of the workers' (Batcher)
  const WorkerCounters& counters() const { return counters_; }

 private:
  struct Worker;
  void run(Worker& worker);
  std::size_t worker_index(std::int32_t ego_id) const;
  Worker& worker_for(std::int32_t ego_id);

  WorkerOptions options_;
  const ModelStore& models_;
  IntentSink& sink_;
  WorkerCounters counters_;
  std::vector<std::unique_ptr<Worker>> workers_;
  std::vector<std::vector<WindowRequest>> staged_;  // submit_all's per-worker shares
  bool stopped_ = false;
};

}  // namespace lanecast::service
