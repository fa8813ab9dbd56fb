// The ark4 stepper (include/slung/sim/imex_ark.hpp, MODEL.md §7): its order
// of accuracy at fixed steps, its stability on a stiff part far beyond any
// explicit step, and on the closed loop its accuracy against a tight dopri5
// run, at the default cables and at cables a hundred times stiffer.
#include "test_sim_common.hpp"

#include <slung/dynamics/state_layout.hpp>
#include <slung/sim/imex_ark.hpp>
#include <slung/sim/stage_operations.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace {

// A damped oscillator (p, v) driven by a slow nonlinear state c: x = (p, c, v),
// so the mechanical entries {0, 2} are not contiguous. Stiff part: ṗ = v,
// v̇ = −ω² p − 2ζω v; explicit part: v̇ += sin c + cos t, ċ = −c/2 + 0.3 p.
struct Oscillator {
  double omega, zeta = 0.5;
  std::vector<int> mech = {0, 2};
  void stiff(const double* x, double* f) const {
    f[0] = x[2];
    f[1] = -omega * omega * x[0] - 2.0 * zeta * omega * x[2];
  }
  void full(const double* x, double* f, double t) const {
    double s[2];
    stiff(x, s);
    f[0] = s[0];
    f[1] = -0.5 * x[1] + 0.3 * x[0];
    f[2] = s[1] + std::sin(x[1]) + std::cos(t);
  }
  const std::vector<int>& mechanical() const { return mech; }
  static int mechanical_dimension() { return 1; }
};

const Eigen::Vector3d kStart(0.2, 1.0, -0.3);

Eigen::Vector3d ark_fixed(Oscillator& sys, double h, double t_end) {
  slung::ImexArk43<Oscillator> st(sys, 1e-6, 1e-6);
  st.set_fixed_step(h);
  st.initialize(kStart, 0.0, h);
  const long n = std::lround(t_end / h);
  for (long k = 0; k < n; ++k) st.do_step();
  EXPECT_NEAR(st.current_time(), t_end, 1e-12);
  const auto& x = st.current_state();
  return Eigen::Vector3d(x[0], x[1], x[2]);
}

// Classical rk4 at a step far inside its stability region: an independent reference.
Eigen::Vector3d rk4_reference(const Oscillator& sys, double h, double t_end) {
  slung::StageState x(kStart.data(), kStart.data() + 3);
  slung::Rk4Stepper rk;
  auto f = [&](const slung::StageState& a, slung::StageState& d, double t) { sys.full(a.data(), d.data(), t); };
  const long n = std::lround(t_end / h);
  for (long k = 0; k < n; ++k) rk.do_step(f, x, static_cast<double>(k) * h, h);
  return Eigen::Vector3d(x[0], x[1], x[2]);
}

TEST(ImexArkOrder, HalvingTheStepCutsTheErrorSixteenfold) {
  Oscillator sys{3.0};
  const Eigen::Vector3d ref = rk4_reference(sys, 1e-4, 2.0);
  std::vector<double> err;
  for (double h : {0.1, 0.05, 0.025}) {
    err.push_back((ark_fixed(sys, h, 2.0) - ref).lpNorm<Eigen::Infinity>());
    std::printf("ark4 h = %.3f: error %.3e\n", h, err.back());
  }
  for (std::size_t k = 1; k < err.size(); ++k) {
    const double q = err[k - 1] / err[k];
    std::printf("ark4 error ratio per halving: %.2f (order %.2f)\n", q, std::log2(q));
    EXPECT_GT(q, 12.0);  // order 4; a wrong coupling coefficient leaves order <= 3 (ratio <= 8)
    EXPECT_LT(q, 20.0);
  }
}

// ω = 10^4 with steps of 10 ms (hω = 100, forty times dopri5's stability
// bound): the stiff mode is damped, and the slow solution is followed.
TEST(ImexArkOrder, StiffPartStableFarBeyondExplicitSteps) {
  Oscillator sys{1e4};
  const Eigen::Vector3d ref = rk4_reference(sys, 2e-5, 2.0);
  const Eigen::Vector3d x = ark_fixed(sys, 0.01, 2.0);
  const double e = (x - ref).lpNorm<Eigen::Infinity>();
  std::printf("ark4 at h omega = 100: error %.3e (|x| %.3e)\n", e, ref.lpNorm<Eigen::Infinity>());
  EXPECT_LT(e, 1e-6);
}

