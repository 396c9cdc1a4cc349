// Batched LSTM inference: the CACC model (24 inputs, 5 frames, 2 x 128 LSTM, dense 32).
#include <benchmark/benchmark.h>

#include <optional>
#include <vector>

#include "core/model/lstm.hpp"
#include "core/random.hpp"

namespace {

using lanecast::core::Activation;
using lanecast::core::LstmNetwork;
using lanecast::core::LstmWorkspace;
using lanecast::core::OutputKind;

constexpr Eigen::Index kFrames = 5;
constexpr Eigen::Index kInputs = 24;

// FP32, or the BF16 path when `bf16` (skipped where the CPU lacks AVX512-BF16).
void lstm_forward_bench(benchmark::State& state, bool bf16) {
  const Eigen::Index batch = state.range(0);
  const Eigen::Index units = state.range(1);
  const LstmNetwork net = lanecast::core::random_network(kInputs, units, 2, 32, Activation::kTanh,
                                                         OutputKind::kBinary, 7);
  const auto packed = bf16 ? lanecast::core::pack_for_bf16(net) : std::nullopt;
  if (bf16 && !packed) {
    state.SkipWithError("this CPU has no AVX512-BF16");
    return;
  }
  lanecast::core::Rng rng(3);
  std::vector<float> windows(static_cast<std::size_t>(batch * kFrames * kInputs));
  for (float& v : windows) v = static_cast<float>(rng.normal());
  std::vector<float> out(static_cast<std::size_t>(batch));
  LstmWorkspace ws;
  ws.reserve(net, kFrames, batch);
  for (auto _ : state) {
    if (packed) {
      lanecast::core::lstm_forward_bf16(net, *packed, kFrames, windows.data(), batch, ws,
                                        out.data());
    } else {
      lanecast::core::lstm_forward(net, kFrames, windows.data(), batch, ws, out.data());
    }
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * batch);
  state.counters["us_per_window"] = benchmark::Counter(
      static_cast<double>(batch) * 1e-6,
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

void BM_LstmForwardFp32(benchmark::State& state) { lstm_forward_bench(state, false); }
void BM_LstmForwardBf16(benchmark::State& state) { lstm_forward_bench(state, true); }

BENCHMARK(BM_LstmForwardFp32)
    ->ArgNames({"batch", "units"})
    ->Args({1, 128})
    ->Args({32, 128})
    ->Args({256, 128})
    ->Args({256, 64})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_LstmForwardBf16)
    ->ArgNames({"batch", "units"})
    ->Args({1, 128})
    ->Args({32, 128})
    ->Args({256, 128})
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
