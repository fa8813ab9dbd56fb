// Batched sin/cos of the Euler angles (vmath.hpp).
#include <slung/dynamics/vmath.hpp>

#include "simd_kernels.hpp"

#ifdef SLUNG_HAVE_AVX2
#include <immintrin.h>
#endif

#include <boost/numeric/odeint/algebra/range_algebra.hpp>
#include <boost/range/iterator_range.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <utility>

namespace slung {

void sincos3_std(const double* x, double* s, double* c) {
  for (int k = 0; k < 3; ++k) {
    s[k] = std::sin(x[k]);
    c[k] = std::cos(x[k]);
  }
}

namespace {

SimdLevel detect_simd_level() {
#ifdef SLUNG_HAVE_AVX2
  __builtin_cpu_init();
  SimdLevel level = SimdLevel::portable;
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"))
    level = __builtin_cpu_supports("avx512f") ? SimdLevel::avx512 : SimdLevel::avx2;
  SimdLevel most;
  if (const char* cap = std::getenv("SLUNG_SIMD"); cap && simd_level_from_name(cap, most))
    level = std::min(level, most);
  return level;
#else
  return SimdLevel::portable;
#endif
}

}  // namespace

const char* to_string(SimdLevel level) {
  return level == SimdLevel::avx512 ? "avx512" : level == SimdLevel::avx2 ? "avx2" : "portable";
}

bool simd_level_from_name(const char* name, SimdLevel& level) {
  for (SimdLevel l : {SimdLevel::portable, SimdLevel::avx2, SimdLevel::avx512})
    if (std::string(name) == to_string(l)) {
      level = l;
      return true;
    }
  return false;
}

SimdLevel simd_level() {
  static const SimdLevel level = detect_simd_level();
  return level;
}

bool cpu_has_avx2_fma() { return simd_level() >= SimdLevel::avx2; }

void sincos3(const double* x, double* s, double* c) {
#ifdef SLUNG_HAVE_AVX2
  // Any argument: SLEEF reduces huge ones exactly, NaN/Inf give NaN.
  if (cpu_has_avx2_fma()) return simd::sincos3_avx2(x, s, c);
#endif
  sincos3_std(x, s, c);
}

void sincos3x2(const double* a, const double* b, double* s, double* c) {
#ifdef SLUNG_HAVE_AVX2
  if (simd_level() == SimdLevel::avx512) return simd::sincos3x2_avx512(a, b, s, c);
#endif
  sincos3(a, s, c);
  sincos3(b, s + 3, c + 3);
}

namespace {

// One loop, vectorised by the compiler for whichever target it is inlined
// into. ivdep: entries are independent even where out is one of the inputs.
// The coefficients and pointers are copied first: a store to out could
// otherwise alias a[], and the loop would reload every coefficient.
template <int N>
[[gnu::always_inline]] inline void combine(double* out, long size, const double* const* x_in, const double* a_in) {
  double a[N];
  const double* x[N];
  for (int j = 0; j < N; ++j) {
    a[j] = a_in[j];
    x[j] = x_in[j];
  }
#pragma GCC ivdep
  for (long i = 0; i < size; ++i) {
    double acc = a[0] * x[0][i];
    for (int j = 1; j < N; ++j) acc = acc + a[j] * x[j][i];
    out[i] = acc;
  }
}

template <int N>
void combine_portable(double* out, long size, const double* const* x, const double* a) {
  combine<N>(out, size, x, a);
}

#ifdef SLUNG_HAVE_AVX2
// "avx2" without "fma": the compiler may not contract a·x + acc.
template <int N>
__attribute__((target("avx2"))) void combine_avx2(double* out, long size, const double* const* x, const double* a) {
  combine<N>(out, size, x, a);
}
// avx512f brings FMA instructions: this file is compiled with -ffp-contract=off
// (CMakeLists.txt) so that a·x + acc stays a multiply and an add; the tests
// compare bits with the portable path.
template <int N>
__attribute__((target("avx512f"))) void combine_avx512(double* out, long size, const double* const* x,
                                                       const double* a) {
  combine<N>(out, size, x, a);
}
#endif

using CombineFn = void (*)(double*, long, const double* const*, const double*);

template <int... N>
const CombineFn* combine_table(std::integer_sequence<int, N...>, bool avx2_if_present) {
#ifdef SLUNG_HAVE_AVX2
  static const CombineFn avx512[] = {combine_avx512<N + 1>...};
  static const CombineFn avx2[] = {combine_avx2<N + 1>...};
  if (avx2_if_present && simd_level() == SimdLevel::avx512) return avx512;
  if (avx2_if_present && cpu_has_avx2_fma()) return avx2;
#else
  (void)avx2_if_present;
#endif
  static const CombineFn portable[] = {combine_portable<N + 1>...};
  return portable;
}

constexpr int kMaxTerms = 8;

// Boost.Odeint's range_algebra norm: m = std::max(m, |x_i|) from 0, i.e. m
// is replaced only where m < |x_i|, so NaN entries are skipped. The result
// is the largest non-NaN |x_i| (or 0), whatever the order, so lanes may run
// separately.
double max_abs_scalar(const double* x, long size) {
  return boost::numeric::odeint::range_algebra::norm_inf(boost::make_iterator_range(x, x + size));
}

#ifdef SLUNG_HAVE_AVX2
__attribute__((target("avx2"))) double max_abs_avx2(const double* x, long size) {
  const __m256d sign = _mm256_set1_pd(-0.0);
  __m256d m0 = _mm256_setzero_pd(), m1 = _mm256_setzero_pd();
  long i = 0;
  // max_pd(a, m) is a > m ? a : m: a NaN a (unordered) leaves m, as std::max(m, a) does.
  for (; i + 8 <= size; i += 8) {
    m0 = _mm256_max_pd(_mm256_andnot_pd(sign, _mm256_loadu_pd(x + i)), m0);
    m1 = _mm256_max_pd(_mm256_andnot_pd(sign, _mm256_loadu_pd(x + i + 4)), m1);
  }
  alignas(32) double lanes[8];
  _mm256_store_pd(lanes, m0);
  _mm256_store_pd(lanes + 4, m1);
  double m = max_abs_scalar(lanes, 8);
  return std::max(m, max_abs_scalar(x + i, size - i));
}

__attribute__((target("avx512f"))) double max_abs_avx512(const double* x, long size) {
  __m512d m0 = _mm512_setzero_pd(), m1 = _mm512_setzero_pd();
  long i = 0;
  // As in max_abs_avx2: max_pd(a, m) keeps m where a is NaN. (The maskz forms
  // with every lane set: GCC 12's plain _mm512_max_pd trips -Wmaybe-uninitialized.)
  const __mmask8 all = 0xFF;
  for (; i + 16 <= size; i += 16) {
    m0 = _mm512_maskz_max_pd(all, _mm512_abs_pd(_mm512_loadu_pd(x + i)), m0);
    m1 = _mm512_maskz_max_pd(all, _mm512_abs_pd(_mm512_loadu_pd(x + i + 8)), m1);
  }
  alignas(64) double lanes[16];
  _mm512_store_pd(lanes, m0);
  _mm512_store_pd(lanes + 8, m1);
  double m = max_abs_scalar(lanes, 16);
  return std::max(m, max_abs_scalar(x + i, size - i));
}
#endif

// weighted_error_norm: odeint's rel_error expression (default_operations.hpp),
// the weight's product, and max_abs's rule m = (v > m ? v : m), which leaves m where v is NaN.
[[gnu::always_inline]] inline double error_norm_scalar(const double* err, long size, const double* x,
                                                      const double* dxdt, const double* w, double eps_abs,
                                                      double eps_rel, double a_x, double a_dxdt) {
  double m = 0.0;
  for (long i = 0; i < size; ++i) {
    double v = std::abs(err[i]) / (eps_abs + eps_rel * (a_x * std::abs(x[i]) + a_dxdt * std::abs(dxdt[i])));
    if (w) v = v * w[i];
    m = std::max(m, v);
  }
  return m;
}

#ifdef SLUNG_HAVE_AVX2
__attribute__((target("avx2"))) double error_norm_avx2(const double* err, long size, const double* x,
                                                       const double* dxdt, const double* w, double eps_abs,
                                                       double eps_rel, double a_x, double a_dxdt) {
  const __m256d sign = _mm256_set1_pd(-0.0), ea = _mm256_set1_pd(eps_abs), er = _mm256_set1_pd(eps_rel),
                ax = _mm256_set1_pd(a_x), ad = _mm256_set1_pd(a_dxdt);
  __m256d m = _mm256_setzero_pd();
  long i = 0;
  for (; i + 4 <= size; i += 4) {
    const __m256d sx = _mm256_add_pd(_mm256_mul_pd(ax, _mm256_andnot_pd(sign, _mm256_loadu_pd(x + i))),
                                     _mm256_mul_pd(ad, _mm256_andnot_pd(sign, _mm256_loadu_pd(dxdt + i))));
    __m256d v = _mm256_div_pd(_mm256_andnot_pd(sign, _mm256_loadu_pd(err + i)), _mm256_add_pd(ea, _mm256_mul_pd(er, sx)));
    if (w) v = _mm256_mul_pd(v, _mm256_loadu_pd(w + i));
    m = _mm256_max_pd(v, m);  // v > m ? v : m
  }
  alignas(32) double lanes[4];
  _mm256_store_pd(lanes, m);
  const double head = max_abs_scalar(lanes, 4);
  return std::max(head, error_norm_scalar(err + i, size - i, x + i, dxdt + i, w ? w + i : nullptr, eps_abs, eps_rel,
                                          a_x, a_dxdt));
}

__attribute__((target("avx512f"))) double error_norm_avx512(const double* err, long size, const double* x,
                                                           const double* dxdt, const double* w, double eps_abs,
                                                           double eps_rel, double a_x, double a_dxdt) {
  const __m512d ea = _mm512_set1_pd(eps_abs), er = _mm512_set1_pd(eps_rel), ax = _mm512_set1_pd(a_x),
                ad = _mm512_set1_pd(a_dxdt);
  const __mmask8 all = 0xFF;  // maskz forms, as in max_abs_avx512
  __m512d m = _mm512_setzero_pd();
  long i = 0;
  for (; i + 8 <= size; i += 8) {
    const __m512d sx = _mm512_add_pd(_mm512_mul_pd(ax, _mm512_abs_pd(_mm512_loadu_pd(x + i))),
                                     _mm512_mul_pd(ad, _mm512_abs_pd(_mm512_loadu_pd(dxdt + i))));
    __m512d v = _mm512_div_pd(_mm512_abs_pd(_mm512_loadu_pd(err + i)), _mm512_add_pd(ea, _mm512_mul_pd(er, sx)));
    if (w) v = _mm512_mul_pd(v, _mm512_loadu_pd(w + i));
    m = _mm512_maskz_max_pd(all, v, m);
  }
  alignas(64) double lanes[8];
  _mm512_store_pd(lanes, m);
  const double head = max_abs_scalar(lanes, 8);
  return std::max(head, error_norm_scalar(err + i, size - i, x + i, dxdt + i, w ? w + i : nullptr, eps_abs, eps_rel,
                                          a_x, a_dxdt));
}
#endif

// all_finite: an entry is NaN or ±Inf exactly when its exponent bits are all
// ones, and adding one to them then carries into the sign bit. Integer
// operations only and no early exit, so the compiler vectorises the loop for
// each target it is built for (as combine above).
[[gnu::always_inline]] inline bool all_finite_loop(const double* x, long size) {
  constexpr std::uint64_t kExponentBits = 0x7FF0000000000000ull, kExponentOne = 1ull << 52;
  std::uint64_t acc = 0;
  for (long i = 0; i < size; ++i) {
    std::uint64_t bits;
    std::memcpy(&bits, x + i, sizeof bits);
    acc |= (bits & kExponentBits) + kExponentOne;
  }
  return (acc >> 63) == 0;
}

bool all_finite_scalar(const double* x, long size) { return all_finite_loop(x, size); }
#ifdef SLUNG_HAVE_AVX2
__attribute__((target("avx2"))) bool all_finite_avx2(const double* x, long size) { return all_finite_loop(x, size); }
__attribute__((target("avx512f"))) bool all_finite_avx512(const double* x, long size) {
  return all_finite_loop(x, size);
}
#endif

void check_terms(int n) {
  if (n < 1 || n > kMaxTerms) throw std::invalid_argument("linear_combination: 1 to 8 terms");
}

}  // namespace

void linear_combination(double* out, long size, int n, const double* const* x, const double* a) {
  static const CombineFn* const table = combine_table(std::make_integer_sequence<int, kMaxTerms>{}, true);
  check_terms(n);
  table[n - 1](out, size, x, a);
}

void linear_combination_portable(double* out, long size, int n, const double* const* x, const double* a) {
  static const CombineFn* const table = combine_table(std::make_integer_sequence<int, kMaxTerms>{}, false);
  check_terms(n);
  table[n - 1](out, size, x, a);
}

double max_abs(const double* x, long size) {
#ifdef SLUNG_HAVE_AVX2
  if (simd_level() == SimdLevel::avx512) return max_abs_avx512(x, size);
  if (cpu_has_avx2_fma()) return max_abs_avx2(x, size);
#endif
  return max_abs_scalar(x, size);
}

double max_abs_portable(const double* x, long size) { return max_abs_scalar(x, size); }

bool all_finite(const double* x, long size) {
#ifdef SLUNG_HAVE_AVX2
  if (simd_level() == SimdLevel::avx512) return all_finite_avx512(x, size);
  if (cpu_has_avx2_fma()) return all_finite_avx2(x, size);
#endif
  return all_finite_scalar(x, size);
}

bool all_finite_portable(const double* x, long size) { return all_finite_scalar(x, size); }

double weighted_error_norm(const double* err, long size, const double* x, const double* dxdt, const double* w,
                           double eps_abs, double eps_rel, double a_x, double a_dxdt) {
#ifdef SLUNG_HAVE_AVX2
  if (simd_level() == SimdLevel::avx512)
    return error_norm_avx512(err, size, x, dxdt, w, eps_abs, eps_rel, a_x, a_dxdt);
  if (cpu_has_avx2_fma()) return error_norm_avx2(err, size, x, dxdt, w, eps_abs, eps_rel, a_x, a_dxdt);
#endif
  return error_norm_scalar(err, size, x, dxdt, w, eps_abs, eps_rel, a_x, a_dxdt);
}

double weighted_error_norm_portable(const double* err, long size, const double* x, const double* dxdt,
                                    const double* w, double eps_abs, double eps_rel, double a_x, double a_dxdt) {
  return error_norm_scalar(err, size, x, dxdt, w, eps_abs, eps_rel, a_x, a_dxdt);
}

}  // namespace slung