using slung::RunResult;
using slung::Scenario;

Scenario paper_obstacle(const char* stepper, double tol, double stiffness_factor) {
  Scenario s = slung::load_scenario_file(SLUNG_SOURCE_DIR "/sweeps/scenarios/paper_obstacle.json");
  s.integration.stepper = std::string(stepper) == "ark4" ? slung::StepperKind::ark4 : slung::StepperKind::dopri5;
  s.integration.abs_tol = s.integration.rel_tol = tol;
  // "auto" resolved: k_c = m_l g / 1 mm, damping ratio 0.5 (MODEL.md §1.2); scale the stiffness.
  const double m = s.plant.load.mass, k_c = stiffness_factor * m * 9.81 / 1e-3;
  s.plant.load.cable_stiffness = k_c;
  s.plant.load.cable_damping = 2.0 * 0.5 * std::sqrt(k_c * m);
  return s;
}

struct Deviation {
  double position = 0.0, metric = 0.0;
  std::string worst;
};

// Final UAV and load positions and every metric but the cost columns, relative.
Deviation deviation(const RunResult& a, const RunResult& b, const Scenario& s) {
  const slung::StateLayout l(s.n_uav, s.control.rbf.neurons + (s.control.rbf.bias ? 1 : 0), true);
  Deviation d;
  const auto xa = slung::view(l, a.final_state), xb = slung::view(l, b.final_state);
  for (int i = 0; i < s.n_uav; ++i) d.position = std::max(d.position, (xa.uav_position(i) - xb.uav_position(i)).norm());
  d.position = std::max(d.position, (xa.load_position() - xb.load_position()).norm());
  const std::vector<std::string> cost = {"wall_seconds", "rhs_evaluations", "steps_accepted", "steps_rejected",
                                         "stepper_restarts"};
  for (const slung::ColumnInfo& col : slung::metric_columns(s.n_uav)) {
    if (std::find(cost.begin(), cost.end(), col.name) != cost.end()) continue;
    const double x = slung::test::metric(a, s.n_uav, col.name), y = slung::test::metric(b, s.n_uav, col.name);
    double rel = 0.0;
    if (!(x == y || (std::isnan(x) && std::isnan(y))))
      rel = (std::isnan(y) || y == 0.0 || !std::isfinite(x)) ? INFINITY : std::abs(x - y) / std::abs(y);
    if (rel > d.metric || d.worst.empty()) {
      d.metric = rel;
      d.worst = col.name;
    }
  }
  return d;
}

double evaluations(const RunResult& r) { return slung::test::metric(r, 2, "rhs_evaluations"); }

// At the default cables and at cables 100 times stiffer (k_c = m_l g / 10 µm,
// ≈ 1,300 rad/s): ark4 at 1e-6 lies within 1e-5 m and 1e-3 relative (every
// metric) of dopri5 at 1e-10. At the stiff cables dopri5 at 1e-6 pays for
// stability, ark4 does not: it needs under a third of dopri5's evaluations.
TEST(ImexArkAccuracy, MatchesTightDopri5AtDefaultAndStiffCables) {
  for (double factor : {1.0, 100.0}) {
    const Scenario s = paper_obstacle("ark4", 1e-6, factor);
    const RunResult run = slung::simulate(s), ref = slung::simulate(paper_obstacle("dopri5", 1e-10, factor)),
                    explicit_run = slung::simulate(paper_obstacle("dopri5", 1e-6, factor));
    ASSERT_EQ(run.status, slung::RunStatus::ok) << run.message;
    ASSERT_EQ(ref.status, slung::RunStatus::ok) << ref.message;
    const Deviation d = deviation(run, ref, s);
    std::printf("k_c x %.0f: ark4 1e-6 position %.3g m, worst metric %s %.3g; %.0f evaluations (dopri5 1e-6: %.0f)\n",
                factor, d.position, d.worst.c_str(), d.metric, evaluations(run), evaluations(explicit_run));
    EXPECT_LT(d.position, 1e-5) << factor;
    EXPECT_LT(d.metric, 1e-3) << factor << " " << d.worst;
    if (factor > 1.0) {
      EXPECT_LT(3.0 * evaluations(run), evaluations(explicit_run));
    }
  }
}

}  // namespace
