#include "service/session/session_manager.hpp"

#include <cmath>
#include <cstdio>
#include <map>

#include <gtest/gtest.h>

#include "core/features/features.hpp"
#include "core/sim/recorder.hpp"
#include "tests/service/replay_support.hpp"

namespace lanecast::service {
namespace {

constexpr std::int64_t kMs = 1'000'000;

VehicleSample sample(std::int32_t id, std::int64_t t_ns, double x_m, int lane = 5) {
  return testing::car_sample(id, t_ns, x_m, lane);
}

std::vector<WindowRequest> advance_all(SessionManager& session, std::int64_t now_ns) {
  std::vector<WindowRequest> out;
  session.advance(now_ns, [&](WindowRequest&& r) { out.push_back(std::move(r)); });
  return out;
}

// The central contract: a recording replayed frame by frame gives, for every ego and frame, the
// window the offline pipeline builds from the same recording with computed roles. With
// `recycle_buffers`, every window's buffer comes back as lanecastd's workers return it, filled
// with garbage first, so a window that kept anything of a buffer's last use would differ. With
// `pad_history`, windows 3 frames apart start at each ego's first frame, padded as offline.
void expect_offline_windows(bool recycle_buffers, bool pad_history = false) {
  core::RecordingPlan plan = core::default_recording_plan(1, 11);
  plan.minutes = 0.5;
  plan.warmup_s = 60.0;
  const core::Result<core::Recording> recording = core::simulate_recording(plan);
  ASSERT_TRUE(recording.is_ok()) << recording.status().message();
  const core::Recording& rec = recording.value();
  core::FeatureSpec spec = core::feature_preset("cacc").value();
  using E = core::EgoQuantity;
  spec.ego_quantities = {E::kLaneOffset,     E::kVy,           E::kLanesLeft, E::kIndicator,
                         E::kIndicatorKnown, E::kIndicatorTime};
  if (pad_history) {
    spec.pad_history = true;
    spec.frame_stride = 3;
  }

  SessionOptions options;
  options.window = window_shape(spec);
  SessionManager session(options);
  session.set_geometry(1, core::LaneGeometry(rec.meta));
  std::vector<WindowRequest> windows;
  testing::replay_frames(rec, [&](const std::vector<VehicleSample>& frame_samples,
                                  const std::vector<std::int32_t>& ended) {
    for (std::int32_t id : ended) session.mark_leaving(id);
    for (const VehicleSample& s : frame_samples) {
      ASSERT_EQ(session.ingest(s, 0), RejectReason::kNone);
    }
    // now = 0: only completeness may close a step, never the wait.
    session.advance(0, [&](WindowRequest&& r) {
      windows.push_back(r);
      if (!recycle_buffers) return;
      core::Scene garbage;
      garbage.ego.x_m = std::nan("");
      garbage.neighbours.fill(garbage.ego);
      garbage.indicator = core::Indicator::kLeft;
      r.scenes.assign(static_cast<std::size_t>(spec.frames) + 1, garbage);
      session.recycle(std::move(r.scenes));
    });
  });
  ASSERT_EQ(session.num_pending_steps(), 0U);

  const core::RecordingScenes scenes(rec, core::RoleSource::kComputed);
  std::size_t expected = 0;
  for (const core::TrackMeta& track : rec.tracks) {
    expected += static_cast<std::size_t>(
        std::max(0, track.final_frame - track.initial_frame + 1 - spec.history_needed() + 1));
  }
  ASSERT_EQ(windows.size(), expected);
  std::size_t padded = 0;
  const auto per_window = static_cast<std::size_t>(spec.features_per_window());
  const auto per_frame = static_cast<std::size_t>(spec.features_per_frame());
  std::vector<float> offline(per_window);
  std::vector<float> live(per_window);
  for (const WindowRequest& w : windows) {
    ASSERT_EQ(w.scenes.size(), static_cast<std::size_t>(spec.frames));
    const int frame = static_cast<int>(w.frame);
    const int first_seen = rec.track(w.ego_id).initial_frame;
    EXPECT_EQ(w.padded, frame - spec.span_frames() + 1 < first_seen) << "ego " << w.ego_id;
    if (w.padded) ++padded;
    ASSERT_TRUE(scenes.encode_window(spec, w.ego_id, frame, offline));
    for (std::size_t f = 0; f < w.scenes.size(); ++f) {
      core::encode_scene(spec, w.scenes[f],
                         std::span<float>(live).subspan(f * per_frame, per_frame));
    }
    for (std::size_t k = 0; k < per_window; ++k) {
      ASSERT_EQ(live[k], offline[k])
          << "ego " << w.ego_id << " frame " << frame << " feature " << k;
    }
  }
  EXPECT_EQ(padded > 0, pad_history);
  EXPECT_EQ(session.counters().role_disagreements, 0U);
  EXPECT_EQ(session.counters().steps_timed_out, 0U);
  // The recording signals, so the indicator features were not all zero.
  EXPECT_TRUE(std::any_of(rec.rows.begin(), rec.rows.end(), [](const core::TrackRow& row) {
    return row.turn_indicator() == core::Indicator::kLeft ||
           row.turn_indicator() == core::Indicator::kRight;
  }));
}

TEST(SessionManager, ReplayedRecordingGivesTheOfflineWindows) { expect_offline_windows(false); }

TEST(SessionManager, RecycledWindowBuffersGiveTheSameWindows) { expect_offline_windows(true); }

TEST(SessionManager, PaddedWindowsAnswerFromTheFirstFrameAsOffline) {
  expect_offline_windows(true, true);
}

// A backlog's peak leaves many buffers recycled; those no window took for a whole period go.
TEST(SessionManager, RecycledBuffersNoWindowNeededForAPeriodAreFreed) {
  SessionOptions options;
  options.window.frames = 2;
  SessionManager session(options);
  const auto recycle = [&session](std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) session.recycle(std::vector<core::Scene>(3));
  };
  recycle(50);
  EXPECT_EQ(session.num_spare_windows(), 50U);
  session.release_idle_spares();  // they came in this period
  EXPECT_EQ(session.num_spare_windows(), 50U);

