#pragma once
/// \file design.hpp
/// Random designs of a sweep:
/// points of the unit cube [0,1)^d from Monte Carlo, Latin hypercube, Sobol,
/// Halton, Saltelli's A/B/AB_i scheme or Morris trajectories, and the distributions that map a
/// unit coordinate to a parameter value by its inverse CDF. Every method goes
/// through the same transform, so a method changes only where the points lie.
/// All functions are pure and thread-safe; a design row is random-access.
#include <nlohmann/json.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace slung::sweep {

/// One step of SplitMix64 (Steele, Lea & Flood 2014): advances `state` by the
/// golden gamma and returns the mixed output.
std::uint64_t splitmix64(std::uint64_t& state);

/// Run i's stream seed: the (i+1)-th output of SplitMix64 seeded with the
/// spec seed. Depends on (spec_seed, index) only, never on threads or shards.
std::uint64_t run_seed(std::uint64_t spec_seed, std::size_t index);

/// The run's own uniform stream: std::mt19937_64 seeded with its run seed,
/// mapped to (0,1) as (x >> 11 + 0.5) 2^-53 (never 0 or 1, so every inverse
/// CDF is finite). Portable: uses no implementation-defined distribution.
class RunStream {
 public:
  explicit RunStream(std::uint64_t seed);
  double uniform();                       ///< in (0, 1)
  std::uint64_t below(std::uint64_t n);   ///< uniform in [0, n), unbiased
 private:
  struct State;
  std::shared_ptr<State> state_;
};

/// Radical inverse of `index` in base prime(dim) (dim 0 → base 2, 1 → 3, ...):
/// the one radical inverse, the RBF centres' (rbf.hpp radical_inverse).
double halton(std::uint64_t index, std::size_t dim);

enum class Method { monte_carlo, lhs, sobol, halton, saltelli, morris };
const char* to_string(Method m);
/// Parses the spec's `random.method`; throws InputError at `path` otherwise.
Method method_from_string(const std::string& s, const std::string& path);

/// The Morris design's options: p levels (even) and the factor (group) of
/// each design dimension; without groups every dimension is its own factor.
struct MorrisOptions {
  std::size_t levels = 4;
  std::vector<std::size_t> factor_of_dim;  ///< dims entries in 0..factors-1; empty: identity
  std::size_t factors = 0;                 ///< k: groups, or dims without groups
};

/// A design of `samples` points in d dimensions. Rows are numbered
/// 0..rows()-1; for saltelli rows() = samples·(d+2), for morris
/// rows() = samples·(k+1) (samples = trajectories r), else rows() = samples.
///
/// - monte_carlo: row r's point is d draws of the run's stream (the run seed
///   passed to point()); the row number is not used.
/// - lhs: McKay's Latin hypercube: per dimension a random permutation π_k of
///   0..N-1 drawn from the design seed; u_k = (π_k(r) + j_k)/N with jitter
///   j_k drawn from the run's stream. Every stratum [s/N, (s+1)/N) of every
///   dimension holds exactly one of the N rows, whatever the jitter.
/// - sobol: boost::random::sobol (Joe–Kuo tables, the zero point skipped):
///   row r is the (r+1)-th point, reached by discard().
/// - halton: row r is the Halton point of index r+1 (index 0 is the origin).
/// - saltelli (Saltelli 2010, Table 2): base sample j = r / (d+2) takes the
///   2d-dimensional Sobol point j+1 (point 0, all 1/2, would give A_0 = B_0):
///   A_j = its first d coordinates, B_j = the
///   last d. Block b = r % (d+2): 0 → A_j, 1 → B_j, 1+i → AB_j^(i) = A_j with
///   coordinate i (1-based) taken from B_j.
/// - morris (Morris 1991, "Factorial sampling plans for preliminary
///   computational experiments", Technometrics 33(2); groups as in Campolongo,
///   Cariboni & Saltelli 2007, Environ. Model. Softw. 22(10)): trajectory
///   t = r / (k+1), step m = r % (k+1). Levels x ∈ {0, 1/(p−1), ..., 1},
///   Δ = p / (2(p−1)). Per trajectory, from the design seed and t only: a
///   base level x*_d ∈ {0, ..., 1−Δ} and a direction ±1 per dimension, and a
///   random order of the k factors. Step 0 puts dimension d at x*_d (+1) or
///   x*_d + Δ (−1); step m moves every dimension of the m-th factor in the
///   order by ±Δ, so one run to the next differs in one factor only, and
///   (f(step m) − f(step m−1))·direction/Δ is its elementary effect.
class UnitDesign {
 public:
  UnitDesign(Method method, std::size_t dims, std::size_t samples, std::uint64_t design_seed,
             MorrisOptions morris = {});

