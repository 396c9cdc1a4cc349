// An INT8 matrix product for the ReLU LSTM's recurrences and deeper input projections, on CPUs
// with AVX512-VNNI (vpdpbusd: four unsigned-by-signed byte products accumulated into each INT32
// lane, twice the products per instruction of vdpbf16ps). The weights are signed bytes with a
// scale per row; the right-hand side is unsigned bytes with a scale per column, which fits the
// outputs of a ReLU cell (h = o * relu(c) >= 0). The CPU is checked at run time; callers fall back
// where it is missing. Kept free of Eigen for the same reason as bf16_gemm.hpp.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace lanecast::core {

// True when this CPU runs the INT8 kernel (AVX512F + AVX512BW + AVX512-VNNI).
bool int8_gemm_supported();

// A (M x K, M a multiple of 16) quantised per row to signed bytes in [-127, 127]: row r holds
// round(a(r, k) / row_scales[r]), row_scales[r] = max_k |a(r, k)| / 127 (1 for a row of zeros).
// Packed in blocks of 16 rows; within a block, for each group of four columns (k..k+3), the 16
// rows' four bytes side by side. K is padded with zeros to a multiple of four.
struct Int8PackedMatrix {
  std::ptrdiff_t rows = 0;
  std::ptrdiff_t cols = 0;
  std::ptrdiff_t col_quads = 0;
  std::vector<std::int8_t> data;
  std::vector<float> row_scales;
};
// Quantises and packs a column-major FP32 matrix (element (r, c) at a[r + c * lda]).
Int8PackedMatrix pack_int8(const float* a, std::ptrdiff_t rows, std::ptrdiff_t cols,
                           std::ptrdiff_t lda);

// Quantises columns of non-negative FP32 values (K x N, column-major, leading dimension ldx) to
// unsigned bytes: column c becomes round(x(k, c) / scales[c]) in ld_out bytes (zero-padded; ld_out
// a multiple of four, at least K), with scales[c] = max_k x(k, c) / 255 (0 for a column of zeros).
// Negative values and NaN read as 0.
void columns_to_u8(const float* x, std::ptrdiff_t k, std::ptrdiff_t n, std::ptrdiff_t ldx,
                   std::uint8_t* out, std::ptrdiff_t ld_out, float* scales);

// C (M x N, column-major, leading dimension ldc) += A * B, with A dequantised by its row scales
// and B (as written by columns_to_u8, leading dimension ldb in bytes) by its column scales: the
// integer products are exact, then scaled once per element. Given a bias (M values), C = bias + A *
// B instead, the bias added to every column and C's contents not read: what filling C with the bias
// first would give, bit for bit, in one pass fewer. Requires int8_gemm_supported().
void gemm_int8_accumulate(const Int8PackedMatrix& a, const std::uint8_t* b, std::ptrdiff_t ldb,
                          const float* b_scales, std::ptrdiff_t n, float* c, std::ptrdiff_t ldc,
                          const float* bias = nullptr);

}  // namespace lanecast::core
