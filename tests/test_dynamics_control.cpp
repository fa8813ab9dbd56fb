// Controllers (MODEL.md §4–§5): NN adaptation against a constant unknown
// force, AFBL with inertia mismatch, thrust/attitude mapping, APF.
#include "test_dynamics_common.hpp"

#include <slung/dynamics/controllers.hpp>
#include <slung/dynamics/rbf.hpp>
#include <slung/dynamics/rotation.hpp>

#include <boost/numeric/odeint.hpp>
#include <gtest/gtest.h>

#include <cmath>

namespace slung {
namespace {

namespace odeint = boost::numeric::odeint;
constexpr double g = kGravity;

/// Settled position error of one UAV hovering in a steady wind with UAV drag
/// (an unknown constant force c_d w = 0.3 N): mean |p − p_r| over [20, 25] s.
double settled_error_in_wind(bool with_nn, double* weight_norm = nullptr) {
  Scenario s = test::hover_scenario(1, Vec3(0, 0, 5));
  s.plant.air.wind = Vec3(3, 0, 0);
  s.plant.air.drag_uav = 0.1;
  if (!with_nn) {
    s.control.rbf.neurons = 0;
    s.control.rbf.bias = false;
  }
  ClosedLoop cl(s);
  State x = cl.initial_state();
  odeint::runge_kutta4<State> stepper;
  const double dt = 1e-3;
  double sum = 0.0;
  int count = 0;
  for (int k = 0; k < 25000; ++k) {
    stepper.do_step(std::ref(cl), x, k * dt, dt);
    if (k >= 20000) {
      sum += (view(cl.layout(), x).uav_position(0) - Vec3(0, 0, 5)).norm();
      ++count;
    }
  }
  if (weight_norm) *weight_norm = view(cl.layout(), x).weights(0).norm();
  return sum / count;
}

TEST(Nngdac, NetworkRemovesSteadyErrorOfConstantForce) {
  double w_nn = 0.0;
  const double e_nn = settled_error_in_wind(true, &w_nn);
  const double e_pd = settled_error_in_wind(false);
  std::printf("[ nngdac   ] settled error: NN %.4f m, PD %.4f m, |M|_F %.3f\n", e_nn, e_pd, w_nn);
  // PD alone: k ρ e = F / m_eff, about 0.3 / (0.629 · 8) = 0.06 m.
  EXPECT_GT(e_pd, 0.03);
  EXPECT_LT(e_nn, 0.3 * e_pd);
  EXPECT_GT(w_nn, 0.01);  // the weights did adapt
}

TEST(Nngdac, CommandAndWeightLawAsWritten) {
  // The pair with a_21 = 1.5 and b_2 = 0.5 (d_2 + b_2 = 2), one evaluation at a
  // hand-made state: e1, e2, r, u_i and dM̂_i/dt of MODEL.md §3–4.1 written out.
  Scenario s = test::hover_scenario(2, Vec3(0, 0, 5));
  s.reference.kind = ReferenceKind::circle;  // v_r ≠ 0
  s.graph.adjacency(1, 0) = 1.5;
  s.graph.pinning[1] = 0.5;
  ClosedLoop cl(s);
  State x = cl.initial_state();
  auto xv = view(cl.layout(), x);
  xv.uav_position(0) += Vec3(0.1, -0.2, 0.05);
  xv.uav_position(1) += Vec3(-0.3, 0.1, 0.2);
  xv.uav_velocity(0) = Vec3(0.2, 0.1, -0.1);
  xv.uav_velocity(1) = Vec3(-0.4, 0.3, 0.2);
  for (int r = 0; r < cl.layout().n_basis; ++r) {
    xv.weights(1).row(r) = Eigen::RowVector3d(0.01 * r, -0.02, 0.005 * r * r);
  }
  State dx(x.size());
  Diagnostics d = cl.make_diagnostics();
  const double t = 1.3;
  cl.evaluate(x, t, &dx, d);
  const ReferenceSample ref = evaluate_reference(s.reference, t);
  const Vec3 D1 = s.formation.offsets[0], D2 = s.formation.offsets[1];
  const Vec3 p1 = xv.uav_position(0), p2 = xv.uav_position(1);
  const Vec3 v1 = xv.uav_velocity(0), v2 = xv.uav_velocity(1);
  const Vec3 e1 = 1.5 * ((p1 - D1) - (p2 - D2)) + 0.5 * (ref.p - (p2 - D2));
  const Vec3 e2 = 1.5 * (v1 - v2) + 0.5 * (ref.v - v2);
  const Vec3 r = e2 + 1.0 * e1;
  EXPECT_LT((d.e1[1] - e1).norm(), 1e-14);
  EXPECT_LT((d.e2[1] - e2).norm(), 1e-14);
  EXPECT_LT((d.r[1] - r).norm(), 1e-14);
  // UAV 1: pinned only.
  EXPECT_LT((d.e1[0] - (ref.p - (p1 - D1))).norm(), 1e-14);
  EXPECT_LT((d.e2[0] - (ref.v - v1)).norm(), 1e-14);
  // φ(z) by hand.
  const auto c = halton_centres(25);
  Eigen::VectorXd phi(26);
  phi[0] = 1.0;
  Eigen::Matrix<double, 6, 1> z;
  z << e1 / 1.0, v2 / 2.0;
  for (int k = 0; k < 25; ++k) phi[1 + k] = std::exp(-(c.row(k).transpose() - z).squaredNorm() / 0.5);
  const Eigen::MatrixXd M = xv.weights(1);
  const Vec3 h_hat = M.transpose() * phi;
  const Vec3 u = 8.0 * r - h_hat + (1.0 / 2.0) * e2;
  EXPECT_LT((d.u_cmd[1] - u).norm(), 1e-12);
  const Eigen::MatrixXd dM = -10.0 * phi * r.transpose() * 2.0 - 0.01 * 10.0 * M;
  EXPECT_LT((Eigen::MatrixXd(view(cl.layout(), dx).weights(1)) - dM).norm(), 1e-12);
  EXPECT_GT(h_hat.norm(), 0.01);  // the NN term is really exercised
}

TEST(ThrustMapping, AttitudeAndThrustFromAcceleration) {
  const ThrustParams p;
  const ThrustMapping yawed(p, 0.529, 0.4), map(p, 0.529, 0.0);
  Vec3 xi;
  // Small command, yaw 0.4: R(ξ_d) e3 u1 / m_ff reproduces u + g e3.
  const Vec3 u(0.7, -0.4, 0.3);
  const double u1 = yawed.map(u, xi);
  EXPECT_EQ(xi[2], 0.4);
  EXPECT_LT((body_z_world(xi) * u1 / 0.529 - (u + g * Vec3::UnitZ())).norm(), 1e-12);
  // Tilt limit per angle, vertical acceleration kept.
  const double u1b = map.map(Vec3(30, 0, 0), xi);
  EXPECT_NEAR(xi[1], p.tilt_max, 1e-15);
  EXPECT_NEAR(body_z_world(xi)[2] * u1b / 0.529, g, 1e-12);
  // No commanded free fall.
  EXPECT_NEAR(map.map(Vec3(0, 0, -20), xi), 0.529 * 0.2 * g, 1e-12);
  // Both angles limited at once (roll via −u_y).
  const double u1c = map.map(Vec3(30, -30, 0), xi);
  EXPECT_NEAR(xi[0], p.tilt_max, 1e-15);
  EXPECT_NEAR(xi[1], p.tilt_max, 1e-15);
  EXPECT_NEAR(body_z_world(xi)[2] * u1c / 0.529, g, 1e-12);
}

/// Rotational dynamics of one UAV under AFBL: ξ, ξ̇ (plant), x_c, ẋ_c, χ̂.
struct AttitudeLoop {
  RotationalModel plant;
  CommandFilter filter;
  Afbl afbl;
  Vec3 (*command)(double);
  void operator()(const State& x, State& dx, double t) const {
    using M = Eigen::Map<const Vec3>;
    using O = Eigen::Map<Vec3>;
    const M xi(&x[0]), rate(&x[3]), xc(&x[6]), xc_rate(&x[9]), chi(&x[12]);
    const Vec3 xc_acc = filter.acceleration(command(t), xc, xc_rate);
    Vec3 chi_rate;
    const Vec3 tau = afbl.torque(xi, rate, xc, xc_rate, xc_acc, chi, chi_rate);
    O{&dx[0]} = rate;
    O{&dx[3]} = plant.acceleration(rate, tau, 0.0);
    O{&dx[6]} = xc_rate;
    O{&dx[9]} = xc_acc;
    O{&dx[12]} = chi_rate;
  }
  /// The lumped term χ = ξ̈_plant − f_nom − G_nom u_τ at state x.
  Vec3 lumped(const State& x, double t, const RotationalModel& nominal) const {
    State dx(15);
    (*this)(x, dx, t);
    const Eigen::Map<const Vec3> xi(&x[0]), rate(&x[3]), xc(&x[6]), xc_rate(&x[9]), chi(&x[12]);
    Vec3 unused;
    const Vec3 tau = afbl.torque(xi, rate, xc, xc_rate, Eigen::Map<const Vec3>(&dx[9]), chi, unused);
    return Eigen::Map<const Vec3>(&dx[3]) - nominal.coupling_terms(rate) - nominal.gain.cwiseProduct(tau);
  }
};

TEST(Afbl, TracksStepWithInertiaMismatchAndLearnsLumpedTerm) {
  const QuadrotorParams q;
  const RotationalModel nominal(q.inertia, q.arm_length, q.rotor_inertia);
  const AfblParams p;
  AttitudeLoop loop{RotationalModel(1.2 * q.inertia, q.arm_length, q.rotor_inertia),
                    CommandFilter(p), Afbl(p, nominal), nullptr};
  odeint::runge_kutta4<State> stepper;
  const double dt = 1e-3;

  // Attitude step.
  loop.command = [](double) { return Vec3(0.2, -0.15, 0.3); };
  State x(15, 0.0);
  for (int k = 0; k < 3000; ++k) stepper.do_step(std::ref(loop), x, k * dt, dt);
  EXPECT_LT((Eigen::Map<const Vec3>(&x[0]) - Vec3(0.2, -0.15, 0.3)).norm(), 1e-3);
  EXPECT_LT(Eigen::Map<const Vec3>(&x[3]).norm(), 1e-2);

  // Constant roll and pitch rates: yaw needs a steady torque against the
  // cross-coupling, which the 20% inertia mismatch turns into a constant
  // lumped term χ_ψ = 0.2 f_ψ. χ̂ converges to it.
  loop.command = [](double t) { return Vec3(2.0 * t, 2.0 * t, 0.0); };
  State y(15, 0.0);
  for (int k = 0; k < 40000; ++k) stepper.do_step(std::ref(loop), y, k * dt, dt);
  const Vec3 chi = loop.lumped(y, 40.0, nominal);
  const Vec3 chi_hat(y[12], y[13], y[14]);
  const double expected = 0.2 * nominal.coupling[2] * 4.0;  // 0.2 (Ix−Iy)/Iz φ̇ θ̇
  std::printf("[ afbl     ] chi_psi %.4f (expected %.4f), chi_hat_psi %.4f\n", chi[2], expected, chi_hat[2]);
  EXPECT_NEAR(chi[2], expected, 0.02 * std::abs(expected));
  EXPECT_NEAR(chi_hat[2], chi[2], 0.05 * std::abs(chi[2]));
  EXPECT_LT((chi_hat - chi).norm(), 0.05 * std::abs(chi[2]));
}

TEST(Afbl, ProjectionKeepsEstimateInBounds) {
  const QuadrotorParams q;
  const RotationalModel nominal(q.inertia, q.arm_length, q.rotor_inertia);
  AfblParams p;
  p.chi_max = 0.05;
  const Afbl afbl(p, nominal);
  Vec3 rate_out;
  // At the upper bound with the law pointing outward (s < 0): frozen.
  afbl.torque(Vec3(0.1, 0, 0), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(),
              Vec3(0.05, -0.05, 0), rate_out);
  EXPECT_EQ(rate_out[0], 0.0);
  // At the lower bound, the law pointing inward: free.
  afbl.torque(Vec3(0, 0.1, 0), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(),
              Vec3(0.05, -0.05, 0), rate_out);
  EXPECT_GT(rate_out[1], 0.0);
  // The value used is clipped: χ̂ = 10 acts like 0.05.
  const Vec3 a = afbl.torque(Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(),
                             Vec3(10, 0, 0), rate_out);
  const Vec3 b = afbl.torque(Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(),
                             Vec3(0.05, 0, 0), rate_out);
  EXPECT_EQ(a, b);
}

TEST(Apf, RepulsionAndTangentialVirtualForce) {
  const ApfParams a;  // K_e 2, K_vir 0.5, ρ_obs 3
  const Obstacle o{Vec3::Zero(), 0.5};
  const Vec3 p(1.5, 0, 0);  // ρ = 1
  const Vec3 goal(-3, 1, 0);
  const Vec3 E = apf_field(a, p, goal, o);
  const Vec3 n = Vec3::UnitX();
  EXPECT_NEAR(E.dot(n), 2.0 * (1 - 1.0 / 3.0), 1e-12);  // E_rep along n; E_vir ⟂ n
  const Vec3 tang = E - E.dot(n) * n;
  EXPECT_NEAR(tang.norm(), 0.5 / 1.0, 1e-12);
  EXPECT_GT(tang[1], 0.0);  // toward the goal's side
  EXPECT_NEAR(tang[2], 0.0, 1e-15);
  // Outside the influence radius: nothing.
  EXPECT_EQ(apf_field(a, Vec3(3.6, 0, 0), goal, o), Vec3::Zero());
  EXPECT_NE(apf_field(a, Vec3(3.4, 0, 0), goal, o), Vec3::Zero());
  // Goal straight behind the obstacle: tangent from e3 × n, still ⟂ n.
  const Vec3 E2 = apf_field(a, p, Vec3(-5, 0, 0), o);
  EXPECT_NEAR((E2 - E2.dot(n) * n).norm(), 0.5, 1e-12);
  EXPECT_NEAR((E2 - E2.dot(n) * n).dot(n), 0.0, 1e-15);
  // ρ clamped at ρ_min inside the field.
  const Vec3 E3 = apf_field(a, Vec3(0.51, 0, 0), goal, o);
  EXPECT_NEAR(E3.dot(n), 2.0 * (1 - 0.05 / 3.0) / (0.05 * 0.05), 1e-9);
  EXPECT_TRUE(E3.allFinite());
}

TEST(Apf, SumVersusOwnSharing) {
  Scenario s = test::hover_scenario(2, Vec3(0, 0, 5));
  s.obstacles.push_back(Obstacle{Vec3(-1.5, 0, 5), 0.0});  // 1.5 m from UAV 1, 2.5 m from UAV 2
  ClosedLoop sum(s);
  Diagnostics d = sum.make_diagnostics();
  sum.evaluate(sum.initial_state(), 0.0, nullptr, d);
  const Vec3 goal1 = Vec3(0, 0, 5), goal2 = Vec3(1, 0, 5);
  const Vec3 E1 = apf_field(s.control.apf, goal1, goal1, s.obstacles[0]);
  const Vec3 E2 = apf_field(s.control.apf, goal2, goal2, s.obstacles[0]);
  EXPECT_LT((d.a_obs[0] - (E1 + E2)).norm(), 1e-12);
  EXPECT_LT((d.a_obs[1] - (E1 + E2)).norm(), 1e-12);
  s.control.apf.share = ApfShare::own;
  ClosedLoop own(s);
  own.evaluate(own.initial_state(), 0.0, nullptr, d);
  EXPECT_LT((d.a_obs[0] - E1).norm(), 1e-12);
  EXPECT_LT((d.a_obs[1] - E2).norm(), 1e-12);
  EXPECT_GT(E2.norm(), 0.0);
  EXPECT_GT(E1.norm(), E2.norm());
}

}  // namespace
}  // namespace slung
