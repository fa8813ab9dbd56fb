// The NLopt wrapper (include/slung/tune/optimizer.hpp).
#include <slung/tune/optimizer.hpp>

#include <nlopt.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <map>
#include <optional>
#include <stdexcept>

namespace slung::tune {

namespace {

struct AlgorithmName {
  Algorithm algorithm;
  const char* name;
};
constexpr AlgorithmName kAlgorithms[] = {{Algorithm::cobyla, "cobyla"},
                                         {Algorithm::bobyqa, "bobyqa"},
                                         {Algorithm::sbplx, "sbplx"},
                                         {Algorithm::isres, "isres"},
                                         {Algorithm::crs2, "crs2"}};

nlopt::algorithm nlopt_algorithm(Algorithm a) {
  switch (a) {
    case Algorithm::cobyla: return nlopt::LN_COBYLA;
    case Algorithm::bobyqa: return nlopt::LN_BOBYQA;
    case Algorithm::sbplx: return nlopt::LN_SBPLX;
    case Algorithm::isres: return nlopt::GN_ISRES;
    case Algorithm::crs2: return nlopt::GN_CRS2_LM;
  }
  return nlopt::LN_COBYLA;
}

// NLopt passes constraints to these; the others see the penalised objective.
bool takes_constraints(Algorithm a) { return a == Algorithm::cobyla || a == Algorithm::isres; }

const char* reason(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS: return "converged";
    case nlopt::STOPVAL_REACHED: return "stopval";
    case nlopt::FTOL_REACHED: return "ftol";
    case nlopt::XTOL_REACHED: return "xtol";
    case nlopt::MAXEVAL_REACHED: return "evaluations";
    case nlopt::MAXTIME_REACHED: return "time";
    default: return "failure";
  }
}

// One search: the cache of distinct points and what NLopt was shown for each.
struct Search {
  const std::vector<Variable>& vars;
  std::size_t n_constraints;
  const Problem& problem;
  const Options& options;
  const std::function<bool()>& stop;
  Result result;
  std::map<std::vector<double>, std::size_t> index;  // point → its row in result
  std::vector<double> shown_objective;               // NaN replaced, penalised or not
  int phase = 0;
  bool penalised = false;
  bool stopped = false;
  std::exception_ptr error;
  nlopt::opt* opt = nullptr;

  std::vector<double> start_unit;  // the start in unit coordinates, mapped back to the start itself

  std::vector<double> point_of(const double* u) const {
    std::vector<double> x(vars.size());
    for (std::size_t i = 0; i < vars.size(); ++i) {
      // The start exactly, not its round trip through log and exp.
      double v = u[i] == start_unit[i] ? vars[i].start : to_value(vars[i], std::clamp(u[i], 0.0, 1.0));
      if (vars[i].integer) v = std::round(v);
      x[i] = std::clamp(v, vars[i].lower, vars[i].upper);
    }
    return x;
  }

  std::size_t evaluate(const double* u) {
    std::vector<double> x = point_of(u);
    const auto it = index.find(x);
    if (it != index.end()) return it->second;
    if (stop && stop()) {
      stopped = true;
      throw nlopt::forced_stop();
    }
    Evaluation e = problem(x);
    if (e.constraints.size() != n_constraints)
      throw std::logic_error("the problem gave " + std::to_string(e.constraints.size()) + " constraint values, not " +
                             std::to_string(n_constraints));
    double shown = e.objective;
    if (std::isnan(shown)) {
      double worst = std::numeric_limits<double>::quiet_NaN();
      for (const Evaluation& v : result.values)
        if (std::isfinite(v.objective) && !(v.objective <= worst)) worst = v.objective;
      shown = std::isnan(worst) ? 1.0 : worst + std::max(1.0, std::fabs(worst));
    }
    const std::size_t k = result.points.size();
    result.points.push_back(x);
    result.values.push_back(std::move(e));
    result.phase.push_back(phase);
    shown_objective.push_back(shown);
    index.emplace(std::move(x), k);
    return k;
  }

  // Exceptions must not cross NLopt's C code: keep the first, stop NLopt.
  template <class F>
  void guarded(F&& f) {
    try {
      f();
    } catch (const nlopt::forced_stop&) {
      opt->force_stop();
    } catch (...) {
      if (!error) error = std::current_exception();
      opt->force_stop();
    }
  }

