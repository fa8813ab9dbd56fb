// The scenario parameter registry (scenario_schema.hpp): the one table of
// every key, its bindings to the structs of scenario.hpp, path lookup and the
// JSON Schema. Defaults not given in the table are read from the struct
// initializers of scenario.hpp, so the two cannot drift apart.
#include "registry.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <deque>
#include <limits>
#include <map>
#include <type_traits>

namespace slung {
namespace detail {
namespace {

using json = nlohmann::json;
using T = ParamType;
constexpr double kPi = 3.14159265358979323846;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// ---- encoders: member -> resolved JSON --------------------------------------
json enc(double x, const Entry& e) { return e.scale == 1.0 ? json(x) : json(rad_to_deg_exact(x)); }
json enc(int x, const Entry&) { return x; }
json enc(bool x, const Entry&) { return x; }
template <class E, std::enable_if_t<std::is_enum_v<E>, int> = 0>
json enc(E x, const Entry& e) { return e.info.choices.at(static_cast<std::size_t>(x)); }
template <int R>
json enc(const Eigen::Matrix<double, R, 1>& v, const Entry& e) {
  if (R == Eigen::Dynamic && v.size() == 0 && e.info.nullable) return nullptr;
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}
json enc(const Eigen::MatrixXd& m, const Entry&) {
  if (m.size() == 0) return nullptr;
  json a = json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    json row = json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    a.push_back(row);
  }
  return a;
}
json enc(const std::vector<double>& v, const Entry&) { return v; }
json enc(const std::vector<Vec3>& v, const Entry& e) {
  if (v.empty() && e.info.nullable) return nullptr;
  json a = json::array();
  for (const Vec3& p : v) a.push_back({p.x(), p.y(), p.z()});
  return a;
}
json enc(const std::optional<double>& o, const Entry& e) {
  if (o) return *o;
  return e.info.type == T::auto_or_number ? json("auto") : json(nullptr);
}

// ---- decoders: validated JSON -> member --------------------------------------
void dec(const json& j, double& x, const Entry& e, int) {
  x = j.is_string() ? kNaN : (e.scale == 1.0 ? j.get<double>() : deg_to_rad(j.get<double>()));
}
void dec(const json& j, int& x, const Entry&, int) { x = static_cast<int>(std::llround(j.get<double>())); }
void dec(const json& j, bool& x, const Entry&, int) { x = j.get<bool>(); }
template <class E, std::enable_if_t<std::is_enum_v<E>, int> = 0>
void dec(const json& j, E& x, const Entry& e, int) {
  const auto& c = e.info.choices;
  x = static_cast<E>(std::find(c.begin(), c.end(), j.get<std::string>()) - c.begin());
}
template <int R>
void dec(const json& j, Eigen::Matrix<double, R, 1>& v, const Entry&, int) {
  if (j.is_null()) { v.resize(0); return; }
  if (R == Eigen::Dynamic) v.resize(static_cast<Eigen::Index>(j.size()));
  for (Eigen::Index i = 0; i < v.size(); ++i) v[i] = j[static_cast<std::size_t>(i)].get<double>();
}
void dec(const json& j, Eigen::MatrixXd& m, const Entry&, int) {
  if (j.is_null()) { m.resize(0, 0); return; }
  const auto r = static_cast<Eigen::Index>(j.size());
  m.resize(r, r);
  for (Eigen::Index i = 0; i < r; ++i)
    for (Eigen::Index k = 0; k < r; ++k)
      m(i, k) = j[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)].get<double>();
}
void dec(const json& j, std::vector<double>& v, const Entry&, int n) {
  if (j.is_null()) v.clear();
  else if (j.is_number()) v.assign(static_cast<std::size_t>(n), j.get<double>());
  else v = j.get<std::vector<double>>();
}
void dec(const json& j, std::vector<Vec3>& v, const Entry&, int) {
  v.clear();
  if (j.is_null()) return;
  for (const json& p : j) v.emplace_back(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
}
void dec(const json& j, std::optional<double>& o, const Entry&, int) {
  if (j.is_number()) o = j.get<double>(); else o.reset();
}

template <class R> constexpr Root root_of();
template <> constexpr Root root_of<Scenario>() { return Root::scenario; }
template <> constexpr Root root_of<Obstacle>() { return Root::obstacle; }

/// Binding from a function `R& -> member&`.
template <class R, class F>
Binding bind(F ref) {
  Binding b;
  b.root = root_of<R>();
  b.get = [ref](const void* r, const Entry& e) {
    return enc(ref(*const_cast<R*>(static_cast<const R*>(r))), e);
  };
  b.set = [ref](void* r, const json& j, const Entry& e, int n) { dec(j, ref(*static_cast<R*>(r)), e, n); };
  return b;
}

/// The obstacle list: each element is read and written through the entries
/// under `obstacles.*` (element keys missing in the JSON take their defaults).
Binding bind_obstacles() {
  Binding b;
  b.root = Root::scenario;
  b.get = [](const void* r, const Entry& e) {
    json a = json::array();
    for (const Obstacle& o : static_cast<const Scenario*>(r)->obstacles) {
      json el = json::object();
      for (const Entry* c : e.children[0]->children) el[c->name] = c->bind.get(&o, *c);
      a.push_back(el);
    }
    return a;
  };
  b.set = [](void* r, const json& j, const Entry& e, int n) {
    auto& list = static_cast<Scenario*>(r)->obstacles;
    list.assign(j.size(), Obstacle{});
    for (std::size_t i = 0; i < j.size(); ++i)
      for (const Entry* c : e.children[0]->children)
        c->bind.set(&list[i], j[i].contains(c->name) ? j[i][c->name] : c->info.default_value, *c, n);
  };
  return b;
}

#define S(member) bind<Scenario>([](Scenario& s) -> auto& { return s.member; })
#define OB(member) bind<Obstacle>([](Obstacle& o) -> auto& { return o.member; })

/// Range text: "" | ">0" | ">=0" | "<=x" | "(a,b)" "[a,b]" "(a,b]" "[a,b)".
void parse_range(ParamInfo& p, const std::string& r) {
  if (r.empty()) return;
  if (r[0] == '>' || r[0] == '<') {
    const bool incl = r.size() > 1 && r[1] == '=';
    const double v = std::stod(r.substr(incl ? 2 : 1));
    if (r[0] == '>') { p.min = v; p.min_exclusive = !incl; }
    else { p.max = v; p.max_exclusive = !incl; }
    return;
  }
  const auto comma = r.find(',');
  p.min = std::stod(r.substr(1, comma - 1));
  p.max = std::stod(r.substr(comma + 1, r.size() - comma - 2));
  p.min_exclusive = r.front() == '(';
  p.max_exclusive = r.back() == ')';
}

struct Table {
  std::vector<Entry> rows;

  Entry& add(T type, std::string path, std::string unit, const std::string& range, std::string desc,
             Binding b = {}) {
    Entry e;
    e.info.path = std::move(path);
    e.info.type = type;
    e.info.unit = std::move(unit);
    e.info.description = std::move(desc);
    parse_range(e.info, range);
    if (type == T::vec3) e.info.length = 3;
    if (type == T::vec2) e.info.length = 2;
    e.bind = std::move(b);
    rows.push_back(std::move(e));
    return rows.back();
  }
  void group(std::string path, std::string desc) { add(T::object, std::move(path), "", "", std::move(desc)); }

  template <class F>
  void quadrotor(const std::string& p, F uav, const std::string& whose) {
    group(p, "quadrotor parameters (" + whose + "; MODEL.md §1.1, AR.Drone defaults §1.4)");
    auto m = [uav](auto member) {
      return bind<Scenario>([uav, member](Scenario& s) -> auto& { return uav(s).*member; });
    };
    using Q = QuadrotorParams;
    add(T::number, p + ".mass", "kg", ">0", "UAV mass m_q", m(&Q::mass));
    add(T::number, p + ".arm_length", "m", ">0", "arm length L", m(&Q::arm_length));
    add(T::vec3, p + ".inertia", "kg m^2", ">0", "principal inertia (Ix, Iy, Iz)", m(&Q::inertia));
    add(T::number, p + ".rotor_inertia", "kg m^2", ">=0", "rotor inertia J_R (gyroscopic term)",
        m(&Q::rotor_inertia));
    add(T::number, p + ".thrust_factor", "N s^2", ">0", "thrust factor b (thrust b w^2 per rotor)",
        m(&Q::thrust_factor));
    add(T::number, p + ".drag_factor", "N m s^2", ">0", "rotor drag factor d (yaw torque d w^2)",
        m(&Q::drag_factor));
    add(T::number, p + ".omega_min", "rad/s", ">=0", "rotor speed floor (saturation); <= omega_max",
        m(&Q::omega_min));
    add(T::number, p + ".omega_max", "rad/s", ">0", "rotor speed ceiling (saturation)", m(&Q::omega_max));
  }
};

Table build_table() {
  Table t;
  t.rows.reserve(128);
  t.group("", "one closed-loop run of slung (MODEL.md); every key optional, {} is the paper's scenario");
  t.add(T::integer, "n_uav", "", "[1,64]", "number of quadrotors N", S(n_uav));

  t.group("plant", "the integrated truth (MODEL.md §1); changing it never changes `nominal`");
  t.quadrotor("plant.uav", [](Scenario& s) -> QuadrotorParams& { return s.plant.uav; }, "plant, every UAV");
  t.add(T::number, "plant.inertia_scale", "", ">0", "multiplies the plant's Ix, Iy, Iz (robustness studies)",
        S(plant.inertia_scale));
  t.add(T::number, "plant.mass_scale", "", ">0", "multiplies the plant's m_q (robustness studies)",
        S(plant.mass_scale));
  t.add(T::boolean, "plant.saturation", "", "", "clamp rotor speeds to [omega_min, omega_max] (MODEL.md §1.1)",
        S(plant.saturation));
  t.group("plant.load", "slung load and cables (MODEL.md §1.2)");
  t.add(T::enumeration, "plant.load.model", "", "",
        "load model: dynamic (spring-damper cables) or quasi_static (paper eqs. 7-8, n_uav <= 2)",
        S(plant.load.model)).info.choices = {"dynamic", "quasi_static"};
  t.add(T::number, "plant.load.mass", "kg", ">0", "load mass m_l", S(plant.load.mass));
  {
    Entry& e = t.add(T::number_list, "plant.load.cable_length", "m", ">0",
                     "cable rest lengths l_i: one number for all cables or a list of n_uav",
                     S(plant.load.cable_length));
    e.info.length = ParamInfo::kNUav;
    e.info.broadcast = true;
    e.info.default_value = 1.0;
  }
  t.add(T::null_or_number, "plant.load.cable_angle_deg", "deg", "(0,90)",
        "derived input: if set, every cable length becomes sep / (2 sin beta), sep = largest desired "
        "inter-agent distance (overrides cable_length; needs n_uav >= 2); null in resolved scenarios",
        S(plant.load.cable_angle_deg));
  t.add(T::auto_or_number, "plant.load.cable_stiffness", "N/m", ">0",
        "cable stiffness k_c; \"auto\" = m_l g / 1 mm (1 mm static stretch under the full load)",
        S(plant.load.cable_stiffness)).info.default_value = "auto";
  t.add(T::auto_or_number, "plant.load.cable_damping", "N s/m", ">=0",
        "cable damping c_c; \"auto\" = 2 * 0.5 * sqrt(k_c m_l) (damping ratio 0.5 with the load alone)",
        S(plant.load.cable_damping)).info.default_value = "auto";
  t.group("plant.ground", "ground plane z = 0, penalty contact (MODEL.md §1.3)");
  t.add(T::boolean, "plant.ground.enabled", "", "", "ground contact for UAVs and load", S(plant.ground.enabled));
  t.add(T::number, "plant.ground.stiffness_per_kg", "N/m/kg", ">0",
        "contact stiffness k_g per kg of body (c_g = 2 sqrt(k_g m))", S(plant.ground.stiffness_per_kg));
  t.add(T::number, "plant.ground.friction_per_kg", "N s/m/kg", ">=0", "tangential viscous friction c_t per kg",
        S(plant.ground.friction_per_kg));
  t.group("plant.air", "wind and linear drag (MODEL.md §1.3; off when all zero)");
  t.add(T::vec3, "plant.air.wind", "m/s", "", "constant wind velocity w", S(plant.air.wind));
  t.add(T::vec3, "plant.air.gust_amplitude", "m/s", "", "gust amplitude A per axis (adds A sin(2 pi f t))",
        S(plant.air.gust_amplitude));
  t.add(T::number, "plant.air.gust_frequency", "Hz", ">=0", "gust frequency f", S(plant.air.gust_frequency));
  t.add(T::number, "plant.air.drag_uav", "N s/m", ">=0", "linear drag coefficient of each UAV",
        S(plant.air.drag_uav));
  t.add(T::number, "plant.air.drag_load", "N s/m", ">=0", "linear drag coefficient of the load",
        S(plant.air.drag_load));

  t.group("nominal", "the controller's own parameters (MODEL.md §4.4); AR.Drone defaults, never copied from plant");
  t.quadrotor("nominal.uav", [](Scenario& s) -> QuadrotorParams& { return s.nominal.uav; }, "controller's model");
  t.add(T::number, "nominal.load_mass", "kg", ">=0", "load mass the controller assumes (0: unaware of the load)",
        S(nominal.load_mass));

  t.group("reference", "the virtual leader, node 0 (MODEL.md §2)");
  t.add(T::enumeration, "reference.kind", "", "", "reference trajectory kind", S(reference.kind)).info.choices = {
      "min_jerk", "step_filtered", "waypoints", "circle"};
  t.add(T::vec3, "reference.start", "m", "", "start point (min_jerk, step_filtered)", S(reference.start));
  t.add(T::vec3, "reference.goal", "m", "", "goal point (min_jerk, step_filtered)", S(reference.goal));
  t.add(T::number, "reference.duration", "s", ">0", "min_jerk move time T", S(reference.duration));
  t.add(T::number, "reference.omega", "rad/s", ">0", "step_filtered filter frequency", S(reference.omega));
  t.add(T::vec3_list, "reference.waypoints", "m", "",
        "waypoints kind: points, the first is the start (>= 2 points)", S(reference.waypoints));
  t.add(T::number_list, "reference.segment_durations", "s", ">0",
        "waypoints kind: one rest-to-rest min-jerk duration per segment", S(reference.segment_durations));
  t.group("reference.circle", "circle kind: counter-clockwise from angle 0 (start ignored)");
  t.add(T::vec2, "reference.circle.center", "m", "", "circle centre (x, y)", S(reference.circle_center));
  t.add(T::number, "reference.circle.radius", "m", ">=0", "circle radius", S(reference.circle_radius));
  t.add(T::number, "reference.circle.period", "s", ">0", "time per revolution", S(reference.circle_period));
  t.add(T::number, "reference.circle.height", "m", "", "circle altitude z", S(reference.circle_height));
  t.add(T::number, "reference.yaw_deg", "deg", "", "constant yaw reference psi_r", S(reference.yaw)).scale =
      kPi / 180;

  t.group("graph", "communication graph (MODEL.md §3); null = default (N = 2: a_21 = 1, b_1 = 1; else chain)");
  {
    Entry& e = t.add(T::matrix, "graph.adjacency", "", ">=0",
                     "adjacency A, n_uav rows of n_uav: a_ij > 0 means UAV i receives UAV j; zero diagonal",
                     S(graph.adjacency));
    e.info.length = ParamInfo::kNUav;
    e.info.nullable = true;
  }
  {
    Entry& e = t.add(T::number_list, "graph.pinning", "", ">=0",
                     "pinning gains b_i (UAV i sees the reference when b_i > 0), n_uav entries",
                     S(graph.pinning));
    e.info.length = ParamInfo::kNUav;
    e.info.nullable = true;
  }
  t.group("formation", "formation offsets (MODEL.md §3)");
  {
    Entry& e = t.add(T::vec3_list, "formation.offsets", "m", "",
                     "offsets Delta_i (desired p_i = p_r + Delta_i), n_uav points; null = line (N = 2) or "
                     "regular polygon of side 1 m",
                     S(formation.offsets));
    e.info.length = ParamInfo::kNUav;
    e.info.nullable = true;
  }

  t.group("control", "controllers (MODEL.md §4, §5)");
  t.group("control.nngdac", "position loop gains (MODEL.md §4.1, paper eqs. 13-14)");
  t.add(T::number, "control.nngdac.k", "1/s", ">0", "tracking gain k", S(control.nngdac.k));
  t.add(T::number, "control.nngdac.rho", "1/s", ">0", "sliding gain rho (r = e2 + rho e1)", S(control.nngdac.rho));
  t.add(T::number, "control.nngdac.delta", "", ">=0", "sigma-modification (leakage) gain delta",
        S(control.nngdac.delta));
  t.add(T::number, "control.nngdac.eta_w", "", ">=0", "NN learning rate eta_w", S(control.nngdac.eta_w));
  t.group("control.rbf", "RBF network (MODEL.md §4.1)");
  t.add(T::integer, "control.rbf.neurons", "", "[0,10000]",
        "number m of Gaussian neurons (Halton centres); 0 with bias false turns the NN off",
        S(control.rbf.neurons));
  t.add(T::boolean, "control.rbf.bias", "", "", "add the constant neuron phi_0 = 1", S(control.rbf.bias));
  t.add(T::number, "control.rbf.width", "", ">0", "Gaussian width sigma (in scaled input units)",
        S(control.rbf.width));
  t.add(T::number, "control.rbf.scale_error", "m", ">0", "input scale s_e of e1", S(control.rbf.scale_error));
  t.add(T::number, "control.rbf.scale_velocity", "m/s", ">0", "input scale s_v of v",
        S(control.rbf.scale_velocity));
  t.group("control.thrust", "acceleration to thrust and attitude (MODEL.md §4.2)");
  t.add(T::boolean, "control.thrust.load_feedforward", "", "", "thrust mass m_ff = m_q + m_l / N (else m_q)",
        S(control.thrust.load_feedforward));
  t.add(T::number, "control.thrust.tilt_max_deg", "deg", "(0,90)", "clamp of the roll and pitch commands",
        S(control.thrust.tilt_max)).scale = kPi / 180;
  t.add(T::number, "control.thrust.min_vertical_fraction", "", "(0,1]",
        "u_z + g >= this * g (no commanded free fall)", S(control.thrust.min_vertical_fraction));
  t.group("control.afbl", "attitude loop (MODEL.md §4.3)");
  t.add(T::number, "control.afbl.filter_omega", "rad/s", ">0", "command filter omega_f",
        S(control.afbl.filter_omega));
  t.add(T::number, "control.afbl.filter_zeta", "", ">0", "command filter damping zeta_f",
        S(control.afbl.filter_zeta));
  t.add(T::number, "control.afbl.lambda", "1/s", ">0", "sliding slope lambda_a (s = de + lambda_a e)",
        S(control.afbl.lambda));
  t.add(T::number, "control.afbl.k", "1/s", ">0", "sliding gain k_a", S(control.afbl.k));
  t.add(T::number, "control.afbl.nu", "", ">0", "adaptation constant nu (dchi/dt = -s / nu)",
        S(control.afbl.nu));
  t.add(T::number, "control.afbl.chi_max", "rad/s^2", ">=0", "projection bound of chi_hat per axis",
        S(control.afbl.chi_max));
  t.group("control.apf", "obstacle avoidance: APF with virtual force (MODEL.md §5)");
  t.add(T::number, "control.apf.K_e", "m^3/s^2", ">=0", "repulsion gain K_e", S(control.apf.k_rep));
  t.add(T::number, "control.apf.K_vir", "m^2/s^2", ">=0", "virtual (tangential) force gain K_vir",
        S(control.apf.k_vir));
  t.add(T::number, "control.apf.rho_obs", "m", ">0",
        "influence radius rho_obs; must exceed the largest desired inter-agent distance", S(control.apf.rho_obs));
  t.add(T::number, "control.apf.rho_min", "m", ">0", "floor on the distance rho inside the field (< rho_obs)",
        S(control.apf.rho_min));
  t.add(T::enumeration, "control.apf.share", "", "",
        "sum: every UAV adds the whole formation's field (paper eq. 46); own: only its own",
        S(control.apf.share)).info.choices = {"sum", "own"};

  t.add(T::object_list, "obstacles", "", "", "spherical obstacles (MODEL.md §5); default none", bind_obstacles());
  t.group("obstacles.*", "one sphere; radius 0 is the paper's point obstacle");
  t.add(T::vec3, "obstacles.*.center", "m", "", "centre c", OB(center));
  t.add(T::number, "obstacles.*.radius", "m", ">=0", "radius R", OB(radius));

  t.group("integration", "time integration with Boost.Odeint (MODEL.md §7)");
  t.add(T::enumeration, "integration.stepper", "", "",
        "bs3 (adaptive, explicit 3(2): the cheapest at the default cables), dopri5 (adaptive, explicit 5(4)), "
        "ark4 (adaptive, cables and ground implicit: for stiff cables) or rk4 (fixed dt)",
        S(integration.stepper)).info.choices = {"rk4", "dopri5", "ark4", "bs3"};
  t.add(T::number, "integration.dt", "s", ">0", "rk4 step (<= dt_out)", S(integration.dt));
  t.add(T::auto_or_number, "integration.abs_tol", "", ">0",
        "bs3/dopri5/ark4 absolute tolerance; \"auto\" = 4e-6 for bs3, 1e-6 for dopri5 and ark4",
        S(integration.abs_tol)).info.default_value = "auto";
  t.add(T::auto_or_number, "integration.rel_tol", "", ">0",
        "bs3/dopri5/ark4 relative tolerance; \"auto\" = 4e-6 for bs3, 1e-6 for dopri5 and ark4",
        S(integration.rel_tol)).info.default_value = "auto";
  t.add(T::number, "integration.rate_tol_scale", "1", ">0",
        "bs3, dopri5: abs_tol and rel_tol times this for the attitude rates (Euler rates, command filter rates) "
        "only",
        S(integration.rate_tol_scale));
  t.add(T::number, "integration.dt_out", "s", ">0", "observer period (metrics, trajectories; <= t_end)",
        S(integration.dt_out));
  t.add(T::number, "integration.t_end", "s", ">0", "horizon", S(integration.t_end));
  t.add(T::number, "integration.divergence_radius", "m", ">0",
        "a UAV farther than this from the reference ends the run (diverged)", S(integration.divergence_radius));
  t.add(T::number, "integration.max_wall_seconds", "s", ">=0", "wall-time budget per run (0 = none)",
        S(integration.max_wall_seconds));

  t.group("metrics", "metric windows and clearance geometry (MODEL.md §5, §8)");
  t.add(T::number, "metrics.settle_fraction", "", "(0,1)", "settled window = last fraction of the horizon",
        S(metrics.settle_fraction));
  t.add(T::number, "metrics.uav_radius", "m", ">=0", "UAV sphere radius for clearance", S(metrics.uav_radius));
  t.add(T::number, "metrics.load_radius", "m", ">=0", "load sphere radius for clearance", S(metrics.load_radius));
  t.add(T::number, "metrics.cable_radius", "m", ">=0", "cable thickness radius for clearance",
        S(metrics.cable_radius));
  t.add(T::boolean, "metrics.stop_on_collision", "", "", "end the run with status collided on contact",
        S(metrics.stop_on_collision));
  t.add(T::number, "metrics.delivery_error_max", "m", ">0",
        "a run that ends with tracking_settled_max above this did not deliver the load (status not_delivered)",
        S(metrics.delivery_error_max));

  t.group("uub", "inputs of the UUB bound (MODEL.md §9); \"auto\" = measured during the run");
  t.add(T::auto_or_number, "uub.Ds_Z", "m/s^2", ">=0", "bound of the cable disturbance; auto: max |F_cable| / m_q",
        S(uub.ds_z));
  t.add(T::number, "uub.eps_Z", "m/s^2", ">=0", "NN approximation error bound", S(uub.eps_z));
  t.add(T::auto_or_number, "uub.H_Z", "m/s^2", ">=0", "bound of the reference acceleration; auto: max |a_r|",
        S(uub.h_z));
  t.add(T::auto_or_number, "uub.M_Z", "", ">=0", "bound of the ideal NN weights; auto: max |M_hat|_F",
        S(uub.m_z));
  return t;
}

#undef S
#undef OB

std::string parent_of(const std::string& p) {
  const auto dot = p.rfind('.');
  return dot == std::string::npos ? std::string() : p.substr(0, dot);
}

struct Registry {
  std::vector<Entry> rows;
  std::vector<ParamInfo> infos;
  std::deque<Entry> elements;  // synthesized `x.*` entries (stable addresses)

  Registry() : rows(build_table().rows) {
    std::map<std::string, Entry*> by_path;
    for (Entry& e : rows) {
      by_path[e.info.path] = &e;
      const auto dot = e.info.path.rfind('.');
      e.name = dot == std::string::npos ? e.info.path : e.info.path.substr(dot + 1);
      if (&e != &rows[0]) by_path.at(parent_of(e.info.path))->children.push_back(&e);
    }
    // Defaults not given in the table come from the struct initializers.
    const Scenario s0{};
    const Obstacle o0{};
    for (Entry& e : rows) {
      if (e.info.type == T::object) e.info.default_value = json::object();
      else if (e.info.default_value.is_null() && e.bind.get)
        e.info.default_value = e.bind.get(e.bind.root == Root::obstacle ? static_cast<const void*>(&o0) : &s0, e);
    }
    for (Entry& e : rows) add_elements(e);
    for (const Entry& e : rows) infos.push_back(e.info);
  }

  Entry& element(Entry& parent, T type, int length) {
    Entry el;
    el.info = parent.info;
    el.info.path = parent.info.path + ".*";
    el.info.type = type;
    el.info.length = length;
    el.info.default_value = nullptr;
    el.info.broadcast = el.info.nullable = false;
    el.info.element = true;
    el.name = "*";
    elements.push_back(std::move(el));
    parent.children.push_back(&elements.back());
    return elements.back();
  }
  void add_elements(Entry& e) {
    switch (e.info.type) {
      case T::vec2: case T::vec3: case T::number_list:
        element(e, T::number, 0);
        break;
      case T::vec3_list:
        element(element(e, T::vec3, 3), T::number, 0);
        break;
      case T::matrix:
        element(element(e, T::number_list, e.info.length), T::number, 0);
        break;
      default:
        break;
    }
  }
};

const Registry& registry() {
  static const Registry r;
  return r;
}

json number_schema(const ParamInfo& p, bool integer = false) {
  json s = {{"type", integer ? "integer" : "number"}};
  if (p.min) s[p.min_exclusive ? "exclusiveMinimum" : "minimum"] = *p.min;
  if (p.max) s[p.max_exclusive ? "exclusiveMaximum" : "maximum"] = *p.max;
  return s;
}

json fixed_array(json items, int n) {
  return {{"type", "array"}, {"items", std::move(items)}, {"minItems", n}, {"maxItems", n}};
}

json node_schema(const Entry& e) {
  const ParamInfo& p = e.info;
  json s;
  switch (p.type) {
    case T::object: {
      s = {{"type", "object"}, {"additionalProperties", false}, {"properties", json::object()}};
      for (const Entry* c : e.children) s["properties"][c->name] = node_schema(*c);
      break;
    }
    case T::number: s = number_schema(p); break;
    case T::integer: s = number_schema(p, true); break;
    case T::boolean: s = {{"type", "boolean"}}; break;
    case T::enumeration: s = {{"type", "string"}, {"enum", p.choices}}; break;
    case T::vec2: case T::vec3: s = fixed_array(number_schema(p), p.length); break;
    case T::number_list: {
      s = {{"type", "array"}, {"items", number_schema(p)}};
      if (p.broadcast) s = {{"anyOf", {number_schema(p), s}}};
      break;
    }
    case T::vec3_list: s = {{"type", "array"}, {"items", fixed_array(number_schema(p), 3)}}; break;
    case T::matrix: s = {{"type", "array"}, {"items", {{"type", "array"}, {"items", number_schema(p)}}}}; break;
    case T::auto_or_number: s = {{"anyOf", {{{"const", "auto"}}, number_schema(p)}}}; break;
    case T::null_or_number: s = {{"anyOf", {{{"type", "null"}}, number_schema(p)}}}; break;
    case T::object_list: s = {{"type", "array"}, {"items", node_schema(*e.children[0])}}; break;
  }
  if (p.nullable) s = {{"anyOf", {{{"type", "null"}}, s}}};
  std::string d = p.description;
  if (!p.unit.empty()) d += " [" + p.unit + "]";
  s["description"] = d;
  s["default"] = p.default_value;
  return s;
}

}  // namespace

// ---- detail -----------------------------------------------------------------
std::string lower(std::string_view s) {
  std::string o(s);
  for (char& c : o) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return o;
}

std::size_t levenshtein(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

const Entry* Entry::child(std::string_view key) const {
  for (const Entry* c : children)
    if (c->name == key) return c;
  return nullptr;
}
std::vector<std::string> Entry::child_names() const {
  std::vector<std::string> n;
  for (const Entry* c : children) n.push_back(c->name);
  return n;
}
const std::vector<Entry>& entries() { return registry().rows; }
const Entry& root() { return registry().rows.front(); }

double deg_to_rad(double deg) { return deg * kPi / 180.0; }
double rad_to_deg_exact(double rad) {
  if (!std::isfinite(rad)) return rad;
  const double d = rad * 180.0 / kPi;
  char buf[40];
  for (int prec = 1; prec <= 17; ++prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, d);
    const double c = std::strtod(buf, nullptr);
    if (deg_to_rad(c) == rad) return c;
  }
  double lo = d, hi = d;  // rad not reachable from a short decimal: nearest exact neighbour
  for (int i = 0; i < 64; ++i) {
    if (deg_to_rad(lo) == rad) return lo;
    if (deg_to_rad(hi) == rad) return hi;
    lo = std::nextafter(lo, -HUGE_VAL);
    hi = std::nextafter(hi, HUGE_VAL);
  }
  return d;
}
}  // namespace detail

