#include "service/inference/worker_pool.hpp"

#include <time.h>

#include <algorithm>
#include <string>
#include <utility>

#include "service/ops/cpus.hpp"
#include "service/ops/thread_name.hpp"

namespace lanecast::service {
namespace {

// The calling thread's CPU time: what its batches cost the worker, without the turns of the
// threads it shares a CPU with (the backlog estimate scales it by the worker's share of a CPU).
std::int64_t thread_cpu_ns() {
  timespec ts{};
  if (clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts) != 0) return 0;  // then the wall time is used
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// How much work the worker reports to its queue at a time. The CPU clock is a system call, ~1.2 us
// a read on a 2-vCPU cloud VM (50 times the steady clock): read twice per batch it took
// ~20% of a window's time at batch 1; once per millisecond of work it takes ~0.1%.
constexpr std::chrono::nanoseconds kCostReportPeriod = std::chrono::milliseconds(1);

// A window built for another model's frames (around a swap) cannot be given to `model`.
bool buildable(const WindowRequest& request, const core::Model& model) {
  const core::FeatureSpec& spec = model.spec();
  return request.scenes.size() >= static_cast<std::size_t>(spec.frames) &&
         request.stride == spec.frame_stride && (!request.padded || spec.pad_history) &&
         (!spec.needs_lane_geometry() || request.has_lane_geometry);
}

// The worker's cost as its queue estimates a backlog from it: wall time, CPU time and entries,
// reported about once per kCostReportPeriod of work (the thread's CPU clock is a system call,
// read once per report rather than per batch).
class CostMeter {
 public:
  // The cost to report with the next take: empty until a period of work has gathered.
  WorkerCost after_batch(std::chrono::nanoseconds wall, std::size_t entries) {
    since_report_.wall += wall;
    since_report_.entries += entries;
    if (since_report_.wall < kCostReportPeriod) return {};
    const std::int64_t cpu_ns = thread_cpu_ns();
    since_report_.cpu = std::chrono::nanoseconds(cpu_ns - reported_cpu_ns_);
    reported_cpu_ns_ = cpu_ns;
    return std::exchange(since_report_, WorkerCost{});
  }

 private:
  WorkerCost since_report_;
  std::int64_t reported_cpu_ns_ = thread_cpu_ns();
};

// Serves runnable windows with one model: encodes them (through the sensor view when it applies
// to the model's features), runs the forward on the configured precision path, applies each ego's
// decision rule and fills the intents. Its buffers persist across batches, so once grown to the
// largest batch it allocates nothing.
class BatchServer {
 public:
  BatchServer(const WorkerOptions& options, WorkerCounters& counters)
      : options_(options), counters_(counters) {}

  std::span<const Intent> serve(const core::Model& model,
                                std::span<const WindowRequest* const> runnable,
                                EgoDecisions& decisions, std::int64_t taken_ns) {
    const bool limited = options_.sensor_view.applies_to(model);
    encode(model, runnable, limited);
    infer(model, static_cast<Eigen::Index>(runnable.size()));
    const std::int64_t inferred_ns = steady_now_ns();
    intents_.resize(runnable.size());
    const auto per_window = static_cast<std::size_t>(model.num_outputs());
    for (std::size_t b = 0; b < runnable.size(); ++b) {
      fill_intent(model, *runnable[b], outputs_.data() + b * per_window, limited, decisions,
                  intents_[b]);
      intents_[b].batch_taken_ns = taken_ns;
      intents_[b].batch_inferred_ns = inferred_ns;
    }
    return intents_;
  }

 private:
  void encode(const core::Model& model, std::span<const WindowRequest* const> runnable,
              bool limited) {
    const core::FeatureSpec& spec = model.spec();
    const auto per_frame = static_cast<std::size_t>(spec.features_per_frame());
    const auto per_window = static_cast<std::size_t>(spec.features_per_window());
    const auto frames = static_cast<std::size_t>(spec.frames);
    features_.resize(per_window * runnable.size());
    for (std::size_t b = 0; b < runnable.size(); ++b) {
      const WindowRequest& r = *runnable[b];
      const std::size_t first = r.scenes.size() - frames;
      for (std::size_t f = 0; f < frames; ++f) {
        const std::span<float> out =
            std::span<float>(features_).subspan(b * per_window + f * per_frame, per_frame);
        if (limited) {  // the sensor view edits a copy; otherwise the window's own Scene
          core::Scene scene = r.scenes[first + f];
          apply_sensor_view(options_.sensor_view, scene);
          core::encode_scene(spec, scene, out);
        } else {
          core::encode_scene(spec, r.scenes[first + f], out);
        }
      }
    }
  }

