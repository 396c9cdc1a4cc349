// lanecastd's pipeline over real DDS (loopback, a domain per process and a partition per test):
// the service in-process, the replay client and an intent subscriber beside it.
#include "service/service.hpp"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <thread>

#include <gtest/gtest.h>
#include <httplib.h>

#include "clients/loadgen.hpp"
#include "clients/replay.hpp"
#include "core/features/features.hpp"
#include "core/metrics/alarms.hpp"
#include "core/model/model.hpp"
#include "core/sensing/sensing.hpp"
#include "core/sim/recorder.hpp"
#include "service/ops/cpus.hpp"
#include "service/ops/memory.hpp"
#include "service/ops/scheduling.hpp"
#include "tests/service/intent_collector.hpp"
#include "tests/service/replay_support.hpp"
#include "wire/conversions.hpp"

namespace lanecast::service {
namespace {

namespace fs = std::filesystem;

int test_domain() { return 100 + static_cast<int>(getpid() % 100); }

std::string test_partition() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return std::string("t") + std::to_string(getpid()) + "-" + info->name();
}

const core::Recording& recording() {
  static const core::Recording r = [] {
    core::RecordingPlan plan = core::default_recording_plan(3, 21);
    plan.minutes = 0.5;
    plan.warmup_s = 60.0;
    return core::simulate_recording(plan).value();
  }();
  return r;
}

// Windows of `frames` frames in a replay of the recording up to `last_frame` (0: the end).
std::size_t expected_windows(const core::Recording& r, int frames, int last_frame = 0) {
  std::size_t n = 0;
  for (const core::TrackMeta& t : r.tracks) {
    const int final_frame = last_frame > 0 ? std::min(t.final_frame, last_frame) : t.final_frame;
    n += static_cast<std::size_t>(std::max(0, final_frame - t.initial_frame + 1 - frames + 1));
  }
  return n;
}

ServiceConfig base_config(const std::string& partition, const std::string& model) {
  ServiceConfig c;
  c.service.instance = "test";
  c.service.model = model;
  c.service.workers = 2;
  c.service.status_period_ms = Millis(200.0);
  c.dds.domain_id = test_domain();
  c.dds.partitions = {partition};
  c.http.port = -1;  // any free port
  // Each test has a partition of its own: no other service can have this name there.
  c.service.duplicate_check_ms = Millis(0.0);
  return c;
}

// For the tests that count every window: no window superseded, and a reader that keeps every
// state (KEEP_ALL, bounded; the replay's reliable writer waits for it) instead of the last 8 per
// vehicle, which a replay at 5x overwrites whenever a loaded CI machine starves the ingestion
// thread for more than ~64 ms (8 frames at 5x): input lost that way is not what these tests test.
ServiceConfig lossless_config(const std::string& partition, const std::string& model) {
  ServiceConfig c = base_config(partition, model);
  c.service.supersede = false;
  c.dds.reader_depth = 0;
  // These tests check exactness, not timing. With the default 20 ms alignment wait, a stall of a
  // busy test machine (sanitizer builds on two cores) between the packets of one frame closes
  // the step without the late vehicles, whose states are then extrapolated: a window that
  // rightly differs from the offline one. Steps of a complete replay close on completeness.
  c.session.alignment_wait_ms = Millis(1000.0);
  c.session.newcomer_wait_ms = Millis(1000.0);  // the same for a vehicle's second state
  // Nor the intent deadline: one stall of a sanitizer build of 200 ms (the default) would count a
  // miss for every live ego. Two seconds still catch a departed ego whose instance was left
  // registered, as the replays run for tens of seconds (the misses have their own test).
  c.dds.intent_deadline_ms = Millis(2000.0);
  return c;
}

// Polls `done` until it holds, up to `seconds`.
bool wait_until(const std::function<bool()>& done, double seconds) {
  const auto t_end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!done()) {
    if (std::chrono::steady_clock::now() > t_end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

// True once `sent` samples are all taken and nothing of them is in flight: no time step waits for
// vehicles, every window built was published or counted as not served, and `collector` holds every
// intent published. From then on no more intents can come for what was sent, so a test can count
// what arrived without sleeping for "long enough".
bool settled(const Service& service, std::uint64_t sent,
             lanecast::testing::IntentCollector& collector) {
  const Service::Figures f = service.figures();
  return f.received >= sent && f.pending_steps == 0.0 &&
         f.published + f.publish_errors + f.superseded + f.unbuildable + f.no_model == f.windows &&
         collector.count() == f.published;
}

// A sample's value in /metrics text ("name value" lines); NaN when absent.
double metric_value(const std::string& text, const std::string& name) {
  const std::string key = "\n" + name + " ";
  const std::size_t at = text.find(key);
  if (at == std::string::npos) return std::nan("");
  return std::strtod(text.c_str() + at + key.size(), nullptr);
}

// Model loads run at nice 10, mostly in the time the serving threads leave: beside other tests
// on a saturated CI machine (sanitizer builds) one can take seconds. Waits for `done`, up to a
// minute.
bool wait_for_model_load(const std::function<bool()>& done) {
  const auto t_end = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!done() && std::chrono::steady_clock::now() < t_end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return done();
}

clients::ReplayOptions replay_options(const std::string& partition, double speed) {
  clients::ReplayOptions o;
  o.speed = speed;
  o.domain_id = test_domain();
  o.partitions = {partition};
  return o;
}

fs::path temp_dir() {
  const fs::path dir = fs::temp_directory_path() /
                       ("lanecast-test-" + std::to_string(getpid()) + "-" + test_partition());
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// Writes `text` to dir/name atomically (write then rename), as deployment tools do.
void install(const fs::path& dir, const std::string& name, const std::string& text) {
  const fs::path tmp = dir / ("." + name + ".tmp");
  {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
  }
  fs::rename(tmp, dir / name);
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

std::string models_dir() { return LANECAST_MODELS_DIR; }

// Each live intent against the offline probability of its window, its times and names, and each
// ego's frames in order without a gap.
void expect_offline_probabilities_in_order(
    const std::vector<lanecast::testing::ReceivedIntent>& intents, const core::Recording& rec,
    const core::Model& model, std::int64_t t0_ns) {
  const core::RecordingScenes scenes(rec, core::RoleSource::kComputed);
  std::vector<testing::WindowEnd> windows;
  for (const lanecast::testing::ReceivedIntent& r : intents) {
    windows.push_back({r.intent.ego_id, r.intent.frame});
  }
  const std::vector<float> offline_probability =
      testing::offline_probabilities(model, scenes, windows);
  std::map<std::int32_t, std::int64_t> last_frame;
  std::size_t mismatches = 0;
  for (std::size_t k = 0; k < intents.size(); ++k) {
    const lanecast_LaneChangeIntent& i = intents[k].intent;
    const float offline = offline_probability[k];
    ASSERT_FALSE(std::isnan(offline)) << "ego " << i.ego_id << " frame " << i.frame;
    if (std::abs(i.change_probability - offline) > 1e-5F && ++mismatches <= 5) {
      ADD_FAILURE() << "ego " << i.ego_id << " frame " << i.frame << ": live "
                    << i.change_probability << ", offline " << offline << ", roles present "
                    << int{i.roles_present};
    }
    EXPECT_EQ(i.source_time_ns, t0_ns + i.frame * 40'000'000);
    EXPECT_STREQ(i.model_name, model.name().c_str());
    EXPECT_STREQ(i.feature_preset, "cacc");
    EXPECT_GT(i.service_time_ns, 0);
    auto [it, inserted] = last_frame.try_emplace(i.ego_id, i.frame);
    if (!inserted) {
      ASSERT_EQ(i.frame, it->second + 1) << "ego " << i.ego_id << ": out of order or missing";
      it->second = i.frame;
    }
  }
  EXPECT_EQ(mismatches, 0U);
}

// /metrics after `published` intents: each window's wait for its step and in its queue is part
// of its receipt-to-publish time; the memory gauges are there.
void expect_stage_and_memory_metrics(const std::string& m, double published) {
  EXPECT_EQ(metric_value(m, "lanecast_intents_published_total"), published);
  for (const char* stage : {"lanecast_step_wait_seconds", "lanecast_queue_wait_seconds"}) {
    EXPECT_EQ(metric_value(m, std::string(stage) + "_count"), published) << stage;
  }
  // Once per forward that published something (an unregistration inside a batch splits it in
  // two), so at most once per intent.
  for (const char* stage : {"lanecast_batch_inference_seconds", "lanecast_batch_publish_seconds"}) {
    const double n = metric_value(m, std::string(stage) + "_count");
    EXPECT_GT(n, 0.0) << stage;
    EXPECT_LE(n, published) << stage;
    EXPECT_GT(metric_value(m, std::string(stage) + "_sum"), 0.0) << stage;
  }
  // The heap's figures only where glibc's can be read.
  EXPECT_GT(metric_value(m, "process_resident_memory_bytes"), 0.0);
  if (heap_figures()) {
    EXPECT_GT(metric_value(m, "lanecast_heap_in_use_bytes"), 0.0);
    EXPECT_GE(metric_value(m, "lanecast_heap_free_bytes"), 0.0);
  } else {
    EXPECT_TRUE(std::isnan(metric_value(m, "lanecast_heap_in_use_bytes")));
  }
  const double stages = metric_value(m, "lanecast_step_wait_seconds_sum") +
                        metric_value(m, "lanecast_queue_wait_seconds_sum");
  EXPECT_GT(stages, 0.0);
  EXPECT_LT(stages, metric_value(m, "lanecast_receive_to_publish_seconds_sum"));
}

TEST(Service, ReplayedRecordingGivesTheOfflineProbabilityForEveryWindowInOrder) {
  const std::string partition = test_partition();
  Service service(lossless_config(partition, models_dir() + "/cacc.json"));
  ASSERT_TRUE(service.start().is_ok());
  lanecast::testing::IntentCollector collector(test_domain(), partition);
  ASSERT_TRUE(collector.wait_for_writer(10.0));

  const core::Recording& rec = recording();
  // 5x real time, every window kept (a stalled worker on a busy machine would otherwise see an
  // ego's window superseded by its next one, by design).
  const auto report = clients::replay_recording(rec, replay_options(partition, 5.0));
  ASSERT_TRUE(report.is_ok()) << report.status().message();
  const auto model = core::load_model(models_dir() + "/cacc.json").value();
  const std::size_t expected = expected_windows(rec, model->spec().frames);
  ASSERT_TRUE(collector.wait_for(expected, 20.0))
      << collector.count() << " of " << expected << "; windows " << service.figures().windows
      << ", published " << service.figures().published << ", superseded "
      << service.figures().superseded << ", timed-out steps " << service.figures().steps_timed_out;
  ASSERT_TRUE(wait_until([&] { return settled(service, report->samples, collector); }, 10.0));
  const std::vector<lanecast::testing::ReceivedIntent> intents = collector.intents();
  ASSERT_EQ(intents.size(), expected);
  expect_offline_probabilities_in_order(intents, rec, *model, report.value().t0_ns);

  const Service::Figures f = service.figures();
  EXPECT_EQ(f.deadline_missed, 0U)
      << "unregistered " << f.unregistered << " of " << rec.tracks.size() << ", timed-out steps "
      << f.steps_timed_out << ", the replay at worst " << 1e3 * report.value().max_lag_s
      << " ms behind";
  EXPECT_EQ(f.role_disagreements, 0U);
  // Every vehicle left at the end of its track: its intent instance was unregistered (vehicles
  // seen for fewer frames than a window never had one).
  std::size_t with_intents = 0;
  for (const core::TrackMeta& t : rec.tracks) {
    if (t.final_frame - t.initial_frame + 1 >= model->spec().frames) ++with_intents;
  }
  EXPECT_TRUE(wait_until([&] { return service.figures().unregistered >= with_intents; }, 5.0));
  EXPECT_EQ(service.figures().unregistered, with_intents) << rec.tracks.size() << " tracks";
  EXPECT_EQ(service.figures().vehicles, 0U);
  expect_stage_and_memory_metrics(service.metrics_text(), static_cast<double>(expected));
  service.stop();
}

// Three cars (ids first_id..first_id + 2, 30 m apart in one lane of `segment`) driving for
// `frames` frames at 25 Hz, written in real time. The writer outlives the call: deleting it would
// unregister the cars.
void write_in_real_time(lanecast::testing::StateWriter& writer, int first_id, int frames,
                        std::uint32_t segment) {
  const std::int64_t t0 = 1'000'000'000;
  for (int f = 1; f <= frames; ++f) {
    for (int id = first_id; id <= first_id + 2; ++id) {
      VehicleSample s =
          testing::car_sample(id, t0 + f * 40'000'000LL, 100.0 + 30.0 * (id - first_id) + 1.2 * f);
      s.frame = f;
      s.segment_id = segment;
      ASSERT_GE(writer.write(s), 0);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(40));
  }
}

// lossless_config, with lanecastd held to ~13,000 states/s (takes of 2 states, 10 ms apart), so
// that a replay at full speed makes a backlog in every build, the sanitizers' too (a CI run's
// ASan build with takes of 16 made none: its writer was no faster than the service).
ServiceConfig backlog_config(const std::string& partition) {
  ServiceConfig config = lossless_config(partition, models_dir() + "/cacc.json");
  config.dds.max_samples_per_take = 2;
  config.dds.take_coalesce_us = Micros(10000);
  return config;
}

// Replays the recording's frames up to last_frame (0: all) as fast as the writer goes and checks
// that an intent arrived for every window. Returns the number of windows.
std::size_t replay_at_full_speed_expecting_every_window(Service& service,
                                                        const std::string& partition,
                                                        int last_frame) {
  lanecast::testing::IntentCollector collector(test_domain(), partition);
  EXPECT_TRUE(collector.wait_for_writer(10.0));
  clients::ReplayOptions o = replay_options(partition, 0.0);
  o.last_frame = last_frame;
  const auto report = clients::replay_recording(recording(), o);
  EXPECT_TRUE(report.is_ok()) << report.status().message();
  const std::size_t expected = expected_windows(recording(), 5, last_frame);
  EXPECT_TRUE(collector.wait_for(expected, 60.0))
      << collector.count() << " of " << expected << "; windows " << service.figures().windows;
  EXPECT_TRUE(wait_until([&] { return settled(service, report->samples, collector); }, 10.0));
  EXPECT_EQ(collector.count(), expected);
  return expected;
}

// A replay as fast as the service takes it, into a service held to ~13,000 states a second (takes
// of 2 samples, 64 a turn, 10 ms before each turn): the service lags, so a vehicle's writer has
// unregistered it (at the end of its track, or the replay's) while its last states still wait in
// the reader, and every one of them reports the instance as no longer alive. The vehicle leaves
// after the last of them, not at the first (where it came back as a new vehicle at the next, its
// windows lost until its window filled again). The first 240 frames only, to count the departures
// in a short run (the next test replays the whole recording).
// A model that declares hysteresis and k of n and pads its history (frames 3 apart), fed a
// recording as V2V would sense it: every vehicle is answered from its first frame, and the alarms
// a client scores from the intents equal those `lanecast evaluate` scores offline on the same
// sensed recording (core/metrics/alarms.hpp, one implementation on both paths).
TEST(Service, ALiveReplayUnderSensingGivesTheOfflineAlarms) {
  core::RecordingPlan plan = core::default_recording_plan(1, 31);
  plan.minutes = 1.0;
  plan.warmup_s = 60.0;
  const core::Recording sensed = core::sense_recording(core::simulate_recording(plan).value(),
                                                       *core::sensing_profile("v2v"), 5);
  core::ModelDefinition def = core::load_model(models_dir() + "/cacc.json").value()->definition();
  def.decision = {0.6, 0.3, 2, 3};
  def.spec.frame_stride = 3;
  def.spec.pad_history = true;
  ASSERT_TRUE(core::attach_test_vectors(def, def.test_vectors.inputs).is_ok());
  const fs::path file = fs::temp_directory_path() / (test_partition() + ".json");
  ASSERT_TRUE(core::save_model(def, file).is_ok());
  const auto model = core::load_model(file).value();

  const std::string partition = test_partition();
  Service service(lossless_config(partition, file.string()));
  ASSERT_TRUE(service.start().is_ok());
  lanecast::testing::IntentCollector collector(test_domain(), partition);
  ASSERT_TRUE(collector.wait_for_writer(10.0));
  ASSERT_TRUE(clients::replay_recording(sensed, replay_options(partition, 5.0)).is_ok());
  const std::size_t expected = expected_windows(sensed, model->spec().history_needed());
  ASSERT_TRUE(collector.wait_for(expected, 30.0)) << collector.count() << " of " << expected;
  core::AlarmTracker live;
  for (const lanecast::testing::ReceivedIntent& r : collector.intents()) {
    live.add(r.intent.ego_id, static_cast<int>(r.intent.frame), r.intent.change);
  }
  fs::remove(file);

  // Offline: every frame of every vehicle, the same rule.
  const core::RecordingScenes scenes(sensed, core::RoleSource::kComputed);
  std::vector<core::AlarmTrack> offline;
  for (const core::TrackMeta& t : sensed.tracks) {
    std::vector<testing::WindowEnd> windows;
    for (int f = t.initial_frame; f <= t.final_frame; ++f) {
      windows.push_back({t.id, f});
    }
    if (windows.empty()) continue;
    const std::vector<float> p = testing::offline_probabilities(*model, scenes, windows);
    offline.push_back(
        core::alarm_track(t.id, static_cast<int>(windows.front().frame), p, model->decision()));
  }
  const core::AlarmReport a = core::judge_alarms(sensed, live.tracks());
  const core::AlarmReport b = core::judge_alarms(sensed, offline);
  EXPECT_EQ(live.ignored(), 0U);
  ASSERT_EQ(a.lane_changes.size(), b.lane_changes.size());
  for (std::size_t i = 0; i < a.lane_changes.size(); ++i) {
    EXPECT_EQ(a.lane_changes[i].detected, b.lane_changes[i].detected) << i;
    EXPECT_EQ(a.lane_changes[i].lead_s, b.lane_changes[i].lead_s) << i;
  }
  EXPECT_EQ(a.episodes, b.episodes);
  EXPECT_EQ(a.false_alarms, b.false_alarms);
  EXPECT_DOUBLE_EQ(a.exposure_hours, b.exposure_hours);
  EXPECT_GT(a.episodes, 0);
  EXPECT_FALSE(a.lane_changes.empty());
}

TEST(Service, AVehicleUnregisteredDuringABacklogLeavesAfterItsLastQueuedState) {
  const std::string partition = test_partition();
  Service service(backlog_config(partition));
  ASSERT_TRUE(service.start().is_ok());
  constexpr int kLastFrame = 240;
  replay_at_full_speed_expecting_every_window(service, partition, kLastFrame);
  std::size_t vehicles = 0;
  for (const core::TrackMeta& t : recording().tracks) {
    vehicles += t.initial_frame <= kLastFrame ? 1 : 0;
  }
  const auto t_end = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (service.figures().evicted < vehicles && std::chrono::steady_clock::now() < t_end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ(service.figures().evicted, vehicles) << "each vehicle leaves once";
  const std::string metrics = service.metrics_text();
  EXPECT_GT(metric_value(metrics, "lanecast_histories_grown_total"), 0.0) << "no backlog was made";
  EXPECT_EQ(metric_value(metrics, "lanecast_window_resets_total"), 0.0);
  service.stop();
}

// A source that loses 2% of its states: the service bridges each lost frame in the ego's window,
// so only the lost states go unanswered (a restarted window would lose the next four too). A
// frame is bridged when another vehicle of the segment reported at its time: a vehicle alone on
// the road (at the recording's start) restarts its window instead, costing up to four more.
TEST(Service, AReplayThatLosesStatesLosesOnlyTheirIntents) {
  const std::string partition = test_partition();
  Service service(lossless_config(partition, models_dir() + "/cacc.json"));
  ASSERT_TRUE(service.start().is_ok());
  lanecast::testing::IntentCollector collector(test_domain(), partition);
  ASSERT_TRUE(collector.wait_for_writer(10.0));
  clients::ReplayOptions o = replay_options(partition, 0.0);
  o.drop_share = 0.02;
  const auto report = clients::replay_recording(recording(), o);
  ASSERT_TRUE(report.is_ok()) << report.status().message();
  ASSERT_GT(report->dropped, 100U);
  EXPECT_TRUE(wait_until([&] { return settled(service, report->samples, collector); }, 30.0));
  const std::string metrics = service.metrics_text();
  const double bridged = metric_value(metrics, "lanecast_frames_bridged_total");
  const double resets = metric_value(metrics, "lanecast_window_resets_total");
  const auto dropped = static_cast<double>(report->dropped);
  // A vehicle's lost last state is not bridged (it has left by the next frame), nor is a lone one.
  EXPECT_LE(bridged, dropped);
  EXPECT_GE(bridged, 0.9 * dropped);
  EXPECT_LE(resets, 0.05 * dropped);
  const std::size_t expected = expected_windows(recording(), 5);
  EXPECT_LE(collector.count(), expected);
  EXPECT_GE(static_cast<double>(collector.count()) + dropped + 4.0 * resets,
            static_cast<double>(expected));
  std::printf("lossy source: %zu of %zu intents, %.0f states dropped, %.0f bridged, %.0f resets\n",
              collector.count(), expected, dropped, bridged, resets);
  service.stop();
}

// A whole recording written as fast as the writer goes, to a reader that keeps every state
// (KEEP_ALL): lanecastd's ingestion falls behind by far more states of a vehicle than its history
// holds. The reader's bound per vehicle makes the reliable writer wait instead, so no state an
// open step needs is dropped and every window arrives.
TEST(Service, AWholeRecordingAtFullSpeedLosesNoWindowToTheHistorysBound) {
  const std::string partition = test_partition();
  Service service(backlog_config(partition));
  ASSERT_TRUE(service.start().is_ok());
  const std::size_t expected = replay_at_full_speed_expecting_every_window(service, partition, 0);
  const std::string metrics = service.metrics_text();
  EXPECT_EQ(metric_value(metrics, "lanecast_history_overflows_total"), 0.0);
  EXPECT_EQ(metric_value(metrics, "lanecast_window_resets_total"), 0.0);
  std::printf("full speed: %zu windows, histories grown %.0f, overflows %.0f\n", expected,
              metric_value(metrics, "lanecast_histories_grown_total"),
              metric_value(metrics, "lanecast_history_overflows_total"));
  service.stop();
}

TEST(Service, DeadlineMissesAreCountedWhenInputStopsAndATighterReaderDoesNotMatch) {
  const std::string partition = test_partition();
  ServiceConfig config = base_config(partition, models_dir() + "/cacc.json");
  // 400 ms: ten frame periods, so the steady phase below counts no miss unless an ego's intents
  // stop for longer than a stall of a sanitizer build on a loaded machine.
  config.dds.intent_deadline_ms = Millis(400.0);
  config.session.vehicle_timeout_ms = Millis(1500.0);
  Service service(config);
  ASSERT_TRUE(service.start().is_ok());
  lanecast::testing::IntentCollector collector(test_domain(), partition);
  lanecast::testing::IntentCollector tight(test_domain(), partition, 50'000'000);  // asks for 50 ms
  ASSERT_TRUE(collector.wait_for_writer(10.0));

  // A real-time replay of 3 s whose vehicles are never unregistered: they just stop.
  clients::ReplayOptions o = replay_options(partition, 1.0);
  o.last_frame = 75;
  o.linger_s = 0.2;
  // Steady replay: no misses while the input flows.
  const auto report = clients::replay_recording(recording(), o);
  ASSERT_TRUE(report.is_ok()) << report.status().message();
  // (the replay unregisters at the end; the vehicles of frame 75 leave then, which counts no miss)
  EXPECT_EQ(service.figures().deadline_missed, 0U);
  EXPECT_GT(collector.count(), 0U);
  EXPECT_EQ(tight.count(), 0U);
  EXPECT_GE(service.figures().incompatible_readers, 1U);
  EXPECT_GE(tight.requested_incompatible(), 1U);

  // Now vehicles that go silent without unregistering: the deadline is missed until eviction.
  lanecast::testing::StateWriter writer(test_domain(), partition, 1);
  const std::size_t before = collector.count();
  write_in_real_time(writer, 9001, 8, 77);
  ASSERT_TRUE(collector.wait_for(before + 12, 5.0));  // 3 egos x frames 5..8
  // (read after the writes: the replay's egos, gone at its end, were unregistered long before)
  const std::uint64_t unregistered_before = service.figures().unregistered;
  // Each of the three silent egos misses at least once before its eviction (1.5 s of silence).
  EXPECT_TRUE(wait_until([&] { return service.figures().deadline_missed >= 3; }, 5.0))
      << service.figures().deadline_missed;
  // Evicted, their instances are unregistered; from then on no deadline of theirs can be missed,
  // which one and a half deadlines without a new miss show.
  ASSERT_TRUE(
      wait_until([&] { return service.figures().unregistered >= unregistered_before + 3; }, 10.0));
  const std::uint64_t misses = service.figures().deadline_missed;
  std::this_thread::sleep_for(config.dds.intent_deadline_ms * 1.5);
  EXPECT_EQ(service.figures().deadline_missed, misses);
  EXPECT_GE(service.figures().evicted, 3U);
  service.stop();
}

// A light load is not held back for a fuller batch: once the ingestion thread has drained its
// input, the windows it queued go at once, however long service.max_delay_ms would let a batch
// wait to fill. Three vehicles give three windows a frame, against batches of 64 and a
// max_delay of a full second: without the release every intent would take ~1 s.
TEST(Service, ALightLoadIsNotHeldBackForAFullerBatch) {
  const std::string partition = test_partition();
  ServiceConfig config = base_config(partition, models_dir() + "/cacc.json");
  config.service.max_batch = 64;
  config.service.max_delay_ms = Millis(1000.0);
  Service service(config);
  ASSERT_TRUE(service.start().is_ok());
  lanecast::testing::IntentCollector collector(test_domain(), partition);
  ASSERT_TRUE(collector.wait_for_writer(10.0));
  lanecast::testing::StateWriter writer(test_domain(), partition, 1);
  write_in_real_time(writer, 9101, 25, 78);
  ASSERT_TRUE(collector.wait_for(3 * 21, 10.0)) << collector.count();  // frames 5..25
  std::vector<std::int64_t> service_ns;
  for (const auto& r : collector.intents()) service_ns.push_back(r.intent.service_time_ns);
  std::sort(service_ns.begin(), service_ns.end());
  // Generous for sanitizer builds on a loaded machine; the held-back batch would be ~1,000 ms.
  EXPECT_LT(service_ns[service_ns.size() / 2], 300'000'000) << "median service time (ns)";
  service.stop();
}

// The load generator the benchmarks use, against the service in this process: a live simulated
// segment at 25 Hz, every expected intent received in time and in order, and a timeline that
// has, per second, the client's latency, the one the service reported and the transit between.
TEST(Service, TheLoadGeneratorsFleetIsServedWithoutLossAndItsTimelineSplitsTheLatency) {
  const std::string partition = test_partition();
  ServiceConfig config = base_config(partition + "-0", models_dir() + "/cacc.json");
  // Every window kept: after a pause of a loaded test machine longer than two frame periods the
  // load generator sends its late frames back to back, and an ego's newer window would rightly
  // supersede its waiting one (the overload test checks that policy); this test checks the count.
  config.service.supersede = false;
  Service service(config);
  ASSERT_TRUE(service.start().is_ok());
  clients::LoadgenOptions o;
  o.vehicles = 30;  // one segment, of 1 km
  o.segment_length_m = 1000.0;
  o.duration_s = 5.0;
  o.warmup_s = 1.0;
  o.domain_id = test_domain();
  o.partition_prefix = partition;
  o.deadline_ms = 1000.0;  // sanitizer builds on a loaded machine: exactness, not speed
  // The per-second report runs on the publisher's thread, right after a frame: holding it up
  // once for 60 ms puts the next frame, due 40 ms after that one, >= 20 ms behind its schedule
  // in the second after (second 1, measured).
  bool held_up = false;
  const auto hold_up_once = [&held_up](const clients::LoadgenSecond&) {
    if (held_up) return;
    held_up = true;
    std::this_thread::sleep_for(std::chrono::milliseconds(60));
  };
  const auto unix_now = [] {
    return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
        .count();
  };
  const double called_at = unix_now();
  const auto report = clients::run_loadgen(o, hold_up_once);
  const double returned_at = unix_now();
  ASSERT_TRUE(report.is_ok()) << report.status().message();
  // Second 0 of the timeline on the wall clock: after the call, and before its end by at least
  // the time of the last frame (the run's length less a frame period: the intents of that frame
  // may all be in at once).
  EXPECT_GE(report->start_unix_s, called_at);
  EXPECT_LE(report->start_unix_s, returned_at - (o.duration_s - 1.0 / o.rate_hz));
  EXPECT_DOUBLE_EQ(report->to_json().at("start_unix_s").get<double>(), report->start_unix_s);
  EXPECT_EQ(report->segments, 1);
  // Ids for life: those on the road, and the few that entered in 5 s.
  EXPECT_GE(static_cast<double>(report->distinct_vehicles), std::floor(report->mean_vehicles));
  EXPECT_LE(static_cast<double>(report->distinct_vehicles), 2.0 * report->mean_vehicles);
  EXPECT_GT(report->expected, 1000U);
  EXPECT_EQ(report->predicted, report->expected);
  EXPECT_EQ(report->lost, 0U);
  EXPECT_EQ(report->out_of_order, 0U);
  EXPECT_EQ(report->duplicates, 0U);
  EXPECT_GT(report->p99_ms, 0.0);
  ASSERT_GE(report->timeline.size(), 3U);
  int with_service_latency = 0;
  double worst_lag_ms = 0.0;
  double intents = 0.0;
  for (const clients::LoadgenSecond& second : report->timeline) {
    EXPECT_GE(second.t_s, o.warmup_s);
    with_service_latency += second.service_p99_ms > 0.0;
    intents += second.intents_per_s;
    // Each intent's transit is its latency less the service's time, so the p99s keep that order.
    if (second.intents_per_s > 0.0) {
      EXPECT_GT(second.transit_p99_ms, 0.0) << "second " << second.t_s;
      EXPECT_LE(second.transit_p99_ms, second.p99_ms) << "second " << second.t_s;
    }
    // The run's worst publisher lag covers every second, so no second's can exceed it.
    EXPECT_GE(second.publish_lag_ms, 0.0);
    EXPECT_LE(second.publish_lag_ms, report->publish_lag_max_ms);
    worst_lag_ms = std::max(worst_lag_ms, second.publish_lag_ms);
  }
  // Every intent in time falls in one second of the timeline: none lost between seconds.
  EXPECT_EQ(intents, static_cast<double>(report->predicted));
  EXPECT_GE(with_service_latency, 2);  // a ServiceStatus every 200 ms here
  EXPECT_GE(worst_lag_ms, 15.0);       // the hold-up
  service.stop();
}

// A flood of new ids, each sending one state and falling silent, into the fleet's segment: the
// ids beyond the budget are refused and counted, those admitted are forgotten within a fraction
// of a second, and the fleet loses nothing.
TEST(Service, AFloodOfNewIdsIsRefusedBeyondTheBudgetAndTheFleetLosesNothing) {
  const std::string partition = test_partition();
  ServiceConfig config = base_config(partition + "-0", models_dir() + "/cacc.json");
  config.service.supersede = false;  // every window kept: the count is what is tested
  config.session.new_vehicles_per_s = 500.0;
  config.session.new_vehicle_burst = 200.0;
  Service service(config);
  ASSERT_TRUE(service.start().is_ok());
  clients::LoadgenOptions o;
  o.vehicles = 30;
  o.segment_length_m = 1000.0;
  o.duration_s = 6.0;
  o.warmup_s = 1.0;
  o.domain_id = test_domain();
  o.partition_prefix = partition;
  o.deadline_ms = 1000.0;  // sanitizer builds on a loaded machine: loss, not speed
  o.flood = {10'000.0, 2.0, 1.0};
  double most_held = 0;
  const auto report = clients::run_loadgen(o, [&](const clients::LoadgenSecond&) {
    most_held = std::max(most_held, service.figures().vehicles);
  });
  ASSERT_TRUE(report.is_ok()) << report.status().message();
  EXPECT_EQ(report->flood_sent, 10'000U);
  EXPECT_GT(report->expected, 500U);
  EXPECT_EQ(report->lost, 0U);
  EXPECT_EQ(report->out_of_order, 0U);
  const Service::Figures f = service.figures();
  // At most the burst and a second's budget get in (and the fleet's own newcomers).
  const std::uint64_t refused = f.rejected[static_cast<int>(RejectReason::kAdmission)];
  EXPECT_GE(refused, 10'000U - 200U - 500U - 100U);
  EXPECT_LE(most_held, 30U + 200U + 500U + 100U);
  // The admitted flood is forgotten once the fleet's time has passed its one state.
  EXPECT_TRUE(wait_until([&service] { return service.figures().vehicles == 0; }, 10.0))
      << service.figures().vehicles << " vehicles held";
  EXPECT_GE(f.evicted, 10'000U - refused);
  service.stop();
}

TEST(Service, BadSamplesAreDroppedAndCountedByReasonAndTheRestIsServed) {
  const std::string partition = test_partition();
  Service service(base_config(partition, models_dir() + "/cacc.json"));
  ASSERT_TRUE(service.start().is_ok());
  lanecast::testing::IntentCollector collector(test_domain(), partition);
  lanecast::testing::StateWriter writer(test_domain(), partition, 0);
  ASSERT_TRUE(collector.wait_for_writer(10.0));
  ASSERT_TRUE(writer.wait_for_reader(5.0));
  const auto good = [](std::int32_t id, int f) {
    VehicleSample s = testing::car_sample(id, 1'000'000'000LL + f * 40'000'000LL, 100.0 + 1.2 * f);
    s.frame = f;
    s.segment_id = 5;
    return s;
  };
  const auto write = [&](const VehicleSample& s) { ASSERT_GE(writer.write(s), 0); };
  for (int f = 1; f <= 6; ++f) {
    write(good(1, f));  // a good vehicle throughout
    VehicleSample bad = good(2, f);
    switch (f) {
      case 1:
        bad.vehicle_id = 0;
        break;
      case 2:
        bad.vx_mps = std::numeric_limits<double>::quiet_NaN();
        break;
      case 3:
        bad.ax_mps2 = 500.0;
        break;
      case 4:
        bad.lane_id = 0;
        break;
      case 5:
        bad.driving_direction = 7;
        break;
      case 6:
        bad = good(1, 3);
        break;  // vehicle 1 going back in time
      default:
        break;
    }
    write(bad);
    std::this_thread::sleep_for(std::chrono::milliseconds(40));
  }
  write(good(1, 6));                        // a duplicate
  ASSERT_TRUE(collector.wait_for(2, 5.0));  // vehicle 1's windows at frames 5 and 6
  ASSERT_TRUE(wait_until([&] { return settled(service, 13, collector); }, 5.0));  // 6 + 6 + 1 sent
  const Service::Figures f = service.figures();
  EXPECT_EQ(f.rejected[static_cast<int>(RejectReason::kZeroId)], 1U);
  EXPECT_EQ(f.rejected[static_cast<int>(RejectReason::kNonFinite)], 1U);
  EXPECT_EQ(f.rejected[static_cast<int>(RejectReason::kOutOfRange)], 1U);
  EXPECT_EQ(f.rejected[static_cast<int>(RejectReason::kUnknownLane)], 1U);
  EXPECT_EQ(f.rejected[static_cast<int>(RejectReason::kBadDirection)], 1U);
  EXPECT_EQ(f.rejected[static_cast<int>(RejectReason::kTimeBackwards)], 1U);
  EXPECT_EQ(f.rejected[static_cast<int>(RejectReason::kTimeDuplicate)], 1U);
  EXPECT_EQ(f.accepted, 6U);
  EXPECT_EQ(collector.count(), 2U);
  const std::string metrics = service.metrics_text();
  EXPECT_NE(metrics.find("lanecast_samples_rejected_total{reason=\"non_finite\"} 1"),
            std::string::npos);
  service.stop();
}

TEST(Service, HotSwapDuringReplayLosesNothingAndABadFileLeavesTheOldModelServing) {
  const std::string partition = test_partition();
  const fs::path dir = temp_dir();
  install(dir, "a-cacc.json", read_text(models_dir() + "/cacc.json"));
  ServiceConfig config = lossless_config(partition, dir.string());
  // The replay may wait for the swap below (wall-clock silence, not a gap in source time): no
  // vehicle may be evicted meanwhile.
  config.session.vehicle_timeout_ms = Millis(60000.0);
  Service service(config);
  ASSERT_TRUE(service.start().is_ok());
  lanecast::testing::IntentCollector collector(test_domain(), partition);
  ASSERT_TRUE(collector.wait_for_writer(10.0));

  const core::Recording& rec = recording();
  std::thread swapper([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    install(dir, "b-acc.json", read_text(models_dir() + "/acc.json"));
  });
  // The load can take longer than the replay (wait_for_model_load). Half-way through, the replay
  // waits for the swap, so that it always lands with windows flowing on both sides of it; then it
  // resumes on its schedule, source times unchanged.
  const int halfway = rec.num_frames() / 2;
  bool waited_for_swap = false;
  const auto report =
      clients::replay_recording(rec, replay_options(partition, 5.0), [&](int frames_done) {
        if (waited_for_swap || frames_done < halfway) return;
        waited_for_swap = true;
        wait_for_model_load([&] { return service.figures().model_swaps > 0; });
      });
  swapper.join();
  EXPECT_TRUE(waited_for_swap);
  ASSERT_TRUE(report.is_ok()) << report.status().message();
  const std::size_t expected = expected_windows(rec, 5);
  EXPECT_TRUE(collector.wait_for(expected, 20.0))
      << collector.count() << " of " << expected << "; states accepted "
      << service.figures().accepted << ", windows " << service.figures().windows << ", published "
      << service.figures().published << ", superseded " << service.figures().superseded
      << ", timed-out steps " << service.figures().steps_timed_out << ", evicted "
      << service.figures().evicted << ", unbuildable " << service.figures().unbuildable;
  EXPECT_TRUE(wait_until([&] { return settled(service, report->samples, collector); }, 10.0));
  const std::vector<lanecast::testing::ReceivedIntent> intents = collector.intents();
  EXPECT_EQ(intents.size(), expected);
  // Per ego: cacc then acc, never back, and no frame skipped.
  std::map<std::int32_t, std::pair<std::int64_t, std::string>> last;
  std::size_t on_acc = 0;
  for (const auto& r : intents) {
    const std::string preset = r.intent.feature_preset;
    if (preset == "acc") ++on_acc;
    auto [it, inserted] = last.try_emplace(r.intent.ego_id, r.intent.frame, preset);
    if (!inserted) {
      EXPECT_EQ(r.intent.frame, it->second.first + 1)
          << "ego " << r.intent.ego_id << " (" << it->second.second << " then " << preset << ")";
      EXPECT_FALSE(it->second.second == "acc" && preset == "cacc") << "went back to the old model";
      it->second = {r.intent.frame, preset};
    }
  }
  EXPECT_GT(on_acc, 0U);
  EXPECT_LT(on_acc, intents.size());
  EXPECT_EQ(service.figures().model_swaps, 1U);
  EXPECT_EQ(service.figures().model_name, "acc");

  // A truncated newer file is rejected; acc serves on.
  const std::string acc_text = read_text(models_dir() + "/acc.json");
  install(dir, "c-broken.json", acc_text.substr(0, acc_text.size() / 2));
  wait_for_model_load([&] { return service.figures().model_rejects > 0; });
  // The directory's newest file is broken: rejected; the next one (acc) is unchanged.
  EXPECT_GE(service.figures().model_rejects, 1U);
  EXPECT_EQ(service.figures().model_name, "acc");
  EXPECT_EQ(service.figures().model_swaps, 1U);
  service.stop();
  fs::remove_all(dir);
}

TEST(Service, ABrokenModelFileIsRejectedAndTheOldModelServesOn) {
  const std::string partition = test_partition();
  const fs::path dir = temp_dir();
  install(dir, "model.json", read_text(models_dir() + "/cacc.json"));
  Service service(base_config(partition, (dir / "model.json").string()));
  ASSERT_TRUE(service.start().is_ok());
  lanecast::testing::IntentCollector collector(test_domain(), partition);
  ASSERT_TRUE(collector.wait_for_writer(10.0));
  // A file whose own test vectors fail (an output bias changed).
  std::string text = read_text(models_dir() + "/acc.json");
  nlohmann::json j = nlohmann::json::parse(text);
  j["layers"][3]["bias"][0] = 3.0;  // the test vectors no longer hold
  install(dir, "model.json", j.dump());
  wait_for_model_load([&] { return service.figures().model_rejects > 0; });
  EXPECT_EQ(service.figures().model_rejects, 1U);
  EXPECT_EQ(service.figures().model_name, "cacc");
  // It still serves.
  clients::ReplayOptions o = replay_options(partition, 20.0);
  o.last_frame = 50;
  ASSERT_TRUE(clients::replay_recording(recording(), o).is_ok());
  EXPECT_TRUE(collector.wait_for(1, 5.0));
  EXPECT_STREQ(collector.intents().front().intent.model_name, "cacc");
  // SIGHUP's path: a valid file, reloaded by hand.
  install(dir, "model.json", read_text(models_dir() + "/acc.json"));
  service.reload_model();
  wait_for_model_load([&] { return service.figures().model_swaps > 0; });
  EXPECT_EQ(service.figures().model_name, "acc");
  service.stop();
  fs::remove_all(dir);
}

TEST(Service, TwoInstancesOnTwoPartitionsServeOnlyTheirOwnTraffic) {
  const std::string a = test_partition() + "-a";
  const std::string b = test_partition() + "-b";
  Service service_a(base_config(a, models_dir() + "/cacc.json"));
  Service service_b(base_config(b, models_dir() + "/cacc.json"));
  ASSERT_TRUE(service_a.start().is_ok());
  ASSERT_TRUE(service_b.start().is_ok());
  lanecast::testing::IntentCollector on_b(test_domain(), b);
  clients::ReplayOptions o = replay_options(a, 20.0);
  o.last_frame = 200;
  const auto report = clients::replay_recording(recording(), o);
  ASSERT_TRUE(report.is_ok()) << report.status().message();
  // B's reader would have had the samples as soon as A's: once A has taken them all, count.
  ASSERT_TRUE(wait_until([&] { return service_a.figures().received >= report->samples; }, 10.0));
  EXPECT_GT(service_a.figures().accepted, 0U);
  EXPECT_GT(service_a.figures().published, 0U);
  EXPECT_EQ(service_b.figures().accepted, 0U);
  EXPECT_EQ(on_b.count(), 0U);
}

ServiceConfig named_config(const std::string& partition, int ownership_strength,
                           double duplicate_check_ms) {
  ServiceConfig c = base_config(partition, models_dir() + "/cacc.json");
  c.service.instance = "twin";
  c.dds.ownership_strength = ownership_strength;
  c.service.duplicate_check_ms =
      Millis(duplicate_check_ms);  // ends early once a peer's status is in
  return c;
}

TEST(Service, ASecondServiceUnderTheSameNameIsRefusedUnlessTheTwoAreAPrimaryStandbyPair) {
  const std::string partition = test_partition();
  Service primary(named_config(partition, 10, 0.0));
  ASSERT_TRUE(primary.start().is_ok());
  for (const int strength : {-1, 10}) {  // SHARED; EXCLUSIVE with the same strength
    Service second(named_config(partition, strength, 10'000.0));
    const core::Status st = second.start();
    ASSERT_FALSE(st.is_ok()) << "strength " << strength;
    EXPECT_NE(st.message().find("service.instance: another service named 'twin'"),
              std::string::npos)
        << st.message();
    EXPECT_NE(st.message().find(partition), std::string::npos) << st.message();
  }
  Service standby(named_config(partition, 5, 10'000.0));
  ASSERT_TRUE(standby.start().is_ok());
  // Another name on the partition, or the same name on another partition, is no duplicate.
  ServiceConfig other = named_config(partition, -1, 2'000.0);
  other.service.instance = "other";
  Service elsewhere_named(other);
  EXPECT_TRUE(elsewhere_named.start().is_ok());
  Service elsewhere(named_config(partition + "-b", -1, 2'000.0));
  EXPECT_TRUE(elsewhere.start().is_ok());
  // No duplicate over three status periods, each service having read the others' statuses.
  std::this_thread::sleep_for(other.service.status_period_ms * 3);
  for (const Service* s : {&primary, &standby, &elsewhere_named, &elsewhere}) {
    EXPECT_EQ(s->figures().duplicate_instances_seen, 0U);
  }
}

// Two services that started together, neither waiting: each finds the other while serving,
// logs and counts it, and the gauge goes back to zero when the other stops.
TEST(Service, ADuplicateThatStartedUnseenIsDetectedWhileServing) {
  const std::string partition = test_partition();
  // Each publishes its first status a period after its start: the second, started at once, has
  // nothing to see at its own start even on a slow (sanitizer) build.
  ServiceConfig config = named_config(partition, -1, 0.0);
  config.service.status_period_ms = Millis(2000);
  Service first(config);
  Service second(config);
  ASSERT_TRUE(first.start().is_ok());
  ASSERT_TRUE(second.start().is_ok());
  for (const Service* s : {&first, &second}) {
    EXPECT_TRUE(wait_until([s] { return s->figures().duplicate_instances == 1; }, 20.0));
    EXPECT_EQ(s->figures().duplicate_instances_seen, 1U);
  }
  EXPECT_EQ(metric_value(first.metrics_text(), "lanecast_duplicate_instances"), 1.0);
  second.stop();
  EXPECT_TRUE(wait_until([&first] { return first.figures().duplicate_instances == 0; }, 20.0));
  EXPECT_EQ(first.figures().duplicate_instances_seen, 1U);
}

// A client process with a keyless reader of the intent topic (tests/service/keyless/): it reports
// the samples it took when stopped.
class KeylessClient {
 public:
  KeylessClient(int domain, const std::string& partition)
      : out_(popen(
            (std::string(KEYLESS_INTENT_READER) + " " + std::to_string(domain) + " " + partition)
                .c_str(),
            "r")) {
    if (out_ != nullptr && std::fscanf(out_, "ready %d", &pid_) != 1) pid_ = -1;
  }
  ~KeylessClient() { stop(); }
  bool running() const { return pid_ > 0; }
  // Stops the process; the samples it took, or -1.
  long stop() {
    long taken = -1;
    if (out_ == nullptr) return taken;
    if (pid_ > 0) kill(pid_, SIGTERM);
    if (std::fscanf(out_, " taken %ld", &taken) != 1) taken = -1;
    pclose(out_);
    out_ = nullptr;
    return taken;
  }

 private:
  FILE* out_ = nullptr;
  int pid_ = -1;
};

// A reader of the intent topic without a key gets nothing: the service sees it in discovery,
// logs and counts it once, and the gauge goes back to zero when it leaves. Keyed readers do not
// count, nor keyless ones on partitions the service does not publish in.
TEST(Service, AKeylessIntentReaderIsCountedAndGetsNothing) {
  const std::string partition = test_partition();
  Service service(base_config(partition, models_dir() + "/cacc.json"));
  ASSERT_TRUE(service.start().is_ok());
  lanecast::testing::IntentCollector collector(test_domain(), partition);
  ASSERT_TRUE(collector.wait_for_writer(10.0));
  KeylessClient elsewhere(test_domain(), partition + "-other");
  KeylessClient keyless(test_domain(), partition);
  ASSERT_TRUE(elsewhere.running() && keyless.running());
  EXPECT_TRUE(wait_until([&] { return service.figures().keyless_readers == 1; }, 20.0));
  EXPECT_EQ(service.figures().keyless_readers_seen, 1U);
  EXPECT_EQ(metric_value(service.metrics_text(), "lanecast_keyless_intent_readers"), 1.0);

  clients::ReplayOptions o = replay_options(partition, 5.0);
  o.last_frame = 50;
  const auto report = clients::replay_recording(recording(), o);
  ASSERT_TRUE(report.is_ok()) << report.status().message();
  ASSERT_TRUE(wait_until([&] { return settled(service, report->samples, collector); }, 10.0));
  EXPECT_GT(collector.count(), 0U);
  // The ServiceStatus carries the metrics table's figures: a status after the replay settled
  // holds the service's own counts and the keyless reader.
  const Service::Figures f = service.figures();
  EXPECT_TRUE(wait_until(
      [&] {
        const std::vector<lanecast_ServiceStatus> st = collector.statuses();
        return !st.empty() && st.back().samples_accepted == f.accepted &&
               st.back().samples_received == f.received &&
               st.back().intents_published == f.published &&
               st.back().keyless_intent_readers == 1 && st.back().intent_readers >= 1;
      },
      10.0));
  EXPECT_EQ(keyless.stop(), 0L);
  EXPECT_TRUE(wait_until([&] { return service.figures().keyless_readers == 0; }, 20.0));
  EXPECT_EQ(service.figures().keyless_readers_seen, 1U);
  service.stop();
}

TEST(Service, StopsGracefullyUnderLoadPublishingWhatWasPending) {
  const std::string partition = test_partition();
  Service service(base_config(partition, models_dir() + "/cacc.json"));
  ASSERT_TRUE(service.start().is_ok());
  lanecast::testing::IntentCollector collector(test_domain(), partition);
  ASSERT_TRUE(collector.wait_for_writer(10.0));
  const core::Recording& rec = recording();
  std::thread replay([&] {
    clients::ReplayOptions o = replay_options(partition, 0.0);  // as fast as it goes
    o.wait_for_reader_s = 5.0;
    o.linger_s = 0.0;
    (void)clients::replay_recording(rec, o);
  });
  // Stop in the middle of the load: once windows flow.
  const auto t_end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (service.figures().published < 200 && std::chrono::steady_clock::now() < t_end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const auto started = std::chrono::steady_clock::now();
  service.stop();
  const double stop_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  replay.join();
  EXPECT_LT(stop_s, 2.0);
  const Service::Figures f = service.figures();
  EXPECT_GT(f.windows, 0U);
  // Every window built was published, superseded (load) or counted as unbuildable.
  EXPECT_EQ(f.published + f.superseded + f.unbuildable, f.windows);
}

TEST(Service, HttpEndpointsAnswer) {
  const std::string partition = test_partition();
  Service service(base_config(partition, models_dir() + "/cacc.json"));
  ASSERT_TRUE(service.start().is_ok());
  std::string reason;
  EXPECT_TRUE(service.healthy(reason)) << reason;
  EXPECT_TRUE(service.ready(reason)) << reason;
  EXPECT_GT(service.http_port(), 0);
  const std::string metrics = service.metrics_text();
  EXPECT_NE(metrics.find("# TYPE lanecast_intents_published_total counter"), std::string::npos);
  EXPECT_NE(metrics.find("lanecast_receive_to_publish_seconds_bucket{le=\"+Inf\"}"),
            std::string::npos);
  service.stop();
  EXPECT_FALSE(service.healthy(reason));
}

// One of the process's threads, from /proc/self/task/TID/status.
struct ThreadSeen {
  pid_t tid = 0;
  std::string cpus;  // Cpus_allowed_list
};

// The process's threads by name, once every one of `names` is there (each thread names itself
// once it runs: on a busy machine, a little after start() returns), or after 5 s.
std::multimap<std::string, ThreadSeen> threads_once_named(const std::vector<std::string>& names) {
  std::multimap<std::string, ThreadSeen> threads;
  for (int attempt = 0; attempt < 500; ++attempt) {
    threads.clear();
    for (const fs::directory_entry& task : fs::directory_iterator("/proc/self/task")) {
      std::ifstream status(task.path() / "status");
      std::string line;
      std::string name;
      ThreadSeen seen;
      seen.tid = static_cast<pid_t>(std::stol(task.path().filename().string()));
      while (std::getline(status, line)) {
        if (line.rfind("Name:\t", 0) == 0) name = line.substr(6);
        if (line.rfind("Cpus_allowed_list:\t", 0) == 0) seen.cpus = line.substr(19);
      }
      threads.emplace(name, seen);
    }
    if (std::all_of(names.begin(), names.end(),
                    [&](const std::string& n) { return threads.count(n) != 0; })) {
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return threads;
}

TEST(Service, RunsItsThreadsOnTheConfiguredCpus) {
  const std::vector<int> allowed = allowed_cpus();
  ServiceConfig c = base_config(test_partition(), models_dir() + "/cacc.json");
  c.service.workers = 0;  // one per listed CPU
  c.service.ingest_cpus = std::to_string(allowed.size() - 1);
  c.service.worker_cpus = "0," + std::to_string(allowed.size() - 1);
  {
    // The first participant of the process: Cyclone's threads start with it.
    Service service(c);
    ASSERT_TRUE(service.start().is_ok());
    const std::string first = std::to_string(allowed.front());
    const std::string last = std::to_string(allowed.back());
    const std::multimap<std::string, ThreadSeen> threads = threads_once_named(
        {"lc-ingest", "lc-worker-0", "lc-worker-1", "lc-status", "recvUC", "tev"});
    const auto only_on = [&](const std::string& name, const std::string& cpu) {
      const auto [begin, end] = threads.equal_range(name);
      EXPECT_NE(begin, end) << "no thread " << name;
      for (auto it = begin; it != end; ++it) EXPECT_EQ(it->second.cpus, cpu) << name;
    };
    only_on("lc-ingest", last);
    only_on("lc-worker-0", first);
    only_on("lc-worker-1", last);
    only_on("recvUC", last);  // Cyclone's receive thread
    only_on("tev", last);     // and its timed events
    // The threads started after the DDS entities keep the process's CPUs.
    only_on("lc-status", cpu_list_text(allowed));
    service.stop();
  }
  EXPECT_EQ(allowed_cpus(), allowed);  // the starting thread's CPUs are its own again

  c.service.worker_cpus = std::to_string(allowed.size());
  Service beyond(c);
  const core::Status st = beyond.start();
  EXPECT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find("service.worker_cpus: position " + std::to_string(allowed.size()) +
                              " is beyond the"),
            std::string::npos)
      << st.message();
}

TEST(Service, GivesItsServingThreadsTheConfiguredTimeSlice) {
  const std::uint64_t before = time_slice_ns();
  if (before == 0) GTEST_SKIP() << "this kernel does not report time slices (before 6.12)";
  ServiceConfig c = base_config(test_partition(), models_dir() + "/cacc.json");
  c.service.workers = 2;
  c.service.time_slice_ms = Millis(0.3);
  Service service(c);
  ASSERT_TRUE(service.start().is_ok());
  EXPECT_EQ(time_slice_ns(), before);  // the starting thread's own slice again
  const std::vector<std::string> serving = {"lc-ingest", "lc-worker-0", "lc-worker-1", "recvUC",
                                            "tev"};
  std::vector<std::string> named = serving;
  named.push_back("lc-status");
  const std::multimap<std::string, ThreadSeen> threads = threads_once_named(named);
  for (const std::string& name : serving) {
    const auto [begin, end] = threads.equal_range(name);
    EXPECT_NE(begin, end) << "no thread " << name;
    for (auto it = begin; it != end; ++it) {
      EXPECT_EQ(time_slice_ns(it->second.tid), 300'000U) << name;
    }
  }
  // Started after the serving threads: the kernel's default.
  const auto [begin, end] = threads.equal_range("lc-status");
  EXPECT_NE(begin, end);
  for (auto it = begin; it != end; ++it) EXPECT_EQ(time_slice_ns(it->second.tid), before);
  service.stop();
}

// Offered 3x what one worker predicts (measured here, in this run; less in optimised builds,
// see below), lanecastd sheds by its one policy (an ego's waiting window is replaced by its newer
// one), counts and reports it, starves no ego, keeps the latency of what it serves bounded and
// /healthz answering, and recovers when the load drops.
// Batch-1 forwards per second of `model_path` on one thread, measured now: the best of five
// 60 ms rounds, as a test running beside this one can only slow a round down.
double batch1_forwards_per_s(const std::string& model_path) {
  const auto model = core::load_model(model_path).value();
  std::vector<float> window(static_cast<std::size_t>(model->spec().features_per_window()), 0.1F);
  core::LstmWorkspace workspace = model->make_workspace(1);
  float out = 0.0F;
  double best = 0.0;
  for (int round = 0; round < 5; ++round) {
    int forwards = 0;
    const auto start = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() - start < std::chrono::milliseconds(60)) {
      model->predict(window.data(), 1, workspace, &out);
      ++forwards;
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    best = std::max(best, forwards / seconds);
  }
  return best;
}

// A dense platoon on three lanes of one segment, written frame by frame in real time.
class Platoon {
 public:
  explicit Platoon(lanecast::testing::StateWriter& writer) : writer_(writer) {}
  void drive(int vehicles, double seconds) {
    const auto start = std::chrono::steady_clock::now();
    auto next = start;
    while (std::chrono::steady_clock::now() - start < std::chrono::duration<double>(seconds)) {
      const std::int64_t t_ns = t0_ns_ + frame_ * 40'000'000;
      for (int v = 1; v <= vehicles; ++v) {
        VehicleSample s = testing::car_sample(
            v, t_ns, 12.0 * (v / 3) + 1.2 * static_cast<double>(frame_), 4 + v % 3);
        s.frame = frame_;
        writer_.write(s);
      }
      ++frame_;
      next += std::chrono::milliseconds(40);
      std::this_thread::sleep_until(next);
    }
  }

 private:
  lanecast::testing::StateWriter& writer_;
  std::int64_t frame_ = 0;
  std::int64_t t0_ns_ = dds_time();
};

// Intents per ego and the latency of what was served, from a collector's intents.
struct ServedShare {
  std::size_t egos = 0;
  int min_per_ego = 0;
  double p99_latency_ms = 0.0;
};
ServedShare served_share(const std::vector<lanecast::testing::ReceivedIntent>& intents) {
  std::map<std::int32_t, int> per_ego;
  std::vector<double> latency_ms;
  for (const lanecast::testing::ReceivedIntent& r : intents) {
    ++per_ego[r.intent.ego_id];
    latency_ms.push_back(static_cast<double>(r.received_wall_ns - r.intent.state_written_ns) *
                         1e-6);
  }
  ServedShare share;
  share.egos = per_ego.size();
  share.min_per_ego = std::numeric_limits<int>::max();
  for (const auto& [ego, n] : per_ego) share.min_per_ego = std::min(share.min_per_ego, n);
  std::sort(latency_ms.begin(), latency_ms.end());
  share.p99_latency_ms =
      latency_ms.empty() ? std::nan("") : latency_ms[latency_ms.size() * 99 / 100];
  return share;
}

// /metrics while overloaded: /healthz still answers, the gauge says overloaded; the queue's
// backlog in seconds.
double check_endpoints_under_overload(const Service& service) {
  httplib::Client http("127.0.0.1", service.http_port());
  http.set_read_timeout(2, 0);
  const httplib::Result health = http.Get("/healthz");
  EXPECT_TRUE(health && health->status == 200) << "no /healthz answer under overload";
  const httplib::Result metrics = http.Get("/metrics");
  if (!metrics) {
    ADD_FAILURE() << "no /metrics answer under overload";
    return std::nan("");
  }
  EXPECT_NE(metrics->body.find("lanecast_overloaded 1"), std::string::npos);
  return metric_value(metrics->body, "lanecast_queue_backlog_seconds");
}

TEST(Service, ThreeTimesOverloadShedsCountedWindowsStarvesNoEgoAndRecovers) {
  const std::string partition = test_partition();
  ServiceConfig config = base_config(partition, models_dir() + "/cacc.json");
  config.service.workers = 1;
  config.service.max_batch = 1;  // one forward per window: the capacity is the batch-1 rate
  config.session.new_vehicle_burst = 4000.0;  // the whole fleet starts at once
  Service service(config);
  ASSERT_TRUE(service.start().is_ok());
  // (an underestimate of the capacity would offer less than 3x once a test beside this one ends)
  const double capacity_hz = batch1_forwards_per_s(models_dir() + "/cacc.json");
  // 3x, at 25 frames/s per vehicle (one window per vehicle and frame), and at most 3,000
  // vehicles (75,000 states/s from one writer thread). In an optimised build that cap is only
  // ~1.1x the bare forwards measured here, but a window costs a worker more than its forward
  // (features, the intent's write): with one worker at batch 1, lanecastd sheds a third of the
  // windows there too (the check on `superseded` below holds it to over a quarter).
  const int vehicles = std::clamp(static_cast<int>(std::ceil(3.0 * capacity_hz / 25.0)), 30, 3000);

  lanecast::testing::IntentCollector collector(test_domain(), partition);
  lanecast::testing::StateWriter writer(test_domain(), partition, 1);
  ASSERT_TRUE(collector.wait_for_writer(10.0));
  ASSERT_TRUE(writer.wait_for_reader(10.0));
  Platoon platoon(writer);
  platoon.drive(vehicles, 3.0);
  // The worker is behind by about the backlog at which it sheds (100 ms by default) or more.
  const double backlog_s = check_endpoints_under_overload(service);
  EXPECT_GT(backlog_s, 0.05);
  const std::vector<lanecast::testing::ReceivedIntent> overloaded_intents = collector.intents();
  const Service::Figures during = service.figures();

  // The load drops to a tenth: the rest go silent (and are evicted after the vehicle timeout).
  platoon.drive(std::max(3, vehicles / 10), 3.0);
  const Service::Figures after = service.figures();
  const std::vector<lanecast_ServiceStatus> statuses = collector.statuses();
  service.stop();

  // Shed, counted: the windows built were predicted or superseded, never lost silently.
  EXPECT_GT(during.superseded, during.windows / 4)
      << "offered " << vehicles * 25 << " windows/s for a capacity of " << capacity_hz;
  EXPECT_EQ(after.published + after.superseded + after.unbuildable, after.windows);
  // Reported in ServiceStatus while it lasted, and no longer once the load dropped.
  ASSERT_FALSE(statuses.empty());
  EXPECT_TRUE(std::any_of(statuses.begin(), statuses.end(), [](const lanecast_ServiceStatus& st) {
    return st.overloaded && st.superseded_rate_hz > 0.0;
  }));
  EXPECT_FALSE(statuses.back().overloaded) << statuses.back().superseded_rate_hz << " shed/s";
  // No ego starved: during overload every ego got intents, and none far fewer than the mean.
  const ServedShare share = served_share(overloaded_intents);
  const double mean_count =
      static_cast<double>(overloaded_intents.size()) / static_cast<double>(vehicles);
  EXPECT_EQ(share.egos, static_cast<std::size_t>(vehicles));
  EXPECT_GE(share.min_per_ego, 0.3 * mean_count) << "mean " << mean_count << " intents per ego";
  // Bounded latency of what is served: behind by the backlog, one window per ego waiting.
  EXPECT_LT(share.p99_latency_ms, 1000.0) << "p99 under 3x overload";
  std::printf(
      "overload: capacity %.0f windows/s, offered %d/s (%d vehicles); shed %llu of %llu "
      "windows; intents per ego min %d mean %.1f; p99 %.1f ms; backlog %.0f ms\n",
      capacity_hz, vehicles * 25, vehicles, static_cast<unsigned long long>(during.superseded),
      static_cast<unsigned long long>(during.windows), share.min_per_ego, mean_count,
      share.p99_latency_ms, backlog_s * 1e3);
}

// With trust.public_key set, lanecastd serves only signed models: an unsigned file is refused at
// start, its signed copy serves, and a bad key file is a clear start-up error.
TEST(Service, WithASigningKeyOnlySignedModelsServe) {
  const fs::path dir = temp_dir();
  const std::string d = dir.string();
  const std::string keys =
      "cd '" + d +
      "' && openssl genpkey -algorithm ed25519 -out signing.pem 2>/dev/null && "
      "openssl pkey -in signing.pem -pubout -out public.pem";
  ASSERT_EQ(std::system(keys.c_str()), 0);
  fs::create_directories(dir / "models");
  install(dir / "models", "acc.json", read_text(models_dir() + "/acc.json"));

  ServiceConfig config = base_config(test_partition(), (dir / "models").string());
  config.trust.public_key = (dir / "public.pem").string();
  {
    Service unsigned_service(config);
    const core::Status st = unsigned_service.start();
    ASSERT_FALSE(st.is_ok());
    EXPECT_NE(st.message().find("no valid model"), std::string::npos) << st.message();
  }
  const std::string sign =
      "cd '" + d +
      "' && openssl pkeyutl -sign -rawin -inkey signing.pem -in models/acc.json "
      "-out models/acc.json.sig";
  ASSERT_EQ(std::system(sign.c_str()), 0);
  {
    Service signed_service(config);
    ASSERT_TRUE(signed_service.start().is_ok());
    EXPECT_EQ(signed_service.figures().model_name, "acc");
  }
  config.trust.public_key = (dir / "absent.pem").string();
  Service no_key(config);
  const core::Status st = no_key.start();
  ASSERT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find("trust.public_key: cannot read"), std::string::npos) << st.message();
  fs::remove_all(dir);
}

TEST(Service, RefusesToStartWithoutAValidModel) {
  const fs::path dir = temp_dir();
  install(dir, "broken.json", "{\"format\": \"lanecast-model\"");
  Service service(base_config(test_partition(), dir.string()));
  const core::Status st = service.start();
  EXPECT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find("no valid model"), std::string::npos) << st.message();
  fs::remove_all(dir);
}

}  // namespace
}  // namespace lanecast::service
