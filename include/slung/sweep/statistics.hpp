#pragma once
/// \file statistics.hpp
/// Statistics over the runs of a sweep: what a spec's `expect` list bounds
/// (`slung run`, `slung check`) and what an optimiser's objective and
/// constraints are made of. One definition each (docs/DECISIONS.md "CI gate"):
///
/// - mean, max, min: of the values given.
/// - quantile(q), 0 ≤ q ≤ 1: linear interpolation between order statistics,
///   x[⌊h⌋] + (h − ⌊h⌋)(x[⌊h⌋+1] − x[⌊h⌋]) with h = q·(n − 1) on the sorted
///   values (Hyndman & Fan type 7, numpy's and R's default).
/// - cvar(alpha), 0 ≤ alpha < 1: the mean of the worst (largest) (1 − alpha)
///   share of the empirical distribution; m = (1 − alpha)·n values count, the
///   boundary value with weight m − ⌊m⌋. alpha = 0 is the mean; as alpha → 1
///   it tends to the max.
/// - failure rate: the share of the runs done (status not not_run) whose
///   status is not ok; ok means delivered (MODEL.md §8: flipped and
///   not_delivered fail). The report and slung.load read the same statuses.
/// - confidence limits of a failure rate, k failures in n runs:
///   Clopper–Pearson (exact: the binomial tail, never below the nominal
///   coverage), through the beta distribution's quantiles. One-sided upper
///   limit at confidence c: the p with P(X ≤ k | n, p) = 1 − c, i.e.
///   B⁻¹(c; k + 1, n − k), and 1 for k = n; one-sided lower: the p with
///   P(X ≥ k | n, p) = 1 − c, B⁻¹(1 − c; k, n − k + 1), and 0 for k = 0. The
///   two-sided c interval is [lower, upper] at (1 + c)/2 each.
///
/// NaN: a NaN value (a failed run's metric, a metric undefined for that run)
/// makes every statistic NaN, and so does an empty set of values; a NaN is
/// never within a bound (Bound::holds). Callers that want only ok runs pick
/// them before (the spec's `"runs": "ok"`).
#include <slung/sim/run.hpp>

#include <nlohmann/json.hpp>

#include <limits>
#include <string>
#include <vector>

namespace slung::stats {

double mean(const std::vector<double>& v);
double max(const std::vector<double>& v);
double min(const std::vector<double>& v);
double quantile(std::vector<double> v, double q);
double cvar(std::vector<double> v, double alpha);
double failure_rate(const std::vector<RunStatus>& statuses);
/// Runs done whose status is not ok (not_run is neither).
std::size_t failures(const std::vector<RunStatus>& statuses);
/// Runs whose status is not not_run: failure_rate's denominator.
std::size_t runs_done(const std::vector<RunStatus>& statuses);

/// One-sided Clopper–Pearson limits for k failures in n runs, 0 < c < 1
/// (NaN for n = 0 or k > n). `k` may be fractional (runs_needed
/// extrapolates the observed rate); the formulas above hold unchanged.
double upper_limit(double k, double n, double confidence);
double lower_limit(double k, double n, double confidence);

struct Interval {
  double lower = 0.0, upper = 1.0;
};
/// The two-sided Clopper–Pearson interval at `confidence` (the one printed
/// next to every failure rate, at 0.95).
Interval failure_interval(std::size_t k, std::size_t n, double confidence = 0.95);

/// The fewest runs N ≥ n at which the one-sided upper limit would be ≤ `max`
/// if failures went on at the observed rate k/n (k·N/n of them, the limit
/// taken at that fractional count); with k = 0 that is
/// ⌈ln(1 − c)/ln(1 − max)⌉, the "rule of three" generalised. n when the
/// limit is ≤ max already; +inf when no number of runs would do (k/n ≥ max).
double runs_needed(std::size_t k, std::size_t n, double max, double confidence);

/// "0.0033 [0.00008, 0.0184]": a rate and its interval, for messages.
std::string rate_text(std::size_t k, std::size_t n, double confidence = 0.95);

/// A statistic over runs and its parameter.
struct Statistic {
  enum class Kind { mean, max, min, quantile, cvar } kind = Kind::mean;
  double param = 0.0;  ///< q for quantile, alpha for cvar
  std::string text() const;  ///< "mean", "quantile(q=0.95)", "cvar(alpha=0.9)"
  double operator()(const std::vector<double>& v) const;
};

/// Reads `statistic` (and `q` for quantile, `alpha` for cvar) of the object
/// `obj` at JSON path `path`. Throws InputError naming `source` and the path
/// (e.g. `expect.2.q`) for an unknown statistic, a missing or out-of-range
/// parameter, or a parameter the statistic does not take.
Statistic parse_statistic(const nlohmann::json& obj, const std::string& path, const std::string& source);

/// The finite number obj[key]; throws InputError naming `source` and
/// `path`.`key` otherwise.
double number_at(const nlohmann::json& obj, const char* key, const std::string& path, const std::string& source);

/// `min` ≤ value ≤ `max`; either side may be open (±inf). NaN never holds.
struct Bound {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool holds(double value) const { return value >= min && value <= max; }
  std::string text() const;  ///< "≤ 0.5", "≥ 1", "in [0, 2]"
};

/// Reads `min` and/or `max` of `obj` (at least one; min ≤ max). Throws
/// InputError naming `source` and the path.
Bound parse_bound(const nlohmann::json& obj, const std::string& path, const std::string& source);

}  // namespace slung::stats
