// Plant physics against independent laws (MODEL.md §1, §6): Lami at the hover
// equilibrium, pendulum period, energy conservation, rotation and the
// written-out equations of motion, quasi-static corner cases, ground.
#include "test_dynamics_common.hpp"

#include <slung/dynamics/rotation.hpp>

#include <boost/numeric/odeint.hpp>
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <random>

namespace slung {
namespace {

namespace odeint = boost::numeric::odeint;
constexpr double g = kGravity;

/// Lami's tensions from the cable directions n_i (UAV → load), signed angles
/// in the vertical plane through both UAVs (MODEL.md §1.2).
std::pair<double, double> lami(const Vec3& p1, const Vec3& p2, const Vec3& n1, const Vec3& n2,
                               double m_l) {
  const Vec3 h = Vec3(p2[0] - p1[0], p2[1] - p1[1], 0).normalized();
  const double b1 = std::atan2(n1.dot(h), -n1[2]);
  const double b2 = std::atan2(-n2.dot(h), -n2[2]);
  return {m_l * g * std::sin(b2) / std::sin(b1 + b2), m_l * g * std::sin(b1) / std::sin(b1 + b2)};
}

struct Geometry {
  double l1, l2;
  Vec3 offset2;
};

class HoverEquilibrium : public ::testing::TestWithParam<Geometry> {};

TEST_P(HoverEquilibrium, TensionsEqualLamiInBothLoadModels) {
  const Geometry geo = GetParam();
  Scenario s = test::hover_scenario(2, Vec3(0, 0, 5));
  s.formation.offsets[1] = geo.offset2;
  s.plant.load.cable_length = {geo.l1, geo.l2};
  ClosedLoop cl(s);
  const State x = cl.initial_state();
  Diagnostics d = cl.make_diagnostics();
  State dxdt(x.size());
  cl.evaluate(x, 0.0, &dxdt, d);

  const auto xv = view(cl.layout(), x);
  const Vec3 p1 = xv.uav_position(0), p2 = xv.uav_position(1), pl = xv.load_position();
  ASSERT_GT(pl[2], 0.0);  // hanging, not on the ground
  // At rest in equilibrium: the load does not accelerate.
  EXPECT_LT(view(cl.layout(), dxdt).load_velocity().norm(), 1e-8);
  // Stretched geometry: Lami exactly.
  const Vec3 n1 = (pl - p1).normalized(), n2 = (pl - p2).normalized();
  const auto [T1, T2] = lami(p1, p2, n1, n2, s.plant.load.mass);
  EXPECT_NEAR(d.tension[0], T1, 1e-9 * T1);
  EXPECT_NEAR(d.tension[1], T2, 1e-9 * T2);
  EXPECT_NEAR(((pl - p1).norm() - geo.l1) * s.plant.load.cable_stiffness, d.tension[0], 1e-9);

  // Quasi-static model (rigid cables): the same tensions up to the 1 mm stretch.
  Scenario q = s;
  q.plant.load.model = LoadModel::quasi_static;
  ClosedLoop clq(q);
  const State xq = clq.initial_state();
  Diagnostics dq = clq.make_diagnostics();
  clq.evaluate(xq, 0.0, nullptr, dq);
  EXPECT_FALSE(dq.load_on_ground);
  EXPECT_NEAR(dq.tension[0], d.tension[0], 5e-3 * T1);
  EXPECT_NEAR(dq.tension[1], d.tension[1], 5e-3 * T2);
  EXPECT_NEAR((dq.p_load - pl).norm(), 0.0, 3e-3);
  // And Lami with the rigid geometry is exact for the quasi-static model.
  const auto [Q1, Q2] = lami(p1, p2, (dq.p_load - p1).normalized(), (dq.p_load - p2).normalized(),
                             q.plant.load.mass);
  EXPECT_NEAR(dq.tension[0], Q1, 1e-9);
  EXPECT_NEAR(dq.tension[1], Q2, 1e-9);
  EXPECT_NEAR((dq.p_load - p1).norm(), geo.l1, 1e-12);
  EXPECT_NEAR((dq.p_load - p2).norm(), geo.l2, 1e-12);
}

INSTANTIATE_TEST_SUITE_P(Geometries, HoverEquilibrium,
                         ::testing::Values(Geometry{1.0, 1.0, Vec3(1, 0, 0)},
                                           Geometry{1.0, 0.7, Vec3(1, 0, 0)},
                                           Geometry{1.2, 0.9, Vec3(0.6, 0.8, -0.2)}));

TEST(HoverEquilibrium, PaperValue) {  // β = 30°: T = m_l g sin30 / sin60 (MODEL.md §10: 1.13 N)
  ClosedLoop cl(test::hover_scenario());
  Diagnostics d = cl.make_diagnostics();
  cl.evaluate(cl.initial_state(), 0.0, nullptr, d);
  EXPECT_NEAR(d.tension[0], 0.2 * g * 0.5 / std::sin(M_PI / 3), 2e-3);
  EXPECT_NEAR(d.tension[1], d.tension[0], 1e-9);
}

TEST(HoverEquilibrium, ThreeUavTriangle) {
  // N = 3, regular triangle of side 1 m: by symmetry T = m_l g / (3 cos β),
  // sin β = R / ℓ with R = 0.5 / sin 60° the circumradius.
  ClosedLoop cl(test::hover_scenario(3, Vec3(0, 0, 5)));
  const State x = cl.initial_state();
  Diagnostics d = cl.make_diagnostics();
  State dx(x.size());
  cl.evaluate(x, 0.0, &dx, d);
  const auto xv = view(cl.layout(), x);
  const double R = 0.5 / std::sin(M_PI / 3);
  const double ell = (xv.load_position() - xv.uav_position(0)).norm();
  const double T = 0.2 * g / (3 * std::sqrt(1 - R * R / (ell * ell)));
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(d.tension[i], T, 1e-9) << i;
  EXPECT_LT(view(cl.layout(), dx).load_velocity().norm(), 1e-8);
  Vec3 centre = Vec3::Zero();
  for (int i = 0; i < 3; ++i) centre += xv.uav_position(i) / 3;
  EXPECT_NEAR(xv.load_position()[0], centre[0], 1e-12);
  EXPECT_NEAR(xv.load_position()[1], centre[1], 1e-12);
}

TEST(InitialState, LoadOnTheGroundWhenItWouldHangBelowZero) {
  Scenario s = test::hover_scenario(2, Vec3(0, 0, 0));
  ClosedLoop cl(s);
  const State x = cl.initial_state();
  const auto xv = view(cl.layout(), x);
  EXPECT_EQ(xv.load_position(), Vec3(0.5, 0, 0));
  EXPECT_EQ(xv.load_velocity(), Vec3::Zero());
  Diagnostics d = cl.make_diagnostics();
  cl.evaluate(x, 0.0, nullptr, d);
  EXPECT_EQ(d.tension[0], 0.0);
  EXPECT_EQ(d.tension[1], 0.0);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(xv.euler(i), Vec3::Zero());
    EXPECT_EQ(xv.uav_velocity(i), Vec3::Zero());
  }
  // Heavy drop of a UAV into the ground: the contact pushes up.
  State y = x;
  view(cl.layout(), y).uav_position(0)[2] = -0.01;
  view(cl.layout(), y).uav_velocity(0) = Vec3(1, 0, -0.5);
  State dy(y.size());
  Diagnostics dd = cl.make_diagnostics();
  cl.evaluate(y, 0.0, &dy, dd);
  EXPECT_GT(view(cl.layout(), dy).uav_velocity(0)[2], 0.0);
  EXPECT_LT(view(cl.layout(), dy).uav_velocity(0)[0], -1.0);  // friction c_t = 5/kg
}

TEST(Ground, LoadRestsAtThePenaltyDepth) {
  Scenario s = test::hover_scenario(2, Vec3(0, 0, 0));
  ClosedLoop cl(s);
  State x = cl.initial_state();
  auto xv = view(cl.layout(), x);
  const double m = s.plant.load.mass, k_g = 2e4 * m, c_t = 5.0 * m;
  xv.load_position()[2] = -m * g / k_g;
  State dx(x.size());
  Diagnostics d = cl.make_diagnostics();
  cl.evaluate(x, 0.0, &dx, d);
  EXPECT_TRUE(d.load_on_ground);
  EXPECT_NEAR(view(cl.layout(), dx).load_velocity().norm(), 0.0, 1e-9);
  xv.load_velocity() = Vec3(0.4, -0.2, 0.0);  // sliding: viscous friction
  cl.evaluate(x, 0.0, &dx, d);
  EXPECT_LT((view(cl.layout(), dx).load_velocity() - Vec3(-c_t * 0.4, c_t * 0.2, 0) / m).norm(), 1e-9);
  s.plant.ground.enabled = false;  // no ground: it falls
  ClosedLoop off(s);
  off.evaluate(x, 0.0, &dx, d);
  EXPECT_NEAR(view(off.layout(), dx).load_velocity()[2], -g, 1e-12);
  EXPECT_FALSE(d.load_on_ground);
}

TEST(Air, LinearDragAgainstWindWithGust) {
  Scenario s = test::hover_scenario(2, Vec3(0, 0, 5));
  ClosedLoop calm(s);
  s.plant.air.wind = Vec3(2, -1, 0);
  s.plant.air.gust_amplitude = Vec3(0.5, 0, 0.3);
  s.plant.air.gust_frequency = 0.7;
  s.plant.air.drag_uav = 0.08;
  s.plant.air.drag_load = 0.03;
  ClosedLoop windy(s);
  State x = calm.initial_state();
  auto xv = view(calm.layout(), x);
  xv.uav_velocity(1) = Vec3(0.3, 0.1, -0.2);
  xv.load_velocity() = Vec3(-0.1, 0.2, 0.0);
  const double t = 0.9;
  const Vec3 w = Vec3(2, -1, 0) + std::sin(2 * M_PI * 0.7 * t) * Vec3(0.5, 0, 0.3);
  State a(x.size()), b(x.size());
  calm(x, a, t);
  windy(x, b, t);
  const auto va = view(calm.layout(), a), vb = view(calm.layout(), b);
  const double m_q = 0.429, m_l = 0.2;
  EXPECT_LT((vb.uav_velocity(1) - va.uav_velocity(1) + 0.08 * (xv.uav_velocity(1) - w) / m_q).norm(), 1e-12);
  EXPECT_LT((vb.load_velocity() - va.load_velocity() + 0.03 * (xv.load_velocity() - w) / m_l).norm(), 1e-12);
}

TEST(Pendulum, SmallSwingPeriodUnderHeavyUavHeldStill) {
  Scenario s = test::hover_scenario(1, Vec3(0, 0, 5));
  s.plant.uav.mass = 1e7;  // held still by its own weight: thrust balances it exactly
  s.plant.ground.enabled = false;
  const double l = 1.3;
  s.plant.load.cable_length = {l};
  ClosedLoop cl(s);
  const Plant& plant = cl.plant();
  State x = cl.initial_state();
  auto xv = view(cl.layout(), x);
  const Vec3 p_uav = xv.uav_position(0);
  const double l_eq = (xv.load_position() - p_uav).norm();  // l + static stretch
  const double th0 = 0.05;
  xv.load_position() = p_uav + l_eq * Vec3(std::sin(th0), 0, -std::cos(th0));
  test::PlantSystem sys{&plant, {UavInput{}}};
  sys.inputs[0].u[0] = plant.uav_mass() * g;

  std::vector<double> crossings;
  double prev_x = xv.load_position()[0] - p_uav[0], prev_t = 0.0;
  const double dt = 5e-4;
  odeint::runge_kutta4<State> stepper;
  for (double t = 0.0; t < 8.0;) {
    stepper.do_step(std::ref(sys), x, t, dt);
    t += dt;
    const double dx = view(cl.layout(), x).load_position()[0] - view(cl.layout(), x).uav_position(0)[0];
    if (prev_x > 0.0 && dx <= 0.0) crossings.push_back(prev_t + dt * prev_x / (prev_x - dx));
    prev_x = dx;
    prev_t = t;
  }
  ASSERT_GE(crossings.size(), 3u);
  const double period = (crossings.back() - crossings.front()) / (crossings.size() - 1);
  EXPECT_NEAR(period, 2 * M_PI * std::sqrt(l / g), 0.01 * 2 * M_PI * std::sqrt(l / g));
  // Tighter, with the static stretch and the amplitude correction (1 + θ0²/16).
  EXPECT_NEAR(period, 2 * M_PI * std::sqrt(l_eq / g) * (1 + th0 * th0 / 16), 1e-3 * period);
  EXPECT_LT((view(cl.layout(), x).uav_position(0) - p_uav).norm(), 1e-4);  // ~ T t² / 2 m_q
}

/// A state with everything moving: UAVs translating and rotating, the load
/// swinging with the cables going slack and taut.
State moving_state(const ClosedLoop& cl) {
  State x = cl.initial_state();
  auto xv = view(cl.layout(), x);
  xv.uav_velocity(0) = Vec3(0.5, 0.0, 0.3);
  xv.uav_velocity(1) = Vec3(-0.3, 0.2, 0.0);
  xv.euler(0) = Vec3(0.1, -0.2, 0.3);
  xv.euler(1) = Vec3(-0.3, 0.1, -0.5);
  xv.euler_rate(0) = Vec3(1.0, -0.5, 0.3);
  xv.euler_rate(1) = Vec3(-0.7, 0.9, -1.1);
  xv.load_position() += Vec3(0.05, 0.02, -0.01);
  xv.load_velocity() = Vec3(0.0, 0.8, 1.5);
  return x;
}

double energy_drift(double dt, double c_c, std::vector<double>* trace = nullptr) {
  Scenario s = test::hover_scenario(2, Vec3(0, 0, 5));
  s.plant.ground.enabled = false;
  s.plant.load.cable_damping = c_c;
  ClosedLoop cl(s);
  State x = moving_state(cl);
  // No thrust (it would do work); torques and Ω on, which conserve ½ Σ I ξ̇².
  test::PlantSystem sys{&cl.plant(), std::vector<UavInput>(2)};
  sys.inputs[0].omega_residual = 300.0;
  sys.inputs[1].omega_residual = -200.0;
  const double e0 = cl.plant().energy(x.data());
  double drift = 0.0;
  odeint::runge_kutta4<State> stepper;
  double t = 0.0;
  for (int k = 0; k < static_cast<int>(std::lround(1.5 / dt)); ++k) {
    stepper.do_step(std::ref(sys), x, t, dt);
    t += dt;
    const double e = cl.plant().energy(x.data());
    if (trace) trace->push_back(e);
    drift = std::max(drift, std::abs(e - e0));
  }
  return drift;
}

TEST(Energy, ConservedWithControlDampingAndGroundOff) {
  const double d1 = energy_drift(2e-4, 0.0), d2 = energy_drift(1e-4, 0.0);
  EXPECT_LT(d1, 1e-4);       // J, of ~40 J total
  EXPECT_LT(d2, 0.6 * d1);  // the stepper's error: it shrinks with dt (kinks at taut/slack)
  std::printf("[ energy   ] drift %.3g J (dt 2e-4), %.3g J (dt 1e-4)\n", d1, d2);
}

TEST(Energy, CableDampingDissipates) {
  std::vector<double> e;
  energy_drift(2e-4, 2.0 * 0.5 * std::sqrt(0.2 * g / 1e-3 * 0.2), &e);
  for (std::size_t k = 1; k < e.size(); ++k) ASSERT_LE(e[k], e[k - 1] + 1e-9) << k;
  EXPECT_LT(e.back(), e.front() - 1e-3);
}

TEST(Rotation, OrthonormalZyxAndThrustAsWrittenOut) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ang(-3.0, 3.0);
  for (int k = 0; k < 50; ++k) {
    const Vec3 e(ang(rng), ang(rng) / 2, ang(rng));
    const Eigen::Matrix3d R = rotation_zyx(e);
    EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-14);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-14);
    const Eigen::Matrix3d ref = (Eigen::AngleAxisd(e[2], Vec3::UnitZ()) *
                                 Eigen::AngleAxisd(e[1], Vec3::UnitY()) *
                                 Eigen::AngleAxisd(e[0], Vec3::UnitX())).toRotationMatrix();
    EXPECT_LT((R - ref).norm(), 1e-14);
    EXPECT_LT((body_z_world(e) - R.col(2)).norm(), 1e-15);
  }
}