std::string format_exact(double v) {
  char buf[40];
  // at least as many digits as the integer part has, so 500 is not "5e+02"
  const int int_digits = std::fabs(v) >= 1 && std::fabs(v) < 1e15 ? 1 + static_cast<int>(std::log10(std::fabs(v))) : 1;
  for (int prec = int_digits; prec <= 17; ++prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

std::string format_number(double v, int significant) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*g", significant, v);
  return buf;
}

// ---- public -------------------------------------------------------------------
using detail::Entry;

bool ParamInfo::in_range(double v) const {
  if (min && (min_exclusive ? !(v > *min) : !(v >= *min))) return false;
  if (max && (max_exclusive ? !(v < *max) : !(v <= *max))) return false;
  return true;
}

std::string ParamInfo::range_text() const {
  if (min && max)
    return std::string("in ") + (min_exclusive ? "(" : "[") + format_exact(*min) + ", " + format_exact(*max) +
           (max_exclusive ? ")" : "]");
  if (min) return (min_exclusive ? "> " : ">= ") + format_exact(*min);
  if (max) return (max_exclusive ? "< " : "<= ") + format_exact(*max);
  return "";
}

std::string ParamInfo::type_text(int n_uav) const {
  const std::string n = length != kNUav ? std::to_string(length) : n_uav > 0 ? std::to_string(n_uav) : "n_uav";
  std::string t;
  switch (type) {
    case ParamType::object: return "an object";
    case ParamType::number: return "a number";
    case ParamType::integer: return "an integer";
    case ParamType::boolean: return "true or false";
    case ParamType::enumeration: {
      t = "one of";
      for (std::size_t i = 0; i < choices.size(); ++i) t += (i ? ", \"" : " \"") + choices[i] + "\"";
      return t;
    }
    case ParamType::vec2: return "[x, y] (2 numbers)";
    case ParamType::vec3: return "[x, y, z] (3 numbers)";
    case ParamType::number_list:
      t = length == 0 ? "a list of numbers" : "a list of " + n + " numbers";
      if (broadcast) t = "a number or " + t;
      break;
    case ParamType::vec3_list: t = length == 0 ? "a list of [x, y, z]" : "a list of " + n + " [x, y, z]"; break;
    case ParamType::matrix: t = "a " + n + " x " + n + " matrix (list of rows)"; break;
    case ParamType::auto_or_number: return "\"auto\" or a number";
    case ParamType::null_or_number: return "null or a number";
    case ParamType::object_list: return "a list of objects";
  }
  return nullable ? "null or " + t : t;
}

const std::vector<ParamInfo>& scenario_parameters() { return detail::registry().infos; }

const ParamInfo* find_parameter(std::string_view dotted) {
  const Entry* e = &detail::root();
  while (!dotted.empty()) {
    const auto dot = dotted.find('.');
    const std::string_view key = dotted.substr(0, dot);
    dotted = dot == std::string_view::npos ? std::string_view() : dotted.substr(dot + 1);
    const Entry* c = e->child(key);
    const bool index = !key.empty() && key.size() < 10 &&
                       std::all_of(key.begin(), key.end(), [](char ch) { return ch >= '0' && ch <= '9'; });
    if (!c && index) {
      c = e->child("*");
      if (c && e->info.length > 0 && std::stoi(std::string(key)) >= e->info.length) return nullptr;
    }
    if (!c) return nullptr;
    e = c;
  }
  return e == &detail::root() ? nullptr : &e->info;
}

nlohmann::json scenario_json_schema() {
  nlohmann::json s = detail::node_schema(detail::root());
  nlohmann::json out = {{"$schema", "https://json-schema.org/draft/2020-12/schema"},
                        {"title", "slung scenario"}};
  out.update(s);
  return out;
}

std::string nearest_key(std::string_view unknown, const std::vector<std::string>& candidates) {
  // No key is near one this long (the longest path has 36 characters), and
  // each distance costs |unknown| x |candidate|.
  if (unknown.size() > 64) return {};
  std::string best;
  std::pair<std::size_t, std::size_t> best_d{SIZE_MAX, SIZE_MAX};
  const std::string lu = detail::lower(unknown);
  for (const std::string& c : candidates) {
    // The distance is at least the difference in length: skip who cannot win.
    const std::size_t gap = unknown.size() > c.size() ? unknown.size() - c.size() : c.size() - unknown.size();
    if (best_d.first != SIZE_MAX && gap > best_d.first) continue;
    const std::pair<std::size_t, std::size_t> d{detail::levenshtein(lu, detail::lower(c)),
                                                detail::levenshtein(unknown, c)};
    if (d < best_d) { best_d = d; best = c; }
  }
  return best;
}

}  // namespace slung
