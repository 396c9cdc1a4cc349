// Training throughput: one RMSprop step of the CACC model (24 inputs, 5 frames, 2 x 128 LSTM,
// dense 32) on a batch of 32 windows, forward + backward (~6.3 MFLOP per window). The training
// issue's goal is >= 10,000 windows/s on one core.
#include <benchmark/benchmark.h>

#include "core/random.hpp"
#include "core/train/trainer.hpp"

namespace {

void BM_TrainStep(benchmark::State& state) {
  const Eigen::Index batch = state.range(0);
  lanecast::core::TrainOptions o;
  o.activation = lanecast::core::Activation::kRelu;
  lanecast::core::Rng rng(1);
  const lanecast::core::LstmNetwork net = lanecast::core::initial_network(24, o, rng);
  std::vector<float> windows(static_cast<std::size_t>(batch * 5 * 24));
  for (float& v : windows) v = static_cast<float>(rng.normal());
  std::vector<int> classes(static_cast<std::size_t>(batch));
  for (std::size_t i = 0; i < classes.size(); ++i) classes[i] = static_cast<int>(i % 2);
  lanecast::core::use_one_blas_thread();  // one core, as training runs it
  auto scratch = lanecast::core::make_train_scratch();
  lanecast::core::LstmNetwork grads;
  for (auto _ : state) {
    const double loss = lanecast::core::loss_and_gradients(net, 5, windows.data(), classes.data(),
                                                           batch, 0.2, &rng, &grads, *scratch);
    benchmark::DoNotOptimize(loss);
  }
  state.SetItemsProcessed(state.iterations() * batch);
}
BENCHMARK(BM_TrainStep)
    ->ArgName("batch")
    ->Arg(16)
    ->Arg(32)
    ->Arg(256)
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
