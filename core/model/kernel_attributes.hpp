// Attributes shared by the AVX-512 kernels (bf16_gemm.cpp, small_gemm.cpp), which are compiled for
// the baseline CPU and select their instructions per function with target(...).
#pragma once

// GCC's loop unrolling for the kernels' tiles (clang unrolls these constant-trip loops on its own).
// Used as the last item of an __attribute__ list.
#if defined(__clang__)
#define LANECAST_UNROLL_LOOPS
#else
#define LANECAST_UNROLL_LOOPS , optimize("unroll-loops")
#endif
