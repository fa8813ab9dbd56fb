#pragma once
/// \file imex_ark.hpp
/// The `ark4` stepper of MODEL.md §7: an implicit–explicit additive
/// Runge–Kutta method for the closed loop split into a stiff, cheap part (the
/// cables and the ground contact acting on the bodies' positions and
/// velocities, MODEL.md §1.2, §1.3) and the rest (controllers, thrust,
/// gravity, drag: explicit). It pays where the cables are much stiffer than
/// the default; docs/DECISIONS.md "Speed" has the measurements.
#include <boost/numeric/odeint/util/odeint_error.hpp>

#include <slung/dynamics/vmath.hpp>
#include <slung/sim/stage_operations.hpp>

#include <Eigen/Core>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <vector>

namespace slung {

/// Kennedy & Carpenter's ARK4(3)6L[2]SA (Appl. Numer. Math. 44, 2003,
/// table 5): six stages, order 4 with an embedded order 3, the implicit part
/// an L-stable, stiffly accurate ESDIRK (γ = 1/4) whose first stage is
/// explicit. Each stage costs one evaluation of the whole right-hand side;
/// the implicit stage equations involve only the stiff part, on the
/// mechanical entries (18 for N = 2). They come in one block per body, its
/// d positions then their d velocities (d = 3 for the plant), with ṗ = v in
/// the stiff part, so each stage equation reduces to the velocities alone
/// (p = r_p + hγ v; 9 unknowns for N = 2), solved by simplified Newton with a
/// difference-quotient Jacobian of the stiff part and Hairer & Wanner's
/// convergence-rate stop (Solving ODEs II, §IV.8). The state between steps is
/// the cubic Hermite interpolant of the step's ends and derivatives (order 3;
/// the derivative at the end is the next step's first stage).
///
/// System: `void full(const double* x, double* f, double t)` (the whole
/// derivative), `void stiff(const double* x, double* f_mech)` (the stiff part
/// at the entries of `mechanical()`, reading only those), `const
/// std::vector<int>& mechanical()` and `int mechanical_dimension()` (d). The interface follows odeint's dense
/// output steppers as SwitchLocator (switch_locator.hpp) uses them.
/// The cubic Hermite interpolant at t of a step from (ta, ya, fa) to (tb, yb, fb)
/// (states and derivatives, n entries): ark4's state between steps, and rk4's
/// in the driver (run.cpp). Order 3.
template <class Y, class Out>
void cubic_hermite(double t, double ta, double tb, const Y& ya, const Y& fa, const Y& yb, const Y& fb, Out& out,
                   std::size_t n) {
  const double h = tb - ta, s = h > 0.0 ? (t - ta) / h : 1.0;
  const double h00 = (1 + 2 * s) * (1 - s) * (1 - s), h10 = s * (1 - s) * (1 - s), h01 = s * s * (3 - 2 * s),
               h11 = s * s * (s - 1);
  for (std::size_t k = 0; k < n; ++k) out[k] = h00 * ya[k] + h01 * yb[k] + h * (h10 * fa[k] + h11 * fb[k]);
}

template <class System>
class ImexArk43 {
 public:
  using State = StageState;  // 64-byte aligned, as the other steppers' (stage_operations.hpp)

  ImexArk43(System& sys, double abs_tol, double rel_tol)
      : sys_(sys), abs_(abs_tol), rel_(rel_tol), mech_(sys.mechanical()), n_(0), m_(static_cast<int>(mech_.size())),
        q_(m_ / 2), dim_(sys.mechanical_dimension()) {
    if (dim_ < 1 || m_ % (2 * dim_) != 0)
      throw std::invalid_argument("ark4: the mechanical entries must come in blocks of d positions and d velocities");
    for (int j = 0; j < q_; ++j) pos_.push_back(2 * dim_ * (j / dim_) + j % dim_);
  }

  /// Fixed steps of the given size, every step accepted (convergence tests);
  /// 0 restores step control.
  void set_fixed_step(double h) { fixed_ = h; }

  template <class X>
  void initialize(const X& x, double t, double dt) {
    n_ = static_cast<int>(x.size());
    if (static_cast<int>(y_.size()) != n_) allocate();
    std::copy_n(x.data(), n_, y_.data());
    t_ = t;
    dt_ = dt;
    have_f_ = false;
  }

