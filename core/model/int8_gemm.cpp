#include "core/model/int8_gemm.hpp"

// GCC 12 reports its own AVX-512 intrinsics (max, min, the INT32 -> FP32 conversion) as reading
// an uninitialised value once inlined, as in lstm_cell.cpp: they pass _mm512_undefined_ps() as the
// unused merge source. A false positive of GCC 12.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
#include <immintrin.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstring>

#include "core/model/kernel_attributes.hpp"

namespace lanecast::core {

bool int8_gemm_supported() {
  static const bool supported = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
           __builtin_cpu_supports("avx512vnni");
  }();
  return supported;
}

Int8PackedMatrix pack_int8(const float* a, std::ptrdiff_t rows, std::ptrdiff_t cols,
                           std::ptrdiff_t lda) {
  assert(rows % 16 == 0);
  Int8PackedMatrix p;
  p.rows = rows;
  p.cols = cols;
  p.col_quads = (cols + 3) / 4;
  p.data.assign(static_cast<std::size_t>(rows * p.col_quads * 4), 0);
  p.row_scales.assign(static_cast<std::size_t>(rows), 1.0F);
  for (std::ptrdiff_t r = 0; r < rows; ++r) {
    float largest = 0.0F;
    for (std::ptrdiff_t k = 0; k < cols; ++k) largest = std::max(largest, std::abs(a[r + k * lda]));
    if (largest > 0.0F) p.row_scales[static_cast<std::size_t>(r)] = largest / 127.0F;
  }
  for (std::ptrdiff_t block = 0; block < rows / 16; ++block) {
    for (std::ptrdiff_t kq = 0; kq < p.col_quads; ++kq) {
      std::int8_t* dst = p.data.data() + (block * p.col_quads + kq) * 64;
      for (std::ptrdiff_t r = 0; r < 16; ++r) {
        const std::ptrdiff_t row = block * 16 + r;
        const float inverse = 1.0F / p.row_scales[static_cast<std::size_t>(row)];
        for (std::ptrdiff_t j = 0; j < 4; ++j) {
          const std::ptrdiff_t k = 4 * kq + j;
          if (k >= cols) continue;
          const float q = std::clamp(std::nearbyint(a[row + k * lda] * inverse), -127.0F, 127.0F);
          dst[r * 4 + j] = static_cast<std::int8_t>(q);
        }
      }
    }
  }
  return p;
}

