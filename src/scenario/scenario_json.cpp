// Scenario JSON: validate a user scenario against the registry, fill the
// defaults, resolve the derived values, check cross-field rules; write the
// resolved scenario back; read scenario files.
#include "registry.hpp"

#include <slung/graph.hpp>
#include <slung/json_input.hpp>

#include <cmath>
#include <algorithm>

namespace slung {
namespace {

using json = nlohmann::json;
using detail::Entry;
using T = ParamType;
constexpr double kG = 9.81;  // MODEL.md: g = 9.81 m/s^2

[[noreturn]] void fail(const std::string& path, const std::string& msg) { throw InputError(path, msg); }

std::string join(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }
std::string join(const std::string& path, std::size_t i) { return join(path, std::to_string(i)); }

std::string found(const json& v) {
  switch (v.type()) {
    case json::value_t::null: return "null";
    case json::value_t::boolean: return v.dump();
    case json::value_t::string: return "the string " + shorten(v.dump());
    case json::value_t::array: return "a list of " + std::to_string(v.size());
    case json::value_t::object: return "an object";
    default: return v.is_number() ? "the number " + v.dump() : v.type_name();
  }
}

[[noreturn]] void type_error(const std::string& expected, const json& v, const std::string& path) {
  fail(path, "expected " + expected + ", got " + found(v));
}

void check_number(const ParamInfo& p, const json& v, const std::string& path, const std::string& expected) {
  if (!v.is_number()) type_error(expected, v, path);
  const double x = v.get<double>();
  if (!std::isfinite(x)) fail(path, "must be a finite number (got " + format_exact(x) + ")");
  if (p.type == T::integer && x != std::floor(x)) type_error("an integer", v, path);
  if (!p.in_range(x)) fail(path, "must be " + p.range_text() + " (got " + v.dump() + ")");
}

/// A list of `want` entries (0: any) of numbers or of [x, y, z].
void check_list(const ParamInfo& p, const json& v, const std::string& path, std::size_t want, int inner, int n) {
  if (!v.is_array()) type_error(p.type_text(n), v, path);
  if (want > 0 && v.size() != want)
    fail(path, "expected " + p.type_text(n) + (p.length == ParamInfo::kNUav ? " (n_uav = " + std::to_string(n) + ")" : "") +
                   ", got " + found(v));
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string pi = join(path, i);
    if (inner == 0) { check_number(p, v[i], pi, "a number"); continue; }
    const std::string what = inner == 3 ? "[x, y, z] (3 numbers)" : "a list of " + std::to_string(inner) + " numbers";
    if (!v[i].is_array() || v[i].size() != static_cast<std::size_t>(inner)) type_error(what, v[i], pi);
    for (std::size_t k = 0; k < v[i].size(); ++k) check_number(p, v[i][k], join(pi, k), "a number");
  }
}

void walk(const Entry& group, const json& v, const std::string& path, int n);

/// Type, shape and range of one user value (n = n_uav).
void check(const Entry& e, const json& v, const std::string& path, int n) {
  const ParamInfo& p = e.info;
  if (v.is_null() && (p.nullable || p.type == T::null_or_number)) return;
  const auto sz_n = static_cast<std::size_t>(n);
  const std::size_t want = p.length == ParamInfo::kNUav ? sz_n : static_cast<std::size_t>(p.length);
  switch (p.type) {
    case T::object: walk(e, v, path, n); return;
    case T::number: case T::integer: case T::null_or_number: check_number(p, v, path, p.type_text()); return;
    case T::boolean: if (!v.is_boolean()) type_error(p.type_text(), v, path); return;
    case T::enumeration:
      if (!v.is_string() || std::find(p.choices.begin(), p.choices.end(), v.get<std::string>()) == p.choices.end())
        type_error(p.type_text(), v, path);
      return;
    case T::vec2: case T::vec3: check_list(p, v, path, want, 0, n); return;
    case T::number_list:
      if (p.broadcast && v.is_number()) check_number(p, v, path, p.type_text());
      else check_list(p, v, path, want, 0, n);
      return;
    case T::vec3_list: check_list(p, v, path, want, 3, n); return;
    case T::matrix: check_list(p, v, path, want, n, n); return;
    case T::auto_or_number:
      if (v != "auto") check_number(p, v, path, p.type_text());
      return;
    case T::object_list:
      if (!v.is_array()) type_error(p.type_text(), v, path);
      for (std::size_t i = 0; i < v.size(); ++i) walk(*e.children.at(0), v[i], join(path, i), n);
      return;
  }
}

/// Every key of an object must be a child of `group`.
void walk(const Entry& group, const json& v, const std::string& path, int n) {
  if (!v.is_object()) type_error("an object", v, path.empty() ? "scenario" : path);
  for (const auto& [key, value] : v.items()) {
    const Entry* c = group.child(key);
    const std::string full = join(path, key);
    if (!c) {
      const auto names = group.child_names();
      const std::string near = nearest_key(key, names);
      std::string msg = "unknown key `" + shorten(full) + "`";
      if (!near.empty() && detail::levenshtein(detail::lower(key), detail::lower(near)) <=
                               std::max<std::size_t>(2, std::max(key.size(), near.size()) / 2)) {
        msg += "; did you mean `" + near + "`?";
      } else {
        msg += "; known keys here:";
        for (std::size_t i = 0; i < names.size(); ++i) msg += (i ? ", " : " ") + names[i];
      }
      throw InputError(full, msg, InputError::Verbatim{});
    }
    check(*c, value, full, n);
  }
}

const json* lookup(const json& user, const std::string& path) {
  const json* cur = &user;
  std::size_t start = 0;
  while (true) {
    const auto dot = path.find('.', start);
    const std::string key = path.substr(start, dot - start);
    if (!cur->is_object()) return nullptr;
    const auto it = cur->find(key);
    if (it == cur->end()) return nullptr;
    cur = &*it;
    if (dot == std::string::npos) return cur;
    start = dot + 1;
  }
}

/// Derived values: default graph/formation, cable lengths from the angle,
/// automatic cable stiffness and damping (MODEL.md §1.2, §3).
void resolve(Scenario& s) {
  const int n = s.n_uav;
  const GraphParams dg = default_graph(n);
  if (s.graph.adjacency.size() == 0) s.graph.adjacency = dg.adjacency;
  if (s.graph.pinning.size() == 0) s.graph.pinning = dg.pinning;
  if (s.formation.offsets.empty()) s.formation.offsets = default_formation(n);
  LoadParams& L = s.plant.load;
  if (L.cable_angle_deg) {
    const std::string p = "plant.load.cable_angle_deg";
    if (n < 2) fail(p, "needs n_uav >= 2: the angle is set from the formation separation (got n_uav = 1)");
    const double sep = max_formation_distance(s.formation.offsets);
    if (!(sep > 0)) fail(p, "needs a formation with a nonzero inter-agent distance");
    L.cable_length.assign(static_cast<std::size_t>(n), sep / (2.0 * std::sin(detail::deg_to_rad(*L.cable_angle_deg))));
    L.cable_angle_deg.reset();  // the lengths carry it now
  }
  if (std::isnan(L.cable_stiffness)) L.cable_stiffness = L.mass * kG / 1e-3;
  if (std::isnan(L.cable_damping)) L.cable_damping = 2.0 * 0.5 * std::sqrt(L.cable_stiffness * L.mass);
  s.integration = with_default_tolerances(s.integration);
}

}  // namespace