  /// One accepted step (rejected attempts are retried inside). Returns the
  /// step's interval.
  std::pair<double, double> do_step() {
    if (!have_f_) {
      sys_.full(y_.data(), f_.data(), t_);
      have_f_ = true;
    }
    for (int fails = 0;; ++fails) {
      if (fails >= 500) throw boost::numeric::odeint::step_adjustment_error("ark4: 500 rejected steps in a row");
      const double h = fixed_ > 0.0 ? fixed_ : dt_;
      double err = 0.0;
      const bool solved = attempt(h, err);
      if (fixed_ > 0.0) {
        if (!solved) throw boost::numeric::odeint::step_adjustment_error("ark4: Newton failed at a fixed step");
        err = 0.0;
      }
      if (!solved) {  // Newton did not converge
        ++rejected_;
        dt_ = 0.25 * h;
        jacobian_age_ = kJacobianMaxAge;  // a fresh Jacobian for the retry
        continue;
      }
      if (!(err <= 1.0)) {
        ++rejected_;
        dt_ = h * std::max(0.2, 0.9 * std::pow(err, -0.25));
        if (!std::isfinite(dt_)) dt_ = 0.2 * h;
        continue;
      }
      // Accepted: y_new becomes the state, f at it the next step's first stage.
      t_old_ = t_;
      y_old_.swap(y_);
      f_old_.swap(f_);
      y_.swap(y_new_);
      t_ = t_old_ + h;
      sys_.full(y_.data(), f_.data(), t_);
      ++accepted_;
      ++jacobian_age_;
      const double grow = err < 0.5 ? 0.9 * std::pow(std::max(err, 1e-4), -0.25) : 1.0;
      dt_ = h * std::min(5.0, std::max(1.0, grow));
      return {t_old_, t_};
    }
  }

  /// Cubic Hermite interpolant over the last step.
  template <class X>
  void calc_state(double t, X& out) const {
    cubic_hermite(t, t_old_, t_, y_old_, f_old_, y_, f_, out, static_cast<std::size_t>(n_));
  }

  const State& current_state() const { return y_; }
  const State& previous_state() const { return y_old_; }
  double current_time() const { return t_; }
  double previous_time() const { return t_old_; }
  double current_time_step() const { return dt_; }
  long accepted() const { return accepted_; }
  long rejected() const { return rejected_; }

 private:
  static constexpr int kStages = 6;
  static constexpr double kGamma = 0.25;
  static constexpr int kJacobianMaxAge = 20;  // accepted steps before the stiff Jacobian is formed again
  static constexpr int kNewtonMaxIter = 8;
  static constexpr double kNewtonTol = 0.01;  // last Newton update, in units of the error tolerance

  void allocate() {
    y_.resize(n_);
    y_old_.resize(n_);
    y_new_.resize(n_);
    f_.resize(n_);
    f_old_.resize(n_);
    stage_.resize(n_);
    err_.resize(n_);
    for (auto& k : ke_) k.resize(n_);
    for (auto& k : ki_) k.resize(m_);
    z_.resize(m_);
    r_.resize(m_);
    g_.resize(m_);
    zp_.resize(m_);
    gp_.resize(m_);
    J_.resize(m_, m_);
    iteration_.resize(q_, q_);
    res_.resize(q_);
    inverse_.resize(q_, q_);
    dz_.resize(q_);
    weight_.resize(m_);
    jacobian_age_ = kJacobianMaxAge;
  }

  // Difference-quotient Jacobian of the stiff part at y_ (mechanical entries only).
  void form_jacobian() {
    for (int a = 0; a < m_; ++a) z_[a] = y_[mech_[a]];
    stiff_at(z_, g_);
    for (int b = 0; b < m_; ++b) {
      const double zb = z_[b], d = 1e-7 * std::max(1.0, std::abs(zb));
      zp_ = z_;
      zp_[b] = zb + d;
      stiff_at(zp_, gp_);
      J_.col(b) = (gp_ - g_) / d;
    }
    jacobian_age_ = 0;
    factored_h_ = -1.0;
  }

  // The stiff part at mechanical values z (the rest of stage_ is not read).
  void stiff_at(const Eigen::VectorXd& z, Eigen::VectorXd& out) {
    for (int a = 0; a < m_; ++a) stage_[mech_[a]] = z[a];
    sys_.stiff(stage_.data(), out.data());
  }