namespace {

// The scalar quantisation of column elements [from, k) with `inverse` = 1 / scale, zero-padding
// to ld_out. The vector code computes the same products and rounds the same way (to nearest even).
void column_tail_to_u8(const float* src, std::ptrdiff_t from, std::ptrdiff_t k,
                       std::ptrdiff_t ld_out, float inverse, std::uint8_t* dst) {
  std::ptrdiff_t i = from;
  for (; i < k; ++i) {
    const float v = src[i] >= 0.0F ? src[i] : 0.0F;  // NaN reads as 0
    const float q = std::nearbyint(v * inverse);
    dst[i] = static_cast<std::uint8_t>(q >= 0.0F ? std::min(q, 255.0F) : 0.0F);
  }
  for (; i < ld_out; ++i) dst[i] = 0;
}

// 1 / scale for a column whose largest value is `largest` (0 for a column of zeros).
float column_scale(float largest, float& inverse) {
  if (!(largest > 0.0F)) {
    inverse = 0.0F;
    return 0.0F;
  }
  inverse = 255.0F / largest;
  return largest / 255.0F;
}

// One tile: kBlocks x 16 rows x NC columns, accumulated over all column quads, in registers.
template <std::size_t kBlocks, std::size_t NC>
__attribute__((target("avx512f,avx512bw,avx512vnni") LANECAST_UNROLL_LOOPS)) void tile(
    const std::int8_t* a, const float* row_scales, std::ptrdiff_t col_quads, const std::uint8_t* b,
    std::ptrdiff_t ldb, const float* b_scales, const float* bias, float* c, std::ptrdiff_t ldc) {
  __m512i acc[kBlocks][NC];
#pragma GCC unroll 8
  for (std::size_t i = 0; i < kBlocks; ++i) {
#pragma GCC unroll 8
    for (std::size_t j = 0; j < NC; ++j) acc[i][j] = _mm512_setzero_si512();
  }
  const std::int8_t* a_block[kBlocks];
#pragma GCC unroll 8
  for (std::size_t i = 0; i < kBlocks; ++i)
    a_block[i] = a + static_cast<std::ptrdiff_t>(i) * col_quads * 64;
  for (std::ptrdiff_t kq = 0; kq < col_quads; ++kq) {
    __m512i av[kBlocks];
#pragma GCC unroll 8
    for (std::size_t i = 0; i < kBlocks; ++i) av[i] = _mm512_loadu_si512(a_block[i] + kq * 64);
#pragma GCC unroll 8
    for (std::size_t j = 0; j < NC; ++j) {
      std::uint32_t quad;
      std::memcpy(&quad, b + static_cast<std::ptrdiff_t>(j) * ldb + 4 * kq, sizeof quad);
      const __m512i bv = _mm512_set1_epi32(static_cast<int>(quad));
      // vpdpbusd in inline assembly: with _mm512_dpbusd_epi32, GCC 12 copies every accumulator
      // through a spare register and the stack on each iteration (the INT8 forward was then
      // slower than the BF16 one: 7.4 against 6.0 us per window).
#pragma GCC unroll 8
      for (std::size_t i = 0; i < kBlocks; ++i)
        __asm__("vpdpbusd %2, %1, %0" : "+v"(acc[i][j]) : "v"(bv), "v"(av[i]));
    }
  }
  __m512 scale[kBlocks];
#pragma GCC unroll 8
  for (std::size_t i = 0; i < kBlocks; ++i)
    scale[i] = _mm512_loadu_ps(row_scales + static_cast<std::ptrdiff_t>(i) * 16);
#pragma GCC unroll 8
  for (std::size_t j = 0; j < NC; ++j) {
    const __m512 col_scale = _mm512_set1_ps(b_scales[j]);
#pragma GCC unroll 8
    for (std::size_t i = 0; i < kBlocks; ++i) {
      float* dst = c + static_cast<std::ptrdiff_t>(j) * ldc + static_cast<std::ptrdiff_t>(i) * 16;
      const __m512 s = _mm512_mul_ps(scale[i], col_scale);
      const __m512 onto = bias != nullptr
                              ? _mm512_loadu_ps(bias + static_cast<std::ptrdiff_t>(i) * 16)
                              : _mm512_loadu_ps(dst);
      _mm512_storeu_ps(dst, _mm512_fmadd_ps(_mm512_cvtepi32_ps(acc[i][j]), s, onto));
    }
  }
}

// All column tiles of one band of kBlocks x 16 rows.
template <std::size_t kBlocks>
void band(const std::int8_t* a_tile, const float* row_scales, std::ptrdiff_t col_quads,
          const std::uint8_t* b, std::ptrdiff_t ldb, const float* b_scales, std::ptrdiff_t n,
          const float* bias, float* c_rows, std::ptrdiff_t ldc) {
  constexpr std::ptrdiff_t kCols = 6;
  std::ptrdiff_t col = 0;
  for (; col + kCols <= n; col += kCols) {
    tile<kBlocks, kCols>(a_tile, row_scales, col_quads, b + col * ldb, ldb, b_scales + col, bias,
                         c_rows + col * ldc, ldc);
  }
  const std::uint8_t* bc = b + col * ldb;
  const float* sc = b_scales + col;
  float* cc = c_rows + col * ldc;
  switch (n - col) {
    case 5:
      tile<kBlocks, 5>(a_tile, row_scales, col_quads, bc, ldb, sc, bias, cc, ldc);
      break;
    case 4:
      tile<kBlocks, 4>(a_tile, row_scales, col_quads, bc, ldb, sc, bias, cc, ldc);
      break;
    case 3:
      tile<kBlocks, 3>(a_tile, row_scales, col_quads, bc, ldb, sc, bias, cc, ldc);
      break;
    case 2:
      tile<kBlocks, 2>(a_tile, row_scales, col_quads, bc, ldb, sc, bias, cc, ldc);
      break;
    case 1:
      tile<kBlocks, 1>(a_tile, row_scales, col_quads, bc, ldb, sc, bias, cc, ldc);
      break;
    default:
      break;
  }
}

__attribute__((target("avx512f,avx512bw"))) void columns_to_u8_avx512(
    const float* x, std::ptrdiff_t k, std::ptrdiff_t n, std::ptrdiff_t ldx, std::uint8_t* out,
    std::ptrdiff_t ld_out, float* scales) {
  const __m512 zero = _mm512_setzero_ps();
  for (std::ptrdiff_t c = 0; c < n; ++c) {
    const float* src = x + c * ldx;
    std::uint8_t* dst = out + c * ld_out;
    // max(v, 0) returns 0 for a NaN v, so NaN never becomes the scale.
    __m512 largest = zero;
    std::ptrdiff_t i = 0;
    for (; i + 16 <= k; i += 16)
      largest = _mm512_max_ps(largest, _mm512_max_ps(_mm512_loadu_ps(src + i), zero));
    alignas(64) float lanes[16];
    _mm512_store_ps(lanes, largest);
    float top = 0.0F;
    for (const float v : lanes) top = v > top ? v : top;
    for (std::ptrdiff_t t = i; t < k; ++t) top = src[t] > top ? src[t] : top;
    float inverse = 0.0F;
    scales[c] = column_scale(top, inverse);
    const __m512 inv = _mm512_set1_ps(inverse);
    const __m512i lo = _mm512_setzero_si512();
    const __m512i hi = _mm512_set1_epi32(255);
    for (i = 0; i + 16 <= k; i += 16) {
      const __m512 v = _mm512_max_ps(_mm512_loadu_ps(src + i), zero);
      const __m512i q =
          _mm512_min_epi32(_mm512_max_epi32(_mm512_cvtps_epi32(_mm512_mul_ps(v, inv)), lo), hi);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(dst + i), _mm512_cvtepi32_epi8(q));
    }
    column_tail_to_u8(src, i, k, ld_out, inverse, dst);
  }
}

}  // namespace