void validate_scenario(const Scenario& s) {
  const int n = s.n_uav;
  // What the parser's per-key checks give a scenario from JSON, for one built in code.
  if (n < 1) fail("n_uav", "must be >= 1 (got " + std::to_string(n) + ")");
  const auto entries = [&](const char* path, long size) {
    if (size != n) fail(path, "needs " + std::to_string(n) + " entries, one per UAV (got " + std::to_string(size) + ")");
  };
  if (s.graph.adjacency.rows() != n || s.graph.adjacency.cols() != n)
    fail("graph.adjacency", "must be " + std::to_string(n) + " x " + std::to_string(n));
  entries("graph.pinning", static_cast<long>(s.graph.pinning.size()));
  entries("formation.offsets", static_cast<long>(s.formation.offsets.size()));
  entries("plant.load.cable_length", static_cast<long>(s.plant.load.cable_length.size()));
  if (s.plant.load.model == LoadModel::dynamic && !(s.plant.load.cable_stiffness > 0.0))
    fail("plant.load.cable_stiffness", "must be resolved to a value > 0 (got " + format_exact(s.plant.load.cable_stiffness) + ")");
  if (s.control.rbf.neurons < 0) fail("control.rbf.neurons", "must be >= 0");
  if (!(s.control.rbf.width > 0.0)) fail("control.rbf.width", "must be > 0 (got " + format_exact(s.control.rbf.width) + ")");
  const IntegrationParams tol = with_default_tolerances(s.integration);
  const auto positive = [](double v, const char* path) {
    if (!(v > 0) || !std::isfinite(v)) fail(path, "must be a positive finite number (got " + format_exact(v) + ")");
  };
  positive(tol.dt_out, "integration.dt_out");
  positive(tol.t_end, "integration.t_end");
  if (tol.stepper == StepperKind::rk4) positive(tol.dt, "integration.dt");
  if (tol.stepper != StepperKind::rk4) {
    positive(tol.abs_tol, "integration.abs_tol");
    positive(tol.rel_tol, "integration.rel_tol");
    positive(tol.rate_tol_scale, "integration.rate_tol_scale");
  }

  // The rules between keys.
  for (const auto& [prefix, q] : {std::pair<std::string, const QuadrotorParams*>{"plant.uav", &s.plant.uav},
                                  {"nominal.uav", &s.nominal.uav}})
    if (!(q->omega_min >= 0.0) || q->omega_min > q->omega_max)
      fail(prefix + ".omega_min",
           "must be <= omega_max = " + format_exact(q->omega_max) + " (got " + format_exact(q->omega_min) + ")");
  for (int i = 0; i < n; ++i)
    if (s.graph.adjacency(i, i) != 0)
      fail("graph.adjacency." + std::to_string(i) + "." + std::to_string(i),
           "the diagonal must be 0: a UAV does not receive itself (got " + format_exact(s.graph.adjacency(i, i)) + ")");
  if (const auto u = unreachable_uavs(s.graph); !u.empty()) {
    std::string list;
    for (std::size_t i = 0; i < u.size(); ++i) list += (i ? ", " : "") + std::to_string(u[i]);
    fail("graph", "UAV " + list + " cannot" +
                      " be reached from a pinned UAV (L̃ is singular); pin one (graph.pinning) or add an edge "
                      "to it (graph.adjacency)");
  }
  if (s.plant.load.model == LoadModel::quasi_static && n > 2)
    fail("plant.load.model", "quasi_static needs n_uav <= 2 (got n_uav = " + std::to_string(n) + ")");

  const auto& d = s.formation.offsets;
  const auto& l = s.plant.load.cable_length;
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const double dist = (d[i] - d[j]).norm(), reach = l[i] + l[j];
      if (dist >= reach)
        fail("plant.load.cable_length",
             "UAVs " + std::to_string(i + 1) + " and " + std::to_string(j + 1) + " are " + format_exact(dist) +
                 " m apart in the formation; their cables cannot both reach the load (l_" + std::to_string(i + 1) +
                 " + l_" + std::to_string(j + 1) + " = " + format_exact(reach) +
                 " m); give longer cables or set plant.load.cable_angle_deg");
    }
  const double sep = max_formation_distance(d);
  const ApfParams& apf = s.control.apf;
  if (!(apf.rho_obs > sep))
    fail("control.apf.rho_obs", "must exceed the largest desired inter-agent distance " + format_exact(sep) +
                                    " m (MODEL.md §5) (got " + format_exact(apf.rho_obs) + ")");
  if (!(apf.rho_min < apf.rho_obs))
    fail("control.apf.rho_min",
         "must be < rho_obs = " + format_exact(apf.rho_obs) + " (got " + format_exact(apf.rho_min) + ")");

  const ReferenceParams& r = s.reference;
  if (r.kind == ReferenceKind::waypoints) {
    if (r.waypoints.size() < 2)
      fail("reference.waypoints", "the waypoints kind needs at least 2 points (got " +
                                      std::to_string(r.waypoints.size()) + "); the first is the start");
    if (r.segment_durations.size() != r.waypoints.size() - 1)
      fail("reference.segment_durations",
           "expected one duration per segment: " + std::to_string(r.waypoints.size() - 1) + " for " +
               std::to_string(r.waypoints.size()) + " waypoints (got " + std::to_string(r.segment_durations.size()) +
               ")");
  }
  const IntegrationParams& ip = s.integration;
  if (ip.dt_out > ip.t_end)
    fail("integration.dt_out", "must be <= t_end = " + format_exact(ip.t_end) + " (got " + format_exact(ip.dt_out) + ")");
  if (ip.stepper == StepperKind::rk4 && ip.dt > ip.dt_out)
    fail("integration.dt", "must be <= dt_out = " + format_exact(ip.dt_out) + " with rk4 (got " + format_exact(ip.dt) + ")");
  check_integration_limits(ip);
}

