// AVX2+FMA kernels (simd_kernels.hpp). This file alone is compiled with
// -mavx2 -mfma; it includes no C++ library header, so no inline function
// built with AVX2 can be merged into code that runs on CPUs without it.
#include "simd_kernels.hpp"

#include <immintrin.h>
#include <sleef.h>

namespace slung::simd {

namespace {

// Four Gaussians from column k on; `masked` loads and stores only the lanes of `mask`.
template <bool masked>
inline void gaussians4(const double* c, int m, int k, const __m256d* zj, __m256d s, __m256i mask, double* phi) {
  __m256d d2 = _mm256_setzero_pd();
  for (int j = 0; j < 6; ++j) {
    const double* p = c + static_cast<long>(j) * m + k;
    const __m256d d = _mm256_sub_pd(masked ? _mm256_maskload_pd(p, mask) : _mm256_loadu_pd(p), zj[j]);
    d2 = _mm256_fmadd_pd(d, d, d2);
  }
  const __m256d x = _mm256_mul_pd(d2, s);
  const __m256d y = Sleef_finz_expd4_u10avx2(x);  // deterministic: the bits of the AVX-512 kernel
  const __m256d keep = _mm256_cmp_pd(x, _mm256_set1_pd(-700.0), _CMP_GE_OQ);  // false below −700 and for NaN
  const __m256d nan = _mm256_cmp_pd(x, x, _CMP_UNORD_Q);
  const __m256d out = _mm256_or_pd(_mm256_and_pd(keep, y), _mm256_and_pd(nan, x));
  if (masked)
    _mm256_maskstore_pd(phi + k, mask, out);
  else
    _mm256_storeu_pd(phi + k, out);
}

}  // namespace

void gaussians_avx2(const double* c, int m, const double* z, double scale, double* phi) {
  __m256d zj[6];
  for (int j = 0; j < 6; ++j) zj[j] = _mm256_set1_pd(z[j]);
  const __m256d s = _mm256_set1_pd(scale);
  int k = 0;
  for (; k + 4 <= m; k += 4) gaussians4<false>(c, m, k, zj, s, _mm256_setzero_si256(), phi);
  if (const int left = m - k; left > 0)  // one masked tail of 1–3 neurons
    gaussians4<true>(c, m, k, zj, s, _mm256_setr_epi64x(-1, left > 1 ? -1 : 0, left > 2 ? -1 : 0, 0), phi);
}

void sincos3_avx2(const double* x, double* s, double* c) {
  const Sleef___m256d_2 sc = Sleef_finz_sincosd4_u10avx2(_mm256_setr_pd(x[0], x[1], x[2], 0.0));
  // Through the stack, not masked loads and stores: fewer instructions, but
  // the caller's loads of s and c then wait for the masked stores (no store
  // forwarding; bench/README.md "The right-hand side, third pass").
  alignas(32) double ss[4], cc[4];
  _mm256_store_pd(ss, sc.x);
  _mm256_store_pd(cc, sc.y);
  for (int k = 0; k < 3; ++k) {
    s[k] = ss[k];
    c[k] = cc[k];
  }
}

}  // namespace slung::simd
