// An FP32 product for the narrow matrices of small batches, on CPUs with AVX-512: at batch 1 the
// LSTM's recurrence is a matrix-vector product and its input projection has one column per frame.
// There a general GEMM spends its time packing and a BLAS GEMV reads the weights at a fraction of
// the cache's bandwidth; this kernel streams A through once with C held in registers. The CPU is
// checked at run time; callers use their general product where it is missing. Kept free of Eigen
// for the same reason as bf16_gemm.hpp: this unit alone is compiled for AVX-512.
#pragma once

#include <cstddef>

namespace lanecast::core {

// The widest product the kernel takes (columns of B and C). At 8 columns OpenBLAS is faster
// (bench/README.md, BM_SmallProduct*).
inline constexpr std::ptrdiff_t kSmallGemmMaxCols = 7;

// True when this CPU runs the kernel (AVX512F) and the shape fits it: rows a multiple of 16,
// 1 <= cols <= kSmallGemmMaxCols.
bool small_gemm_fits(std::ptrdiff_t rows, std::ptrdiff_t cols);

// C (M x N, column-major, leading dimension ldc) += A (M x K, column-major, lda) * B (K x N,
// column-major, ldb). Requires small_gemm_fits(M, N).
void small_gemm_accumulate(const float* a, std::ptrdiff_t m, std::ptrdiff_t k, std::ptrdiff_t lda,
                           const float* b, std::ptrdiff_t ldb, std::ptrdiff_t n, float* c,
                           std::ptrdiff_t ldc);

}  // namespace lanecast::core