  static double objective(unsigned n, const double* u, double* grad, void* data) {
    auto& s = *static_cast<Search*>(data);
    double out = HUGE_VAL;
    s.guarded([&] {
      ++s.result.calls;
      const std::size_t k = s.evaluate(u);
      out = s.shown_objective[k];
      if (s.penalised) out += s.options.penalty * violation(s.result.values[k]);
    });
    return out;
  }

  static void constraints(unsigned m, double* c, unsigned n, const double* u, double* grad, void* data) {
    auto& s = *static_cast<Search*>(data);
    std::fill(c, c + m, HUGE_VAL);
    s.guarded([&] {
      const Evaluation& e = s.result.values[s.evaluate(u)];
      for (unsigned i = 0; i < m; ++i) c[i] = std::isnan(e.constraints[i]) ? kNaNViolation : e.constraints[i];
    });
  }

  // One NLopt run from `start` (unit coordinates); returns its stop reason.
  std::string run(Algorithm algorithm, std::vector<double> start, std::size_t max_calls, double max_seconds) {
    nlopt::opt o(nlopt_algorithm(algorithm), static_cast<unsigned>(vars.size()));
    opt = &o;
    penalised = n_constraints > 0 && !takes_constraints(algorithm);
    o.set_lower_bounds(std::vector<double>(vars.size(), 0.0));
    o.set_upper_bounds(std::vector<double>(vars.size(), 1.0));
    o.set_min_objective(&Search::objective, this);
    if (n_constraints > 0 && takes_constraints(algorithm))
      o.add_inequality_mconstraint(&Search::constraints, this, std::vector<double>(n_constraints, 0.0));
    o.set_maxeval(static_cast<int>(std::min<std::size_t>(max_calls, 1u << 30)));
    if (max_seconds > 0) o.set_maxtime(max_seconds);
    o.set_xtol_abs(options.xtol);
    if (!is_global(algorithm)) o.set_initial_step(options.initial_step);
    if (is_global(algorithm) && options.population > 0) o.set_population(static_cast<unsigned>(options.population));
    nlopt::srand(options.seed + static_cast<std::uint64_t>(phase));  // NLopt's generator is global
    double f = 0.0;
    std::string why;
    try {
      why = reason(o.optimize(start, f));
    } catch (const nlopt::forced_stop&) {
      why = "stopped";
    } catch (const nlopt::roundoff_limited&) {
      why = "roundoff";  // NLopt: the result is still useful
    } catch (const std::invalid_argument& e) {
      // Refused before a single point: the search cannot start (the caller says so, exit 2).
      if (result.values.empty() && !error)
        throw std::invalid_argument(std::string("NLopt refused to start ") + to_string(algorithm) + ": " + e.what());
      why = std::string("invalid arguments (NLopt: ") + e.what() + ")";
    } catch (const std::bad_alloc&) {
      throw;
    } catch (const std::runtime_error& e) {
      why = std::string("failure (NLopt: ") + e.what() + ")";
    }
    opt = nullptr;
    if (error) std::rethrow_exception(error);
    if (stopped) why = "stopped";
    return why;
  }
};

void check(const std::vector<Variable>& vars, const Options& o) {
  if (vars.empty()) throw std::invalid_argument("no decision variables");
  for (const Variable& v : vars) {
    if (!(v.lower < v.upper)) throw std::invalid_argument(v.path + ": lower bound not below upper bound");
    if (v.log_scale && !(v.lower > 0)) throw std::invalid_argument(v.path + ": log scale needs a positive lower bound");
    if (!(v.start >= v.lower && v.start <= v.upper)) throw std::invalid_argument(v.path + ": start outside the bounds");
  }
  if (o.max_evaluations < 1) throw std::invalid_argument("max_evaluations must be at least 1");
  if (const std::optional<TuneLimit> l = nlopt_limit_broken(to_string(o.algorithm), vars.size(), o))
    throw std::invalid_argument("tune." + l->key + ": " + l->message);
  if (!(o.xtol > 0) || !(o.initial_step > 0) || !(o.penalty >= 0) || !(o.global_share > 0 && o.global_share <= 1))
    throw std::invalid_argument("bad optimiser options");
}

}  // namespace

