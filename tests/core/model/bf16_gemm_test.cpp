#include "core/model/bf16_gemm.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/model/lstm.hpp"
#include "core/random.hpp"
#include "tests/core/model/bias_store_check.hpp"
#include "tests/core/model/naive_lstm.hpp"
#include "tests/core/model/shipped_decisions.hpp"

namespace lanecast::core {
namespace {

TEST(Bf16, RoundsToNearestEven) {
  EXPECT_EQ(from_bf16(to_bf16(1.0F)), 1.0F);
  EXPECT_EQ(from_bf16(to_bf16(-2.5F)), -2.5F);
  // 1 + 2^-8 is halfway between two BF16 values: ties go to the even one (1.0).
  EXPECT_EQ(from_bf16(to_bf16(1.0F + 0x1.0p-8F)), 1.0F);
  EXPECT_EQ(from_bf16(to_bf16(1.0F + 0x1.8p-8F)), 1.0F + 0x1.0p-7F);
  EXPECT_TRUE(std::isnan(from_bf16(to_bf16(std::numeric_limits<float>::quiet_NaN()))));
  EXPECT_NEAR(from_bf16(to_bf16(3.14159F)), 3.14159F, 3.14159F / 128.0F);
}

TEST(Bf16, GemmMatchesANaiveProductOfTheRoundedValues) {
  if (!bf16_gemm_supported()) GTEST_SKIP() << "this CPU has no AVX512-BF16";
  Rng rng(5);
  for (const auto& [m, k, n] :
       {std::tuple{16, 1, 1}, {64, 24, 7}, {512, 128, 13}, {48, 33, 6}, {32, 5, 300}}) {
    std::vector<float> a(static_cast<std::size_t>(m * k));
    std::vector<float> x(static_cast<std::size_t>(k * n));
    std::vector<float> c(static_cast<std::size_t>(m * n));
    for (float& v : a) v = static_cast<float>(rng.normal());
    for (float& v : x) v = static_cast<float>(rng.normal());
    for (float& v : c) v = static_cast<float>(rng.normal());
    const std::vector<float> c0 = c;
    const Bf16PackedMatrix packed = pack_bf16(a.data(), m, k, m);
    const std::ptrdiff_t ldb = (k + 1) / 2 * 2;
    std::vector<std::uint16_t> b(static_cast<std::size_t>(ldb * n));
    columns_to_bf16(x.data(), k, n, k, b.data(), ldb);
    gemm_bf16_accumulate(packed, b.data(), ldb, n, c.data(), m);
    for (int col = 0; col < n; ++col) {
      for (int row = 0; row < m; ++row) {
        auto want = static_cast<double>(c0[static_cast<std::size_t>(row + col * m)]);
        for (int i = 0; i < k; ++i) {
          want +=
              static_cast<double>(from_bf16(to_bf16(a[static_cast<std::size_t>(row + i * m)]))) *
              static_cast<double>(from_bf16(to_bf16(x[static_cast<std::size_t>(i + col * k)])));
        }
        ASSERT_NEAR(c[static_cast<std::size_t>(row + col * m)], want, 1e-4 * (1.0 + std::abs(want)))
            << m << "x" << k << "x" << n << " at " << row << "," << col;
      }
    }
  }
}

// Onto a bias: C's contents are not read, and the result is the bias filled into C then
// accumulated, bit for bit.
TEST(Bf16, GemmOntoABiasIsTheFilledProductBitForBit) {
  if (!bf16_gemm_supported()) GTEST_SKIP() << "this CPU has no AVX512-BF16";
  Rng rng(9);
  for (const ProductShape& shape : kBiasStoreShapes) {
    const int m = shape.m;
    const int k = shape.k;
    const int n = shape.n;
    const ProductOperands ops = random_operands(shape, rng, /*nonnegative=*/false);
    const Bf16PackedMatrix packed = pack_bf16(ops.a.data(), m, k, m);
    const std::ptrdiff_t ldb = (k + 1) / 2 * 2;
    std::vector<std::uint16_t> b(static_cast<std::size_t>(ldb * n));
    columns_to_bf16(ops.x.data(), k, n, k, b.data(), ldb);
    expect_bias_store_equals_filled(m, n, rng, [&](float* c, const float* bias) {
      gemm_bf16_accumulate(packed, b.data(), ldb, n, c, m, bias);
    });
  }
}

TEST(Bf16, LstmForwardStaysWithinOneHundredthOfFp32) {
  if (!bf16_gemm_supported()) GTEST_SKIP() << "this CPU has no AVX512-BF16";
  for (Activation act : {Activation::kTanh, Activation::kRelu}) {
    const LstmNetwork net = random_network(24, 128, 2, 32, act, OutputKind::kBinary, 17);
    const std::optional<LstmBf16Weights> packed = pack_for_bf16(net);
    ASSERT_TRUE(packed.has_value());
    Rng rng(2);
    for (Eigen::Index batch : {1, 5, 64, 257}) {
      std::vector<float> windows(static_cast<std::size_t>(batch * 5 * 24));
      for (float& v : windows) v = static_cast<float>(rng.normal());
      std::vector<float> fp32(static_cast<std::size_t>(batch));
      std::vector<float> bf16(static_cast<std::size_t>(batch));
      LstmWorkspace ws;
      lstm_forward(net, 5, windows.data(), batch, ws, fp32.data());
      lstm_forward_bf16(net, *packed, 5, windows.data(), batch, ws, bf16.data(), 0.0F);
      for (std::size_t i = 0; i < fp32.size(); ++i) EXPECT_NEAR(bf16[i], fp32[i], 1e-2) << batch;
    }
  }
}

// A window with a class probability inside (band, 1 - band) is recomputed in FP32; the others
// keep their BF16 outputs untouched (a time output, not a probability, does not count). The band
// is set to the batch's median so that both kinds occur.
TEST(Bf16, RecomputesTheUncertainWindowsInFp32) {
  if (!bf16_gemm_supported()) GTEST_SKIP() << "this CPU has no AVX512-BF16";
  for (OutputKind kind :
       {OutputKind::kBinary, OutputKind::kThreeClass, OutputKind::kThreeClassTime}) {
    const LstmNetwork net = random_network(24, 128, 2, 32, Activation::kRelu, kind, 23);
    const std::optional<LstmBf16Weights> packed = pack_for_bf16(net);
    ASSERT_TRUE(packed.has_value());
    const Eigen::Index k = net.num_outputs();
    const Eigen::Index batch = 257;
    Rng rng(4);
    std::vector<float> windows(static_cast<std::size_t>(batch * 5 * 24));
    for (float& v : windows) v = static_cast<float>(3.0 * rng.normal());
    const auto size = static_cast<std::size_t>(batch * k);
    std::vector<float> fp32(size), raw(size), refined(size);
    LstmWorkspace ws;
    lstm_forward(net, 5, windows.data(), batch, ws, fp32.data());
    lstm_forward_bf16(net, *packed, 5, windows.data(), batch, ws, raw.data(), 0.0F);
    // A window's distance from certainty: its output closest to 1/2, as min(p, 1 - p).
    auto margin = [&](const std::vector<float>& p, Eigen::Index w) {
      float best = 0.0F;
      for (Eigen::Index c = 0; c < net.num_classes(); ++c) {
        const float v = p[static_cast<std::size_t>(w * k + c)];
        best = std::max(best, std::min(v, 1.0F - v));
      }
      return best;
    };
    std::vector<float> margins;
    for (Eigen::Index w = 0; w < batch; ++w) margins.push_back(margin(raw, w));
    std::nth_element(margins.begin(), margins.begin() + batch / 2, margins.end());
    const float band = margins[static_cast<std::size_t>(batch / 2)];
    ASSERT_GT(band, 0.0F);
    const Eigen::Index reported =
        lstm_forward_bf16(net, *packed, 5, windows.data(), batch, ws, refined.data(), band);
    Eigen::Index recomputed = 0;
    for (Eigen::Index w = 0; w < batch; ++w) {
      const bool uncertain = margin(raw, w) > band;
      recomputed += uncertain ? 1 : 0;
      for (Eigen::Index c = 0; c < k; ++c) {
        const auto i = static_cast<std::size_t>(w * k + c);
        if (uncertain) {
          EXPECT_NEAR(refined[i], fp32[i], 1e-5) << "window " << w;
        } else {
          EXPECT_EQ(refined[i], raw[i]) << "window " << w;
        }
      }
    }
    EXPECT_EQ(reported, recomputed);
    EXPECT_GT(recomputed, 0);
    EXPECT_LT(recomputed, batch);
  }
}

TEST(Bf16, PackingRefusesShapesTheKernelCannotTake) {
  const LstmNetwork odd = random_network(6, 6, 2, 8, Activation::kTanh, OutputKind::kBinary, 1);
  EXPECT_FALSE(pack_for_bf16(odd).has_value());  // 4H = 24 is not a multiple of 16
  const std::string reason = bf16_unavailable_reason(odd);
  EXPECT_NE(reason.find(bf16_gemm_supported() ? "24 gate rows are not a multiple of 16"
                                              : "this CPU has no AVX512-BF16"),
            std::string::npos)
      << reason;
  const LstmNetwork even = random_network(6, 8, 2, 8, Activation::kTanh, OutputKind::kBinary, 1);
  EXPECT_EQ(bf16_unavailable_reason(even).empty(), bf16_gemm_supported());
}

TEST(Bf16, KeepsTheShippedModelsDecisions) {
  if (!bf16_gemm_supported()) GTEST_SKIP() << "this CPU has no AVX512-BF16";
  testing::expect_shipped_decisions_kept(
      "BF16", kBf16RefineBand,
      [](const Model& model, const float* windows, Eigen::Index n, LstmWorkspace& ws, float* out,
         float band, Eigen::Index* recomputed) {
        return model.predict_bf16(windows, n, ws, out, band, recomputed);
      });
}

}  // namespace
}  // namespace lanecast::core
