// One simulated 17-minute recording of the default dataset (~1,000 vehicles), including writing its
// three files: the simulator issue's goal is <= 5 s on one core.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "core/data/highd_io.hpp"
#include "core/sim/recorder.hpp"

namespace {

void BM_SimulateAndWriteRecording(benchmark::State& state) {
  const auto dir = std::filesystem::temp_directory_path() / "lanecast_simulator_bench";
  std::filesystem::create_directories(dir);
  const lanecast::core::RecordingPlan plan =
      lanecast::core::default_recording_plan(static_cast<int>(state.range(0)), 1);
  std::size_t vehicles = 0;
  for (auto _ : state) {
    auto r = lanecast::core::simulate_recording(plan);
    vehicles = r->tracks.size();
    if (!lanecast::core::write_recording(*r, dir).is_ok()) state.SkipWithError("write failed");
  }
  state.counters["vehicles"] = static_cast<double>(vehicles);
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_SimulateAndWriteRecording)
    ->ArgName("location")
    ->Arg(1)  // 3+3 lanes, 2300 veh/h per direction
    ->Arg(2)  // 2+2 lanes, 1700 veh/h per direction
    ->Unit(benchmark::kSecond)
    ->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