double to_value(const Variable& v, double u) {
  if (v.log_scale) return std::exp(std::log(v.lower) + u * (std::log(v.upper) - std::log(v.lower)));
  return v.lower + u * (v.upper - v.lower);
}

double to_unit(const Variable& v, double value) {
  const double u = v.log_scale ? (std::log(value) - std::log(v.lower)) / (std::log(v.upper) - std::log(v.lower))
                               : (value - v.lower) / (v.upper - v.lower);
  return std::clamp(u, 0.0, 1.0);
}

const char* to_string(Algorithm a) {
  for (const auto& n : kAlgorithms)
    if (n.algorithm == a) return n.name;
  return "?";
}

bool is_global(Algorithm a) { return a == Algorithm::isres || a == Algorithm::crs2; }

bool algorithm_from_string(const std::string& s, Algorithm& out) {
  for (const auto& n : kAlgorithms)
    if (s == n.name) {
      out = n.algorithm;
      return true;
    }
  return false;
}

std::vector<std::string> algorithm_names() {
  std::vector<std::string> v;
  for (const auto& n : kAlgorithms) v.emplace_back(n.name);
  return v;
}

double violation(const Evaluation& e) {
  double v = 0.0;
  for (double c : e.constraints) v += std::isnan(c) ? kNaNViolation : std::max(0.0, c);
  return v;
}

bool feasible(const Evaluation& e) {
  return std::all_of(e.constraints.begin(), e.constraints.end(), [](double c) { return c <= 0.0; });
}

std::size_t best_of(const std::vector<Evaluation>& values, bool& is_feasible) {
  // NaN objectives lose to any number.
  const auto less = [](double a, double b) { return !std::isnan(a) && (std::isnan(b) || a < b); };
  std::size_t best = 0;
  is_feasible = feasible(values[0]);
  for (std::size_t k = 1; k < values.size(); ++k) {
    const Evaluation& e = values[k];
    const Evaluation& b = values[best];
    const bool f = feasible(e);
    bool better;
    if (f != is_feasible) better = f;
    else if (f) better = less(e.objective, b.objective);
    else better = violation(e) < violation(b) || (violation(e) == violation(b) && less(e.objective, b.objective));
    if (better) {
      best = k;
      is_feasible = f;
    }
  }
  return best;
}

Result minimize(const std::vector<Variable>& variables, std::size_t n_constraints, const Problem& problem,
                const Options& options, const std::function<bool()>& stop) {
  check(variables, options);
  Search s{variables, n_constraints, problem, options, stop, {}, {}, {}, 0, false, false, nullptr, nullptr, {}};
  std::vector<double> start(variables.size());
  for (std::size_t i = 0; i < variables.size(); ++i) start[i] = to_unit(variables[i], variables[i].start);
  s.start_unit = start;
  const auto t0 = std::chrono::steady_clock::now();
  const bool two_phases = is_global(options.algorithm) && options.refine;
  const std::size_t first_calls =
      two_phases ? std::max<std::size_t>(1, static_cast<std::size_t>(std::llround(options.global_share *
                                                                                   double(options.max_evaluations))))
                 : options.max_evaluations;
  s.result.stop_reason = s.run(options.algorithm, start, first_calls, options.max_seconds);
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const bool time_left = options.max_seconds <= 0 || elapsed < options.max_seconds;
  if (two_phases && first_calls < options.max_evaluations && time_left && s.result.stop_reason != "stopped" &&
      !s.result.values.empty()) {
    bool f = false;
    const std::vector<double>& best = s.result.points[best_of(s.result.values, f)];
    for (std::size_t i = 0; i < variables.size(); ++i) start[i] = to_unit(variables[i], best[i]);
    s.phase = 1;
    s.result.stop_reason =
        s.run(Algorithm::cobyla, start, options.max_evaluations - first_calls,
              options.max_seconds > 0 ? options.max_seconds - elapsed : 0.0);
  }
  if (!s.result.values.empty()) s.result.best = best_of(s.result.values, s.result.best_feasible);
  return std::move(s.result);
}

}  // namespace slung::tune
