// The service's ingestion side without DDS: a simulated recording's samples, frame by frame,
// through validation and the session manager (time alignment, roles, feature scenes), every
// window handed to a sink that drops it and gives its buffer back for a later window (as
// lanecastd's workers do). items_per_second counts samples.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "core/sim/recorder.hpp"
#include "service/session/reject_reason.hpp"
#include "service/session/session_manager.hpp"

namespace {

using lanecast::wire::VehicleSample;

struct Frames {
  std::vector<std::vector<VehicleSample>> samples;  // per frame
  std::vector<std::vector<std::int32_t>> ended;     // tracks that ended the frame before
  std::size_t total = 0;
};

// segment 0: highD-like (a 420 m window, ~11 vehicles per frame); 1: a segment as `lanecast
// loadgen` drives it (1.6 km of a 2 km road, 3 lanes and 3,000 vehicles/h each way: ~66).
Frames make_frames(int segment) {
  Frames out;
  lanecast::core::RecordingPlan plan = lanecast::core::default_recording_plan(1, 9);
  plan.minutes = segment == 0 ? 1.0 : 0.25;
  plan.warmup_s = 90.0;
  if (segment == 1) {
    plan.simulation.lanes_per_direction = 3;
    plan.simulation.flow_veh_per_hour = 3000.0;
    plan.simulation.road_length_m = 2000.0;
    plan.simulation.window_start_m = 200.0;
    plan.simulation.window_length_m = 1600.0;
  }
  auto recording = lanecast::core::simulate_recording(plan);
  if (!recording) return out;
  const lanecast::core::Recording& rec = *recording;
  const auto period_ns = static_cast<std::int64_t>(std::llround(1e9 / rec.meta.frame_rate));
  for (int frame = 1; frame <= rec.num_frames(); ++frame) {
    std::vector<VehicleSample>& samples = out.samples.emplace_back();
    for (const std::uint32_t index : rec.frame_row_indexes(frame)) {
      const lanecast::core::TrackRow& row = rec.rows[index];
      samples.push_back(lanecast::wire::sample_from_track_row(rec, row, row.frame * period_ns, 1));
    }
    out.total += samples.size();
    std::vector<std::int32_t>& ended = out.ended.emplace_back();
    for (const lanecast::core::TrackMeta& track : rec.tracks) {
      if (track.final_frame == frame - 1) ended.push_back(track.id);
    }
  }
  return out;
}

const Frames& frames(int segment) {
  static const Frames highd = make_frames(0);
  static const Frames loadgen = make_frames(1);
  return segment == 0 ? highd : loadgen;
}

void BM_SessionIngest(benchmark::State& state) {
  const Frames& f = frames(static_cast<int>(state.range(0)));
  if (f.total == 0) {
    state.SkipWithError("the simulated recording failed");
    return;
  }
  std::uint64_t windows = 0;
  lanecast::service::SessionManager* session_of_sink = nullptr;
  const auto sink = [&](lanecast::service::WindowRequest&& r) {
    benchmark::DoNotOptimize(r.scenes.data());
    ++windows;
    session_of_sink->recycle(std::move(r.scenes));
  };
  for (auto _ : state) {
    lanecast::service::SessionOptions options;
    options.window.frames = 5;
    lanecast::service::SessionManager session(options);
    session_of_sink = &session;
    std::vector<std::int32_t> departed;
    for (std::size_t i = 0; i < f.samples.size(); ++i) {
      for (const std::int32_t id : f.ended[i]) session.mark_leaving(id);
      for (const VehicleSample& s : f.samples[i]) benchmark::DoNotOptimize(session.ingest(s, 0));
      session.advance(0, sink);
      departed.clear();
      session.take_departed(departed);
    }
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(f.total));
  state.counters["windows_per_iteration"] =
      static_cast<double>(windows) / static_cast<double>(state.iterations());
  state.counters["vehicles_per_frame"] =
      static_cast<double>(f.total) / static_cast<double>(f.samples.size());
}

BENCHMARK(BM_SessionIngest)
    ->ArgName("segment")
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