double default_tolerance(StepperKind stepper) {
  // bs3: the loosest tolerance that keeps the accuracy checks with a margin and the shipped studies'
  // statuses (5e-6 missed a collision; docs/DECISIONS.md "Speed"); the others keep 1e-6 (rk4 ignores it).
  return stepper == StepperKind::bs3 ? 4e-6 : 1e-6;
}

IntegrationParams with_default_tolerances(IntegrationParams ip) {
  if (std::isnan(ip.abs_tol)) ip.abs_tol = default_tolerance(ip.stepper);
  if (std::isnan(ip.rel_tol)) ip.rel_tol = default_tolerance(ip.stepper);
  return ip;
}

void check_integration_limits(const IntegrationParams& ip) {
  if (!(ip.t_end / ip.dt_out <= kMaxSamplesPerRun))
    fail("integration.dt_out", "t_end / dt_out = " + format_exact(ip.t_end / ip.dt_out) +
                                   " observer samples, more than the limit of 1e7 per run (got dt_out = " +
                                   format_exact(ip.dt_out) + ")");
  if (ip.stepper == StepperKind::rk4 && !(ip.dt_out / ip.dt <= kMaxRk4StepsPerSample))
    fail("integration.dt", "dt_out / dt = " + format_exact(ip.dt_out / ip.dt) +
                               " rk4 steps per observer sample, more than the limit of 1e9 (got dt = " +
                               format_exact(ip.dt) + ")");
}