TEST(Rotation, PlantMatchesWrittenOutEquationsOfMotion) {
  // One free UAV (cable slack, ground off): MODEL.md §1.1 written out.
  Scenario s = test::hover_scenario(1, Vec3(0, 0, 5));
  s.plant.ground.enabled = false;
  s.plant.inertia_scale = 1.3;
  s.plant.mass_scale = 0.9;
  ClosedLoop cl(s);
  State x = cl.initial_state();
  auto xv = view(cl.layout(), x);
  xv.load_position() = xv.uav_position(0) - Vec3(0, 0, 0.5);  // slack
  const double f = 0.3, th = -0.4, p = 1.1;
  xv.euler(0) = Vec3(f, th, p);
  const Vec3 rate(0.7, -1.3, 0.4);
  xv.euler_rate(0) = rate;
  UavInput in;
  in.u = Eigen::Vector4d(5.0, 0.2, -0.1, 0.03);
  in.omega_residual = 40.0;
  State dx(x.size(), 0.0);
  cl.plant().derivative(x.data(), 0.0, &in, dx.data(), nullptr);
  const auto dv = view(cl.layout(), dx);
  const double m = 0.429 * 0.9, u1 = 5.0;
  const double cf = std::cos(f), sf = std::sin(f), ct = std::cos(th), st = std::sin(th),
               cp = std::cos(p), sp = std::sin(p);
  EXPECT_NEAR(dv.uav_velocity(0)[0], (cf * st * cp + sf * sp) * u1 / m, 1e-12);
  EXPECT_NEAR(dv.uav_velocity(0)[1], (cf * st * sp - sf * cp) * u1 / m, 1e-12);
  EXPECT_NEAR(dv.uav_velocity(0)[2], -g + cf * ct * u1 / m, 1e-12);
  const double Ix = 2.237568e-3 * 1.3, Iy = 2.985236e-3 * 1.3, Iz = 4.80374e-3 * 1.3;
  const double L = 0.1785, JR = 2e-5, Om = 40.0;
  EXPECT_NEAR(dv.euler_rate(0)[0],
              rate[1] * rate[2] * (Iy - Iz) / Ix - JR / Ix * rate[1] * Om + L / Ix * 0.2, 1e-9);
  EXPECT_NEAR(dv.euler_rate(0)[1],
              rate[0] * rate[2] * (Iz - Ix) / Iy + JR / Iy * rate[0] * Om + L / Iy * -0.1, 1e-9);
  EXPECT_NEAR(dv.euler_rate(0)[2], rate[0] * rate[1] * (Ix - Iy) / Iz + 0.03 / Iz, 1e-9);
  EXPECT_EQ(dv.euler(0), rate);
  // The load falls freely (slack cable, no drag).
  EXPECT_NEAR((dv.load_velocity() + g * Vec3::UnitZ()).norm(), 0.0, 1e-12);
}