void columns_to_u8(const float* x, std::ptrdiff_t k, std::ptrdiff_t n, std::ptrdiff_t ldx,
                   std::uint8_t* out, std::ptrdiff_t ld_out, float* scales) {
  assert(ld_out >= k && ld_out % 4 == 0);
  if (int8_gemm_supported()) {
    columns_to_u8_avx512(x, k, n, ldx, out, ld_out, scales);
    return;
  }
  for (std::ptrdiff_t c = 0; c < n; ++c) {
    const float* src = x + c * ldx;
    float top = 0.0F;
    for (std::ptrdiff_t i = 0; i < k; ++i) top = src[i] > top ? src[i] : top;
    float inverse = 0.0F;
    scales[c] = column_scale(top, inverse);
    column_tail_to_u8(src, 0, k, ld_out, inverse, out + c * ld_out);
  }
}

void gemm_int8_accumulate(const Int8PackedMatrix& a, const std::uint8_t* b, std::ptrdiff_t ldb,
                          const float* b_scales, std::ptrdiff_t n, float* c, std::ptrdiff_t ldc,
                          const float* bias) {
  assert(int8_gemm_supported());
  const std::ptrdiff_t row_blocks = a.rows / 16;
  for (std::ptrdiff_t rb = 0; rb < row_blocks; rb += 4) {
    const std::int8_t* a_tile = a.data.data() + rb * a.col_quads * 64;
    const float* scales = a.row_scales.data() + rb * 16;
    float* c_rows = c + rb * 16;
    const float* bias_rows = bias != nullptr ? bias + rb * 16 : nullptr;
    switch (std::min<std::ptrdiff_t>(4, row_blocks - rb)) {
      case 4:
        band<4>(a_tile, scales, a.col_quads, b, ldb, b_scales, n, bias_rows, c_rows, ldc);
        break;
      case 3:
        band<3>(a_tile, scales, a.col_quads, b, ldb, b_scales, n, bias_rows, c_rows, ldc);
        break;
      case 2:
        band<2>(a_tile, scales, a.col_quads, b, ldb, b_scales, n, bias_rows, c_rows, ldc);
        break;
      default:
        band<1>(a_tile, scales, a.col_quads, b, ldb, b_scales, n, bias_rows, c_rows, ldc);
        break;
    }
  }
}

}  // namespace lanecast::core
