#include "core/model/int8_gemm.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/model/lstm.hpp"
#include "core/model/model.hpp"
#include "core/random.hpp"
#include "tests/core/model/bias_store_check.hpp"
#include "tests/core/model/shipped_decisions.hpp"

namespace lanecast::core {
namespace {

TEST(Int8, WeightsRoundToTheNearestStepOfTheirRowsScale) {
  // Two rows of 16 (the kernel's block), five columns: padded to two quads.
  std::vector<float> a(16 * 5, 0.0F);
  for (int k = 0; k < 5; ++k)
    a[static_cast<std::size_t>(0 + k * 16)] = 0.5F * static_cast<float>(k) - 1.0F;
  a[1] = 2.54F;  // row 1 has one value: it becomes 127
  const Int8PackedMatrix p = pack_int8(a.data(), 16, 5, 16);
  EXPECT_EQ(p.col_quads, 2);
  EXPECT_FLOAT_EQ(p.row_scales[0], 1.0F / 127.0F);  // row 0's largest magnitude is 1
  EXPECT_FLOAT_EQ(p.row_scales[1], 2.54F / 127.0F);
  EXPECT_EQ(p.row_scales[2], 1.0F);  // a row of zeros
  // Row 0 in quad 0 is -1, -0.5, 0, 0.5 -> -127, -64 (63.5 to even), 0, 64; quad 1: 1, pad 0.
  EXPECT_EQ(p.data[0], -127);
  EXPECT_EQ(p.data[1], -64);
  EXPECT_EQ(p.data[2], 0);
  EXPECT_EQ(p.data[3], 64);
  EXPECT_EQ(p.data[4], 127);  // row 1, column 0
  EXPECT_EQ(p.data[64], 127);
  EXPECT_EQ(p.data[65], 0);
}

TEST(Int8, ColumnsBecomeBytesOfTheirLargestValue) {
  // Columns of 21 values (a vector's 16 and a tail of 5), padded to 24 bytes.
  const std::ptrdiff_t k = 21;
  std::vector<float> x(static_cast<std::size_t>(k * 4), 0.0F);
  for (std::ptrdiff_t i = 0; i < k; ++i)
    x[static_cast<std::size_t>(i)] = static_cast<float>(i) * 0.1F;
  x[static_cast<std::size_t>(k + 3)] = -1.0F;  // negative: reads as 0
  x[static_cast<std::size_t>(k + 4)] = std::numeric_limits<float>::quiet_NaN();
  x[static_cast<std::size_t>(k + 20)] = 5.1F;  // the largest, in the tail
  // column 2 is all zeros; column 3 has only a NaN
  x[static_cast<std::size_t>(3 * k + 7)] = std::numeric_limits<float>::quiet_NaN();
  std::vector<std::uint8_t> q(24 * 4, 99);
  std::vector<float> scales(4);
  columns_to_u8(x.data(), k, 4, k, q.data(), 24, scales.data());
  EXPECT_FLOAT_EQ(scales[0], 2.0F / 255.0F);
  EXPECT_EQ(q[20], 255);
  EXPECT_EQ(q[0], 0);
  EXPECT_EQ(q[10], static_cast<std::uint8_t>(std::nearbyint(1.0F * (255.0F / 2.0F))));
  EXPECT_EQ(q[21], 0);  // padding
  EXPECT_EQ(q[23], 0);
  EXPECT_FLOAT_EQ(scales[1], 5.1F / 255.0F);
  EXPECT_EQ(q[24 + 3], 0);
  EXPECT_EQ(q[24 + 4], 0);
  EXPECT_EQ(q[24 + 20], 255);
  EXPECT_EQ(scales[2], 0.0F);
  EXPECT_EQ(scales[3], 0.0F);
  for (std::size_t i = 48; i < 96; ++i) EXPECT_EQ(q[i], 0) << i;
}

// The spec: the exact integer product of the quantised values, scaled by the row's and the
// column's scales.
TEST(Int8, GemmMatchesANaiveProductOfTheQuantisedValues) {
  if (!int8_gemm_supported()) GTEST_SKIP() << "this CPU has no AVX512-VNNI";
  Rng rng(5);
  for (const auto& [m, k, n] :
       {std::tuple{16, 1, 1}, {64, 24, 7}, {512, 128, 13}, {48, 33, 6}, {32, 5, 300}}) {
    std::vector<float> a(static_cast<std::size_t>(m * k));
    std::vector<float> x(static_cast<std::size_t>(k * n));
    std::vector<float> c(static_cast<std::size_t>(m * n));
    for (float& v : a) v = static_cast<float>(rng.normal());
    for (float& v : x) v = static_cast<float>(std::max(0.0, 2.0 * rng.normal()));
    for (float& v : c) v = static_cast<float>(rng.normal());
    const std::vector<float> c0 = c;
    const Int8PackedMatrix packed = pack_int8(a.data(), m, k, m);
    const std::ptrdiff_t ldb = (k + 3) / 4 * 4;
    std::vector<std::uint8_t> b(static_cast<std::size_t>(ldb * n));
    std::vector<float> scales(static_cast<std::size_t>(n));
    columns_to_u8(x.data(), k, n, k, b.data(), ldb, scales.data());
    gemm_int8_accumulate(packed, b.data(), ldb, scales.data(), n, c.data(), m);
    // The packed layout: row r of block r / 16, column i in quad i / 4.
    auto weight = [&](int row, int i) {
      const std::ptrdiff_t at =
          ((row / 16) * packed.col_quads + i / 4) * 64 + (row % 16) * 4 + i % 4;
      return static_cast<std::int64_t>(packed.data[static_cast<std::size_t>(at)]);
    };
    for (int col = 0; col < n; ++col) {
      for (int row = 0; row < m; ++row) {
        std::int64_t sum = 0;
        for (int i = 0; i < k; ++i)
          sum += weight(row, i) * b[static_cast<std::size_t>(i + col * ldb)];
        const double want =
            static_cast<double>(c0[static_cast<std::size_t>(row + col * m)]) +
            static_cast<double>(sum) *
                static_cast<double>(packed.row_scales[static_cast<std::size_t>(row)]) *
                static_cast<double>(scales[static_cast<std::size_t>(col)]);
        ASSERT_NEAR(c[static_cast<std::size_t>(row + col * m)], want, 1e-4 * (1.0 + std::abs(want)))
            << m << "x" << k << "x" << n << " at " << row << "," << col;
      }
    }
    // And the quantised values themselves are within half a step of the originals.
    for (int row = 0; row < m; ++row) {
      for (int i = 0; i < k; ++i) {
        const float step = packed.row_scales[static_cast<std::size_t>(row)];
        ASSERT_NEAR(static_cast<float>(weight(row, i)) * step,
                    a[static_cast<std::size_t>(row + i * m)], 0.5F * step * (1.0F + 1e-5F));
      }
    }
  }
}

// Onto a bias: C's contents are not read, and the result is the bias filled into C then
// accumulated, bit for bit.
TEST(Int8, GemmOntoABiasIsTheFilledProductBitForBit) {
  if (!int8_gemm_supported()) GTEST_SKIP() << "this CPU has no AVX512-VNNI";
  Rng rng(9);
  for (const ProductShape& shape : kBiasStoreShapes) {
    const int m = shape.m;
    const int k = shape.k;
    const int n = shape.n;
    const ProductOperands ops = random_operands(shape, rng, /*nonnegative=*/true);
    const Int8PackedMatrix packed = pack_int8(ops.a.data(), m, k, m);
    const std::ptrdiff_t ldb = (k + 3) / 4 * 4;
    std::vector<std::uint8_t> b(static_cast<std::size_t>(ldb * n));
    std::vector<float> scales(static_cast<std::size_t>(n));
    columns_to_u8(ops.x.data(), k, n, k, b.data(), ldb, scales.data());
    expect_bias_store_equals_filled(m, n, rng, [&](float* c, const float* bias) {
      gemm_int8_accumulate(packed, b.data(), ldb, scales.data(), n, c, m, bias);
    });
  }
}

TEST(Int8, LstmForwardStaysWithinTwoHundredthsOfFp32) {
  if (!int8_gemm_supported()) GTEST_SKIP() << "this CPU has no AVX512-VNNI";
  const LstmNetwork net =
      random_network(24, 128, 2, 32, Activation::kRelu, OutputKind::kBinary, 17);
  const std::optional<LstmInt8Weights> packed = pack_for_int8(net);
  ASSERT_TRUE(packed.has_value());
  Rng rng(2);
  float worst = 0.0F;
  for (Eigen::Index batch : {1, 5, 64, 257}) {
    std::vector<float> windows(static_cast<std::size_t>(batch * 5 * 24));
    for (float& v : windows) v = static_cast<float>(rng.normal());
    std::vector<float> fp32(static_cast<std::size_t>(batch));
    std::vector<float> int8(static_cast<std::size_t>(batch));
    LstmWorkspace ws;
    lstm_forward(net, 5, windows.data(), batch, ws, fp32.data());
    lstm_forward_int8(net, *packed, 5, windows.data(), batch, ws, int8.data(), 0.0F);
    for (std::size_t i = 0; i < fp32.size(); ++i) {
      worst = std::max(worst, std::abs(int8[i] - fp32[i]));
      EXPECT_NEAR(int8[i], fp32[i], 2e-2) << batch;
    }
  }
  std::printf("INT8 vs FP32, random ReLU network: max difference %.1e\n",
              static_cast<double>(worst));
}

// Without AVX512-BF16 the first layer's input projection runs in FP32; the rest is the same.
TEST(Int8, TheFirstLayerInFp32GivesNearlyTheSameOutputs) {
  if (!int8_gemm_supported()) GTEST_SKIP() << "this CPU has no AVX512-VNNI";
  const LstmNetwork net =
      random_network(24, 128, 2, 32, Activation::kRelu, OutputKind::kThreeClass, 9);
  std::optional<LstmInt8Weights> packed = pack_for_int8(net);
  ASSERT_TRUE(packed.has_value());
  LstmInt8Weights fp32_first = *packed;
  fp32_first.w_ih_first.reset();
  Rng rng(6);
  const Eigen::Index batch = 40;
  std::vector<float> windows(static_cast<std::size_t>(batch * 5 * 24));
  for (float& v : windows) v = static_cast<float>(rng.normal());
  std::vector<float> fp32(static_cast<std::size_t>(batch * 3));
  std::vector<float> a(fp32.size()), b(fp32.size());
  LstmWorkspace ws;
  lstm_forward(net, 5, windows.data(), batch, ws, fp32.data());
  lstm_forward_int8(net, *packed, 5, windows.data(), batch, ws, a.data(), 0.0F);
  lstm_forward_int8(net, fp32_first, 5, windows.data(), batch, ws, b.data(), 0.0F);
  for (std::size_t i = 0; i < fp32.size(); ++i) {
    EXPECT_NEAR(a[i], fp32[i], 2e-2) << i;
    EXPECT_NEAR(b[i], fp32[i], 2e-2) << i;
  }
}

TEST(Int8, PackingRefusesNetworksTheKernelCannotTake) {
  const LstmNetwork tanh = random_network(24, 16, 2, 8, Activation::kTanh, OutputKind::kBinary, 1);
  EXPECT_FALSE(pack_for_int8(tanh).has_value());  // tanh cells output negative values
  const LstmNetwork odd = random_network(6, 6, 2, 8, Activation::kRelu, OutputKind::kBinary, 1);
  EXPECT_FALSE(pack_for_int8(odd).has_value());  // 4H = 24 is not a multiple of 16
  // And each refusal says why (lanecastd logs it when it serves a model in FP32 instead).
  const LstmNetwork relu = random_network(24, 16, 2, 8, Activation::kRelu, OutputKind::kBinary, 1);
  if (!int8_gemm_supported()) {
    EXPECT_EQ(int8_unavailable_reason(relu), "this CPU has no AVX512-VNNI");
    return;
  }
  EXPECT_EQ(int8_unavailable_reason(relu), "");
  EXPECT_TRUE(pack_for_int8(relu).has_value());
  EXPECT_NE(int8_unavailable_reason(tanh).find("tanh"), std::string::npos)
      << int8_unavailable_reason(tanh);
  EXPECT_NE(int8_unavailable_reason(odd).find("24 gate rows are not a multiple of 16"),
            std::string::npos)
      << int8_unavailable_reason(odd);
}

TEST(Int8, KeepsTheShippedModelsDecisions) {
  if (!int8_gemm_supported()) GTEST_SKIP() << "this CPU has no AVX512-VNNI";
  testing::expect_shipped_decisions_kept(
      "INT8", kInt8RefineBand,
      [](const Model& model, const float* windows, Eigen::Index n, LstmWorkspace& ws, float* out,
         float band, Eigen::Index* recomputed) {
        return model.predict_int8(windows, n, ws, out, band, recomputed);
      });
}

}  // namespace
}  // namespace lanecast::core
