// MODEL.md §6 / closed_loop.hpp contract: operator() allocates nothing, is a
// pure function of (t, x), and evaluate() runs the same code path.
#include "test_dynamics_common.hpp"

#include <boost/numeric/odeint.hpp>
#include <gtest/gtest.h>

#include <chrono>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <new>

namespace {
long g_allocations = 0;
}

void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace slung {
namespace {

/// A state away from every special case: moving UAVs, weights and estimates
/// nonzero, the load swinging.
State busy_state(const ClosedLoop& cl) {
  State x = cl.initial_state();
  for (std::size_t k = 0; k < x.size(); ++k) x[k] += 0.01 * std::sin(1.7 * k + 0.3);
  if (cl.layout().load_states) x[cl.layout().load_offset() + 2] -= 0.02;  // cables taut
  return x;
}

Scenario busy_scenario(LoadModel model) {
  Scenario s = test::hover_scenario(2, Vec3(0, 0, 5));
  s.plant.load.model = model;
  s.obstacles.push_back(Obstacle{Vec3(0.5, 0.5, 6.0), 0.2});  // inside ρ_obs: APF active
  s.plant.air.wind = Vec3(1, 0, 0);
  s.plant.air.drag_uav = 0.05;
  s.plant.air.drag_load = 0.02;
  return s;
}

TEST(DynamicsAlloc, OperatorAllocatesNothing) {
  for (LoadModel model : {LoadModel::dynamic, LoadModel::quasi_static}) {
    ClosedLoop cl(busy_scenario(model));
    const State x = busy_state(cl);
    State dxdt(x.size());
    cl(x, dxdt, 1.0);  // warm-up
    const long before = g_allocations;
    for (int k = 0; k < 1000; ++k) cl(x, dxdt, 1.0 + 1e-3 * k);
    EXPECT_EQ(g_allocations - before, 0) << "model " << static_cast<int>(model);
  }
}

// One model, two workspaces (two threads' ClosedLoops): evaluating one leaves
// the other's last outputs as a loop of its own would have them.
TEST(DynamicsAlloc, OneModelServesTwoWorkspaces) {
  auto model = std::make_shared<const ClosedLoopModel>(busy_scenario(LoadModel::dynamic));
  ClosedLoop a(model), b(model), alone(busy_scenario(LoadModel::dynamic));
  ClosedLoop copy = a;
  EXPECT_EQ(&copy.model(), model.get());  // copies share the model
  const State x = busy_state(a);
  State y = x;
  for (double& v : y) v *= 1.01;
  State da(x.size()), db(x.size()), dalone(x.size());
  a(x, da, 1.0);
  b(y, db, 2.0);  // another workspace: a's scratch is untouched
  alone(x, dalone, 1.0);
  EXPECT_EQ(da, dalone);
  Diagnostics from_a = a.make_diagnostics(), from_alone = alone.make_diagnostics();
  a.last_outputs(from_a);
  alone.last_outputs(from_alone);
  for (int i = 0; i < a.layout().n_uav; ++i) {
    EXPECT_EQ(from_a.u_cmd[i], from_alone.u_cmd[i]);
    EXPECT_EQ(from_a.u_applied[i], from_alone.u_applied[i]);
  }
  EXPECT_EQ(from_a.ref.p, from_alone.ref.p);
  EXPECT_NE(db, da);
}

TEST(DynamicsAlloc, CountingOperatorNewWorks) {  // the test above could fail
  const long before = g_allocations;
  auto* v = new std::vector<double>(100);
  delete v;
  EXPECT_GE(g_allocations - before, 2);
}

TEST(DynamicsAlloc, PureFunctionAndSameCodePathAsEvaluate) {
  ClosedLoop cl(busy_scenario(LoadModel::dynamic));
  const State x = busy_state(cl);
  State other = cl.initial_state(), a(x.size()), b(x.size()), c(x.size()), junk(x.size());
  cl(x, a, 2.0);
  cl(other, junk, 7.0);  // nothing carried over from this one
  cl(x, b, 2.0);
  Diagnostics diag = cl.make_diagnostics();
  cl.evaluate(x, 2.0, &c, diag);
  for (std::size_t k = 0; k < x.size(); ++k) {
    EXPECT_EQ(a[k], b[k]) << k;
    EXPECT_EQ(a[k], c[k]) << k;
  }
  // A copy evaluates the same.
  ClosedLoop copy = cl;
  State d(x.size());
  copy(x, d, 2.0);
  for (std::size_t k = 0; k < x.size(); ++k) EXPECT_EQ(a[k], d[k]) << k;
  // Diagnostics are those of this evaluation.
  EXPECT_GT(diag.tension[0], 0.0);
  EXPECT_NE(diag.a_obs[0].norm(), 0.0);
  EXPECT_EQ(diag.a_obs[0], diag.a_obs[1]);  // share = sum
}

// evaluate() without dxdt skips the work only ẋ needs; the diagnostics must
// be the same bits as with it.
TEST(DynamicsAlloc, DiagnosticsAloneEqualThoseWithTheDerivative) {
  for (LoadModel model : {LoadModel::dynamic, LoadModel::quasi_static}) {
    ClosedLoop cl(busy_scenario(model));
    const State x = busy_state(cl);
    State dxdt(x.size());
    Diagnostics with = cl.make_diagnostics(), alone = cl.make_diagnostics();
    cl.evaluate(x, 2.0, &dxdt, with);
    cl.evaluate(x, 2.0, nullptr, alone);
    const int n = cl.layout().n_uav;
    for (int i = 0; i < n; ++i) {
      EXPECT_EQ(with.u_cmd[i], alone.u_cmd[i]);
      EXPECT_EQ(with.a_obs[i], alone.a_obs[i]);
      EXPECT_EQ(with.euler_des[i], alone.euler_des[i]);
      EXPECT_EQ(with.u_applied[i], alone.u_applied[i]);
      EXPECT_EQ(with.rotor_w[i], alone.rotor_w[i]);
      EXPECT_EQ(with.rotor_saturated[i], alone.rotor_saturated[i]);
      EXPECT_EQ(with.tension[i], alone.tension[i]);
      EXPECT_EQ(with.cable_force[i], alone.cable_force[i]);
      EXPECT_EQ(with.e1[i], alone.e1[i]);
      EXPECT_EQ(with.e2[i], alone.e2[i]);
      EXPECT_EQ(with.r[i], alone.r[i]);
    }
    EXPECT_EQ(with.ref.p, alone.ref.p);
    EXPECT_EQ(with.p_load, alone.p_load);
    EXPECT_EQ(with.v_load, alone.v_load);
    EXPECT_EQ(with.load_on_ground, alone.load_on_ground);
    EXPECT_EQ(with.cable_overstretched, alone.cable_overstretched);
  }
}

TEST(DynamicsAlloc, StateSizeMatchesModel) {
  Scenario s = test::hover_scenario();
  EXPECT_EQ(ClosedLoop(s).layout().size(), 204);  // MODEL.md §6
  s.plant.load.model = LoadModel::quasi_static;
  EXPECT_EQ(ClosedLoop(s).layout().size(), 198);
}

// Not an assertion (no timing in tests): prints the CPU ns per evaluation
// for the paper's configuration (N = 2, m = 25, bias, dynamic load), over
// states sampled along the paper's trajectory (lift-off, move, settle).
TEST(DynamicsAlloc, ReportEvaluationCost) {
  Scenario s = test::hover_scenario();
  s.reference.start = Vec3::Zero();
  s.reference.goal = Vec3(15, 15, 15);
  ClosedLoop cl(s);
  State x = cl.initial_state(), dxdt(x.size());
  std::vector<State> xs;
  std::vector<double> ts;
  boost::numeric::odeint::runge_kutta4<State> stepper;
  for (int k = 0; k < 30000; ++k) {  // 30 s at dt = 1 ms
    if (k % 300 == 0) {
      xs.push_back(x);
      ts.push_back(k * 1e-3);
    }
    stepper.do_step(std::ref(cl), x, k * 1e-3, 1e-3);
  }
  const int n = 200000;
  double sink = 0.0;
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t c0 = std::clock();
  for (int k = 0; k < n; ++k) {
    const std::size_t j = k % xs.size();
    cl(xs[j], dxdt, ts[j]);
    sink += dxdt[k % dxdt.size()];
  }
  const double cpu_ns = 1e9 * static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC / n;
  const double wall_ns =
      std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count() / n;
  std::printf("[ cost     ] %.0f ns CPU (%.0f ns wall) per RHS evaluation (N=2, m=25, dynamic, "
              "paper trajectory), sink %g\n", cpu_ns, wall_ns, sink);
  SUCCEED();
}

}  // namespace
}  // namespace slung
