#include "core/model/small_gemm.hpp"

#include <immintrin.h>

#include <algorithm>
#include <array>
#include <cassert>
#include <type_traits>

#include "core/model/kernel_attributes.hpp"

namespace lanecast::core {

namespace {

bool avx512_supported() {
  static const bool supported = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f") != 0;
  }();
  return supported;
}

// One tile: R x 16 rows x NC columns of C, accumulated over all of K in registers. A is read
// column by column (R x 16 contiguous floats each), every value of B broadcast once per column.
template <std::size_t R, std::size_t NC>
__attribute__((target("avx512f") LANECAST_UNROLL_LOOPS)) void tile(
    const float* a, std::ptrdiff_t k_count, std::ptrdiff_t lda, const float* b, std::ptrdiff_t ldb,
    float* c, std::ptrdiff_t ldc) {
  __m512 acc[R][NC];
#pragma GCC unroll 16
  for (std::size_t i = 0; i < R; ++i) {
#pragma GCC unroll 8
    for (std::size_t j = 0; j < NC; ++j) acc[i][j] = _mm512_setzero_ps();
  }
  for (std::ptrdiff_t k = 0; k < k_count; ++k) {
    const float* a_col = a + k * lda;
    __m512 av[R];
#pragma GCC unroll 16
    for (std::size_t i = 0; i < R; ++i)
      av[i] = _mm512_loadu_ps(a_col + static_cast<std::ptrdiff_t>(i) * 16);
#pragma GCC unroll 8
    for (std::size_t j = 0; j < NC; ++j) {
      const __m512 bv = _mm512_set1_ps(b[k + static_cast<std::ptrdiff_t>(j) * ldb]);
#pragma GCC unroll 16
      for (std::size_t i = 0; i < R; ++i) acc[i][j] = _mm512_fmadd_ps(av[i], bv, acc[i][j]);
    }
  }
#pragma GCC unroll 8
  for (std::size_t j = 0; j < NC; ++j) {
#pragma GCC unroll 16
    for (std::size_t i = 0; i < R; ++i) {
      float* dst = c + static_cast<std::ptrdiff_t>(j) * ldc + static_cast<std::ptrdiff_t>(i) * 16;
      _mm512_storeu_ps(dst, _mm512_add_ps(_mm512_loadu_ps(dst), acc[i][j]));
    }
  }
}

// Every row of C for NC columns: bands of R x 16 rows, then single blocks of 16 for the rest.
// R x NC accumulators stay within the 32 vector registers with room for A's values.
template <std::size_t R, std::size_t NC>
void columns(const float* a, std::ptrdiff_t m, std::ptrdiff_t k, std::ptrdiff_t lda, const float* b,
             std::ptrdiff_t ldb, float* c, std::ptrdiff_t ldc) {
  constexpr auto band = static_cast<std::ptrdiff_t>(R * 16);
  std::ptrdiff_t row = 0;
  for (; row + band <= m; row += band) tile<R, NC>(a + row, k, lda, b, ldb, c + row, ldc);
  for (; row < m; row += 16) tile<1, NC>(a + row, k, lda, b, ldb, c + row, ldc);
}

// The same product over a panel-packed A: each panel is its own column-major block of `height` rows
// (a multiple of 16, at most kPanelRows), read with the tile of that height.
template <std::size_t NC>
void panel_columns(const PanelMatrix& a, const float* b, std::ptrdiff_t ldb, float* c,
                   std::ptrdiff_t ldc) {
  static_assert(kPanelRows == 64, "one tile per panel height below");
  for (std::ptrdiff_t row = 0; row < a.rows; row += kPanelRows) {
    const std::ptrdiff_t height = std::min(kPanelRows, a.rows - row);
    const float* panel = a.data.data() + row * a.cols;
    switch (height / 16) {
      case 4:
        tile<4, NC>(panel, a.cols, height, b, ldb, c + row, ldc);
        break;
      case 3:
        tile<3, NC>(panel, a.cols, height, b, ldb, c + row, ldc);
        break;
      case 2:
        tile<2, NC>(panel, a.cols, height, b, ldb, c + row, ldc);
        break;
      default:
        tile<1, NC>(panel, a.cols, height, b, ldb, c + row, ldc);
        break;
    }
  }
}

// Calls f(std::integral_constant<std::size_t, width>, first column) for the columns of C in groups
// of up to six, each one pass over A (a window's five frames at batch 1 take one). Both layouts
// group alike, so that they sum in the same order.
template <typename F>
void in_column_groups(std::ptrdiff_t n, F&& f) {
  for (std::ptrdiff_t col = 0; col < n;) {
    const std::ptrdiff_t width = std::min<std::ptrdiff_t>(n - col, 6);
    switch (width) {
      case 6:
        f(std::integral_constant<std::size_t, 6>{}, col);
        break;
      case 5:
        f(std::integral_constant<std::size_t, 5>{}, col);
        break;
      case 4:
        f(std::integral_constant<std::size_t, 4>{}, col);
        break;
      case 3:
        f(std::integral_constant<std::size_t, 3>{}, col);
        break;
      case 2:
        f(std::integral_constant<std::size_t, 2>{}, col);
        break;
      default:
        f(std::integral_constant<std::size_t, 1>{}, col);
        break;
    }
    col += width;
  }
}

// On a column-major A, the row blocks R per band for each group width NC (see columns()).
constexpr std::array<std::size_t, 7> kColumnMajorBandBlocks = {0, 16, 8, 6, 4, 4, 3};

}  // namespace

bool small_gemm_fits(std::ptrdiff_t rows, std::ptrdiff_t cols) {
  return avx512_supported() && rows > 0 && rows % 16 == 0 && cols >= 1 && cols <= kSmallGemmMaxCols;
}

void small_gemm_accumulate(const float* a, std::ptrdiff_t m, std::ptrdiff_t k, std::ptrdiff_t lda,
                           const float* b, std::ptrdiff_t ldb, std::ptrdiff_t n, float* c,
                           std::ptrdiff_t ldc) {
  assert(small_gemm_fits(m, n));
  in_column_groups(n, [&](auto width, std::ptrdiff_t col) {
    constexpr std::size_t nc = decltype(width)::value;
    columns<kColumnMajorBandBlocks[nc], nc>(a, m, k, lda, b + col * ldb, ldb, c + col * ldc, ldc);
  });
}

PanelMatrix pack_panels(const float* a, std::ptrdiff_t rows, std::ptrdiff_t cols,
                        std::ptrdiff_t lda) {
  assert(rows % 16 == 0 && cols >= 0 && lda >= rows);
  PanelMatrix p;
  p.rows = rows;
  p.cols = cols;
  p.data.resize(static_cast<std::size_t>(rows * cols));
  float* dst = p.data.data();
  for (std::ptrdiff_t row = 0; row < rows; row += kPanelRows) {
    const std::ptrdiff_t height = std::min(kPanelRows, rows - row);
    for (std::ptrdiff_t k = 0; k < cols; ++k) dst = std::copy_n(a + row + k * lda, height, dst);
  }
  return p;
}

void small_gemm_accumulate(const PanelMatrix& a, const float* b, std::ptrdiff_t ldb,
                           std::ptrdiff_t n, float* c, std::ptrdiff_t ldc) {
  assert(small_gemm_fits(a.rows, n));
  in_column_groups(n, [&](auto width, std::ptrdiff_t col) {
    panel_columns<decltype(width)::value>(a, b + col * ldb, ldb, c + col * ldc, ldc);
  });
}

}  // namespace lanecast::core