  Method method() const { return method_; }
  std::size_t dims() const { return dims_; }
  std::size_t samples() const { return samples_; }
  std::size_t rows() const;

  /// Writes the d coordinates of row `row` into u; `stream_seed` is the
  /// run's seed (used by monte_carlo draws and lhs jitter only).
  void point(std::size_t row, std::uint64_t stream_seed, double* u) const;
  std::vector<double> point(std::size_t row, std::uint64_t stream_seed) const;

  /// saltelli: the base sample j and block b (0 A, 1 B, 1+i AB_i) of a row.
  std::size_t saltelli_sample(std::size_t row) const { return row / (dims_ + 2); }
  std::size_t saltelli_block(std::size_t row) const { return row % (dims_ + 2); }

  /// morris: k, p, Δ, and a row's trajectory, step, the factor its step moved
  /// (−1 at step 0) and that move's direction on the factor's first dimension
  /// (+1 up, −1 down; 0 at step 0).
  std::size_t morris_factors() const { return morris_.factors; }
  std::size_t morris_levels() const { return morris_.levels; }
  double morris_delta() const;
  std::size_t morris_trajectory(std::size_t row) const { return row / (morris_.factors + 1); }
  std::size_t morris_step(std::size_t row) const { return row % (morris_.factors + 1); }
  std::int64_t morris_factor(std::size_t row) const;
  std::int64_t morris_direction(std::size_t row) const;

 private:
  struct MorrisPath {
    std::vector<std::size_t> base;    ///< level index of x*_d, per dimension
    std::vector<int> dir;             ///< ±1 per dimension
    std::vector<std::size_t> order;   ///< factor moved at step m+1
  };
  MorrisPath morris_path(std::size_t trajectory) const;

  Method method_;
  std::size_t dims_;
  std::size_t samples_;
  std::uint64_t seed_ = 0;
  MorrisOptions morris_;
  std::shared_ptr<const std::vector<std::uint32_t>> perm_;  ///< lhs: dims × samples
};

/// A distribution over one parameter, per component for vector parameters
/// (each component is one design dimension), or a `choice` among whole JSON
/// values (one dimension). Parsed from the spec's `{"uniform": [lo, hi]}`,
/// `{"normal": {"mean", "std", "truncate": [lo, hi]}}`, `{"lognormal":
/// {"mu" | "median", "sigma"}}` (of the log), `{"loguniform": [lo, hi]}`,
/// `{"choice": [v, ...]}`. Bounds are scalars or vectors of `components`.
struct Distribution {
  enum class Kind { uniform, normal, lognormal, loguniform, choice };
  Kind kind = Kind::uniform;
  std::size_t components = 1;  ///< length of the parameter (1 for scalars)
  bool vector = false;         ///< the parameter is a JSON array
  bool integer = false;        ///< the parameter is an integer
  std::vector<double> a, b;    ///< uniform/loguniform: low, high; normal: mean, std; lognormal: mu, sigma
  std::vector<double> lo, hi;  ///< normal truncation (±inf when absent)
  std::vector<nlohmann::json> choices;

  /// Design dimensions this distribution takes (1 for choice).
  std::size_t dims() const { return kind == Kind::choice ? 1 : components; }
  /// Inverse CDF of component c at u ∈ (0,1) (continuous kinds).
  double quantile(std::size_t c, double u) const;
  /// The parameter's JSON value from its dims() unit coordinates. Integer
  /// parameters: uniform is discrete uniform on {lo..hi}; other kinds round
  /// to the nearest integer.
  nlohmann::json value(const double* u) const;
  /// The spec's text for messages, e.g. `uniform`.
  const char* kind_name() const;
};

/// Parse the distribution object at JSON path `path` for a parameter with
/// `components` entries (`vector` when it is an array). Throws InputError
/// (path named) for an unknown kind, wrong types, low ≥ high, std ≤ 0, a log
/// distribution over non-positive values, an empty choice, or non-integer
/// bounds of an integer parameter.
Distribution parse_distribution(const nlohmann::json& j, const std::string& path,
                                std::size_t components, bool vector, bool integer);

/// Hickernell's centred L2 discrepancy of n points in [0,1]^d (row major),
/// used by the tests and by `slung expand` diagnostics.
double centered_l2_discrepancy(const std::vector<double>& points, std::size_t d);

}  // namespace slung::sweep
