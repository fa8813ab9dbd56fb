#pragma once
/// \file vmath.hpp
/// Sine and cosine of the three Euler angles at once (MODEL.md §1.1: the
/// thrust direction R e3 needs cos and sin of φ, θ, ψ for every UAV at every
/// RHS evaluation). SLEEF's deterministic 1.0-ulp sincos, four lanes wide with
/// AVX2+FMA and eight with AVX-512F where the CPU has them (the same bits at
/// both widths), else std::sin/std::cos; within 2 ulp of std::sin/std::cos for
/// every finite x (both are within 1 ulp of the exact value), NaN for NaN/Inf.
/// Like the RBF kernels, the result may differ in the last bit between a CPU
/// with AVX2 and one without, never between threads. Also the stepper algebra's
/// kernels (stage sums, error norm), and the level that picks them all.

namespace slung {

/// The widest kernels this process runs (vmath, rbf): AVX-512F where the CPU
/// has it and AVX2+FMA, else AVX2+FMA, else the portable SSE2 code; detected
/// once. The environment variable SLUNG_SIMD (`portable`, `avx2`, `avx512`)
/// caps it, read at the first call; any other value leaves it uncapped (the
/// `slung` tool refuses other values with exit 2). The
/// stepper algebra gives the same bits on every level, the RBF kernels the
/// same bits at avx2 and avx512.
enum class SimdLevel { portable = 0, avx2 = 1, avx512 = 2 };
SimdLevel simd_level();
/// "portable", "avx2", "avx512".
const char* to_string(SimdLevel level);
/// The level a SLUNG_SIMD value names; false for any other value.
bool simd_level_from_name(const char* name, SimdLevel& level);
/// simd_level() ≥ avx2.
bool cpu_has_avx2_fma();

/// s[k] = sin(x[k]), c[k] = cos(x[k]) for k = 0, 1, 2.
void sincos3(const double* x, double* s, double* c);

/// The same for two angle triples: a → s[0..3), c[0..3) and b → s[3..6),
/// c[3..6). One AVX-512 call where simd_level() allows, else two sincos3
/// calls; the same bits either way (two UAVs' R e3 per RHS evaluation).
void sincos3x2(const double* a, const double* b, double* s, double* c);

/// The portable path (std::sin / std::cos), for tests.
void sincos3_std(const double* x, double* s, double* c);

/// out[i] = a[0]·x[0][i] + a[1]·x[1][i] + … + a[n−1]·x[n−1][i] for i < size,
/// 1 ≤ n ≤ 8, summed left to right with separate multiplies and adds (no
/// FMA), so that the AVX2 and the portable path give the bits of the scalar
/// expression. out may be one of the x (entry i is read before it is written).
/// The stage sums of the Runge–Kutta steppers (slung/sim/stage_operations.hpp).
void linear_combination(double* out, long size, int n, const double* const* x, const double* a);
/// The portable path of linear_combination (SSE2), for tests.
void linear_combination_portable(double* out, long size, int n, const double* const* x, const double* a);

/// max over i of |err[i]| / (eps_abs + eps_rel·(a_x·|x[i]| + a_dxdt·|dxdt[i]|))
/// · w[i] (w nullptr: no weights), NaN entries skipped, 0 if none: Boost.Odeint's
/// rel_error, the weights' product and norm_inf in one pass, operation for
/// operation (so the same bits on every path). err is only read.
double weighted_error_norm(const double* err, long size, const double* x, const double* dxdt, const double* w,
                           double eps_abs, double eps_rel, double a_x, double a_dxdt);
double weighted_error_norm_portable(const double* err, long size, const double* x, const double* dxdt,
                                    const double* w, double eps_abs, double eps_rel, double a_x, double a_dxdt);

/// Whether no entry is NaN or ±Inf (the observer's check of the state at
/// every sample, MODEL.md §8): exact on every path.
bool all_finite(const double* x, long size);
bool all_finite_portable(const double* x, long size);

/// max |x_i| over the entries that are not NaN, 0 if none: Boost.Odeint's
/// range_algebra norm_inf (std::max from 0) exactly, vectorised.
double max_abs(const double* x, long size);
double max_abs_portable(const double* x, long size);

}  // namespace slung
