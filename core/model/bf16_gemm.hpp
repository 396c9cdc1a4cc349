// A BF16 matrix product for the LSTM's big multiplications, on CPUs with AVX512-BF16
// (vdpbf16ps: two BF16 products accumulated into each FP32 lane). The CPU is checked at run time;
// callers fall back to FP32 where it is missing. Kept free of Eigen: this unit alone is compiled
// for AVX-512, so no template of the rest of lanecast is instantiated with instructions the
// baseline CPU lacks.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace lanecast::core {

// True when this CPU runs the BF16 kernel (AVX512F + AVX512BW + AVX512-BF16).
bool bf16_gemm_supported();

// FP32 -> BF16 with round-to-nearest-even (NaN kept NaN).
std::uint16_t to_bf16(float x);
float from_bf16(std::uint16_t x);

// A (M x K, M a multiple of 16) packed for the kernel: blocks of 16 rows; within a block, for each
// pair of columns (k, k+1), the 16 rows' two values side by side. K is padded to an even count.
struct Bf16PackedMatrix {
  std::ptrdiff_t rows = 0;
  std::ptrdiff_t cols = 0;
  std::ptrdiff_t col_pairs = 0;
  std::vector<std::uint16_t> data;
};
// Packs a column-major FP32 matrix (element (r, c) at a[r + c * lda]).
Bf16PackedMatrix pack_bf16(const float* a, std::ptrdiff_t rows, std::ptrdiff_t cols,
                           std::ptrdiff_t lda);

// Converts columns of FP32 (K x N, column-major, leading dimension ldx) to BF16 columns of
// 2 * col_pairs values each (zero-padded), as the kernel reads its right-hand side.
void columns_to_bf16(const float* x, std::ptrdiff_t k, std::ptrdiff_t n, std::ptrdiff_t ldx,
                     std::uint16_t* out, std::ptrdiff_t ld_out);

// C (M x N, column-major, leading dimension ldc) += A * B, with B as written by columns_to_bf16
// (leading dimension ldb, in BF16 values). Given a bias (M values), C = bias + A * B instead, the
// bias added to every column and C's contents not read: what filling C with the bias first would
// give, bit for bit, in one pass fewer. Requires bf16_gemm_supported().
void gemm_bf16_accumulate(const Bf16PackedMatrix& a, const std::uint16_t* b, std::ptrdiff_t ldb,
                          std::ptrdiff_t n, float* c, std::ptrdiff_t ldc,
                          const float* bias = nullptr);

}  // namespace lanecast::core