TEST(CableModel, TensionOnlyWithDamping) {
  Scenario s = test::hover_scenario(1, Vec3(0, 0, 5));
  ClosedLoop cl(s);
  const double k = s.plant.load.cable_stiffness, c = s.plant.load.cable_damping;
  State x = cl.initial_state();
  auto xv = view(cl.layout(), x);
  Diagnostics d = cl.make_diagnostics();
  xv.load_position() = Vec3(0, 0, 5 - 1.002);
  xv.load_velocity() = Vec3(0, 0, -0.01);  // stretching
  cl.evaluate(x, 0.0, nullptr, d);
  EXPECT_NEAR(d.tension[0], k * 0.002 + c * 0.01, 1e-9);
  EXPECT_NEAR((d.cable_force[0] - d.tension[0] * -Vec3::UnitZ()).norm(), 0.0, 1e-12);
  xv.load_velocity() = Vec3(0, 0, 1.0);  // shortening fast: pushes? no, clipped to 0
  cl.evaluate(x, 0.0, nullptr, d);
  EXPECT_EQ(d.tension[0], 0.0);
  xv.load_position() = Vec3(0, 0, 5 - 0.99);  // slack
  xv.load_velocity() = Vec3(0, 0, -5.0);
  cl.evaluate(x, 0.0, nullptr, d);
  EXPECT_EQ(d.tension[0], 0.0);
}

