// The LSTM's element-wise step with AVX-512, for the FP32 and BF16 forward passes: after the
// products, each window's gates go through their activations and update the cell and the output
// in one pass, sixteen units at a time in registers. It is a third of the BF16 forward pass's time
// when written with Eigen in this project's baseline ISA (AVX2). The CPU is checked at run time;
// callers keep their Eigen version where it is missing. Kept free of Eigen for the same reason as
// bf16_gemm.hpp: this unit alone is compiled for AVX-512.
#pragma once

#include <cstddef>

namespace lanecast::core {

// True when this CPU runs the kernel (AVX512F) and the layer fits it (units a multiple of 16).
bool lstm_cell_fits(std::ptrdiff_t units);

// For each of `windows` windows w (units = H):
//   gates + w * 4H: the pre-activations of gates i, f, g, o (H each, in that order);
//   i, f, o = sigmoid, g' = act(g) (tanh, or max(0, .) when relu);
//   cell + w * H:   c = f * c + i * g' (c = i * g' when first_step: the state before is zero);
//   out + w * H:    h = act(c) * o.
// Requires lstm_cell_fits(H). The gates are read only.
void lstm_cell_step(const float* gates, std::ptrdiff_t units, std::ptrdiff_t windows,
                    bool first_step, bool relu, float* cell, float* out);

}  // namespace lanecast::core