bool resolves_independently(const std::string& path) {
  // What resolve() and validate_scenario() read or derive: keep in step with them.
  static const char* const kCoupled[] = {"n_uav", "graph", "formation", "plant.load", "plant.uav.omega_",
                                         "nominal.uav.omega_", "control.apf", "reference", "integration",
                                         "obstacles"};
  for (const char* prefix : kCoupled)
    if (path.rfind(prefix, 0) == 0) return false;
  for (const Entry& e : detail::entries())
    if (e.info.path == path) return e.bind.root == detail::Root::scenario && e.children.empty();
  return false;
}

Scenario scenario_from_json(const json& user) {
  const Entry& root = detail::root();
  const Entry& n_entry = *root.child("n_uav");
  if (!user.is_object()) type_error("a scenario object", user, "scenario");
  int n = n_entry.info.default_value.get<int>();
  if (const auto it = user.find("n_uav"); it != user.end()) {
    check(n_entry, *it, "n_uav", 0);
    n = static_cast<int>(std::llround(it->get<double>()));
  }
  walk(root, user, "", n);
  Scenario s;
  for (const Entry& e : detail::entries()) {
    if (e.bind.root != detail::Root::scenario) continue;  // groups; obstacle keys go with their list
    const json* v = lookup(user, e.info.path);
    e.bind.set(&s, v ? *v : e.info.default_value, e, n);
  }
  resolve(s);
  validate_scenario(s);
  return s;
}

json scenario_to_json(const Scenario& s) {
  json out = json::object();
  for (const Entry& e : detail::entries()) {
    if (e.bind.root != detail::Root::scenario) continue;
    json* cur = &out;
    std::size_t start = 0;
    for (auto dot = e.info.path.find('.'); dot != std::string::npos; dot = e.info.path.find('.', start)) {
      cur = &(*cur)[e.info.path.substr(start, dot - start)];
      start = dot + 1;
    }
    (*cur)[e.name] = e.bind.get(&s, e);
  }
  return out;
}

bool operator==(const Scenario& a, const Scenario& b) {
  for (const Entry& e : detail::entries())
    if (e.bind.root == detail::Root::scenario && e.bind.get(&a, e) != e.bind.get(&b, e)) return false;
  return true;
}

Scenario load_scenario_file(const std::string& path) {
  const json j = read_json_file(path, "the scenario file");
  try {
    return scenario_from_json(j);
  } catch (const InputError& e) {
    throw InputError(e.path(), path + ": " + e.what(), InputError::Verbatim{});
  }
}

}  // namespace slung
