#pragma once
/// \file rbf.hpp
/// The RBF network of NNGDAC (MODEL.md §4.1, paper §III-B).
///
/// Basis φ(z) ∈ R^{m+bias}, z ∈ R⁶: entry 0 is the constant bias neuron
/// (when enabled), then m Gaussians exp(−|z − c_k|² / (2σ²)) whose centres
/// are the Halton points 1..m (bases 2, 3, 5, 7, 11, 13) mapped to [−1, 1]⁶.
/// The first centre is (0, −1/3, −0.6, −5/7, −9/11, −11/13).
#include <slung/scenario.hpp>

#include <Eigen/Core>

#include <vector>

#include <cmath>

namespace slung {

/// The m Gaussians exp(scale · |z − c_k|²) (scale = −1/(2σ²)) into phi[0..m),
/// centres column-major (m × 6). AVX-512F or AVX2+FMA where the CPU has them
/// (simd_level(), vmath.hpp), else SSE2 (or scalar); the exponential is SLEEF's 1.0-ulp exp.
/// The AVX2 path forms |z − c_k|² with FMA, so the two paths may differ by a
/// few ulp of the argument times |argument| — a run is bit-identical across
/// thread counts on one machine, not across CPUs with and without AVX2.
void gaussians(const double* centres, int m, const double* z, double scale, double* phi);
void gaussians_sse2(const double* centres, int m, const double* z, double scale, double* phi);
/// Returns false (and does nothing) below simd_level() avx2 (a CPU without
/// AVX2/FMA, or SLUNG_SIMD=portable).
bool gaussians_avx2(const double* centres, int m, const double* z, double scale, double* phi);
/// Eight neurons at a time, the same bits as gaussians_avx2; false (and
/// nothing done) below simd_level() avx512 (vmath.hpp).
bool gaussians_avx512(const double* centres, int m, const double* z, double scale, double* phi);

/// The network's output and weight rate (MODEL.md §4.1, paper eqs. 13–14) in
/// one pass over the nb × 3 row-major weights w: h = wᵀ φ and
/// dw_k = cr φ_k + c_leak w_k per row k, with cr = −η (d_i + b_i) r (3 values)
/// and c_leak = −δ η. AVX2+FMA where the CPU has it (see gaussians()).
/// dw null: h alone, the same bits (what diagnostics need).
void rbf_output_and_rate(const double* phi, int nb, const double* w, double* dw, const double* cr, double c_leak,
                         double* h);

/// out[k] = e^{x[k]} (k < n; x may alias out), 0 below −700, NaN stays NaN:
/// SLEEF's 1.0-ulp exp, two lanes (SSE2), or std::exp off x86-64.
void exp_nonpositive(const double* x, double* out, int n);

using Vector6d = Eigen::Matrix<double, 6, 1>;

/// Van der Corput radical inverse of `index` (≥ 0) in `base` (≥ 2), in [0, 1).
/// Inline: the sweep's Halton design uses it too, in builds without the dynamics (tests/fuzz).
inline double radical_inverse(int base, long index) {
  double inv = 1.0 / base, f = inv, r = 0.0;
  for (long i = index; i > 0; i /= base, f *= inv) r += f * static_cast<double>(i % base);
  return r;
}

/// The first m Halton centres mapped to [−1, 1]⁶; row k is centre k (0-based,
/// i.e. Halton index k + 1).
Eigen::Matrix<double, Eigen::Dynamic, 6> halton_centres(int m);

class RbfBasis {
 public:
  RbfBasis() = default;
  explicit RbfBasis(const RbfParams& p);

  int size() const { return n_gauss_ + (bias_ ? 1 : 0); }  ///< m + bias
  int gaussians() const { return n_gauss_; }
  bool bias() const { return bias_; }
  const Eigen::Matrix<double, Eigen::Dynamic, 6>& centres() const { return centres_; }

  /// φ(z) into phi (length size()). No allocation.
  void evaluate(const Vector6d& z, Eigen::Ref<Eigen::VectorXd> phi) const {
    int off = 0;
    if (bias_) phi[off++] = 1.0;
    slung::gaussians(centres_.data(), n_gauss_, z.data(), neg_inv_two_sigma2_, phi.data() + off);
  }

  /// φ(z_i) for n inputs into phi + i·size(), i < n, the bits of n evaluate()
  /// calls. At simd_level() avx512 the n·size() exponentials are one pass in
  /// place (eight lanes, so no partly empty vector per UAV).
  void evaluate_many(const Vector6d* z, int n, double* phi) const;

 private:
  Eigen::Matrix<double, Eigen::Dynamic, 6> centres_;  // column-major: one column per coordinate
  int n_gauss_ = 0;
  bool bias_ = false;
  double neg_inv_two_sigma2_ = -2.0;
};

}  // namespace slung
