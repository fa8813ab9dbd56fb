#pragma once
// AVX2+FMA and AVX-512F kernels of the RHS (src/dynamics/simd_avx2.cpp and
// simd_avx512.cpp, compiled with -mavx2 -mfma and -mavx512f -mfma). Call them
// only where simd_level() (vmath.hpp) allows. The math functions are SLEEF's
// (libsleef, 1.0-ulp variants; the exponential its deterministic one, the
// same bits at either width).
namespace slung::simd {

/// phi[k] = exp(scale · |z − c_k|²), k < m (centres column-major, m × 6);
/// 0 where the argument is below −700, NaN stays NaN (rbf.hpp).
void gaussians_avx2(const double* centres, int m, const double* z, double scale, double* phi);
/// The same, eight neurons at a time: the same bits as gaussians_avx2.
void gaussians_avx512(const double* centres, int m, const double* z, double scale, double* phi);
/// Its two halves: x[k] = scale · |z − c_k|² for k < m, then out[k] = exp(x[k])
/// for k < n (0 below −700, NaN stays NaN; out may be x), so that several
/// UAVs' exponents share one exp pass.
void gaussian_exponents_avx512(const double* centres, int m, const double* z, double scale, double* x);
void gaussian_exp_avx512(const double* x, int n, double* out);

/// sin and cos of x[0..3) (any finite or non-finite x).
void sincos3_avx2(const double* x, double* s, double* c);
/// sin and cos of a[0..3) into s[0..3), c[0..3) and of b[0..3) into s[3..6),
/// c[3..6): one 8-lane call, the bits of two sincos3_avx2 calls.
void sincos3x2_avx512(const double* a, const double* b, double* s, double* c);

}  // namespace slung::simd