// The switching functions the integrator locates (Plant::switching_functions)
// are positive exactly where the derivative's mode is on: a cable carries
// tension at rest iff g = s > 0, the load is on the ground iff g = −z > 0, a
// UAV's acceleration feels the ground iff its g = −z > 0.
TEST(Switching, FunctionsMatchThePlantsModes) {
  Scenario s = test::hover_scenario(2, Vec3(0, 0, 0.5));
  ClosedLoop cl(s);
  Scenario no_ground = s;
  no_ground.plant.ground.enabled = false;
  ClosedLoop off(no_ground);
  const Plant& plant = cl.plant();
  ASSERT_EQ(plant.switching_count(), 5);  // 2 cables, 2 UAVs, the load
  EXPECT_EQ(off.plant().switching_count(), 2);
  EXPECT_FALSE(plant.switch_jumps_off(0));  // a cable going slack is continuous
  EXPECT_TRUE(plant.switch_jumps_off(2) && plant.switch_jumps_off(4));
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.2, 1.2);
  Diagnostics d = cl.make_diagnostics(), d_off = off.make_diagnostics();
  int taut = 0, contact = 0;
  for (int trial = 0; trial < 400; ++trial) {
    State x = cl.initial_state();  // at rest
    auto xv = view(cl.layout(), x);
    for (int i = 0; i < 2; ++i) xv.uav_position(i) = Vec3(u(rng), u(rng), 0.3 * u(rng));
    xv.load_position() = Vec3(u(rng), u(rng), 0.2 * u(rng) - 0.5);
    State dx(x.size()), dx_off(x.size());
    cl.evaluate(x, 0.0, &dx, d);
    off.evaluate(x, 0.0, &dx_off, d_off);
    double sw[5];
    plant.switching_functions(x.data(), sw);
    for (int i = 0; i < 2; ++i) {
      EXPECT_EQ(sw[i] > 0.0, d.tension[i] > 0.0) << trial;
      taut += sw[i] > 0.0;
      const bool feels_ground = view(cl.layout(), dx).uav_velocity(i)[2] != view(off.layout(), dx_off).uav_velocity(i)[2];
      EXPECT_EQ(sw[2 + i] > 0.0, feels_ground) << trial;
      contact += sw[2 + i] > 0.0;
    }
    EXPECT_EQ(sw[4] > 0.0, d.load_on_ground) << trial;
  }
  EXPECT_GT(taut, 50);  // both sides of every surface were visited
  EXPECT_LT(taut, 750);
  EXPECT_GT(contact, 50);
  EXPECT_LT(contact, 750);
  // Quasi-static: the UAVs' ground contact, then the load's lift-off (the hanging point's height).
  Scenario qs = s;
  qs.plant.load.model = LoadModel::quasi_static;
  ClosedLoop quasi(qs);
  ASSERT_EQ(quasi.plant().switching_count(), 3);
  EXPECT_TRUE(quasi.plant().switch_jumps_off(2));
  Diagnostics dq = quasi.make_diagnostics();
  int lifted = 0;
  for (int trial = 0; trial < 200; ++trial) {
    State x = quasi.initial_state();
    auto xv = view(quasi.layout(), x);
    xv.uav_position(0) = Vec3(0, 0, 0.4 + u(rng));  // heights around the 0.87 m a 30° cable needs
    xv.uav_position(1) = Vec3(1.0, 0, 0.4 + u(rng));
    quasi.evaluate(x, 0.0, nullptr, dq);
    double sw[3];
    quasi.plant().switching_functions(x.data(), sw);
    EXPECT_EQ(sw[2] > 0.0, dq.load_on_ground) << trial;
    lifted += !dq.load_on_ground;
  }
  EXPECT_GT(lifted, 20);
  EXPECT_LT(lifted, 180);
}

