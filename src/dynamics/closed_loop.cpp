// Closed-loop right-hand side (MODEL.md §3–§6) around the plant of plant.cpp.
#include <slung/dynamics/closed_loop.hpp>
#include <slung/dynamics/controllers.hpp>
#include <slung/dynamics/mixer.hpp>
#include <slung/dynamics/plant.hpp>
#include <slung/dynamics/rbf.hpp>

#include <string>

namespace slung {

struct ClosedLoopModel::Impl {
  struct Edge {
    int j;     // neighbour (0-based)
    double a;  // a_ij
  };

  Scenario sc;
  StateLayout layout;
  Plant plant;
  Mixer mixer;
  RbfBasis rbf;
  ThrustMapping thrust;
  CommandFilter filter;
  Afbl afbl;
  std::vector<int> edge_begin;  // edges of UAV i: [edge_begin[i], edge_begin[i+1])
  std::vector<Edge> edges;
  std::vector<double> pin, deg_pin;  // b_i, d_i + b_i
  std::vector<Vec3> offsets;
  double k = 0, rho = 0, delta = 0, eta = 0, inv_se = 0, inv_sv = 0, yaw = 0;
  bool apf_on = false;

  explicit Impl(const Scenario& s);
  // rates = false (diagnostics only, dxdt unused): the work that only ẋ needs
  // is skipped. A template, so that the stepper's path has no test for it.
  template <bool rates>
  void eval(const double* x, double t, double* dxdt, Diagnostics* diag, ClosedLoopWorkspace::Scratch& ws) const;
};

// Scratch only: nothing carried between evaluations but what last_outputs reads.
struct ClosedLoopWorkspace::Scratch {
  explicit Scratch(const ClosedLoopModel::Impl& m);
  std::vector<double> phi;  // φ of every UAV, n × (m + bias)
  std::vector<Vec3> e1s, e2s, rs, us, xi_dess;
  std::vector<double> u1s;
  std::vector<Vector6d> zs;
  std::vector<Vec3> e_apf;
  std::vector<UavInput> inputs;
  std::vector<char> saturated;  // the last evaluation's mixer clamps (last_outputs)
  std::vector<Eigen::Vector4d> w_wanted;  // the mixer's w before clamping
  ReferenceSample ref_last;  // the last evaluation's reference and APF sum (last_outputs)
  Vec3 e_sum_last = Vec3::Zero();
};

ClosedLoopModel::Impl::Impl(const Scenario& s)
    : sc(s),
      layout(s.n_uav, s.control.rbf.neurons + (s.control.rbf.bias ? 1 : 0),
             s.plant.load.model == LoadModel::dynamic),
      plant(s),
      mixer(s.nominal.uav, s.plant.uav, s.plant.saturation),
      rbf(s.control.rbf),
      thrust(s.control.thrust, s.nominal.uav.mass + (s.control.thrust.load_feedforward
                                                          ? s.nominal.load_mass / s.n_uav
                                                          : 0.0),
             s.reference.yaw),
      filter(s.control.afbl),
      afbl(s.control.afbl, RotationalModel(s.nominal.uav.inertia, s.nominal.uav.arm_length,
                                           s.nominal.uav.rotor_inertia)) {
  const int n = s.n_uav;  // a validated scenario (validate_scenario): sizes and the graph hold
  edge_begin.push_back(0);
  for (int i = 0; i < n; ++i) {
    double deg = 0.0;
    for (int j = 0; j < n; ++j) {
      const double a = s.graph.adjacency(i, j);
      if (a != 0.0 && j != i) {
        edges.push_back({j, a});
        deg += a;
      }
    }
    edge_begin.push_back(static_cast<int>(edges.size()));
    pin.push_back(s.graph.pinning[i]);
    deg_pin.push_back(deg + s.graph.pinning[i]);
  }
  offsets = s.formation.offsets;
  const auto& ng = s.control.nngdac;
  k = ng.k;
  rho = ng.rho;
  delta = ng.delta;
  eta = ng.eta_w;
  inv_se = 1.0 / s.control.rbf.scale_error;
  inv_sv = 1.0 / s.control.rbf.scale_velocity;
  yaw = s.reference.yaw;
  apf_on = !s.obstacles.empty();
}

ClosedLoopWorkspace::Scratch::Scratch(const ClosedLoopModel::Impl& m) {
  const int n = m.layout.n_uav;
  phi.assign(static_cast<std::size_t>(n) * static_cast<std::size_t>(m.rbf.size()), 0.0);
  e1s.assign(n, Vec3::Zero());
  e2s.assign(n, Vec3::Zero());
  rs.assign(n, Vec3::Zero());
  zs.assign(n, Vector6d::Zero());
  us.assign(n, Vec3::Zero());
  xi_dess.assign(n, Vec3::Zero());
  u1s.assign(n, 0.0);
  e_apf.assign(n, Vec3::Zero());
  inputs.assign(n, UavInput{});
  saturated.assign(n, 0);
  w_wanted.assign(n, Eigen::Vector4d::Zero());
}

template <bool rates>
void ClosedLoopModel::Impl::eval(const double* x, double t, double* dxdt, Diagnostics* diag,
                                 ClosedLoopWorkspace::Scratch& ws) const {
  auto& [phi, e1s, e2s, rs, us, xi_dess, u1s, zs, e_apf, inputs, saturated, w_wanted, ref_last, e_sum_last] = ws;
  const int n = layout.n_uav;
  const ReferenceSample ref = evaluate_reference(sc.reference, t);
  ref_last = ref;
  const auto xv = view(layout, x);
  const auto dv = view(layout, dxdt);

  // APF (§5): each UAV's own field, then the shared sum.
  Vec3 e_sum = Vec3::Zero();
  if (apf_on) {
    for (int i = 0; i < n; ++i) {
      const Vec3 p = xv.uav_position(i), goal = ref.p + offsets[i];
      Vec3 e = Vec3::Zero();
      for (const Obstacle& o : sc.obstacles) e += apf_field(sc.control.apf, p, goal, o);
      e_apf[i] = e;
      e_sum += e;
    }
    e_sum_last = e_sum;
  }

  auto a_obs = [&](int i) -> Vec3 {
    if (!apf_on) return Vec3::Zero();
    return sc.control.apf.share == ApfShare::sum ? e_sum : e_apf[i];
  };

  // Neighbourhood errors (§3, paper eq. 15 with offsets) and the network's
  // inputs of every UAV first, so that all their Gaussians are one batch.
  for (int i = 0; i < n; ++i) {
    const Vec3 p = xv.uav_position(i), v = xv.uav_velocity(i);
    const Vec3 q = p - offsets[i];
    Vec3 e1 = pin[i] * (ref.p - q);
    Vec3 e2 = pin[i] * (ref.v - v);
    for (int k_e = edge_begin[i]; k_e < edge_begin[i + 1]; ++k_e) {
      const Edge& ed = edges[k_e];
      e1 += ed.a * ((xv.uav_position(ed.j) - offsets[ed.j]) - q);
      e2 += ed.a * (xv.uav_velocity(ed.j) - v);
    }
    e1s[i] = e1;
    e2s[i] = e2;
    rs[i] = e2 + rho * e1;
    zs[i] << inv_se * e1, inv_sv * v;
  }
  rbf.evaluate_many(zs.data(), n, phi.data());

  // Phase by phase over the UAVs, not UAV by UAV: each phase is a latency chain (the thrust mapping's
  // atan, asin, roots and divisions; the mixer's roots), and the UAVs' chains are independent.
  for (int i = 0; i < n; ++i) {
    const Vec3 &e2 = e2s[i], &r = rs[i];
    const double* phi_i = phi.data() + static_cast<std::ptrdiff_t>(i) * layout.n_basis;
    // NNGDAC (§4.1, paper eqs. 13–14): ĥ = M̂ᵀ φ and dM̂/dt = c_φ φ rᵀ + c_leak M̂
    // in one pass over the weights.
    const double c_phi = -eta * deg_pin[i], c_leak = -delta * eta;
    const double cr[3] = {c_phi * r[0], c_phi * r[1], c_phi * r[2]};
    Vec3 h_hat;
    rbf_output_and_rate(phi_i, layout.n_basis, x + layout.uav_offset(i) + StateLayout::kWeights,
                        rates ? dxdt + layout.uav_offset(i) + StateLayout::kWeights : nullptr, cr, c_leak,
                        h_hat.data());
    us[i] = k * r - h_hat + (rho / deg_pin[i]) * e2 + a_obs(i);
  }
  // Thrust and attitude (§4.2).
  for (int i = 0; i < n; ++i) u1s[i] = thrust.map(us[i], xi_dess[i]);
  for (int i = 0; i < n; ++i) {
    // Command filter and AFBL (§4.3).
    const Vec3& xi_des = xi_dess[i];
    const Vec3 xc = xv.filter(i), xc_rate = xv.filter_rate(i);
    const Vec3 xc_acc = filter.acceleration(xi_des, xc, xc_rate);
    Vec3 chi_rate;
    const Vec3 tau = afbl.torque(xv.euler(i), xv.euler_rate(i), xc, xc_rate, xc_acc,
                                 xv.chi_hat(i), chi_rate);
    if constexpr (rates) {
      dv.filter(i) = xc_rate;
      dv.filter_rate(i) = xc_acc;
      dv.chi_hat(i) = chi_rate;
    }

    // Mixer (§1.1).
    const MixerOutput mix = mixer.apply(Eigen::Vector4d(u1s[i], tau[0], tau[1], tau[2]), rates);
    inputs[i].u = mix.u;
    inputs[i].omega_residual = mix.omega_residual;
    saturated[i] = mix.saturated;
    w_wanted[i] = mix.w_wanted;

    if (diag) {
      diag->u_cmd[i] = us[i];
      diag->a_obs[i] = a_obs(i);
      diag->euler_des[i] = xi_des;
      diag->u_applied[i] = mix.u;
      diag->rotor_w[i] = mix.w;
      diag->rotor_saturated[i] = mix.saturated;
      diag->clamp_excess[i] = mixer.clamp_excess(mix.w_wanted);
      diag->e1[i] = e1s[i];
      diag->e2[i] = e2s[i];
      diag->r[i] = rs[i];
    }
  }
  if (diag) diag->ref = ref;
  plant.derivative(x, t, inputs.data(), dxdt, diag);
}

ClosedLoopModel::ClosedLoopModel(const Scenario& scenario) : impl_(std::make_unique<const Impl>(scenario)) {}
ClosedLoopModel::~ClosedLoopModel() = default;

ClosedLoopWorkspace::ClosedLoopWorkspace(const ClosedLoopModel& model)
    : s_(std::make_unique<Scratch>(*model.impl_)) {}
ClosedLoopWorkspace::~ClosedLoopWorkspace() = default;
ClosedLoopWorkspace::ClosedLoopWorkspace(const ClosedLoopWorkspace& o) : s_(std::make_unique<Scratch>(*o.s_)) {}
ClosedLoopWorkspace& ClosedLoopWorkspace::operator=(const ClosedLoopWorkspace& o) {
  if (this != &o) s_ = std::make_unique<Scratch>(*o.s_);
  return *this;
}

ClosedLoop::ClosedLoop(const Scenario& scenario) : ClosedLoop(std::make_shared<const ClosedLoopModel>(scenario)) {}
ClosedLoop::ClosedLoop(std::shared_ptr<const ClosedLoopModel> model) : model_(std::move(model)), ws_(*model_) {}
ClosedLoop::ClosedLoop(const ClosedLoop& o) : model_(o.model_), ws_(*model_) {}
ClosedLoop& ClosedLoop::operator=(const ClosedLoop& o) {
  if (this != &o) {
    model_ = o.model_;
    ws_ = ClosedLoopWorkspace(*model_);
  }
  return *this;
}

const StateLayout& ClosedLoopModel::layout() const { return impl_->layout; }
const Scenario& ClosedLoopModel::scenario() const { return impl_->sc; }
const Plant& ClosedLoopModel::plant() const { return impl_->plant; }

State ClosedLoopModel::initial_state() const {
  const Impl& m = *impl_;
  const int n = m.layout.n_uav;
  State x(m.layout.size(), 0.0);
  const auto xv = view(m.layout, x);
  const Vec3 p0 = evaluate_reference(m.sc.reference, 0.0).p;
  const Vec3 level(0.0, 0.0, m.yaw);
  std::vector<Vec3> p_uav(n);
  for (int i = 0; i < n; ++i) {
    p_uav[i] = p0 + m.offsets[i];
    xv.uav_position(i) = p_uav[i];
    xv.euler(i) = level;
    xv.filter(i) = level;
  }
  if (m.layout.load_states) {
    const auto& load = m.sc.plant.load;
    Vec3 p_l = elastic_equilibrium(p_uav, load.cable_length, load.cable_stiffness, load.mass);
    if (m.sc.plant.ground.enabled && p_l[2] < 0.0) {
      p_l = Vec3::Zero();
      for (const Vec3& p : p_uav) p_l += p / n;
      p_l[2] = 0.0;
    }
    xv.load_position() = p_l;
  }
  return x;
}

void ClosedLoopModel::derivative(const double* x, double* dxdt, double t, ClosedLoopWorkspace& ws) const {
  impl_->eval<true>(x, t, dxdt, nullptr, *ws.s_);
}

void ClosedLoopModel::last_outputs(const ClosedLoopWorkspace& ws, Diagnostics& d) const {
  const Impl& m = *impl_;
  const ClosedLoopWorkspace::Scratch& w = *ws.s_;
  if (static_cast<int>(d.tension.size()) != m.layout.n_uav) d = make_diagnostics();
  d.ref = w.ref_last;
  const bool sum = m.sc.control.apf.share == ApfShare::sum;
  for (int i = 0; i < m.layout.n_uav; ++i) {
    d.a_obs[i] = !m.apf_on ? Vec3::Zero() : sum ? w.e_sum_last : w.e_apf[i];
    d.u_cmd[i] = w.us[i];
    d.u_applied[i] = w.inputs[i].u;
    d.rotor_saturated[i] = w.saturated[i] != 0;
    d.clamp_excess[i] = m.mixer.clamp_excess(w.w_wanted[i]);
    d.e1[i] = w.e1s[i];
    d.r[i] = w.rs[i];
  }
}

Diagnostics ClosedLoopModel::make_diagnostics() const {
  const int n = impl_->layout.n_uav;
  Diagnostics d;
  d.u_cmd.assign(n, Vec3::Zero());
  d.a_obs.assign(n, Vec3::Zero());
  d.euler_des.assign(n, Vec3::Zero());
  d.u_applied.assign(n, Eigen::Vector4d::Zero());
  d.rotor_w.assign(n, Eigen::Vector4d::Zero());
  d.rotor_saturated.assign(n, false);
  d.clamp_excess.assign(n, -std::numeric_limits<double>::infinity());
  d.tension.assign(n, 0.0);
  d.cable_force.assign(n, Vec3::Zero());
  d.e1.assign(n, Vec3::Zero());
  d.e2.assign(n, Vec3::Zero());
  d.r.assign(n, Vec3::Zero());
  return d;
}

void ClosedLoopModel::evaluate(const State& x, double t, State* dxdt, Diagnostics& diag,
                               ClosedLoopWorkspace& ws) const {
  if (static_cast<int>(diag.tension.size()) != impl_->layout.n_uav) diag = make_diagnostics();
  if (dxdt && static_cast<int>(dxdt->size()) != impl_->layout.size()) dxdt->resize(impl_->layout.size());
  if (dxdt)
    impl_->eval<true>(x.data(), t, dxdt->data(), &diag, *ws.s_);
  else
    impl_->eval<false>(x.data(), t, nullptr, &diag, *ws.s_);
}

}  // namespace slung
