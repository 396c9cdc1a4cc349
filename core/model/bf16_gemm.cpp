#include "core/model/bf16_gemm.hpp"

#include <immintrin.h>

#include <bit>
#include <cassert>
#include <cstring>

#include "core/model/kernel_attributes.hpp"

namespace lanecast::core {

bool bf16_gemm_supported() {
  static const bool supported = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
           __builtin_cpu_supports("avx512bf16");
  }();
  return supported;
}

std::uint16_t to_bf16(float x) {
  const auto bits = std::bit_cast<std::uint32_t>(x);
  if ((bits & 0x7f800000U) == 0x7f800000U && (bits & 0x007fffffU) != 0) {
    return static_cast<std::uint16_t>((bits >> 16) | 0x40U);  // quiet NaN
  }
  const std::uint32_t rounding = 0x7fffU + ((bits >> 16) & 1U);
  return static_cast<std::uint16_t>((bits + rounding) >> 16);
}

float from_bf16(std::uint16_t x) {
  return std::bit_cast<float>(static_cast<std::uint32_t>(x) << 16);
}

Bf16PackedMatrix pack_bf16(const float* a, std::ptrdiff_t rows, std::ptrdiff_t cols,
                           std::ptrdiff_t lda) {
  assert(rows % 16 == 0);
  Bf16PackedMatrix p;
  p.rows = rows;
  p.cols = cols;
  p.col_pairs = (cols + 1) / 2;
  p.data.assign(static_cast<std::size_t>(rows * p.col_pairs * 2), 0);
  for (std::ptrdiff_t block = 0; block < rows / 16; ++block) {
    for (std::ptrdiff_t kp = 0; kp < p.col_pairs; ++kp) {
      std::uint16_t* dst = p.data.data() + (block * p.col_pairs + kp) * 32;
      for (std::ptrdiff_t r = 0; r < 16; ++r) {
        for (std::ptrdiff_t j = 0; j < 2; ++j) {
          const std::ptrdiff_t k = 2 * kp + j;
          dst[r * 2 + j] = k < cols ? to_bf16(a[(block * 16 + r) + k * lda]) : 0;
        }
      }
    }
  }
  return p;
}