  // The forward on the BF16 or INT8 path when configured and the model has one (windows near the
  // decision threshold recomputed in FP32, counted), else in FP32.
  void infer(const core::Model& model, Eigen::Index n) {
    if (workspace_model_ != &model ||
        workspace_.max_batch() < static_cast<Eigen::Index>(options_.max_batch)) {
      workspace_ = model.make_workspace(static_cast<Eigen::Index>(options_.max_batch));
      workspace_model_ = &model;
    }
    outputs_.resize(static_cast<std::size_t>(model.num_outputs()) * static_cast<std::size_t>(n));
    Eigen::Index recomputed = 0;
    bool reduced = false;
    switch (served_precision(model, options_.precision)) {
      case Precision::kInt8:
        reduced = model.predict_int8(features_.data(), n, workspace_, outputs_.data(),
                                     core::kInt8RefineBand, &recomputed);
        break;
      case Precision::kBf16:
        reduced = model.predict_bf16(features_.data(), n, workspace_, outputs_.data(),
                                     core::kBf16RefineBand, &recomputed);
        break;
      case Precision::kFp32:
        break;
    }
    if (reduced) {
      counters_.recomputed_fp32.fetch_add(static_cast<std::uint64_t>(recomputed),
                                          std::memory_order_relaxed);
    } else {
      model.predict(features_.data(), n, workspace_, outputs_.data());
    }
  }

  void fill_intent(const core::Model& model, const WindowRequest& r, const float* row, bool limited,
                   EgoDecisions& decisions, Intent& intent) const {
    const bool directional = model.num_classes() == 3;
    intent.ego_id = r.ego_id;
    intent.segment_id = r.segment_id;
    intent.source_time_ns = r.source_time_ns;
    intent.frame = r.frame;
    intent.change_probability = model.change_probability(row);
    intent.change = decisions.decide(r.ego_id, model.decision(),
                                     static_cast<double>(intent.change_probability));
    intent.left_probability = directional ? row[1] : -1.0F;
    intent.right_probability = directional ? row[2] : -1.0F;
    intent.seconds_to_crossing = model.seconds_to_crossing(row);
    core::Scene last = r.scenes.back();
    if (limited) apply_sensor_view(options_.sensor_view, last);
    std::uint8_t present = 0;
    for (std::size_t role = 0; role < last.neighbours.size(); ++role) {
      if (last.neighbours[role]) present = static_cast<std::uint8_t>(present | (1U << role));
    }
    intent.roles_present = present;
    intent.receive_ns = r.receive_ns;
    intent.written_ns = r.written_ns;
    intent.queued_ns = r.queued_ns;
    intent.model = &model;
  }

