#include "core/model/lstm_cell.hpp"

// GCC 12 reports its own AVX-512 intrinsics (max, min, scalef, roundscale, ...) as reading an
// uninitialised value once inlined (they pass _mm512_undefined_ps() as the unused merge source):
// a false positive of GCC 12.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <immintrin.h>

#include <cassert>

namespace lanecast::core {

bool lstm_cell_fits(std::ptrdiff_t units) {
  static const bool supported = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw");
  }();
  return supported && units > 0 && units % 16 == 0;
}

namespace {

#define LANECAST_AVX512 __attribute__((target("avx512f,avx512bw"), always_inline)) inline

// e^x for x in [-88, 88] (callers clamp): x = n ln2 + r with |r| <= ln2 / 2, e^r by a degree-6
// polynomial (Taylor; relative error < 2e-7 on that interval), times 2^n exactly (scalef).
LANECAST_AVX512 __m512 exp_ps(__m512 x) {
  const __m512 n = _mm512_roundscale_ps(_mm512_mul_ps(x, _mm512_set1_ps(1.44269504088896341F)),
                                        _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  __m512 r = _mm512_fnmadd_ps(n, _mm512_set1_ps(0.693359375F), x);  // ln 2, high part (exact)
  r = _mm512_fnmadd_ps(n, _mm512_set1_ps(-2.12194440e-4F), r);      // ln 2, low part
  __m512 p = _mm512_set1_ps(1.0F / 720.0F);
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0F / 120.0F));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0F / 24.0F));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0F / 6.0F));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(0.5F));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0F));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0F));
  return _mm512_scalef_ps(p, n);
}

// 1 / (1 + e^-x), with e^-x taken at x clamped to +-88 (beyond, the result is 0 or 1 in float).
LANECAST_AVX512 __m512 sigmoid_ps(__m512 x) {
  const __m512 bound = _mm512_set1_ps(88.0F);
  x = _mm512_min_ps(_mm512_max_ps(x, _mm512_sub_ps(_mm512_setzero_ps(), bound)), bound);
  const __m512 d =
      _mm512_add_ps(_mm512_set1_ps(1.0F), exp_ps(_mm512_sub_ps(_mm512_setzero_ps(), x)));
  return _mm512_div_ps(_mm512_set1_ps(1.0F), d);
}

// tanh x = sign(x) (1 - e^-2|x|) / (1 + e^-2|x|), with |x| clamped to 9 (tanh 9 is 1 in float).
// Near 0 the difference loses relative precision but keeps an absolute error of ~1e-7.
LANECAST_AVX512 __m512 tanh_ps(__m512 x) {
  // The sign bit by integer operations: the FP32 ones (and_ps, ...) need AVX512DQ.
  const __m512i sign_mask = _mm512_set1_epi32(static_cast<int>(0x80000000U));
  const __m512i bits = _mm512_castps_si512(x);
  const __m512 ax = _mm512_min_ps(_mm512_castsi512_ps(_mm512_andnot_si512(sign_mask, bits)),
                                  _mm512_set1_ps(9.0F));
  const __m512 e = exp_ps(_mm512_mul_ps(ax, _mm512_set1_ps(-2.0F)));
  const __m512 one = _mm512_set1_ps(1.0F);
  const __m512 t = _mm512_div_ps(_mm512_sub_ps(one, e), _mm512_add_ps(one, e));
  return _mm512_castsi512_ps(
      _mm512_or_si512(_mm512_castps_si512(t), _mm512_and_si512(sign_mask, bits)));
}

LANECAST_AVX512 __m512 activate(__m512 x, bool relu) {
  return relu ? _mm512_max_ps(x, _mm512_setzero_ps()) : tanh_ps(x);
}

#undef LANECAST_AVX512

template <bool kFirst, bool kRelu>
__attribute__((target("avx512f,avx512bw"))) void cell_step(const float* gates, std::ptrdiff_t h,
                                                           std::ptrdiff_t windows, float* cell,
                                                           float* out) {
  for (std::ptrdiff_t w = 0; w < windows; ++w) {
    const float* g = gates + w * 4 * h;
    float* c = cell + w * h;
    float* o = out + w * h;
    for (std::ptrdiff_t k = 0; k < h; k += 16) {
      const __m512 in_gate = sigmoid_ps(_mm512_loadu_ps(g + k));
      const __m512 candidate = activate(_mm512_loadu_ps(g + 2 * h + k), kRelu);
      __m512 state = _mm512_mul_ps(in_gate, candidate);
      if (!kFirst) {
        const __m512 forget = sigmoid_ps(_mm512_loadu_ps(g + h + k));
        state = _mm512_fmadd_ps(forget, _mm512_loadu_ps(c + k), state);
      }
      _mm512_storeu_ps(c + k, state);
      const __m512 out_gate = sigmoid_ps(_mm512_loadu_ps(g + 3 * h + k));
      const __m512 output = _mm512_mul_ps(activate(state, kRelu), out_gate);
      _mm512_storeu_ps(o + k, output);
    }
  }
}

}  // namespace

void lstm_cell_step(const float* gates, std::ptrdiff_t units, std::ptrdiff_t windows,
                    bool first_step, bool relu, float* cell, float* out) {
  assert(lstm_cell_fits(units));
  if (first_step) {
    if (relu) {
      cell_step<true, true>(gates, units, windows, cell, out);
    } else {
      cell_step<true, false>(gates, units, windows, cell, out);
    }
  } else if (relu) {
    cell_step<false, true>(gates, units, windows, cell, out);
  } else {
    cell_step<false, false>(gates, units, windows, cell, out);
  }
}

}  // namespace lanecast::core
