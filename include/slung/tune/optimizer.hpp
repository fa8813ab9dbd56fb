#pragma once
/// \file optimizer.hpp
/// Derivative-free minimisation over a box with inequality constraints, on
/// NLopt (docs/DECISIONS.md "Tuning"). The optimiser works in the unit cube:
/// each variable maps u ∈ [0, 1] to its bounds linearly or logarithmically,
/// and integer variables are rounded after the map. The problem is called
/// once per distinct point (rounded), in the order NLopt asks for points, so
/// a deterministic problem gives a deterministic sequence of candidates: the
/// same seed, the same candidates, whoever computes the values (a resume
/// replays the sequence with stored values).
#include <slung/tune/spec.hpp>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace slung::tune {


/// A decision variable: bounds, scale, integer, start (spec.hpp).
using Variable = TuneVariable;

/// Unit coordinate ↔ value of one variable (value not rounded).
double to_value(const Variable& v, double u);
double to_unit(const Variable& v, double value);

/// - cobyla: NLopt's LN_COBYLA; constraints passed to it as such.
/// - bobyqa, sbplx: LN_BOBYQA / LN_SBPLX, which take bounds only: the
///   objective they see is f + penalty·Σ max(0, c_i).
/// - isres: GN_ISRES (global, takes constraints), then COBYLA from the best
///   point (`refine`).
/// - crs2: GN_CRS2_LM (global, penalised as bobyqa), then COBYLA (`refine`).
enum class Algorithm { cobyla, bobyqa, sbplx, isres, crs2 };
const char* to_string(Algorithm a);
bool is_global(Algorithm a);
/// Parses a name of to_string(); false for an unknown one.
bool algorithm_from_string(const std::string& s, Algorithm& out);
/// The names, for messages and the schema.
std::vector<std::string> algorithm_names();

struct Options : TuneSettings {
  Algorithm algorithm = Algorithm::cobyla;
};

/// A point's value: the objective (minimised) and the constraints, each
/// feasible when ≤ 0. NaN is allowed in both (an undefined statistic): a NaN
/// constraint is violated; what NLopt sees for NaN is described at minimize().
struct Evaluation {
  double objective = 0.0;
  std::vector<double> constraints;
};

/// Total violation Σ max(0, c_i), a NaN constraint counting kNaNViolation.
double violation(const Evaluation& e);
inline constexpr double kNaNViolation = 1.0;
bool feasible(const Evaluation& e);

struct Result {
  std::vector<std::vector<double>> points;  ///< distinct points, in the order first asked for
  std::vector<Evaluation> values;           ///< aligned with points
  std::vector<int> phase;                   ///< 0 the first algorithm, 1 the COBYLA refinement
  std::size_t calls = 0;                    ///< NLopt's calls (repeats included)
  /// The best point: the feasible one with the least objective (earliest on
  /// ties), or with none feasible the least violation, then objective.
  std::size_t best = 0;
  bool best_feasible = false;
  std::string stop_reason;  ///< "evaluations", "xtol", "time", "roundoff", "stopped", ...
};

/// The problem: value at point x (values of the variables, integers rounded).
using Problem = std::function<Evaluation(const std::vector<double>& x)>;

/// Minimises `problem` over the box from each variable's start. A NaN
/// objective is shown to NLopt as the worst finite objective so far plus
/// max(1, |that|) (1 before any), so the search moves away without an
/// infinity in its models; a NaN constraint as kNaNViolation. `stop` (may be
/// empty) is polled before each new point: true ends the search with
/// stop_reason "stopped". An exception from `problem` ends the search and
/// is rethrown after NLopt has returned. Throws std::invalid_argument for
/// bad variables or options (checked before NLopt is called, NLopt's own
/// limits with nlopt_limit_broken), and when NLopt refuses its
/// arguments before the first point (a limit that check does not know).
Result minimize(const std::vector<Variable>& variables, std::size_t n_constraints, const Problem& problem,
                const Options& options, const std::function<bool()>& stop = {});

/// Chooses the best of evaluations as Result::best does; values must not be empty.
std::size_t best_of(const std::vector<Evaluation>& values, bool& is_feasible);

}  // namespace slung::tune
