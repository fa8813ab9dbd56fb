#pragma once
/// \file plant.hpp
/// The plant of MODEL.md §1: quadrotors (Euler-rate model, §1.1), the load
/// and cables (`dynamic` spring–damper or `quasi_static` Lami, §1.2), ground
/// contact and air (§1.3). Inputs are the *applied* rotor quantities (after
/// the mixer), so the plant can be driven on its own (energy and pendulum
/// tests) or by the controllers (ClosedLoop).
#include <slung/dynamics/constants.hpp>
#include <slung/dynamics/diagnostics.hpp>
#include <slung/dynamics/state_layout.hpp>
#include <slung/scenario.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <vector>

namespace slung {

/// Applied inputs of one UAV: u = (u1 N, u2 N, u3 N, u4 N m) and the residual
/// rotor speed Ω (rad/s) of the gyroscopic term.
struct UavInput {
  Eigen::Vector4d u = Eigen::Vector4d::Zero();
  double omega_residual = 0.0;
};

/// Euler-rate rotational dynamics (MODEL.md §1.1, paper eq. 4 corrected):
///     φ̈ = θ̇ψ̇ (Iy−Iz)/Ix − (J_R/Ix) θ̇ Ω + (L/Ix) u2
///     θ̈ = φ̇ψ̇ (Iz−Ix)/Iy + (J_R/Iy) φ̇ Ω + (L/Iy) u3
///     ψ̈ = φ̇θ̇ (Ix−Iy)/Iz + (1/Iz) u4
struct RotationalModel {
  Eigen::Vector3d coupling = Eigen::Vector3d::Zero();  ///< (Iy−Iz)/Ix, (Iz−Ix)/Iy, (Ix−Iy)/Iz
  Eigen::Vector3d gain = Eigen::Vector3d::Zero();      ///< G = (L/Ix, L/Iy, 1/Iz)
  double gyro_x = 0.0, gyro_y = 0.0;                   ///< J_R/Ix, J_R/Iy

  RotationalModel() = default;
  RotationalModel(const Eigen::Vector3d& inertia, double arm, double rotor_inertia) {
    const double ix = inertia[0], iy = inertia[1], iz = inertia[2];
    coupling = {(iy - iz) / ix, (iz - ix) / iy, (ix - iy) / iz};
    gain = {arm / ix, arm / iy, 1.0 / iz};
    gyro_x = rotor_inertia / ix;
    gyro_y = rotor_inertia / iy;
  }
  /// The cross-coupling terms f(ξ̇) (no gyroscopic term).
  Eigen::Vector3d coupling_terms(const Eigen::Vector3d& rate) const {
    return {coupling[0] * rate[1] * rate[2], coupling[1] * rate[0] * rate[2],
            coupling[2] * rate[0] * rate[1]};
  }
  /// ξ̈ for rates ξ̇, torque inputs (u2, u3, u4) and Ω.
  Eigen::Vector3d acceleration(const Eigen::Vector3d& rate, const Eigen::Vector3d& u_tau,
                               double omega) const {
    Eigen::Vector3d a = coupling_terms(rate) + gain.cwiseProduct(u_tau);
    a[0] -= gyro_x * rate[1] * omega;
    a[1] += gyro_y * rate[0] * omega;
    return a;
  }
};

/// Quasi-static load (MODEL.md §1.2, N ≤ 2): where the load hangs and what
/// the cables pull.
struct QuasiStaticLoad {
  Vec3 p_load = Vec3::Zero();
  double tension[2] = {0.0, 0.0};        ///< T_i (N)
  Vec3 n[2] = {-Vec3::UnitZ(), -Vec3::UnitZ()};  ///< unit vectors UAV i → load
  bool on_ground = false;
  bool overstretched = false;            ///< N = 2 spheres do not meet (run fails)
};

/// Solve the quasi-static hang for n = 1 or 2 UAVs at p_uav with rest
/// lengths l. `ground` enables the resting-on-the-ground case (z < 0).
QuasiStaticLoad solve_quasi_static(int n, const Vec3* p_uav, const double* l, double m_load,
                                   bool ground);

/// Rest position of the load under UAVs fixed at p_uav with elastic cables
/// (tension k_c s for stretch s > 0, no ground): the minimiser of
/// m_l g z + Σ ½ k_c max(0, |p − p_i| − l_i)², found by damped Newton (the
/// energy is convex, so the minimum is global). MODEL.md §6.
Vec3 elastic_equilibrium(const std::vector<Vec3>& p_uav, const std::vector<double>& l,
                         double k_c, double m_load);

/// Resolved plant parameters and the plant part of the right-hand side.
class Plant {
 public:
  Plant() = default;
  explicit Plant(const Scenario& s);

