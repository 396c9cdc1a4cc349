#include "service/inference/worker_pool.hpp"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include <gtest/gtest.h>

#include "core/sim/recorder.hpp"
#include "service/session/session_manager.hpp"
#include "tests/service/replay_support.hpp"

namespace lanecast::service {
namespace {

struct Received {
  Intent intent;
  std::string model_name;
  std::size_t batch = 0;  // index of the publish call
  std::size_t worker = 0;
};

class CollectingSink : public IntentSink {
 public:
  void publish(std::size_t worker, std::span<const Intent> intents) override {
    std::lock_guard lock(mutex_);
    for (const Intent& i : intents) received_.push_back({i, i.model->name(), batches_, worker});
    ++batches_;
    changed_.notify_all();
  }
  void unregister(std::size_t worker, std::int32_t ego_id, std::uint32_t) override {
    std::lock_guard lock(mutex_);
    unregistered_.push_back(ego_id);
    unregistered_by_[ego_id] = worker;
    changed_.notify_all();
  }
  void wait_for(std::size_t n) {
    std::unique_lock lock(mutex_);
    changed_.wait_for(lock, std::chrono::seconds(30), [&] { return received_.size() >= n; });
  }
  std::vector<Received> received() {
    std::lock_guard lock(mutex_);
    return received_;
  }
  std::vector<std::int32_t> unregistered() {
    std::lock_guard lock(mutex_);
    return unregistered_;
  }
  std::map<std::int32_t, std::size_t> unregistered_by() {
    std::lock_guard lock(mutex_);
    return unregistered_by_;
  }