namespace {

// GCC spells the BF16 vector reinterpretation as a C-style vector cast.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wold-style-cast"

// One tile: kBlocks x 16 rows x NC columns, accumulated over all column pairs, in registers.
template <std::size_t kBlocks, std::size_t NC>
__attribute__((target("avx512f,avx512bw,avx512bf16") LANECAST_UNROLL_LOOPS)) void tile(
    const std::uint16_t* a, std::ptrdiff_t col_pairs, const std::uint16_t* b, std::ptrdiff_t ldb,
    const float* bias, float* c, std::ptrdiff_t ldc) {
  // Fully unrolled small loops, so that the kBlocks x NC accumulators stay in registers.
  __m512 acc[kBlocks][NC];
#pragma GCC unroll 8
  for (std::size_t i = 0; i < kBlocks; ++i) {
#pragma GCC unroll 8
    for (std::size_t j = 0; j < NC; ++j) acc[i][j] = _mm512_setzero_ps();
  }
  const std::uint16_t* a_block[kBlocks];
#pragma GCC unroll 8
  for (std::size_t i = 0; i < kBlocks; ++i)
    a_block[i] = a + static_cast<std::ptrdiff_t>(i) * col_pairs * 32;
  for (std::ptrdiff_t kp = 0; kp < col_pairs; ++kp) {
    __m512i av[kBlocks];
#pragma GCC unroll 8
    for (std::size_t i = 0; i < kBlocks; ++i) av[i] = _mm512_loadu_si512(a_block[i] + kp * 32);
#pragma GCC unroll 8
    for (std::size_t j = 0; j < NC; ++j) {
      std::uint32_t pair;
      std::memcpy(&pair, b + static_cast<std::ptrdiff_t>(j) * ldb + 2 * kp, sizeof pair);
      const __m512i bv = _mm512_set1_epi32(static_cast<int>(pair));
#pragma GCC unroll 8
      for (std::size_t i = 0; i < kBlocks; ++i) {
        acc[i][j] = _mm512_dpbf16_ps(acc[i][j], (__m512bh)av[i], (__m512bh)bv);
      }
    }
  }
#pragma GCC unroll 8
  for (std::size_t j = 0; j < NC; ++j) {
#pragma GCC unroll 8
    for (std::size_t i = 0; i < kBlocks; ++i) {
      float* dst = c + static_cast<std::ptrdiff_t>(j) * ldc + static_cast<std::ptrdiff_t>(i) * 16;
      const __m512 onto = bias != nullptr
                              ? _mm512_loadu_ps(bias + static_cast<std::ptrdiff_t>(i) * 16)
                              : _mm512_loadu_ps(dst);
      _mm512_storeu_ps(dst, _mm512_add_ps(onto, acc[i][j]));
    }
  }
}

// The scalar conversion of column elements [from, k), zero-padding to ld_out.
void column_tail_to_bf16(const float* src, std::ptrdiff_t from, std::ptrdiff_t k,
                         std::ptrdiff_t ld_out, std::uint16_t* dst) {
  std::ptrdiff_t i = from;
  for (; i < k; ++i) dst[i] = to_bf16(src[i]);
  for (; i < ld_out; ++i) dst[i] = 0;
}

// All column tiles of one band of kBlocks x 16 rows.
template <std::size_t kBlocks>
void band(const std::uint16_t* a_tile, std::ptrdiff_t col_pairs, const std::uint16_t* b,
          std::ptrdiff_t ldb, std::ptrdiff_t n, const float* bias, float* c_rows,
          std::ptrdiff_t ldc) {
  constexpr std::ptrdiff_t kCols = 6;
  std::ptrdiff_t col = 0;
  for (; col + kCols <= n; col += kCols) {
    tile<kBlocks, kCols>(a_tile, col_pairs, b + col * ldb, ldb, bias, c_rows + col * ldc, ldc);
  }
  const std::uint16_t* bc = b + col * ldb;
  float* cc = c_rows + col * ldc;
  switch (n - col) {
    case 5:
      tile<kBlocks, 5>(a_tile, col_pairs, bc, ldb, bias, cc, ldc);
      break;
    case 4:
      tile<kBlocks, 4>(a_tile, col_pairs, bc, ldb, bias, cc, ldc);
      break;
    case 3:
      tile<kBlocks, 3>(a_tile, col_pairs, bc, ldb, bias, cc, ldc);
      break;
    case 2:
      tile<kBlocks, 2>(a_tile, col_pairs, bc, ldb, bias, cc, ldc);
      break;
    case 1:
      tile<kBlocks, 1>(a_tile, col_pairs, bc, ldb, bias, cc, ldc);
      break;
    default:
      break;
  }
}

__attribute__((target("avx512f,avx512bw,avx512bf16"))) void columns_to_bf16_avx512(
    const float* x, std::ptrdiff_t k, std::ptrdiff_t n, std::ptrdiff_t ldx, std::uint16_t* out,
    std::ptrdiff_t ld_out) {
  for (std::ptrdiff_t c = 0; c < n; ++c) {
    const float* src = x + c * ldx;
    std::uint16_t* dst = out + c * ld_out;
    std::ptrdiff_t i = 0;
    for (; i + 32 <= k; i += 32) {
      const __m512bh v =
          _mm512_cvtne2ps_pbh(_mm512_loadu_ps(src + i + 16), _mm512_loadu_ps(src + i));
      _mm512_storeu_si512(dst + i, (__m512i)v);
    }
    column_tail_to_bf16(src, i, k, ld_out, dst);
  }
}

#pragma GCC diagnostic pop

}  // namespace

void columns_to_bf16(const float* x, std::ptrdiff_t k, std::ptrdiff_t n, std::ptrdiff_t ldx,
                     std::uint16_t* out, std::ptrdiff_t ld_out) {
  if (bf16_gemm_supported()) {
    columns_to_bf16_avx512(x, k, n, ldx, out, ld_out);
    return;
  }
  for (std::ptrdiff_t c = 0; c < n; ++c)
    column_tail_to_bf16(x + c * ldx, 0, k, ld_out, out + c * ld_out);
}

void gemm_bf16_accumulate(const Bf16PackedMatrix& a, const std::uint16_t* b, std::ptrdiff_t ldb,
                          std::ptrdiff_t n, float* c, std::ptrdiff_t ldc, const float* bias) {
  assert(bf16_gemm_supported());
  const std::ptrdiff_t row_blocks = a.rows / 16;
  for (std::ptrdiff_t rb = 0; rb < row_blocks; rb += 4) {
    const std::uint16_t* a_tile = a.data.data() + rb * a.col_pairs * 32;
    float* c_rows = c + rb * 16;
    const float* bias_rows = bias != nullptr ? bias + rb * 16 : nullptr;
    switch (std::min<std::ptrdiff_t>(4, row_blocks - rb)) {
      case 4:
        band<4>(a_tile, a.col_pairs, b, ldb, n, bias_rows, c_rows, ldc);
        break;
      case 3:
        band<3>(a_tile, a.col_pairs, b, ldb, n, bias_rows, c_rows, ldc);
        break;
      case 2:
        band<2>(a_tile, a.col_pairs, b, ldb, n, bias_rows, c_rows, ldc);
        break;
      default:
        band<1>(a_tile, a.col_pairs, b, ldb, n, bias_rows, c_rows, ldc);
        break;
    }
  }
}

}  // namespace lanecast::core