  const StateLayout& layout() const { return layout_; }

  /// Writes the plant rows of dxdt (p, v, ξ, ξ̇ of each UAV; p_l, v_l in the
  /// dynamic model) from the applied inputs in[0..N-1]; leaves the controller
  /// rows untouched. diag (optional) receives tensions, cable forces and the
  /// load's position/velocity/ground/overstretch flags; with dxdt null it
  /// does only that.
  void derivative(const double* x, double t, const UavInput* in, double* dxdt,
                  Diagnostics* diag) const;

  /// The stiff part of the plant rows (MODEL.md §7, the IMEX stepper): for
  /// every body (UAVs, and the load in the dynamic model) ṗ = v and v̇ =
  /// (cable + ground force) / mass, written at the entries of
  /// mechanical_indices() into f (one value per index, in that order). It
  /// reads only those entries of x. Gravity, thrust and drag are not in it.
  void stiff_derivative(const double* x, double* f) const;
  /// State indices the stiff part reads and writes: p(3) v(3) of each UAV,
  /// then p_l(3) v_l(3) in the dynamic model.
  const std::vector<int>& mechanical_indices() const { return mech_; }

  /// Mechanical energy of the dynamic model (J): kinetic (translational and
  /// Euler-rate ½ Σ I ξ̇², which the Euler-rate model conserves), gravity, and
  /// cable elastic energy. Ground contact energy is not included.
  double energy(const double* x) const;

  /// Where the right-hand side jumps (MODEL.md §1.2, §1.3): a cable going
  /// taut while stretching (tension jumps by c_c ṡ) and a body touching the
  /// ground (the contact damping and friction start). One function per
  /// surface, positive exactly where the plant treats the mode as on:
  /// g = s_i for each cable of the dynamic model (taut iff s_i > 0), then
  /// g = −z for each UAV and for the load (contact iff z < 0; in the
  /// quasi-static model z of the hanging point, where the Lami tensions
  /// start or stop); none for a disabled ground. SwitchLocator
  /// (sim/switch_locator.hpp) locates their sign changes.
  int switching_count() const;
  void switching_functions(const double* x, double* g) const;
  /// A cable going slack is continuous (T → 0 as s → 0⁺ with ṡ ≤ 0); a body
  /// leaving the ground is not (its friction stops).
  bool switch_jumps_off(int k) const { return quasi_static_ || k >= n_; }

  /// The cables' tensions T_i (N) and the load's position from the state
  /// alone, as derivative() computes them (MODEL.md §1.2); for the metrics'
  /// points between samples (§8). `on_ground` and `overstretched` as in
  /// Diagnostics. With dxdt (ẋ at x) and `rate`, also dT_i/dt of a taut cable
  /// of the dynamic model, k_c ṡ + c_c s̈ (0 for a slack one; NaN in the
  /// quasi-static model, whose tensions are no function of integrated velocities).
  void cables(const double* x, double* tension, Vec3& p_load, bool& on_ground, bool& overstretched,
              const double* dxdt = nullptr, double* rate = nullptr) const;

  /// The load's position from the state alone (integrated, or the
  /// quasi-static hang), as cables() gives it.
  Vec3 load_position(const double* x) const;

  /// Wind velocity at t (m/s), MODEL.md §1.3.
  Vec3 wind(double t) const;

  double uav_mass() const { return m_q_; }       ///< plant m_q (scaled)
  double load_mass() const { return m_l_; }
  const RotationalModel& rotational() const { return rot_; }

 private:
  /// derivative(); rates = false: diagnostics only (dxdt unused).
  template <bool rates>
  void derivative(const double* x, double t, const UavInput* in, double* dxdt, Diagnostics* diag) const;
  /// Penalty ground force (N) on a body of the given ground coefficients.
  struct Contact { double k = 0, c = 0, ct = 0; };
  static Vec3 ground_force(const Contact& c, const Vec3& p, const Vec3& v) {
    if (!(p[2] < 0.0)) return Vec3::Zero();
    const double normal = std::max(0.0, -c.k * p[2] - c.c * v[2]);
    return {-c.ct * v[0], -c.ct * v[1], normal};
  }

  StateLayout layout_;
  int n_ = 0;
  bool quasi_static_ = false;
  bool ground_ = true;
  double m_q_ = 0, m_l_ = 0;
  RotationalModel rot_;
  Vec3 inertia_ = Vec3::Zero();  // plant Ix, Iy, Iz (scaled)
  std::vector<double> l_;
  double k_c_ = 0, c_c_ = 0;
  Contact contact_uav_, contact_load_;
  AirParams air_;
  bool air_on_ = false;
  std::vector<int> mech_;
};

}  // namespace slung