 private:
  std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<Received> received_;
  std::vector<std::int32_t> unregistered_;
  std::map<std::int32_t, std::size_t> unregistered_by_;  // ego -> the worker that unregistered it
  std::size_t batches_ = 0;
};

std::shared_ptr<const core::Model> shipped(const std::string& name) {
  auto model = core::load_model(std::string(LANECAST_MODELS_DIR) + "/" + name);
  EXPECT_TRUE(model.is_ok()) << model.status().message();
  return model.value();
}

const core::Recording& small_recording() {
  static const core::Recording recording = [] {
    core::RecordingPlan plan = core::default_recording_plan(2, 5);
    plan.minutes = 0.4;
    plan.warmup_s = 60.0;
    return core::simulate_recording(plan).value();
  }();
  return recording;
}

// The offline pipeline's probabilities for the windows the intents answer.
std::vector<float> offline_probabilities(const core::Model& model,
                                         const std::vector<Received>& received) {
  const core::RecordingScenes scenes(small_recording(), core::RoleSource::kComputed);
  std::vector<testing::WindowEnd> windows;
  for (const Received& r : received) windows.push_back({r.intent.ego_id, r.intent.frame});
  return testing::offline_probabilities(model, scenes, windows);
}

// Replays the recording through a session and the pool; after frame `swap_frame` the store
// switches to `second`. Returns what the sink received.
std::vector<Received> run(const std::shared_ptr<const core::Model>& first,
                          const std::shared_ptr<const core::Model>& second, int swap_frame,
                          int workers, std::size_t& submitted, std::size_t& submitted_before_swap,
                          std::vector<std::int32_t>* unregistered = nullptr,
                          Precision precision = Precision::kFp32,
                          std::uint64_t* recomputed_fp32 = nullptr,
                          std::map<std::int32_t, std::size_t>* unregistered_by = nullptr) {
  const core::Recording& rec = small_recording();
  ModelStore store;
  store.swap({first, "first", 0, ""});
  CollectingSink sink;
  WorkerOptions options;
  options.workers = workers;
  options.max_batch = 16;
  options.max_delay = std::chrono::microseconds(200);
  options.precision = precision;
  WorkerPool pool(options, store, sink);
  SessionOptions session_options;
  session_options.window = window_shape(first->spec());
  SessionManager session(session_options);
  session.set_geometry(1, core::LaneGeometry(rec.meta));  // for models that read lane offsets
  submitted = 0;
  submitted_before_swap = 0;
  int frame = 0;
  testing::replay_frames(
      rec, [&](const std::vector<VehicleSample>& samples, const std::vector<std::int32_t>& ended) {
        ++frame;
        for (std::int32_t id : ended) session.mark_leaving(id);
        for (const VehicleSample& s : samples) (void)session.ingest(s, 0);
        std::vector<WindowRequest> windows;  // a step's windows go together, as in lanecastd
        session.advance(0, [&](WindowRequest&& r) { windows.push_back(std::move(r)); });
        const std::size_t step_windows = windows.size();
        submitted += step_windows;
        pool.submit_all(windows);
        // The spent requests come back, their buffers reused for later windows as lanecastd does.
        EXPECT_EQ(windows.size(), step_windows);
        for (WindowRequest& spent : windows) session.recycle(std::move(spent.scenes));
        std::vector<std::int32_t> departed;
        session.take_departed(departed);
        for (std::int32_t id : departed) pool.submit_unregister(id, 1);
        sink.wait_for(submitted);  // paced like a real-time source: no window superseded
        if (frame == swap_frame) {
          submitted_before_swap = submitted;
          store.swap({second, "second", 0, ""});
        }
      });
  pool.stop();
  EXPECT_EQ(pool.counters().superseded.load(), 0U);
  if (unregistered != nullptr) *unregistered = sink.unregistered();
  if (unregistered_by != nullptr) *unregistered_by = sink.unregistered_by();
  if (recomputed_fp32 != nullptr) *recomputed_fp32 = pool.counters().recomputed_fp32.load();
  return sink.received();
}

TEST(WorkerPool, IntentsEqualTheOfflinePredictionOfTheSameWindow) {
  const auto cacc = shipped("cacc.json");
  std::size_t submitted = 0;
  std::size_t before = 0;
  std::vector<std::int32_t> unregistered;
  std::map<std::int32_t, std::size_t> unregistered_by;
  const std::vector<Received> received = run(cacc, cacc, -1, 2, submitted, before, &unregistered,
                                             Precision::kFp32, nullptr, &unregistered_by);
  ASSERT_EQ(received.size(), submitted);
  ASSERT_GT(submitted, 1000U);
  // An ego's intents and its unregistration come from one worker (lanecastd gives each worker an
  // intent writer of its own), and both workers serve.
  std::map<std::int32_t, std::size_t> worker_of;
  std::set<std::size_t> workers_seen;
  for (const Received& r : received) {
    ASSERT_LT(r.worker, 2U);
    workers_seen.insert(r.worker);
    const auto [it, inserted] = worker_of.try_emplace(r.intent.ego_id, r.worker);
    ASSERT_EQ(it->second, r.worker) << "ego " << r.intent.ego_id;
  }
  EXPECT_EQ(workers_seen.size(), 2U);
  for (const auto& [ego, worker] : unregistered_by) {
    const auto it = worker_of.find(ego);
    if (it != worker_of.end()) {
      EXPECT_EQ(worker, it->second) << "ego " << ego;
    }
  }

  const std::vector<float> offline_probability = offline_probabilities(*cacc, received);
  std::map<std::int32_t, std::int64_t> last_time;
  for (std::size_t k = 0; k < received.size(); ++k) {
    const Received& r = received[k];
    const float offline = offline_probability[k];
    ASSERT_NEAR(r.intent.change_probability, offline, 1e-5);
    EXPECT_EQ(r.intent.change, static_cast<double>(offline) >= cacc->threshold());
    EXPECT_TRUE(std::isnan(r.intent.seconds_to_crossing));  // a model without that output
    // In order per ego.
    auto [it, inserted] = last_time.try_emplace(r.intent.ego_id, r.intent.source_time_ns);
    if (!inserted) {
      ASSERT_GT(r.intent.source_time_ns, it->second);
      it->second = r.intent.source_time_ns;
    }
  }
  // Every ego whose track ended (before the last frame) was unregistered after its last intent.
  EXPECT_FALSE(unregistered.empty());
}

// cacc.json's network reading its frames `stride` apart, its history padded or not.
std::shared_ptr<const core::Model> cacc_with_windows(int stride, bool pad_history) {
  core::ModelDefinition def = shipped("cacc.json")->definition();
  def.spec.frame_stride = stride;
  def.spec.pad_history = pad_history;
  EXPECT_TRUE(core::attach_test_vectors(def, def.test_vectors.inputs).is_ok());
  return core::Model::create(def).value();
}

// Replays the recording through `model` alone: every window is answered, with the offline
// prediction of the same window. Returns the intents.
std::vector<Received> expect_offline_intents(const std::shared_ptr<const core::Model>& model) {
  std::size_t submitted = 0;
  std::size_t before = 0;
  const std::vector<Received> received = run(model, model, -1, 2, submitted, before);
  EXPECT_EQ(received.size(), submitted);
  EXPECT_GT(submitted, 500U);
  const std::vector<float> offline = offline_probabilities(*model, received);
  for (std::size_t k = 0; k < received.size(); ++k) {
    EXPECT_NEAR(received[k].intent.change_probability, offline[k], 1e-5)
        << "ego " << received[k].intent.ego_id << " frame " << received[k].intent.frame;
  }
  return received;
}

// A model that reads its frames 3 apart: the session keeps the span, the intents still equal the
// offline prediction of the same (strided) window.
TEST(WorkerPool, AStridedModelGetsTheOfflineWindows) {
  expect_offline_intents(cacc_with_windows(3, false));
}

// A model that pads its history: every ego is answered from its first frame, as offline. A padded
// window that reaches a model that does not pad (made before a swap) is counted as unbuildable,
// never served.
TEST(WorkerPool, APaddingModelAnswersFromTheFirstFrameAndOthersGetNoPaddedWindow) {
  std::map<std::int32_t, std::int64_t> first_frame;
  for (const Received& r : expect_offline_intents(cacc_with_windows(3, true))) {
    first_frame.try_emplace(r.intent.ego_id, r.intent.frame);
  }
  ASSERT_FALSE(first_frame.empty());
  for (const auto& [ego, frame] : first_frame) {
    EXPECT_EQ(frame, small_recording().track(ego).initial_frame) << "ego " << ego;
  }

  ModelStore store;
  store.swap({cacc_with_windows(3, false), "plain", 0, ""});
  CollectingSink sink;
  WorkerPool pool(WorkerOptions{}, store, sink);
  WindowRequest r;
  r.ego_id = 1;
  r.stride = 3;
  r.scenes.resize(5);
  r.padded = true;
  pool.submit(std::move(r));
  pool.stop();
  EXPECT_EQ(pool.counters().unbuildable.load(), 1U);
  EXPECT_TRUE(sink.received().empty());
}

// A model that estimates the seconds to the crossing: each intent carries the offline estimate of
// the same window.
TEST(WorkerPool, IntentsCarryTheModelsSecondsToTheCrossing) {
  const auto model = shipped("early_warning_time.json");
  ASSERT_TRUE(model->has_time_output());
  std::size_t submitted = 0;
  std::size_t before = 0;
  const std::vector<Received> received = run(model, model, -1, 2, submitted, before);
  ASSERT_EQ(received.size(), submitted);
  ASSERT_GT(submitted, 100U);
  const core::RecordingScenes scenes(small_recording(), core::RoleSource::kComputed);
  std::vector<testing::WindowEnd> windows;
  for (const Received& r : received) windows.push_back({r.intent.ego_id, r.intent.frame});
  std::vector<float> seconds;
  testing::offline_probabilities(*model, scenes, windows, &seconds);
  for (std::size_t k = 0; k < received.size(); ++k) {
    ASSERT_GE(received[k].intent.seconds_to_crossing, 0.0F);
    ASSERT_NEAR(received[k].intent.seconds_to_crossing, seconds[k], 1e-4)
        << "ego " << received[k].intent.ego_id << " frame " << received[k].intent.frame;
  }
}

// A model that declares hysteresis and k of the last n frames: each intent's decision is that rule
// replayed over its ego's probabilities in frame order, across both workers.
TEST(WorkerPool, AppliesTheModelsDecisionRulePerEgo) {
  core::ModelDefinition def = shipped("cacc.json")->definition();
  def.decision = {0.6, 0.2, 2, 3};
  const std::shared_ptr<const core::Model> model = core::Model::create(def).value();
  std::size_t submitted = 0;
  std::size_t before = 0;
  const std::vector<Received> received = run(model, model, -1, 2, submitted, before);
  ASSERT_EQ(received.size(), submitted);
  std::map<std::int32_t, core::DecisionState> replay;
  std::size_t changes = 0;
  std::size_t differ_from_threshold = 0;
  for (const Received& r : received) {
    const double p = static_cast<double>(r.intent.change_probability);
    const bool expected = replay[r.intent.ego_id].update(def.decision, p);
    ASSERT_EQ(r.intent.change, expected)
        << "ego " << r.intent.ego_id << " frame " << r.intent.frame;
    changes += expected ? 1U : 0U;
    differ_from_threshold += expected != (p >= 0.6) ? 1U : 0U;
  }
  EXPECT_GT(changes, 0U);
  EXPECT_GT(differ_from_threshold, 0U);  // the rule did more than the threshold would
}

// On a reduced-precision path the uncertain windows are computed again in FP32 (and counted): well
// inside the band (where the kernel's error cannot take a window out of it: `surely`, a little
// wider for INT8, whose error is larger) a probability equals the offline FP32 one, and every
// other stays within 1e-2 of it.
void expect_uncertain_windows_recomputed(Precision precision, float surely) {
  const auto model = shipped("acc.json");
  ASSERT_EQ(served_precision(*model, precision), precision);
  std::size_t submitted = 0;
  std::size_t before = 0;
  std::uint64_t recomputed = 0;
  const std::vector<Received> received =
      run(model, model, -1, 2, submitted, before, nullptr, precision, &recomputed);
  ASSERT_EQ(received.size(), submitted);

  const std::vector<float> offline_probability = offline_probabilities(*model, received);
  std::uint64_t surely_uncertain = 0;
  std::uint64_t maybe_uncertain = 0;
  for (std::size_t k = 0; k < received.size(); ++k) {
    const Received& r = received[k];
    const float offline = offline_probability[k];
    EXPECT_NEAR(r.intent.change_probability, offline, 1e-2);
    if (offline >= surely && offline <= 1.0F - surely) {
      ++surely_uncertain;
      EXPECT_NEAR(r.intent.change_probability, offline, 1e-5);
    }
    if (offline > 0.01F && offline < 0.99F) ++maybe_uncertain;
  }
  EXPECT_GT(surely_uncertain, 0U);
  EXPECT_GE(recomputed, surely_uncertain);
  EXPECT_LE(recomputed, maybe_uncertain);
  std::printf("%s: %zu windows, %llu recomputed in FP32 (%llu-%llu uncertain in FP32)\n",
              std::string(precision_name(precision)).c_str(), submitted,
              static_cast<unsigned long long>(recomputed),
              static_cast<unsigned long long>(surely_uncertain),
              static_cast<unsigned long long>(maybe_uncertain));
}

TEST(WorkerPool, TheBf16PathRecomputesUncertainWindowsInFp32AndCountsThem) {
  if (!shipped("acc.json")->has_bf16()) GTEST_SKIP() << "this CPU has no AVX512-BF16";
  expect_uncertain_windows_recomputed(Precision::kBf16, 0.03F);
}

TEST(WorkerPool, TheInt8PathRecomputesUncertainWindowsInFp32AndCountsThem) {
  if (!shipped("acc.json")->has_int8()) GTEST_SKIP() << "this CPU has no AVX512-VNNI";
  expect_uncertain_windows_recomputed(Precision::kInt8, 0.05F);
}

// The precision a model is served in: the one configured where the CPU and the network allow it.
TEST(WorkerPool, PrecisionFallsBackToFp32WhereThePathIsMissing) {
  const auto model = shipped("cacc.json");
  EXPECT_EQ(served_precision(*model, Precision::kFp32), Precision::kFp32);
  EXPECT_EQ(served_precision(*model, Precision::kInt8),
            model->has_int8() ? Precision::kInt8 : Precision::kFp32);
  EXPECT_EQ(served_precision(*model, Precision::kBf16),
            model->has_bf16() ? Precision::kBf16 : Precision::kFp32);
  EXPECT_EQ(precision_fallback_reason(*model, Precision::kFp32), "");
  EXPECT_EQ(precision_fallback_reason(*model, Precision::kInt8).empty(), model->has_int8());
  // A tanh network never has the INT8 path, and the reason says so: the ACC model's weights with
  // tanh cells (its test vectors' outputs computed again for them).
  core::ModelDefinition tanh_definition = shipped("acc.json")->definition();
  tanh_definition.network.cell_activation = core::Activation::kTanh;
  const core::LstmNetwork folded =
      core::fold_normalisation(tanh_definition.network, tanh_definition.normalisation);
  core::LstmWorkspace workspace;
  workspace.reserve(folded, tanh_definition.spec.frames, 1);
  core::TestVectors& vectors = tanh_definition.test_vectors;
  for (std::size_t i = 0; i < vectors.inputs.size(); ++i) {
    core::lstm_forward(folded, tanh_definition.spec.frames, vectors.inputs[i].data(), 1, workspace,
                       vectors.outputs[i].data());
  }
  auto created = core::Model::create(std::move(tanh_definition));
  ASSERT_TRUE(created.is_ok()) << created.status().message();
  const std::shared_ptr<const core::Model> tanh_model = created.value();
  EXPECT_EQ(served_precision(*tanh_model, Precision::kInt8), Precision::kFp32);
  const std::string reason = precision_fallback_reason(*tanh_model, Precision::kInt8);
  EXPECT_NE(reason.find("int8 is not available: "), std::string::npos) << reason;
  EXPECT_NE(reason.find(core::int8_gemm_supported() ? "tanh" : "AVX512-VNNI"), std::string::npos)
      << reason;
  Precision p = Precision::kFp32;
  EXPECT_TRUE(parse_precision("int8", p));
  EXPECT_EQ(p, Precision::kInt8);
  EXPECT_FALSE(parse_precision("fp16", p));
  EXPECT_EQ(p, Precision::kInt8);
}

TEST(WorkerPool, AHotSwapTakesEffectAtABatchBoundaryAndLosesNothing) {
  const auto cacc = shipped("cacc.json");
  const auto acc = shipped("acc.json");
  std::size_t submitted = 0;
  std::size_t before = 0;
  const int swap_frame = small_recording().num_frames() / 2;
  const std::vector<Received> received = run(cacc, acc, swap_frame, 2, submitted, before);
  ASSERT_EQ(received.size(), submitted);
  std::map<std::size_t, std::string> model_of_batch;
  std::size_t on_acc = 0;
  for (std::size_t i = 0; i < received.size(); ++i) {
    const Received& r = received[i];
    auto [it, inserted] = model_of_batch.try_emplace(r.batch, r.model_name);
    EXPECT_EQ(it->second, r.model_name) << "a batch mixed two models";
    if (r.model_name == acc->name()) ++on_acc;
    // Everything submitted after the swap ran on the new model.
    if (i >= before) {
      EXPECT_EQ(r.model_name, acc->name());
    }
  }
  EXPECT_EQ(on_acc, submitted - before);
}

TEST(WorkerPool, WindowsWithoutAModelAreCountedNotPublished) {
  ModelStore store;
  CollectingSink sink;
  WorkerPool pool(WorkerOptions{}, store, sink);
  WindowRequest r;
  r.ego_id = 1;
  r.scenes.resize(5);
  pool.submit(std::move(r));
  pool.stop();
  EXPECT_EQ(pool.counters().no_model.load(), 1U);
  EXPECT_TRUE(sink.received().empty());
}

// Overload: windows arrive 3x faster than the (slowed) sink takes them. The queue stays bounded by
// the number of egos, the oldest pending window of an ego is the one dropped (superseded), every
// ego keeps being served, and each ego's intents stay in order.
TEST(WorkerPool, UnderOverloadItShedsOldWindowsStarvesNoEgoAndStaysBounded) {
  class SlowSink : public CollectingSink {
   public:
    void publish(std::size_t worker, std::span<const Intent> intents) override {
      std::this_thread::sleep_for(std::chrono::milliseconds(3));
      CollectingSink::publish(worker, intents);
    }
  };
  const auto cacc = shipped("cacc.json");
  ModelStore store;
  store.swap({cacc, "cacc", 0, ""});
  SlowSink sink;
  WorkerOptions options;
  options.workers = 1;
  options.max_batch = 8;
  options.supersede_backlog = std::chrono::microseconds(0);  // every newer window supersedes
  WorkerPool pool(options, store, sink);
  constexpr int kEgos = 40;
  constexpr int kFrames = 60;
  std::size_t max_depth = 0;
  for (int f = 1; f <= kFrames; ++f) {
    for (int ego = 1; ego <= kEgos; ++ego) {
      WindowRequest r;
      r.ego_id = ego;
      r.frame = f;
      r.source_time_ns = f;
      r.scenes.resize(5);
      pool.submit(std::move(r));
    }
    pool.release();
    max_depth = std::max(max_depth, pool.queue_depth());
    // 40 windows per 5 ms offered; the sink takes ~8 per 3 ms: about 3x overload.
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  pool.stop();
  const std::vector<Received> received = sink.received();
  EXPECT_LE(max_depth, static_cast<std::size_t>(kEgos));
  EXPECT_GT(pool.counters().superseded.load(), 0U);
  EXPECT_EQ(received.size() + pool.counters().superseded.load(),
            static_cast<std::size_t>(kEgos * kFrames));
  std::map<std::int32_t, std::vector<std::int64_t>> frames;
  for (const Received& r : received) frames[r.intent.ego_id].push_back(r.intent.frame);
  ASSERT_EQ(frames.size(), static_cast<std::size_t>(kEgos));  // no ego starved
  for (const auto& [ego, list] : frames) {
    EXPECT_GE(list.size(), 5U) << "ego " << ego << " served too rarely";
    EXPECT_TRUE(std::is_sorted(list.begin(), list.end())) << "ego " << ego << " out of order";
    EXPECT_EQ(list.back(), kFrames) << "the newest window of ego " << ego << " was served";
  }
}

// Extreme but finite inputs never give a non-finite probability.
TEST(WorkerPool, ExtremeFiniteInputsGiveFiniteProbabilities) {
  for (const char* name : {"cacc.json", "acc.json"}) {
    const auto model = shipped(name);
    const auto n = static_cast<std::size_t>(model->spec().features_per_window());
    core::LstmWorkspace workspace = model->make_workspace(4);
    const float values[] = {3e38F, -3e38F, 1e20F, -1e-30F};
    std::vector<float> windows;
    for (float v : values) {
      for (std::size_t i = 0; i < n; ++i) windows.push_back(i % 2 == 0 ? v : -v);
    }
    std::vector<float> out(4 * static_cast<std::size_t>(model->num_outputs()));
    model->predict(windows.data(), 4, workspace, out.data());
    for (float p : out) {
      EXPECT_TRUE(std::isfinite(p)) << name;
      EXPECT_GE(p, 0.0F);
      EXPECT_LE(p, 1.0F);
    }
  }
}

}  // namespace
}  // namespace lanecast::service
