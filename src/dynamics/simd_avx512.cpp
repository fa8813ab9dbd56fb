// AVX-512F kernels (simd_kernels.hpp). This file alone is compiled with
// -mavx512f -mfma; like simd_avx2.cpp it includes no C++ library header.
#include "simd_kernels.hpp"

#include <immintrin.h>
#include <sleef.h>

namespace slung::simd {

namespace {

__mmask8 first_lanes(int left) {
  return left >= 8 ? static_cast<__mmask8>(0xFF) : static_cast<__mmask8>((1u << left) - 1u);
}

}  // namespace

// Eight lanes of simd_avx2.cpp's gaussians4, operation for operation (the
// same FMA chain over the six coordinates, the same product with the scale,
// SLEEF's deterministic exp): the same bits as the AVX2 kernel.
void gaussian_exponents_avx512(const double* c, int m, const double* z, double scale, double* x) {
  __m512d zj[6];
  for (int j = 0; j < 6; ++j) zj[j] = _mm512_set1_pd(z[j]);
  const __m512d s = _mm512_set1_pd(scale);
  for (int k = 0; k < m; k += 8) {
    const __mmask8 mask = first_lanes(m - k);
    __m512d d2 = _mm512_setzero_pd();
    for (int j = 0; j < 6; ++j) {
      const __m512d d = _mm512_sub_pd(_mm512_maskz_loadu_pd(mask, c + static_cast<long>(j) * m + k), zj[j]);
      d2 = _mm512_fmadd_pd(d, d, d2);
    }
    _mm512_mask_storeu_pd(x + k, mask, _mm512_mul_pd(d2, s));
  }
}

void gaussian_exp_avx512(const double* x, int n, double* out) {
  const __m512d cutoff = _mm512_set1_pd(-700.0);
  for (int k = 0; k < n; k += 8) {
    const __mmask8 mask = first_lanes(n - k);
    const __m512d v = _mm512_maskz_loadu_pd(mask, x + k);
    const __m512d y = Sleef_finz_expd8_u10avx512f(v);
    const __mmask8 keep = _mm512_cmp_pd_mask(v, cutoff, _CMP_GE_OQ);  // false below −700 and for NaN
    const __mmask8 nan = _mm512_cmp_pd_mask(v, v, _CMP_UNORD_Q);
    _mm512_mask_storeu_pd(out + k, mask, _mm512_mask_mov_pd(_mm512_maskz_mov_pd(keep, y), nan, v));
  }
}

void gaussians_avx512(const double* c, int m, const double* z, double scale, double* phi) {
  gaussian_exponents_avx512(c, m, z, scale, phi);
  gaussian_exp_avx512(phi, m, phi);
}

void sincos3x2_avx512(const double* a, const double* b, double* s, double* c) {
  // a into lanes 0–2, b into lanes 3–5 (expand-load: b's three entries, in order, into the set lanes).
  const __m512d x = _mm512_mask_expandloadu_pd(_mm512_maskz_loadu_pd(0x07, a), 0x38, b);
  const Sleef___m512d_2 sc = Sleef_finz_sincosd8_u10avx512f(x);
  _mm512_mask_storeu_pd(s, 0x3F, sc.x);
  _mm512_mask_storeu_pd(c, 0x3F, sc.y);
}

}  // namespace slung::simd