  // Mechanical entry of velocity unknown j (body j / d, axis j % d), and of the matching position.
  int position_entry(int j) const { return pos_[j]; }
  int velocity_entry(int j) const { return pos_[j] + dim_; }

  // Solve z = r + hγ f_I(z) from the guess in z_ (simplified Newton) on the velocities u: with
  // p = r_p + hγ u the residual is u − r_v − hγ a(r_p + hγ u, u).
  bool solve_stage(double h) {
    const double hg = h * kGamma;
    double *z = z_.data(), *res = res_.data(), *w = weight_.data();
    const double *r = r_.data(), *g = g_.data(), *d = dz_.data();
    for (int a = 0; a < m_; ++a) w[a] = 1.0 / (abs_ + rel_ * std::abs(r[a]));  // the tolerance's scale
    for (int j = 0; j < q_; ++j) z[position_entry(j)] = r[position_entry(j)] + hg * z[velocity_entry(j)];
    eta_ = std::pow(std::max(eta_, 1e-16), 0.8);
    double norm_prev = 0.0;
    for (int it = 0; it < kNewtonMaxIter; ++it) {
      stiff_at(z_, g_);
      for (int j = 0; j < q_; ++j) {
        const int v = velocity_entry(j);
        res[j] = z[v] - r[v] - hg * g[v];
      }
      dz_.noalias() = inverse_ * res_;
      double norm = 0.0;
      for (int j = 0; j < q_; ++j) {
        const int v = velocity_entry(j), p = position_entry(j);
        z[v] -= d[j];
        z[p] -= hg * d[j];
        norm = std::max({norm, std::abs(d[j]) * w[v], hg * std::abs(d[j]) * w[p]});
      }
      if (!std::isfinite(norm)) return false;
      if (it > 0) {
        const double theta = norm / norm_prev;
        if (theta >= 0.99) return false;
        eta_ = theta / (1.0 - theta);
      }
      if (eta_ * norm <= kNewtonTol || norm <= 1e-3 * kNewtonTol) return true;
      norm_prev = norm;
    }
    return false;
  }

  bool attempt(double h, double& err) {
    if (jacobian_age_ >= kJacobianMaxAge) form_jacobian();
    // Simplified Newton: the iteration matrix is kept while h stays within 20% of the h it was formed for.
    if (!(std::abs(h - factored_h_) <= 0.2 * factored_h_)) {
      // d(residual)/du = I − hγ (hγ ∂a/∂p + ∂a/∂v), from the velocity rows of J_.
      const double hg = h * kGamma;
      for (int k = 0; k < q_; ++k)
        for (int j = 0; j < q_; ++j)
          iteration_(j, k) = (j == k ? 1.0 : 0.0) - hg * (hg * J_(velocity_entry(j), position_entry(k)) +
                                                        J_(velocity_entry(j), velocity_entry(k)));
      // q_ is a dozen at most: with the inverse each solve is one matrix–vector product.
      inverse_ = iteration_.partialPivLu().inverse();
      factored_h_ = h;
    }
    // Stage 1: y_n itself (explicit).
    sys_.stiff(y_.data(), ki_[0].data());
    ke_[0] = f_;
    for (int a = 0; a < m_; ++a) ke_[0][mech_[a]] -= ki_[0][a];
    for (int i = 1; i < kStages; ++i) {
      const double* terms[kStages + 1] = {y_.data()};
      double coef[kStages + 1] = {1.0};
      for (int j = 0; j < i; ++j) {
        terms[j + 1] = ke_[j].data();
        coef[j + 1] = h * kAE[i][j];
      }
      linear_combination(stage_.data(), n_, i + 1, terms, coef);
      for (int a = 0; a < m_; ++a) r_[a] = stage_[mech_[a]];
      for (int j = 0; j < i; ++j) r_ += (h * kAI[i][j]) * ki_[j];
      z_ = r_ + (h * kGamma) * ki_[i - 1];
      if (!solve_stage(h)) return false;
      // The stage's stiff derivative from its equation, z = r + hγ f_I(z) (no further evaluation).
      for (int a = 0; a < m_; ++a) {
        stage_[mech_[a]] = z_[a];
        ki_[i][a] = (z_[a] - r_[a]) / (h * kGamma);
      }
      sys_.full(stage_.data(), ke_[i].data(), t_ + kC[i] * h);
      for (int a = 0; a < m_; ++a) ke_[i][mech_[a]] -= ki_[i][a];
    }
    {
      const double* terms[kStages + 1] = {y_.data()};
      double coef[kStages + 1] = {1.0}, coef_err[kStages];
      for (int j = 0; j < kStages; ++j) {
        terms[j + 1] = ke_[j].data();
        coef[j + 1] = h * kB[j];
        coef_err[j] = h * (kB[j] - kD[j]);
      }
      linear_combination(y_new_.data(), n_, kStages + 1, terms, coef);
      linear_combination(err_.data(), n_, kStages, terms + 1, coef_err);
    }
    for (int a = 0; a < m_; ++a) {
      double yi = 0.0, ei = 0.0;
      for (int j = 0; j < kStages; ++j) {
        yi += h * kB[j] * ki_[j][a];
        ei += h * (kB[j] - kD[j]) * ki_[j][a];
      }
      y_new_[mech_[a]] += yi;
      err_[mech_[a]] += ei;
    }
    // odeint's error norm: max |e| / (abs + rel (|y_n| + h |f_n|)), NaN entries skipped as there (the
    // observer reports a NaN state).
    err = weighted_error_norm(err_.data(), n_, y_.data(), f_.data(), nullptr, abs_, rel_, 1.0, h);
    return true;
  }

