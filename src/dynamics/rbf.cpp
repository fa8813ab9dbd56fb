#include <slung/dynamics/rbf.hpp>
#include <slung/dynamics/vmath.hpp>

#include "simd_kernels.hpp"

#include <algorithm>

#if defined(__x86_64__)
#include <immintrin.h>
#include <sleef.h>
#endif

namespace slung {

Eigen::Matrix<double, Eigen::Dynamic, 6> halton_centres(int m) {
  static constexpr int kBases[6] = {2, 3, 5, 7, 11, 13};
  Eigen::Matrix<double, Eigen::Dynamic, 6> c(m, 6);
  for (int k = 0; k < m; ++k)
    for (int j = 0; j < 6; ++j) c(k, j) = 2.0 * radical_inverse(kBases[j], k + 1) - 1.0;
  return c;
}

void exp_nonpositive(const double* x, double* out, int n) {
#if defined(__x86_64__)
  const __m128d cutoff = _mm_set1_pd(-700.0);
  auto exp2 = [&](__m128d v) {  // 0 below −700 (a Gaussian far from every centre), NaN stays NaN
    const __m128d keep = _mm_cmpge_pd(v, cutoff), nan = _mm_cmpunord_pd(v, v);
    return _mm_or_pd(_mm_and_pd(keep, Sleef_expd2_u10sse2(v)), _mm_and_pd(nan, v));
  };
  int k = 0;
  for (; k + 2 <= n; k += 2) _mm_storeu_pd(out + k, exp2(_mm_loadu_pd(x + k)));
  if (k < n) _mm_store_sd(out + k, exp2(_mm_load_sd(x + k)));
#else
  for (int k = 0; k < n; ++k) out[k] = x[k] != x[k] ? x[k] : x[k] < -700.0 ? 0.0 : std::exp(x[k]);
#endif
}

void gaussians_sse2(const double* c, int m, const double* z, double scale, double* phi) {
  for (int k = 0; k < m; ++k) phi[k] = 0.0;
  for (int j = 0; j < 6; ++j) {  // one contiguous pass per coordinate
    const double* cj = c + static_cast<std::ptrdiff_t>(j) * m;
    for (int k = 0; k < m; ++k) {
      const double d = cj[k] - z[j];
      phi[k] += d * d;
    }
  }
  for (int k = 0; k < m; ++k) phi[k] *= scale;
  exp_nonpositive(phi, phi, m);
}

#ifdef SLUNG_HAVE_AVX2
namespace {

// rbf_output_and_rate, four weight rows (12 doubles, three vectors) at a time:
// the activations are spread over the rows' x, y, z lanes by permutes.
// rates = false: h alone (the same bits), no dw.
template <bool rates>
__attribute__((target("avx2,fma"))) int rbf_rows_avx2(const double* phi, int nb, const double* w, double* dw,
                                                      const double* cr, double c_leak, double* h) {
  const __m256d c0 = _mm256_setr_pd(cr[0], cr[1], cr[2], cr[0]);
  const __m256d c1 = _mm256_setr_pd(cr[1], cr[2], cr[0], cr[1]);
  const __m256d c2 = _mm256_setr_pd(cr[2], cr[0], cr[1], cr[2]);
  const __m256d leak = _mm256_set1_pd(c_leak);
  __m256d a0 = _mm256_setzero_pd(), a1 = _mm256_setzero_pd(), a2 = _mm256_setzero_pd();
  int k = 0;
  for (; k + 4 <= nb; k += 4) {
    const __m256d f = _mm256_loadu_pd(phi + k);
    const __m256d p0 = _mm256_permute4x64_pd(f, _MM_SHUFFLE(1, 0, 0, 0));  // f0 f0 f0 f1
    const __m256d p1 = _mm256_permute4x64_pd(f, _MM_SHUFFLE(2, 2, 1, 1));  // f1 f1 f2 f2
    const __m256d p2 = _mm256_permute4x64_pd(f, _MM_SHUFFLE(3, 3, 3, 2));  // f2 f3 f3 f3
    const double* wk = w + 3 * k;
    const __m256d w0 = _mm256_loadu_pd(wk), w1 = _mm256_loadu_pd(wk + 4), w2 = _mm256_loadu_pd(wk + 8);
    a0 = _mm256_fmadd_pd(p0, w0, a0);
    a1 = _mm256_fmadd_pd(p1, w1, a1);
    a2 = _mm256_fmadd_pd(p2, w2, a2);
    if (!rates) continue;
    double* dk = dw + 3 * k;
    _mm256_storeu_pd(dk, _mm256_fmadd_pd(c0, p0, _mm256_mul_pd(leak, w0)));
    _mm256_storeu_pd(dk + 4, _mm256_fmadd_pd(c1, p1, _mm256_mul_pd(leak, w1)));
    _mm256_storeu_pd(dk + 8, _mm256_fmadd_pd(c2, p2, _mm256_mul_pd(leak, w2)));
  }
  alignas(32) double b0[4], b1[4], b2[4];
  _mm256_store_pd(b0, a0);
  _mm256_store_pd(b1, a1);
  _mm256_store_pd(b2, a2);
  // Lanes: a0 = (x, y, z, x), a1 = (y, z, x, y), a2 = (z, x, y, z).
  h[0] = (b0[0] + b0[3]) + (b1[2] + b2[1]);
  h[1] = (b0[1] + b1[0]) + (b1[3] + b2[2]);
  h[2] = (b0[2] + b1[1]) + (b2[0] + b2[3]);
  return k;
}

}  // namespace
#endif

bool gaussians_avx2(const double* c, int m, const double* z, double scale, double* phi) {
#ifdef SLUNG_HAVE_AVX2
  if (!cpu_has_avx2_fma()) return false;
  simd::gaussians_avx2(c, m, z, scale, phi);
  return true;
#else
  (void)c, (void)m, (void)z, (void)scale, (void)phi;
  return false;
#endif
}

bool gaussians_avx512(const double* c, int m, const double* z, double scale, double* phi) {
#ifdef SLUNG_HAVE_AVX2
  if (simd_level() != SimdLevel::avx512) return false;
  simd::gaussians_avx512(c, m, z, scale, phi);
  return true;
#else
  (void)c, (void)m, (void)z, (void)scale, (void)phi;
  return false;
#endif
}

void gaussians(const double* c, int m, const double* z, double scale, double* phi) {
  if (!gaussians_avx512(c, m, z, scale, phi) && !gaussians_avx2(c, m, z, scale, phi))
    gaussians_sse2(c, m, z, scale, phi);
}

void rbf_output_and_rate(const double* phi, int nb, const double* w, double* dw, const double* cr, double c_leak,
                         double* h) {
  int k = 0;
  double acc[3] = {0.0, 0.0, 0.0};
#ifdef SLUNG_HAVE_AVX2
  if (cpu_has_avx2_fma())
    k = dw ? rbf_rows_avx2<true>(phi, nb, w, dw, cr, c_leak, acc)
           : rbf_rows_avx2<false>(phi, nb, w, dw, cr, c_leak, acc);
#endif
  // The rows the kernel left (all of them without AVX2), in the same order as
  // before, but summed in registers: through h, every sum waited on the store
  // before it (h may alias dw), which cost as much as the kernel's rows.
  double h0 = acc[0], h1 = acc[1], h2 = acc[2];
  const double cr0 = cr[0], cr1 = cr[1], cr2 = cr[2];
  for (; k < nb; ++k) {
    const double f = phi[k];
    const double w0 = w[3 * k], w1 = w[3 * k + 1], w2 = w[3 * k + 2];
    h0 += f * w0;
    h1 += f * w1;
    h2 += f * w2;
    if (dw) {
      dw[3 * k] = cr0 * f + c_leak * w0;
      dw[3 * k + 1] = cr1 * f + c_leak * w1;
      dw[3 * k + 2] = cr2 * f + c_leak * w2;
    }
  }
  h[0] = h0;
  h[1] = h1;
  h[2] = h2;
}

void RbfBasis::evaluate_many(const Vector6d* z, int n, double* phi) const {
  const int nb = size(), off = bias_ ? 1 : 0;
#ifdef SLUNG_HAVE_AVX2
  if (simd_level() == SimdLevel::avx512 && n > 1) {
    // Every UAV's exponents in place, the bias slots at 0 meanwhile, then one exp pass over all rows.
    for (int i = 0; i < n; ++i) {
      double* row = phi + static_cast<std::ptrdiff_t>(i) * nb;
      if (bias_) row[0] = 0.0;
      simd::gaussian_exponents_avx512(centres_.data(), n_gauss_, z[i].data(), neg_inv_two_sigma2_, row + off);
    }
    simd::gaussian_exp_avx512(phi, n * nb, phi);
    if (bias_)
      for (int i = 0; i < n; ++i) phi[static_cast<std::ptrdiff_t>(i) * nb] = 1.0;
    return;
  }
#endif
  for (int i = 0; i < n; ++i)
    evaluate(z[i], Eigen::Map<Eigen::VectorXd>(phi + static_cast<std::ptrdiff_t>(i) * nb, nb));
}

RbfBasis::RbfBasis(const RbfParams& p) : n_gauss_(p.neurons), bias_(p.bias) {
  centres_ = halton_centres(p.neurons);
  neg_inv_two_sigma2_ = -1.0 / (2.0 * p.width * p.width);
}

}  // namespace slung
