#include "core/model/small_gemm.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <tuple>
#include <vector>

#include "core/random.hpp"

namespace lanecast::core {
namespace {

TEST(SmallGemm, FitsOnlyNarrowProductsOfWholeRowBlocks) {
  if (!small_gemm_fits(16, 1)) GTEST_SKIP() << "this CPU has no AVX-512";
  EXPECT_TRUE(small_gemm_fits(512, kSmallGemmMaxCols));
  EXPECT_FALSE(small_gemm_fits(512, kSmallGemmMaxCols + 1));
  EXPECT_FALSE(small_gemm_fits(512, 0));
  EXPECT_FALSE(small_gemm_fits(24, 1));
  EXPECT_FALSE(small_gemm_fits(0, 1));
}

// The specification: a naive triple loop in double, on every column count the kernel takes, row
// counts that leave partial bands, and leading dimensions larger than the matrices.
TEST(SmallGemm, PacksPanelsOfUpTo64RowsColumnByColumn) {
  constexpr std::ptrdiff_t kRows = 80;  // one panel of 64 rows, one of 16
  constexpr std::ptrdiff_t kCols = 3;
  constexpr std::ptrdiff_t kLda = 83;
  std::vector<float> a(static_cast<std::size_t>(kLda * kCols));
  for (std::size_t i = 0; i < a.size(); ++i) a[i] = static_cast<float>(i);
  const PanelMatrix p = pack_panels(a.data(), kRows, kCols, kLda);
  ASSERT_EQ(p.data.size(), static_cast<std::size_t>(kRows * kCols));
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(p.data.data()) % 64, 0U);
  auto at = [&](std::ptrdiff_t r, std::ptrdiff_t c) {
    return a[static_cast<std::size_t>(r + c * kLda)];
  };
  EXPECT_EQ(p.data[0], at(0, 0));
  EXPECT_EQ(p.data[63], at(63, 0));
  EXPECT_EQ(p.data[64], at(0, 1));       // the first panel's next column
  EXPECT_EQ(p.data[3 * 64], at(64, 0));  // the second panel starts after all of the first's
  EXPECT_EQ(p.data[3 * 64 + 16], at(64, 1));
  EXPECT_EQ(p.data.back(), at(79, 2));
}

TEST(SmallGemm, MatchesANaiveProduct) {
  if (!small_gemm_fits(16, 1)) GTEST_SKIP() << "this CPU has no AVX-512";
  Rng rng(11);
  for (const auto& [m, k, extra_ld] : {std::tuple{16, 1, 0},
                                       {32, 24, 0},
                                       {48, 7, 3},
                                       {112, 128, 0},
                                       {512, 128, 0},
                                       {512, 24, 5},
                                       {272, 33, 1}}) {
    for (std::ptrdiff_t n = 1; n <= kSmallGemmMaxCols; ++n) {
      const std::ptrdiff_t lda = m + extra_ld;
      const std::ptrdiff_t ldb = k + extra_ld;
      const std::ptrdiff_t ldc = m + 2 * extra_ld;
      std::vector<float> a(static_cast<std::size_t>(lda * k));
      std::vector<float> b(static_cast<std::size_t>(ldb * n));
      std::vector<float> c(static_cast<std::size_t>(ldc * n));
      for (float& v : a) v = static_cast<float>(rng.normal());
      for (float& v : b) v = static_cast<float>(rng.normal());
      for (float& v : c) v = static_cast<float>(rng.normal());
      const std::vector<float> c0 = c;
      small_gemm_accumulate(a.data(), m, k, lda, b.data(), ldb, n, c.data(), ldc);
      // The panel layout sums the same products in the same order: equal bit for bit.
      std::vector<float> c_panels = c0;
      small_gemm_accumulate(pack_panels(a.data(), m, k, lda), b.data(), ldb, n, c_panels.data(),
                            ldc);
      ASSERT_EQ(c_panels, c) << m << "x" << k << " times " << k << "x" << n << ", panels";
      for (std::ptrdiff_t col = 0; col < n; ++col) {
        for (std::ptrdiff_t row = 0; row < ldc; ++row) {
          const auto at = static_cast<std::size_t>(row + col * ldc);
          if (row >= m) {  // outside the product: untouched
            ASSERT_EQ(c[at], c0[at]);
            continue;
          }
          auto want = static_cast<double>(c0[at]);
          for (std::ptrdiff_t i = 0; i < k; ++i) {
            want += static_cast<double>(a[static_cast<std::size_t>(row + i * lda)]) *
                    static_cast<double>(b[static_cast<std::size_t>(i + col * ldb)]);
          }
          ASSERT_NEAR(c[at], want, 1e-5 * (1.0 + std::sqrt(static_cast<double>(k))))
              << m << "x" << k << " times " << k << "x" << n << ", row " << row << " col " << col;
        }
      }
    }
  }
}

}  // namespace
}  // namespace lanecast::core
