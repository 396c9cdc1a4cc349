#include "core/model/small_gemm.hpp"

#include <gtest/gtest.h>

#include <cmath>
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
