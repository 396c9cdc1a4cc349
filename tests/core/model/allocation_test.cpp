// The LSTM hot path allocates nothing once its workspace is reserved, in the build that runs the
// tests (EIGEN_RUNTIME_NO_MALLOC, in lstm_test.cpp, sees only Eigen's own allocations, and only in
// Debug builds). This binary counts every allocation of the test's thread
// (tests/support/counting_allocator.hpp): Eigen, the standard library, OpenBLAS.
#include <gtest/gtest.h>

#include <cstddef>
#include <filesystem>
#include <limits>
#include <vector>

#include "core/model/lstm.hpp"
#include "core/model/model.hpp"
#include "core/random.hpp"

#include "tests/support/counting_allocator.hpp"

namespace lanecast::core {
namespace {

using lanecast::testing::allocations_of;

std::vector<float> random_windows(Eigen::Index batch, Eigen::Index floats, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<float> w(static_cast<std::size_t>(batch * floats));
  for (float& v : w) v = static_cast<float>(rng.normal() * 1.5);
  return w;
}

TEST(Allocations, TheCounterSeesEveryAllocation) {
  if (!lanecast::testing::kAllocationsCounted) GTEST_SKIP() << "a sanitizer owns the allocator";
  // The other tests would pass vacuously if the replacement were not in effect. (Through a
  // volatile pointer: a new-expression whose result goes unused may be elided.)
  static double* volatile kept = nullptr;
  EXPECT_EQ(allocations_of([] { kept = new double(1.0); }), 1U);
  delete kept;
  EXPECT_EQ(allocations_of([] {
              std::vector<float> v(100);
              kept = reinterpret_cast<double*>(v.data());
            }),
            1U);
  EXPECT_EQ(allocations_of([] {
              Eigen::MatrixXf m(4, 4);
              kept = reinterpret_cast<double*>(m.data());
            }),
            1U);
  kept = nullptr;
}

// Every path lstm_forward takes: the small-product kernel (batches 1-7) on column-major weights
// and on panels, the general product (larger batches), the BF16 path with its FP32 recomputation.
TEST(Allocations, LstmForwardAllocatesNothingWithAReservedWorkspace) {
  if (!lanecast::testing::kAllocationsCounted) GTEST_SKIP() << "a sanitizer owns the allocator";
  const LstmNetwork net = random_network(24, 128, 2, 32, Activation::kTanh, OutputKind::kBinary, 3);
  const std::optional<LstmPanels> panels = pack_for_small_batches(net);
  const std::optional<LstmBf16Weights> bf16 = pack_for_bf16(net);
  LstmWorkspace ws;
  ws.reserve(net, 5, 256);
  for (Eigen::Index batch : {1, 5, 17, 256}) {
    const std::vector<float> windows = random_windows(batch, 5 * 24, 4);
    std::vector<float> out(static_cast<std::size_t>(batch));
    // The first call of a process may set up the GEMM backend: once before counting.
    lstm_forward(net, 5, windows.data(), batch, ws, out.data());
    EXPECT_EQ(allocations_of([&] { lstm_forward(net, 5, windows.data(), batch, ws, out.data()); }),
              0U)
        << "batch " << batch;
    EXPECT_EQ(allocations_of([&] {
                lstm_forward(net, 5, windows.data(), batch, ws, out.data(),
                             panels ? &*panels : nullptr);
              }),
              0U)
        << "batch " << batch << ", panels";
    if (bf16) {
      // The smallest band recomputes every window whose output is not exactly 0 or 1: the FP32
      // recomputation runs on the whole batch (checked, so that the count covers it).
      Eigen::Index recomputed = 0;
      EXPECT_EQ(allocations_of([&] {
                  recomputed = lstm_forward_bf16(net, *bf16, 5, windows.data(), batch, ws,
                                                 out.data(), std::numeric_limits<float>::min(),
                                                 panels ? &*panels : nullptr);
                }),
                0U)
          << "batch " << batch << ", BF16";
      EXPECT_EQ(recomputed, batch);
    }
  }
}

TEST(Allocations, AShippedModelPredictsWithoutAllocating) {
  if (!lanecast::testing::kAllocationsCounted) GTEST_SKIP() << "a sanitizer owns the allocator";
  Result<std::shared_ptr<const Model>> model =
      load_model(std::filesystem::path(LANECAST_MODELS_DIR) / "cacc.json");
  ASSERT_TRUE(model) << model.status().message();
  const Model& m = **model;
  LstmWorkspace ws = m.make_workspace(64);
  for (Eigen::Index batch : {1, 6, 64}) {
    const std::vector<float> windows = random_windows(batch, m.spec().features_per_window(), 9);
    std::vector<float> out(static_cast<std::size_t>(batch * m.num_outputs()));
    m.predict(windows.data(), batch, ws, out.data());
    EXPECT_EQ(allocations_of([&] { m.predict(windows.data(), batch, ws, out.data()); }), 0U)
        << "batch " << batch;
    if (m.has_bf16()) {
      EXPECT_EQ(allocations_of([&] { m.predict_bf16(windows.data(), batch, ws, out.data()); }), 0U)
          << "batch " << batch << ", BF16";
    }
  }
}

}  // namespace
}  // namespace lanecast::core
