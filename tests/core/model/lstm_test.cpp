#include "core/model/lstm.hpp"

#include <gtest/gtest.h>

#include <optional>

#include "core/random.hpp"
#include "tests/core/model/naive_lstm.hpp"

namespace lanecast::core {
namespace {

std::vector<float> random_windows(Eigen::Index batch, Eigen::Index frames, Eigen::Index features,
                                  std::uint64_t seed, double scale = 1.5) {
  Rng rng(seed);
  std::vector<float> w(static_cast<std::size_t>(batch * frames * features));
  for (float& v : w) v = static_cast<float>(rng.normal() * scale);
  return w;
}

struct Case {
  Activation activation;
  OutputKind output;
};

class LstmForward : public ::testing::TestWithParam<Case> {};

TEST_P(LstmForward, MatchesTheNaiveReferenceForBatchesOneTo300) {
  const Case c = GetParam();
  constexpr Eigen::Index kFrames = 5;
  constexpr Eigen::Index kInputs = 24;
  const LstmNetwork net = random_network(kInputs, 32, 2, 16, c.activation, c.output, 11);
  ASSERT_TRUE(net.validate().is_ok());
  const std::optional<LstmPanels> panels = pack_for_small_batches(net);
  LstmWorkspace ws;
  const Eigen::Index k = net.num_outputs();
  for (Eigen::Index batch : {1, 2, 3, 7, 16, 31, 64, 129, 256, 300}) {
    const std::vector<float> windows =
        random_windows(batch, kFrames, kInputs, 100 + static_cast<std::uint64_t>(batch));
    std::vector<float> out(static_cast<std::size_t>(batch * k));
    std::vector<float> out_panels(out.size());
    lstm_forward(net, kFrames, windows.data(), batch, ws, out.data());
    lstm_forward(net, kFrames, windows.data(), batch, ws, out_panels.data(),
                 panels ? &*panels : nullptr);
    for (Eigen::Index b = 0; b < batch; ++b) {
      const std::vector<double> want =
          testing::naive_forward(net, kFrames, windows.data() + b * kFrames * kInputs);
      for (Eigen::Index j = 0; j < k; ++j) {
        const auto at = static_cast<std::size_t>(b * k + j);
        ASSERT_NEAR(out[at], want[static_cast<std::size_t>(j)], 1e-5)
            << "batch " << batch << " window " << b << " output " << j;
        ASSERT_NEAR(out_panels[at], want[static_cast<std::size_t>(j)], 1e-5)
            << "panels, batch " << batch << " window " << b << " output " << j;
      }
    }
  }
}

TEST_P(LstmForward, SingleCallsEqualOneBatchCall) {
  const Case c = GetParam();
  const LstmNetwork net = random_network(6, 16, 2, 8, c.activation, c.output, 5);
  constexpr Eigen::Index kFrames = 7;
  constexpr Eigen::Index kBatch = 40;
  const std::vector<float> windows = random_windows(kBatch, kFrames, 6, 9);
  const Eigen::Index k = net.num_outputs();
  std::vector<float> batched(static_cast<std::size_t>(kBatch * k));
  LstmWorkspace ws;
  lstm_forward(net, kFrames, windows.data(), kBatch, ws, batched.data());
  for (Eigen::Index b = 0; b < kBatch; ++b) {
    std::vector<float> one(static_cast<std::size_t>(k));
    lstm_forward(net, kFrames, windows.data() + b * kFrames * 6, 1, ws, one.data());
    for (Eigen::Index j = 0; j < k; ++j) {
      EXPECT_NEAR(one[static_cast<std::size_t>(j)], batched[static_cast<std::size_t>(b * k + j)],
                  1e-6);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Activations, LstmForward,
                         ::testing::Values(Case{Activation::kTanh, OutputKind::kBinary},
                                           Case{Activation::kRelu, OutputKind::kBinary},
                                           Case{Activation::kTanh, OutputKind::kThreeClass},
                                           Case{Activation::kRelu, OutputKind::kThreeClass},
                                           Case{Activation::kTanh, OutputKind::kThreeClassTime}));

// A window's probabilities must not depend on where the caller's output buffer starts (Eigen's
// scalar and vector exp differ in the last bits, and an unaligned destination mixes them). Large
// inputs saturate the outputs, where the two differ most.
TEST(LstmForward, TheOutputDoesNotDependOnTheBuffersAlignment) {
  for (OutputKind kind : {OutputKind::kBinary, OutputKind::kThreeClass}) {
    const LstmNetwork net = random_network(6, 16, 2, 8, Activation::kRelu, kind, 11);
    constexpr Eigen::Index kFrames = 5;
    constexpr Eigen::Index kBatch = 37;
    std::vector<float> windows = random_windows(kBatch, kFrames, 6, 3);
    for (float& v : windows) v *= 40.0F;
    const auto size = static_cast<std::size_t>(kBatch * net.num_outputs());
    std::vector<float> buffer(size + 16);
    LstmWorkspace ws;
    lstm_forward(net, kFrames, windows.data(), kBatch, ws, buffer.data());
    const std::vector<float> first(buffer.begin(),
                                   buffer.begin() + static_cast<std::ptrdiff_t>(size));
    for (std::size_t offset = 1; offset < 16; ++offset) {
      lstm_forward(net, kFrames, windows.data(), kBatch, ws, buffer.data() + offset);
      for (std::size_t i = 0; i < size; ++i) {
        ASSERT_EQ(buffer[offset + i], first[i]) << "output " << i << " at offset " << offset;
      }
    }
  }
}

// The panel layout changes where the small-batch kernel reads the weights, not what it sums or in
// which order: the outputs are equal bit for bit, for layers whose 4H rows fill whole panels (128,
// 512), leave a shorter last one (80, 48) or fit in less than one (16).
TEST(LstmForward, ThePanelLayoutGivesTheSameOutputsBitForBit) {
  for (Eigen::Index units : {4, 12, 20, 32, 128}) {
    const LstmNetwork net =
        random_network(6, units, 2, 8, Activation::kTanh, OutputKind::kThreeClass, 17);
    const std::optional<LstmPanels> panels = pack_for_small_batches(net);
    if (!panels) GTEST_SKIP() << "this CPU has no AVX-512";
    for (Eigen::Index batch = 1; batch <= kSmallGemmMaxCols + 1; ++batch) {
      const std::vector<float> windows = random_windows(batch, 5, 6, 23);
      std::vector<float> plain(static_cast<std::size_t>(batch * 3));
      std::vector<float> packed(plain.size());
      LstmWorkspace ws;
      lstm_forward(net, 5, windows.data(), batch, ws, plain.data());
      lstm_forward(net, 5, windows.data(), batch, ws, packed.data(), &*panels);
      for (std::size_t i = 0; i < plain.size(); ++i) {
        ASSERT_EQ(packed[i], plain[i]) << units << " units, batch " << batch << ", output " << i;
      }
    }
  }
}

TEST(LstmForward, ThePapersCaccShapeMatchesTheReference) {
  const LstmNetwork net = random_network(24, 128, 2, 32, Activation::kRelu, OutputKind::kBinary, 3);
  const std::vector<float> windows = random_windows(20, 5, 24, 4);
  std::vector<float> out(20);
  LstmWorkspace ws;
  lstm_forward(net, 5, windows.data(), 20, ws, out.data());
  for (Eigen::Index b = 0; b < 20; ++b) {
    EXPECT_NEAR(out[static_cast<std::size_t>(b)],
                testing::naive_forward(net, 5, windows.data() + b * 120)[0], 1e-5);
  }
}

// 20 units are not whole AVX-512 vectors: the cell update takes the portable Eigen path (as every
// layer does on CPUs without AVX-512).
TEST(LstmForward, ThePortableCellPathMatchesTheReference) {
  for (Activation a : {Activation::kTanh, Activation::kRelu}) {
    const LstmNetwork net = random_network(6, 20, 2, 8, a, OutputKind::kThreeClass, 13);
    for (Eigen::Index batch : {1, 9, 40}) {
      const std::vector<float> windows = random_windows(batch, 4, 6, 21);
      std::vector<float> out(static_cast<std::size_t>(batch * 3));
      LstmWorkspace ws;
      lstm_forward(net, 4, windows.data(), batch, ws, out.data());
      for (Eigen::Index b = 0; b < batch; ++b) {
        const std::vector<double> want = testing::naive_forward(net, 4, windows.data() + b * 24);
        for (Eigen::Index j = 0; j < 3; ++j) {
          ASSERT_NEAR(out[static_cast<std::size_t>(b * 3 + j)], want[static_cast<std::size_t>(j)],
                      1e-5);
        }
      }
    }
  }
}

TEST(LstmForward, ExtremeButFiniteInputsGiveFiniteProbabilities) {
  for (Activation a : {Activation::kTanh, Activation::kRelu}) {
    const LstmNetwork net = random_network(4, 8, 2, 4, a, OutputKind::kThreeClass, 8);
    std::vector<float> windows = random_windows(6, 3, 4, 2, 1e30);
    windows[0] = 3.0e38F;
    windows[1] = -3.0e38F;
    std::vector<float> out(18);
    LstmWorkspace ws;
    lstm_forward(net, 3, windows.data(), 6, ws, out.data());
    for (float p : out) {
      EXPECT_TRUE(std::isfinite(p));
      EXPECT_GE(p, 0.0F);
      EXPECT_LE(p, 1.0F);
    }
  }
}

TEST(LstmNetwork, ValidateNamesTheBadShape) {
  LstmNetwork net = random_network(24, 16, 2, 8, Activation::kTanh, OutputKind::kBinary, 1);
  net.lstm[1].w_hh = Eigen::MatrixXf::Zero(64, 8);
  const Status s = net.validate();
  ASSERT_FALSE(s.is_ok());
  EXPECT_EQ(s.message(), "lstm[1].w_hh: expected 64x16, got 64x8");
  net = random_network(24, 16, 2, 8, Activation::kTanh, OutputKind::kBinary, 1);
  net.dense.bias(2) = std::numeric_limits<float>::infinity();
  EXPECT_EQ(net.validate().message(), "dense.bias: holds a non-finite number");
}

#ifdef EIGEN_RUNTIME_NO_MALLOC
TEST(LstmForward, AllocatesNothingWithAReservedWorkspace) {
  const LstmNetwork net = random_network(24, 128, 2, 32, Activation::kTanh, OutputKind::kBinary, 3);
  const std::optional<LstmPanels> panels = pack_for_small_batches(net);
  LstmWorkspace ws;
  ws.reserve(net, 5, 256);
  for (Eigen::Index batch : {1, 5, 17, 256}) {
    const std::vector<float> windows = random_windows(batch, 5, 24, 4);
    std::vector<float> out(static_cast<std::size_t>(batch));
    Eigen::internal::set_is_malloc_allowed(false);
    lstm_forward(net, 5, windows.data(), batch, ws, out.data());
    lstm_forward(net, 5, windows.data(), batch, ws, out.data(), panels ? &*panels : nullptr);
    Eigen::internal::set_is_malloc_allowed(true);
  }
}
#endif

}  // namespace
}  // namespace lanecast::core
