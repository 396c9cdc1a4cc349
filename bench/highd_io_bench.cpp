// Reading and writing highD tracks files. The text is a simulated 17-minute recording (~1,000
// vehicles, the size of a real highD recording), made once per run.
#include <benchmark/benchmark.h>

#include "core/data/highd_io.hpp"
#include "core/sim/recorder.hpp"

namespace {

const lanecast::core::Recording& recording() {
  static const lanecast::core::Recording r =
      *lanecast::core::simulate_recording(lanecast::core::default_recording_plan(2, 1));
  return r;
}
const std::string& tracks_text() {
  static const std::string text = lanecast::core::format_tracks(recording().rows);
  return text;
}

void BM_ParseTracks(benchmark::State& state) {
  const std::string& text = tracks_text();
  for (auto _ : state) {
    auto rows = lanecast::core::parse_tracks(text, "tracks.csv");
    benchmark::DoNotOptimize(rows);
  }
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(text.size()));
  state.counters["rows"] = static_cast<double>(recording().rows.size());
}
BENCHMARK(BM_ParseTracks)->Unit(benchmark::kMillisecond);

void BM_AssembleRecording(benchmark::State& state) {
  const lanecast::core::Recording& r = recording();
  for (auto _ : state) {
    auto assembled = lanecast::core::assemble_recording(r.meta, r.tracks, r.rows, "bench");
    benchmark::DoNotOptimize(assembled);
  }
}
BENCHMARK(BM_AssembleRecording)->Unit(benchmark::kMillisecond);

void BM_FormatTracks(benchmark::State& state) {
  const lanecast::core::Recording& r = recording();
  for (auto _ : state) {
    std::string text = lanecast::core::format_tracks(r.rows);
    benchmark::DoNotOptimize(text);
  }
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(tracks_text().size()));
}
BENCHMARK(BM_FormatTracks)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