  // ARK4(3)6L[2]SA: explicit and implicit stage coefficients, weights b, embedded weights d, nodes c.
  static constexpr double kAE[6][6] = {
      {0, 0, 0, 0, 0, 0},
      {0.5, 0, 0, 0, 0, 0},
      {13861.0 / 62500.0, 6889.0 / 62500.0, 0, 0, 0, 0},
      {-116923316275.0 / 2393684061468.0, -2731218467317.0 / 15368042101831.0, 9408046702089.0 / 11113171139209.0,
       0, 0, 0},
      {-451086348788.0 / 2902428689909.0, -2682348792572.0 / 7519795681897.0, 12662868775082.0 / 11960479115383.0,
       3355817975965.0 / 11060851509271.0, 0, 0},
      {647845179188.0 / 3216320057751.0, 73281519250.0 / 8382639484533.0, 552539513391.0 / 3454668386233.0,
       3354512671639.0 / 8306763924573.0, 4040.0 / 17871.0, 0}};
  static constexpr double kAI[6][6] = {
      {0, 0, 0, 0, 0, 0},
      {0.25, 0.25, 0, 0, 0, 0},
      {8611.0 / 62500.0, -1743.0 / 31250.0, 0.25, 0, 0, 0},
      {5012029.0 / 34652500.0, -654441.0 / 2922500.0, 174375.0 / 388108.0, 0.25, 0, 0},
      {15267082809.0 / 155376265600.0, -71443401.0 / 120774400.0, 730878875.0 / 902184768.0,
       2285395.0 / 8070912.0, 0.25, 0},
      {82889.0 / 524892.0, 0, 15625.0 / 83664.0, 69875.0 / 102672.0, -2260.0 / 8211.0, 0.25}};
  static constexpr double kB[6] = {82889.0 / 524892.0, 0, 15625.0 / 83664.0, 69875.0 / 102672.0, -2260.0 / 8211.0,
                                   0.25};
  static constexpr double kD[6] = {4586570599.0 / 29645900160.0, 0, 178811875.0 / 945068544.0,
                                   814220225.0 / 1159782912.0, -3700637.0 / 11593932.0, 61727.0 / 225920.0};
  static constexpr double kC[6] = {0, 0.5, 83.0 / 250.0, 31.0 / 50.0, 17.0 / 20.0, 1.0};

  System& sys_;
  double abs_, rel_;
  const std::vector<int>& mech_;
  int n_, m_, q_, dim_;  // state size, mechanical entries, velocity unknowns, positions per body
  std::vector<int> pos_;  // mechanical entry of each velocity unknown's position
  State y_, y_old_, y_new_, f_, f_old_, stage_, err_;
  State ke_[kStages];
  Eigen::VectorXd ki_[kStages], z_, r_, g_, dz_, zp_, gp_, res_, weight_;
  Eigen::MatrixXd J_, iteration_, inverse_;
  double t_ = 0.0, t_old_ = 0.0, dt_ = 0.0, factored_h_ = -1.0;
  bool have_f_ = false;
  double eta_ = 1.0;
  double fixed_ = 0.0;
  int jacobian_age_ = kJacobianMaxAge;
  long accepted_ = 0, rejected_ = 0;
};

}  // namespace slung