// Quasi-static corner cases (MODEL.md §1.2).
TEST(QuasiStatic, SlackCableHangsBelowTheOtherUav) {
  const Vec3 p[2] = {Vec3(0, 0, 5), Vec3(0.3, 0, 3.5)};
  const double l[2] = {2.0, 1.0};
  const QuasiStaticLoad q = solve_quasi_static(2, p, l, 0.2, true);
  EXPECT_NEAR((q.p_load - Vec3(0, 0, 3)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(q.tension[0], 0.2 * g, 1e-12);
  EXPECT_EQ(q.tension[1], 0.0);
  EXPECT_LT((q.p_load - p[1]).norm(), l[1]);  // really slack
}

TEST(QuasiStatic, SphereInsideSphereShorterCableCarries) {
  const Vec3 p[2] = {Vec3(0, 0, 5), Vec3(0.2, 0, 5)};
  const double l[2] = {1.0, 0.5};
  const QuasiStaticLoad q = solve_quasi_static(2, p, l, 0.2, true);
  EXPECT_NEAR((q.p_load - Vec3(0.2, 0, 4.5)).norm(), 0.0, 1e-12);
  EXPECT_EQ(q.tension[0], 0.0);
  EXPECT_NEAR(q.tension[1], 0.2 * g, 1e-12);
}

TEST(QuasiStatic, StackedUavs) {
  const Vec3 p[2] = {Vec3(0, 0, 5), Vec3(0, 0, 4)};
  const double l[2] = {1.5, 1.0};
  const QuasiStaticLoad q = solve_quasi_static(2, p, l, 0.2, true);
  // Only the upper cable can hold the load (hanging below UAV 2 would need 2.5 m > 1.5 m).
  EXPECT_NEAR((q.p_load - Vec3(0, 0, 3.5)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(q.tension[0], 0.2 * g, 1e-12);
  EXPECT_EQ(q.tension[1], 0.0);
  EXPECT_FALSE(q.overstretched);
}

TEST(QuasiStatic, OverstretchedIsFlagged) {
  Scenario s = test::hover_scenario(2, Vec3(0, 0, 5));
  s.plant.load.model = LoadModel::quasi_static;
  ClosedLoop cl(s);
  State x = cl.initial_state();
  view(cl.layout(), x).uav_position(1) = Vec3(2.01, 0, 5);
  Diagnostics d = cl.make_diagnostics();
  cl.evaluate(x, 0.0, nullptr, d);
  EXPECT_TRUE(d.cable_overstretched);
  view(cl.layout(), x).uav_position(1) = Vec3(1.99, 0, 5);
  cl.evaluate(x, 0.0, nullptr, d);
  EXPECT_FALSE(d.cable_overstretched);
  EXPECT_GT(d.tension[0], 5.0);  // nearly straight cables: large tension
}

TEST(QuasiStatic, RestsOnTheGroundUntilLifted) {
  const Vec3 p[2] = {Vec3(0, 0, 0.5), Vec3(1, 0, 0.5)};
  const double l[2] = {1.0, 1.0};
  const QuasiStaticLoad q = solve_quasi_static(2, p, l, 0.2, true);
  EXPECT_TRUE(q.on_ground);
  EXPECT_NEAR((q.p_load - Vec3(0.5, 0, 0)).norm(), 0.0, 1e-12);
  EXPECT_EQ(q.tension[0], 0.0);
  EXPECT_EQ(q.tension[1], 0.0);
  const QuasiStaticLoad off = solve_quasi_static(2, p, l, 0.2, false);  // no ground
  EXPECT_FALSE(off.on_ground);
  EXPECT_NEAR(off.tension[0], 0.2 * g * 0.5 / std::sin(M_PI / 3), 1e-12);
  // N = 1: straight below, T = m_l g when higher than l above the ground.
  const QuasiStaticLoad one = solve_quasi_static(1, p, l, 0.2, true);
  EXPECT_TRUE(one.on_ground);
  const Vec3 high[1] = {Vec3(0, 0, 1.5)};
  const QuasiStaticLoad up = solve_quasi_static(1, high, l, 0.2, true);
  EXPECT_NEAR(up.tension[0], 0.2 * g, 1e-12);
  EXPECT_NEAR((up.p_load - Vec3(0, 0, 0.5)).norm(), 0.0, 1e-12);
}

TEST(QuasiStatic, LoadVelocityIsTheHangingPointsRate) {
  Scenario s = test::hover_scenario(2, Vec3(0, 0, 5));
  s.plant.load.model = LoadModel::quasi_static;
  ClosedLoop cl(s);
  State x = cl.initial_state();
  view(cl.layout(), x).uav_velocity(1) = Vec3(0.3, 0, 0.1);
  Diagnostics d0 = cl.make_diagnostics(), d1 = cl.make_diagnostics();
  cl.evaluate(x, 0.0, nullptr, d0);
  State y = x;
  const double h = 1e-5;
  view(cl.layout(), y).uav_position(1) += h * Vec3(0.3, 0, 0.1);
  cl.evaluate(y, 0.0, nullptr, d1);
  EXPECT_NEAR((d0.v_load - (d1.p_load - d0.p_load) / h).norm(), 0.0, 1e-4);
  EXPECT_GT(d0.v_load.norm(), 0.05);
}

}  // namespace
}  // namespace slung