  const WorkerOptions& options_;
  WorkerCounters& counters_;
  std::vector<float> features_;
  std::vector<float> outputs_;
  std::vector<Intent> intents_;
  core::LstmWorkspace workspace_;
  const core::Model* workspace_model_ = nullptr;
};

}  // namespace

std::string_view precision_name(Precision p) {
  switch (p) {
    case Precision::kBf16:
      return "bf16";
    case Precision::kInt8:
      return "int8";
    case Precision::kFp32:
      break;
  }
  return "fp32";
}

bool parse_precision(std::string_view name, Precision& out) {
  for (Precision p : {Precision::kFp32, Precision::kBf16, Precision::kInt8}) {
    if (name == precision_name(p)) {
      out = p;
      return true;
    }
  }
  return false;
}

Precision served_precision(const core::Model& model, Precision wanted) {
  if (wanted == Precision::kInt8 && model.has_int8()) return Precision::kInt8;
  if (wanted == Precision::kBf16 && model.has_bf16()) return Precision::kBf16;
  return Precision::kFp32;
}

std::string precision_fallback_reason(const core::Model& model, Precision wanted) {
  if (served_precision(model, wanted) == wanted) return "";
  const core::LstmNetwork& network = model.definition().network;
  const std::string reason = wanted == Precision::kInt8 ? core::int8_unavailable_reason(network)
                                                        : core::bf16_unavailable_reason(network);
  // Appended rather than concatenated: GCC 12 at -O2 warns about operator+ here (array-bounds).
  std::string out(precision_name(wanted));
  out += " is not available: ";
  out += reason.empty() ? "the model has no weights packed for it" : reason;
  return out;
}

struct WorkerPool::Worker {
  Worker(std::size_t i, const WorkerOptions& options)
      : index(i),
        queue(options.max_batch, options.max_delay, options.supersede, options.supersede_backlog) {}
  std::size_t index;
  Batcher queue;
  EgoDecisions decisions;  // the worker thread's own
  std::thread thread;
};

WorkerPool::WorkerPool(WorkerOptions options, const ModelStore& models, IntentSink& sink)
    : options_(std::move(options)), models_(models), sink_(sink) {
  const int n = std::max(options_.workers, 1);
  for (int i = 0; i < n; ++i) {
    workers_.push_back(std::make_unique<Worker>(static_cast<std::size_t>(i), options_));
  }
  for (std::size_t i = 0; i < workers_.size(); ++i) {
    Worker* w = workers_[i].get();
    const std::string name = "lc-worker-" + std::to_string(i);
    w->thread = std::thread([this, w, name] {
      name_this_thread(name.c_str());
      run(*w);
    });
  }
}

WorkerPool::~WorkerPool() { stop(); }

std::size_t WorkerPool::worker_index(std::int32_t ego_id) const {
  return static_cast<std::size_t>(static_cast<std::uint32_t>(ego_id)) % workers_.size();
}

WorkerPool::Worker& WorkerPool::worker_for(std::int32_t ego_id) {
  return *workers_[worker_index(ego_id)];
}

void WorkerPool::submit(WindowRequest&& request) {
  if (worker_for(request.ego_id).queue.push(std::move(request))) {
    counters_.superseded.fetch_add(1, std::memory_order_relaxed);
  }
}

void WorkerPool::submit_all(std::vector<WindowRequest>& requests, bool release) {
  std::size_t superseded = 0;
  if (workers_.size() == 1) {
    superseded = workers_[0]->queue.push_all(requests, release);
  } else {
    staged_.resize(workers_.size());
    for (WindowRequest& r : requests) staged_[worker_index(r.ego_id)].push_back(std::move(r));
    requests.clear();
    for (std::size_t i = 0; i < workers_.size(); ++i) {
      superseded += workers_[i]->queue.push_all(staged_[i], release);
      for (WindowRequest& spent : staged_[i]) requests.push_back(std::move(spent));
      staged_[i].clear();
    }
  }
  if (superseded > 0) counters_.superseded.fetch_add(superseded, std::memory_order_relaxed);
}

void WorkerPool::submit_unregister(std::int32_t ego_id, std::uint32_t segment_id) {
  worker_for(ego_id).queue.push_unregister(ego_id, segment_id);
}

void WorkerPool::release() {
  for (auto& worker : workers_) worker->queue.release();
}

void WorkerPool::release_idle() {
  for (auto& worker : workers_) worker->queue.release_idle();
  for (std::vector<WindowRequest>& share : staged_) share.shrink_to_fit();  // empty between calls
}

void WorkerPool::stop() {
  if (stopped_) return;
  stopped_ = true;
  for (auto& worker : workers_) worker->queue.stop();
  for (auto& worker : workers_) {
    if (worker->thread.joinable()) worker->thread.join();
  }
}

int WorkerPool::pin_workers(std::span<const int> cpus) {
  if (cpus.empty()) return 0;
  for (std::size_t i = 0; i < workers_.size(); ++i) {
    const int cpu = cpus[i % cpus.size()];
    if (const int error = pin_thread(workers_[i]->thread.native_handle(), {&cpu, 1})) return error;
  }
  return 0;
}

std::size_t WorkerPool::queue_depth() const {
  std::size_t n = 0;
  for (const auto& worker : workers_) n += worker->queue.size();
  return n;
}

std::chrono::nanoseconds WorkerPool::queue_backlog() const {
  std::chrono::nanoseconds longest(0);
  for (const auto& worker : workers_) longest = std::max(longest, worker->queue.backlog());
  return longest;
}

void WorkerPool::run(Worker& worker) {
  std::vector<QueueEntry> batch;
  std::vector<const WindowRequest*> runnable;
  BatchServer server(options_, counters_);
  CostMeter meter;
  WorkerCost report;  // handed to the queue with the next take: it estimates its backlog from it
  while (worker.queue.pop_batch(batch, report)) {
    const std::int64_t taken_ns = steady_now_ns();
    const ServedModel served = models_.current();  // one model for the whole batch
    const core::Model* model = served.model.get();
    const auto serve_runnable = [&] {
      if (model == nullptr || runnable.empty()) return;
      sink_.publish(worker.index, server.serve(*model, runnable, worker.decisions, taken_ns));
      counters_.windows.fetch_add(runnable.size(), std::memory_order_relaxed);
      runnable.clear();
    };
    // Entries are handled in queue order; an unregister serves the windows before it first.
    for (const QueueEntry& entry : batch) {
      if (entry.kind == QueueEntry::Kind::kUnregister) {
        serve_runnable();
        worker.decisions.forget(entry.request.ego_id);
        sink_.unregister(worker.index, entry.request.ego_id, entry.request.segment_id);
      } else if (model == nullptr) {
        counters_.no_model.fetch_add(1, std::memory_order_relaxed);
      } else if (!buildable(entry.request, *model)) {
        counters_.unbuildable.fetch_add(1, std::memory_order_relaxed);
      } else {
        runnable.push_back(&entry.request);
      }
    }
    serve_runnable();
    counters_.batches.fetch_add(1, std::memory_order_relaxed);
    report = meter.after_batch(std::chrono::nanoseconds(steady_now_ns() - taken_ns), batch.size());
  }
}

}  // namespace lanecast::service