  // The next period's windows take 4 spares and give them back.
  std::vector<WindowRequest> windows;
  for (int f = 1; f <= 5; ++f) {
    const std::int64_t t = f * 40 * kMs;
    ASSERT_EQ(session.ingest(sample(7, t, 1.2 * f), t), RejectReason::kNone);
    session.advance(t, [&](WindowRequest&& r) { windows.push_back(std::move(r)); });
  }
  ASSERT_EQ(windows.size(), 4U);
  EXPECT_EQ(session.num_spare_windows(), 46U);
  for (WindowRequest& w : windows) session.recycle(std::move(w.scenes));
  session.release_idle_spares();  // 46 stayed unused all period
  EXPECT_EQ(session.num_spare_windows(), 4U);
  session.release_idle_spares();
  EXPECT_EQ(session.num_spare_windows(), 0U);
}

TEST(SessionManager, StepWaitsForEveryLiveVehicleThenForTheAlignmentWait) {
  SessionOptions options;
  options.window.frames = 1;
  options.alignment_wait_s = 0.02;
  SessionManager session(options);
  ASSERT_EQ(session.ingest(sample(1, 40 * kMs, 100.0), 0), RejectReason::kNone);
  ASSERT_EQ(session.ingest(sample(2, 40 * kMs, 130.0), 0), RejectReason::kNone);
  // The segment's first step: its set of vehicles is not known yet, so it waits...
  EXPECT_TRUE(advance_all(session, 10 * kMs).empty());
  // ...for a later sample (or the alignment wait).
  ASSERT_EQ(session.ingest(sample(1, 80 * kMs, 101.2), 10 * kMs), RejectReason::kNone);
  ASSERT_EQ(session.ingest(sample(2, 80 * kMs, 131.2), 10 * kMs), RejectReason::kNone);
  EXPECT_EQ(advance_all(session, 10 * kMs).size(), 4U);
  // Only vehicle 1 reported the next frame: that step waits for vehicle 2...
  ASSERT_EQ(session.ingest(sample(1, 120 * kMs, 102.4), 15 * kMs), RejectReason::kNone);
  EXPECT_TRUE(advance_all(session, 20 * kMs).empty());
  EXPECT_TRUE(advance_all(session, 34 * kMs).empty());
  // ...until the wait is over; vehicle 2 is then extrapolated to the step's time as PV.
  const std::vector<WindowRequest> late = advance_all(session, 36 * kMs);
  ASSERT_EQ(late.size(), 1U);
  const auto& pv = late[0].scenes.back().neighbours[static_cast<std::size_t>(core::Role::kPV)];
  ASSERT_TRUE(pv.has_value());
  EXPECT_NEAR(pv->x_m, 131.2 + 30.0 * 0.04, 1e-9);
  EXPECT_EQ(session.counters().steps_timed_out, 1U);
}

// A newcomer (one state so far) is waited for only newcomer_wait once the others are in: a frame's
// states come together, and a new id that sent one state and fell silent (a flood of them)
// must not hold every step of the segment for the whole alignment wait.
TEST(SessionManager, ANewcomerHoldsAStepOnlyForTheNewcomerWait) {
  SessionOptions options;
  options.window.frames = 1;
  options.alignment_wait_s = 0.02;
  options.newcomer_wait_s = 0.002;
  SessionManager session(options);
  const auto pv_of = [](const WindowRequest& w) {
    return w.scenes.back().neighbours[static_cast<std::size_t>(core::Role::kPV)];
  };
  ASSERT_EQ(session.ingest(sample(1, 40 * kMs, 100.0), 0), RejectReason::kNone);
  ASSERT_EQ(session.ingest(sample(1, 80 * kMs, 101.2), 0), RejectReason::kNone);
  ASSERT_EQ(session.ingest(sample(2, 80 * kMs, 130.0), 0), RejectReason::kNone);  // new
  EXPECT_EQ(advance_all(session, 0).size(), 3U);
  // Vehicle 2's second state comes within the newcomer wait: the step has its exact state.
  ASSERT_EQ(session.ingest(sample(1, 120 * kMs, 102.4), 10 * kMs), RejectReason::kNone);
  EXPECT_TRUE(advance_all(session, 10 * kMs).empty());
  ASSERT_EQ(session.ingest(sample(2, 120 * kMs, 131.0), 11 * kMs), RejectReason::kNone);
  std::vector<WindowRequest> windows = advance_all(session, 11 * kMs);
  ASSERT_EQ(windows.size(), 2U);
  const auto& ego1 = windows[0].ego_id == 1 ? windows[0] : windows[1];
  ASSERT_TRUE(pv_of(ego1).has_value());
  EXPECT_DOUBLE_EQ(pv_of(ego1)->x_m, 131.0);
  // Vehicle 3 sends one state and falls silent: the next step waits 2 ms for it, not 20.
  ASSERT_EQ(session.ingest(sample(1, 160 * kMs, 103.6), 20 * kMs), RejectReason::kNone);
  ASSERT_EQ(session.ingest(sample(2, 160 * kMs, 132.2), 20 * kMs), RejectReason::kNone);
  ASSERT_EQ(session.ingest(sample(3, 160 * kMs, 160.0), 20 * kMs), RejectReason::kNone);
  EXPECT_EQ(advance_all(session, 20 * kMs).size(), 3U);
  ASSERT_EQ(session.ingest(sample(1, 200 * kMs, 104.8), 30 * kMs), RejectReason::kNone);
  ASSERT_EQ(session.ingest(sample(2, 200 * kMs, 133.4), 30 * kMs), RejectReason::kNone);
  EXPECT_TRUE(advance_all(session, 30 * kMs).empty());
  EXPECT_TRUE(advance_all(session, 31 * kMs).empty());
  windows = advance_all(session, 32 * kMs);
  ASSERT_EQ(windows.size(), 2U);
  const auto& ego2 = windows[0].ego_id == 2 ? windows[0] : windows[1];
  ASSERT_TRUE(pv_of(ego2).has_value());
  EXPECT_NEAR(pv_of(ego2)->x_m, 160.0 + 30.0 * 0.04, 1e-9);  // extrapolated
  EXPECT_EQ(session.counters().newcomers_missed, 1U);
  EXPECT_EQ(session.counters().steps_timed_out, 0U);
}

// A new id that sent one state and fell silent is forgotten once, in the segment's source time,
// no step can use its state (staleness and a frame), not after the vehicle timeout: a flood of
// them is not held for seconds. An established vehicle waits for the timeout as before.
TEST(SessionManager, ANewcomerThatFellSilentIsForgottenOnceNoStepCanUseIt) {
  SessionOptions options;
  options.window.frames = 5;  // vehicle 2 never has a window
  options.staleness_s = 0.2;
  options.vehicle_timeout_s = 2.0;
  SessionManager session(options);
  std::vector<std::int32_t> evicted;
  ASSERT_EQ(session.ingest(sample(2, 40 * kMs, 130.0), 40 * kMs), RejectReason::kNone);
  ASSERT_EQ(session.ingest(sample(3, 40 * kMs, 160.0, 6), 40 * kMs), RejectReason::kNone);
  ASSERT_EQ(session.ingest(sample(3, 80 * kMs, 161.2, 6), 80 * kMs), RejectReason::kNone);
  for (int f = 1; f <= 10; ++f) {
    const std::int64_t t = f * 40 * kMs;
    ASSERT_EQ(session.ingest(sample(1, t, 100.0 + 1.2 * f), t), RejectReason::kNone);
    advance_all(session, t);
    session.evict_silent(t, evicted);
    // Vehicle 2's state (40 ms) counts up to 240 ms; at 320 ms a frame more has passed.
    EXPECT_EQ(session.holds(2), t < 320 * kMs) << "at " << t / kMs << " ms";
    EXPECT_TRUE(session.holds(3));  // two states: the vehicle timeout applies
  }
  EXPECT_EQ(session.counters().evicted, 1U);
  EXPECT_TRUE(evicted.empty());  // it never had a window, so no intent instance to unregister
}

// In a backlog the newcomer's next state may wait in the reader behind other vehicles' states,
// which moved the segment's time on: it is kept (until the timeout), and forgotten once the input
// is drained.
TEST(SessionManager, ANewcomerIsNotForgottenWhileTheInputIsBacklogged) {
  SessionOptions options;
  options.window.frames = 5;
  options.staleness_s = 0.2;
  options.vehicle_timeout_s = 2.0;
  SessionManager session(options);
  std::vector<std::int32_t> evicted;
  ASSERT_EQ(session.ingest(sample(2, 40 * kMs, 130.0), 40 * kMs), RejectReason::kNone);
  for (int f = 1; f <= 10; ++f) {  // vehicle 1's queued states, taken first
    const std::int64_t t = f * 40 * kMs;
    ASSERT_EQ(session.ingest(sample(1, t, 100.0 + 1.2 * f), 40 * kMs), RejectReason::kNone);
  }
  advance_all(session, 400 * kMs);
  session.evict_silent(400 * kMs, evicted, /*input_drained=*/false);
  EXPECT_TRUE(session.holds(2));
  ASSERT_EQ(session.ingest(sample(2, 80 * kMs, 131.2), 400 * kMs), RejectReason::kNone);
  EXPECT_EQ(session.counters().evicted, 0U);
  session.evict_silent(400 * kMs, evicted, /*input_drained=*/true);
  EXPECT_TRUE(session.holds(2));  // two states now: the timeout applies
}

// New ids beyond the budget are rejected, counted as "admission", while the vehicles already
// held are served as before; the budget refills with time.
TEST(SessionManager, NewIdsBeyondTheBudgetAreRejectedAndKnownOnesServed) {
  SessionOptions options;
  options.new_vehicles_per_s = 100.0;
  options.new_vehicle_burst = 3.0;
  SessionManager session(options);
  for (std::int32_t id = 1; id <= 3; ++id) {
    ASSERT_EQ(session.ingest(sample(id, 40 * kMs, 100.0 + 20 * id), 0), RejectReason::kNone);
  }
  EXPECT_EQ(session.ingest(sample(4, 40 * kMs, 190.0), 0), RejectReason::kAdmission);
  for (std::int32_t id = 1; id <= 3; ++id) {
    EXPECT_EQ(session.ingest(sample(id, 80 * kMs, 101.2 + 20 * id), 1 * kMs), RejectReason::kNone);
  }
  EXPECT_EQ(session.ingest(sample(4, 80 * kMs, 191.2), 1 * kMs), RejectReason::kAdmission);
  // 10 ms later one token has come back: vehicle 4 is admitted, vehicle 5 not yet.
  EXPECT_EQ(session.ingest(sample(4, 120 * kMs, 192.4), 10 * kMs), RejectReason::kNone);
  EXPECT_EQ(session.ingest(sample(5, 120 * kMs, 230.0), 10 * kMs), RejectReason::kAdmission);
  EXPECT_EQ(session.counters().rejected[static_cast<int>(RejectReason::kAdmission)], 3U);
  EXPECT_EQ(session.num_vehicles(), 4U);
}

// A DDS take returns its samples instance by instance: after a stall, a take may hold one
// vehicle's whole backlog before any of the others' states of the same times. The backlog here
// (40 frames) is longer than a vehicle's usual history (16 states): the history grows rather than
// drop states the open steps still need, every window is there, and it shrinks back afterwards.
TEST(SessionManager, ABacklogTakenInstanceByInstanceLosesNoWindow) {
  SessionOptions options;
  options.window.frames = 3;
  SessionManager session(options);
  std::size_t windows = 0;
  for (int f = 1; f <= 2; ++f) {  // both vehicles' first frames, in time order
    for (std::int32_t id : {1, 2}) {
      ASSERT_EQ(session.ingest(sample(id, f * 40 * kMs, 100.0 + 30 * id + f), 0),
                RejectReason::kNone);
    }
    windows += advance_all(session, 0).size();
  }
  constexpr int kLast = 42;
  for (std::int32_t id : {1, 2}) {  // then the backlog, vehicle by vehicle
    for (int f = 3; f <= kLast; ++f) {
      ASSERT_EQ(session.ingest(sample(id, f * 40 * kMs, 100.0 + 30 * id + f), 0),
                RejectReason::kNone);
    }
    windows += advance_all(session, 0).size();
  }
  // A window at every frame from the third on, for both.
  EXPECT_EQ(windows, 2U * (kLast - 2));
  EXPECT_EQ(session.counters().window_resets, 0U);
  EXPECT_GT(session.counters().histories_grown, 0U);
  // Back to the usual history: the next frames still make windows.
  for (std::int32_t id : {1, 2}) {
    ASSERT_EQ(session.ingest(sample(id, (kLast + 1) * 40 * kMs, 200.0 + id), 0),
              RejectReason::kNone);
  }
  EXPECT_EQ(advance_all(session, 1'000'000 * kMs).size(), 2U);
  EXPECT_EQ(session.counters().window_resets, 0U);
}

// Beyond its bound (256 states) a vehicle's history drops its oldest state though an open step
// needs it: counted, and the windows of those steps are lost.
TEST(SessionManager, ABacklogBeyondTheHistorysBoundIsCounted) {
  SessionOptions options;
  options.window.frames = 3;
  SessionManager session(options);
  constexpr int kLast = 300;
  for (std::int32_t id : {1, 2}) {  // each vehicle's whole backlog, no step closed meanwhile
    for (int f = 1; f <= kLast; ++f) {
      ASSERT_EQ(session.ingest(sample(id, f * 40 * kMs, 100.0 + 30 * id + f), 0),
                RejectReason::kNone);
    }
  }
  // Each kept its newest 256 states: frames 1-44 went while their steps were open.
  EXPECT_EQ(session.counters().history_overflows, 2U * (kLast - 256));
  // Windows from the third kept frame on (45, 46, 47), for both.
  EXPECT_EQ(advance_all(session, 0).size(), 2U * (256 - 2));
}

TEST(SessionManager, StaleNeighboursAreAbsent) {
  SessionOptions options;
  options.window.frames = 1;
  options.staleness_s = 0.2;
  SessionManager session(options);
  ASSERT_EQ(session.ingest(sample(2, 40 * kMs, 130.0), 0), RejectReason::kNone);
  ASSERT_EQ(session.ingest(sample(1, 300 * kMs, 100.0), 0), RejectReason::kNone);
  const std::vector<WindowRequest> windows = advance_all(session, 0);
  ASSERT_EQ(windows.size(), 2U);
  const WindowRequest& w = windows[1];
  EXPECT_EQ(w.ego_id, 1);
  for (const auto& n : w.scenes.back().neighbours) EXPECT_FALSE(n.has_value());
}

TEST(SessionManager, TimeOrderIsCheckedPerVehicle) {
  SessionManager session(SessionOptions{});
  ASSERT_EQ(session.ingest(sample(1, 80 * kMs, 100.0), 0), RejectReason::kNone);
  EXPECT_EQ(session.ingest(sample(1, 40 * kMs, 100.0), 0), RejectReason::kTimeBackwards);
  EXPECT_EQ(session.ingest(sample(1, 80 * kMs, 100.0), 0), RejectReason::kTimeDuplicate);
  // Another vehicle is unaffected.
  EXPECT_EQ(session.ingest(sample(2, 40 * kMs, 100.0), 0), RejectReason::kNone);
  EXPECT_EQ(session.counters().rejected[static_cast<int>(RejectReason::kTimeBackwards)], 1U);
  EXPECT_EQ(session.counters().rejected[static_cast<int>(RejectReason::kTimeDuplicate)], 1U);
}

TEST(SessionManager, WindowNeedsConsecutiveFramesAndRestartsAfterAGap) {
  SessionOptions options;
  options.window.frames = 3;
  SessionManager session(options);
  std::size_t windows = 0;
  const auto feed = [&](std::int64_t t) {
    ASSERT_EQ(session.ingest(sample(1, t, 100.0), 0), RejectReason::kNone);
    windows += advance_all(session, 0).size();
  };
  feed(40 * kMs);
  feed(80 * kMs);
  EXPECT_EQ(windows, 0U);
  feed(120 * kMs);
  EXPECT_EQ(windows, 1U);
  feed(240 * kMs);  // two frames missing
  feed(280 * kMs);
  EXPECT_EQ(windows, 1U);
  EXPECT_EQ(session.counters().window_resets, 1U);
  feed(320 * kMs);
  EXPECT_EQ(windows, 2U);
}

// Two vehicles 60 m apart at 30 m/s; vehicle 1's state of `lost_frame` never comes. Appends the
// windows of vehicle 1 to `ego_windows`, fed frames 1..last with each frame's steps closed after
// the alignment wait.
void feed_with_a_lost_state(SessionManager& session, int lost_frame, int last,
                            std::vector<WindowRequest>& ego_windows) {
  for (int f = 1; f <= last; ++f) {
    const std::int64_t t = f * 40 * kMs;
    for (const std::int32_t id : {1, 2}) {
      if (id == 1 && f == lost_frame) continue;
      const double x = 100.0 + 60.0 * id + 1.2 * f;
      ASSERT_EQ(session.ingest(sample(id, t, x), t), RejectReason::kNone);
    }
    for (WindowRequest& w : advance_all(session, t + 30 * kMs)) {
      if (w.ego_id == 1) ego_windows.push_back(std::move(w));
    }
  }
}

TEST(SessionManager, ALostStateIsBridgedAndTheWindowGoesOn) {
  SessionOptions options;
  options.window = {3, 2};  // spans 5 frames
  SessionManager session(options);
  std::vector<WindowRequest> windows;
  feed_with_a_lost_state(session, 7, 12, windows);
  // A window at every frame from the fifth on, but the lost one.
  ASSERT_EQ(windows.size(), 7U);
  EXPECT_EQ(session.counters().frames_bridged, 1U);
  EXPECT_EQ(session.counters().window_resets, 0U);
  // The window ending at frame 9 reads frames 5, 7, 9: frame 7 is frame 6 extrapolated by 40 ms
  // (30 m/s), and vehicle 2's state of frame 7 is its PV.
  const WindowRequest& w = windows[3];
  ASSERT_EQ(w.source_time_ns, 9 * 40 * kMs);
  const core::Scene& bridged = w.scenes[1];
  EXPECT_NEAR(bridged.ego.x_m, 100.0 + 60.0 + 1.2 * 6 + 30.0 * 0.04, 1e-9);
  const auto& pv = bridged.neighbours[static_cast<std::size_t>(core::Role::kPV)];
  ASSERT_TRUE(pv.has_value());
  EXPECT_NEAR(pv->x_m, 100.0 + 120.0 + 1.2 * 7, 1e-9);
}

TEST(SessionManager, AStateThatComesAfterItsFrameWasBridgedTakesItsPlace) {
  SessionOptions options;
  options.window.frames = 3;
  SessionManager session(options);
  std::size_t windows = 0;
  const auto feed = [&](std::int32_t id, int f, std::int64_t now_ns) {
    ASSERT_EQ(session.ingest(sample(id, f * 40 * kMs, 100.0 + 60.0 * id + 2.0 * f), now_ns),
              RejectReason::kNone);
  };
  for (int f = 1; f <= 3; ++f) {
    feed(1, f, 0);
    feed(2, f, 0);
    windows += advance_all(session, 0).size();
  }
  feed(2, 4, 0);  // vehicle 1's state of frame 4 is late: the step closes without it
  windows += advance_all(session, 100 * kMs).size();
  EXPECT_EQ(session.counters().frames_bridged, 1U);
  std::vector<WindowRequest> late;
  feed(1, 4, 100 * kMs);
  session.advance(100 * kMs, [&](WindowRequest&& r) { late.push_back(std::move(r)); });
  // Its window comes, and reads its state rather than the extrapolated one.
  ASSERT_EQ(late.size(), 1U);
  EXPECT_EQ(late[0].ego_id, 1);
  EXPECT_EQ(late[0].scenes.back().ego.x_m, 100.0 + 60.0 + 8.0);
  EXPECT_EQ(late[0].scenes[1].ego.x_m, 100.0 + 60.0 + 6.0);
  EXPECT_EQ(session.counters().states_too_late, 0U);
  EXPECT_EQ(session.counters().window_resets, 0U);
  EXPECT_EQ(windows, 2U + 1U);  // frame 3 of both, frame 4 of vehicle 2
}

TEST(SessionManager, AStateOlderThanItsEgosNewestSceneMakesNoWindow) {
  SessionOptions options;
  options.window.frames = 3;
  SessionManager session(options);
  const auto feed = [&](std::int32_t id, int f) {
    ASSERT_EQ(session.ingest(sample(id, f * 40 * kMs, 100.0 + 60.0 * id + 2.0 * f), 0),
              RejectReason::kNone);
  };
  for (int f = 1; f <= 5; ++f) {
    feed(2, f);
    if (f <= 3) feed(1, f);  // vehicle 1's frames 4 and 5 come late
    advance_all(session, 1'000 * kMs);
  }
  EXPECT_EQ(session.counters().frames_bridged, 2U);
  feed(1, 4);  // its window has moved on to frame 5: no window
  EXPECT_TRUE(advance_all(session, 1'000 * kMs).empty());
  EXPECT_EQ(session.counters().states_too_late, 1U);
  feed(1, 5);  // takes the bridged frame's place
  const std::vector<WindowRequest> late = advance_all(session, 1'000 * kMs);
  ASSERT_EQ(late.size(), 1U);
  EXPECT_EQ(late[0].scenes.back().ego.x_m, 100.0 + 60.0 + 10.0);
  EXPECT_EQ(session.counters().window_resets, 0U);
}

TEST(SessionManager, ASilenceLongerThanStalenessStillRestartsTheWindow) {
  SessionOptions options;
  options.window.frames = 3;
  options.staleness_s = 0.05;  // a frame and a bit
  SessionManager session(options);
  std::size_t windows = 0;
  for (int f = 1; f <= 10; ++f) {
    for (const std::int32_t id : {1, 2}) {
      if (id == 1 && (f == 5 || f == 6)) continue;  // two frames: beyond the staleness
      const std::int64_t t = f * 40 * kMs;
      ASSERT_EQ(session.ingest(sample(id, t, 100.0 + 60.0 * id + f), t), RejectReason::kNone);
    }
    windows += advance_all(session, f * 40 * kMs + 30 * kMs).size();
  }
  EXPECT_EQ(session.counters().frames_bridged, 1U);  // frame 5; at frame 6 it is absent
  EXPECT_EQ(session.counters().window_resets, 1U);
  // Vehicle 2 at frames 3-10; vehicle 1 at 3 and 4, then from 9 on (frames 7, 8, 9 refill).
  EXPECT_EQ(windows, 8U + 2U + 2U);
}

// A model with another window length is swapped in: each ego's window keeps its newest frames,
// in order, and grows to the new length from there.
TEST(SessionManager, AChangedWindowLengthKeepsTheNewestFrames) {
  SessionOptions options;
  options.window.frames = 3;
  SessionManager session(options);
  std::vector<WindowRequest> windows;
  const auto feed = [&](int frame) {
    ASSERT_EQ(session.ingest(sample(1, frame * 40 * kMs, 100.0 + frame), 0), RejectReason::kNone);
    for (WindowRequest& w : advance_all(session, 0)) windows.push_back(std::move(w));
  };
  const auto frames_of = [](const WindowRequest& w) {
    std::vector<double> frames;
    for (const core::Scene& scene : w.scenes) frames.push_back(scene.ego.x_m - 100.0);
    return frames;
  };
  for (int frame = 1; frame <= 5; ++frame) feed(frame);
  ASSERT_EQ(windows.size(), 3U);
  EXPECT_EQ(frames_of(windows.back()), (std::vector<double>{3, 4, 5}));

  session.set_window({5, 1});
  feed(6);
  EXPECT_EQ(windows.size(), 3U);  // four frames so far
  feed(7);
  ASSERT_EQ(windows.size(), 4U);
  EXPECT_EQ(frames_of(windows.back()), (std::vector<double>{3, 4, 5, 6, 7}));

  session.set_window({2, 1});
  feed(8);
  ASSERT_EQ(windows.size(), 5U);
  EXPECT_EQ(frames_of(windows.back()), (std::vector<double>{7, 8}));
}

// A model that reads its frames a stride apart: the session keeps the whole span and hands over
// every stride-th frame, ending with the newest; a span beyond max_window_frames is clamped.
TEST(SessionManager, AStridedWindowTakesEveryStrideThFrame) {
  SessionOptions options;
  options.window = {3, 4};  // frames t-8, t-4, t
  options.max_window_frames = 12;
  SessionManager session(options);
  std::vector<WindowRequest> windows;
  for (int frame = 1; frame <= 10; ++frame) {
    ASSERT_EQ(session.ingest(sample(1, frame * 40 * kMs, 100.0 + frame), 0), RejectReason::kNone);
    for (WindowRequest& w : advance_all(session, 0)) windows.push_back(std::move(w));
  }
  ASSERT_EQ(windows.size(), 2U);  // frames 9 and 10 end the first full spans
  std::vector<double> frames;
  for (const core::Scene& scene : windows.back().scenes) frames.push_back(scene.ego.x_m - 100.0);
  EXPECT_EQ(frames, (std::vector<double>{2, 6, 10}));
  session.set_window({5, 4});  // span 17 > 12: as many frames as fit, 4 apart
  ASSERT_EQ(session.ingest(sample(1, 11 * 40 * kMs, 111.0), 0), RejectReason::kNone);
  for (WindowRequest& w : advance_all(session, 0)) windows.push_back(std::move(w));
  ASSERT_EQ(windows.size(), 3U);
  EXPECT_EQ(windows.back().scenes.size(), 3U);
}

TEST(SessionManager, SamplesFasterThanTheFrameRateAreNeighbourStatesOnly) {
  SessionOptions options;
  options.window.frames = 1;
  SessionManager session(options);
  ASSERT_EQ(session.ingest(sample(1, 40 * kMs, 100.0), 0), RejectReason::kNone);
  ASSERT_EQ(session.ingest(sample(1, 50 * kMs, 100.3), 0), RejectReason::kNone);
  EXPECT_EQ(advance_all(session, 0).size(), 1U);
  EXPECT_EQ(session.counters().decimated, 1U);
}

TEST(SessionManager, PredictEveryKthFrameAndOnlyOwnShard) {
  SessionOptions options;
  options.window.frames = 1;
  options.predict_every = 2;
  options.shard_count = 2;
  options.shard_index = 1;
  SessionManager session(options);
  std::map<std::int32_t, int> per_ego;
  for (int f = 1; f <= 6; ++f) {
    for (std::int32_t id : {1, 2}) {
      ASSERT_EQ(session.ingest(sample(id, f * 40 * kMs, 100.0 * id + f), 0), RejectReason::kNone);
    }
    for (const WindowRequest& w : advance_all(session, 0)) ++per_ego[w.ego_id];
  }
  EXPECT_EQ(per_ego[1], 3);  // odd ids are shard 1 of 2; every second frame
  EXPECT_EQ(per_ego.count(2), 0U);
}

TEST(SessionManager, CapacityRejectsNewVehiclesOnlyAndSilentOnesAreEvicted) {
  SessionOptions options;
  options.max_vehicles = 2;
  options.window.frames = 1;
  options.vehicle_timeout_s = 1.0;
  SessionManager session(options);
  ASSERT_EQ(session.ingest(sample(1, 40 * kMs, 100.0), 0), RejectReason::kNone);
  ASSERT_EQ(session.ingest(sample(2, 40 * kMs, 150.0), 0), RejectReason::kNone);
  EXPECT_EQ(session.ingest(sample(3, 40 * kMs, 200.0), 0), RejectReason::kCapacity);
  EXPECT_EQ(session.ingest(sample(1, 80 * kMs, 101.0), 500 * kMs), RejectReason::kNone);
  advance_all(session, 500 * kMs);
  std::vector<std::int32_t> evicted;
  session.evict_silent(1200 * kMs, evicted);  // vehicle 2 silent for 1.2 s
  EXPECT_EQ(evicted, std::vector<std::int32_t>{2});
  EXPECT_EQ(session.num_vehicles(), 1U);
  EXPECT_EQ(session.ingest(sample(3, 120 * kMs, 200.0), 1200 * kMs), RejectReason::kNone);
}

TEST(SessionManager, ReportedIdsThatDisagreeAreCounted) {
  SessionOptions options;
  options.window.frames = 1;
  SessionManager session(options);
  VehicleSample ego = sample(1, 40 * kMs, 100.0);
  ego.reported_neighbours[static_cast<std::size_t>(core::Role::kPV)] = 3;  // really 2
  ASSERT_EQ(session.ingest(ego, 0), RejectReason::kNone);
  ASSERT_EQ(session.ingest(sample(2, 40 * kMs, 130.0), 0), RejectReason::kNone);
  advance_all(session, 100 * kMs);
  EXPECT_EQ(session.counters().role_disagreements, 1U);
}

TEST(SessionManager, ALeavingVehicleCountsUntilTheStepsOfItsLastSampleHaveClosed) {
  SessionOptions options;
  options.window.frames = 1;
  SessionManager session(options);
  ASSERT_EQ(session.ingest(sample(1, 40 * kMs, 100.0), 0), RejectReason::kNone);
  ASSERT_EQ(session.ingest(sample(2, 40 * kMs, 130.0), 0), RejectReason::kNone);
  std::vector<WindowRequest> windows = advance_all(session, 100 * kMs);  // the first step waits
  ASSERT_EQ(windows.size(), 2U);
  // Vehicle 2's last sample and its unregister arrive together with vehicle 1's next one.
  ASSERT_EQ(session.ingest(sample(2, 80 * kMs, 131.2), 0), RejectReason::kNone);
  session.mark_leaving(2);
  ASSERT_EQ(session.ingest(sample(1, 80 * kMs, 101.2), 0), RejectReason::kNone);
  windows = advance_all(session, 0);
  ASSERT_EQ(windows.size(), 2U);
  for (const WindowRequest& w : windows) {
    if (w.ego_id != 1) continue;
    const auto& pv = w.scenes.back().neighbours[static_cast<std::size_t>(core::Role::kPV)];
    ASSERT_TRUE(pv.has_value());  // still there at its last frame
    EXPECT_DOUBLE_EQ(pv->x_m, 131.2);
  }
  std::vector<std::int32_t> departed;
  session.take_departed(departed);
  EXPECT_EQ(departed, std::vector<std::int32_t>{2});
  EXPECT_EQ(session.num_vehicles(), 1U);
}

// Churn: 20,000 distinct vehicles pass through (1,000 at a time), each for 25 frames; silent ones
// are evicted. What the session holds stays bounded, and so does the process's memory.
TEST(SessionManager, ChurnOfManyThousandsOfIdsKeepsMemoryFlat) {
  SessionOptions options;
  options.vehicle_timeout_s = 0.2;
  options.new_vehicles_per_s = 0.0;  // 1000 new ids at once, every second: churn, not a flood
  SessionManager session(options);
  const auto resident_kb = [] {
    long pages = 0;
    long resident = 0;
    if (std::FILE* f = std::fopen("/proc/self/statm", "r")) {
      if (std::fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = 0;
      std::fclose(f);
    }
    return resident * 4;
  };
  long after_warmup_kb = 0;
  std::size_t max_held = 0;
  std::vector<std::int32_t> evicted;
  std::size_t windows = 0;
  const int generations = 20;
  for (int g = 0; g < generations; ++g) {
    for (int f = 1; f <= 25; ++f) {
      const std::int64_t t = (static_cast<std::int64_t>(g) * 25 + f) * 40 * kMs;
      for (int k = 0; k < 1000; ++k) {
        const std::int32_t id = g * 1000 + k + 1;
        VehicleSample s = sample(id, t, 10.0 * k + 1.2 * f, 5 + k % 2);
        ASSERT_EQ(session.ingest(s, t), RejectReason::kNone);
      }
      session.advance(t, [&](WindowRequest&&) { ++windows; });
      evicted.clear();
      session.evict_silent(t, evicted);
      max_held = std::max(max_held, session.num_vehicles());
    }
    if (g == 4) after_warmup_kb = resident_kb();
  }
  EXPECT_GT(windows, 0U);
  EXPECT_LE(max_held, 2000U);  // the current generation, and at most the previous one
  EXPECT_EQ(session.counters().evicted, static_cast<std::uint64_t>(1000 * (generations - 1)));
#if !defined(__SANITIZE_ADDRESS__)  // ASan's quarantine holds freed memory by design
  const long growth_kb = resident_kb() - after_warmup_kb;
  EXPECT_LT(growth_kb, 8 * 1024) << "resident memory grew by " << growth_kb << " kB";
#else
  (void)after_warmup_kb;
#endif
}

}  // namespace
}  // namespace lanecast::service
