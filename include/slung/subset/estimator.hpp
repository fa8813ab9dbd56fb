#pragma once
/// \file estimator.hpp
/// Subset simulation (Au & Beck 2001, "Estimation of small failure
/// probabilities in high dimensions by subset simulation", Probabilistic
/// Engineering Mechanics 16(4):263-277) for failure probabilities too small
/// for plain Monte Carlo (docs/DECISIONS.md "Subset simulation").
///
/// The estimator works in standard-normal space u ∈ R^d and knows nothing of
/// what a margin is: the caller maps u to a run, evaluates the margin g(u)
/// (failure: g ≤ 0) and gives it back. It is driven one batch at a time so
/// the caller can run a whole batch in parallel (the sweep engine): level 0
/// is one batch of N i.i.d. standard-normal points; each later batch is one
/// step of every Markov chain of the level, all chains at once. Every random
/// number comes from a stream seeded by (seed, level, chain, step) alone
/// (stream_seed), and a batch's margins are given back in batch order, so the
/// estimate depends neither on threads nor on the order runs finish.
///
/// Levels: with Nc = p0·N seeds, level j's threshold b_j is the Nc-th
/// smallest margin of level j−1 (ties broken by the sample's position in the
/// level); its Nc smallest samples seed Nc chains of the modified Metropolis
/// algorithm (Au & Beck 2001 §4: a component-wise proposal, here normal with
/// standard deviation `proposal_std`, each component accepted with the ratio
/// of the standard-normal densities, then the candidate accepted if its
/// margin ≤ b_j). The chains' lengths add up to N (seeds included), so a
/// level after the first runs at most N − Nc new points; a candidate whose
/// every component was rejected equals the current state and is not run. The
/// last level m is the first whose count of g ≤ 0 reaches Nc (or the
/// `max_levels`-th): P_f = p0^m · N_f / N.
///
/// Coefficient of variation: level j's δ_j² = (1 − P_j)/(P_j N)·(1 + γ_j)
/// (Au & Beck 2001 eqs. 27-29), γ_0 = 0 (i.i.d.), γ_j from the correlation
/// of the level's failure indicators along its chains (their eq. 29, lags
/// weighted by the number of sample pairs at that lag, which is their
/// (1 − k/Ns) for chains of equal length Ns). Combined as δ² = Σ δ_j²
/// (the levels treated as uncorrelated, Au & Beck's usual approximation;
/// `cov_upper` = Σ δ_j, their bound for fully correlated levels).
///
/// A NaN margin (a run that did not produce the metric) counts as −∞: failed
/// at every level. A caller maps a failed run (status) to −∞ the same way.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace slung::subset {

struct Settings {
  std::size_t samples_per_level = 1000;  ///< N, per level (seeds included)
  double p0 = 0.1;                       ///< conditional probability of each intermediate level, in (0, 0.5]
  std::size_t max_levels = 10;           ///< levels at most, level 0 included (≥ 1)
  std::uint64_t seed = 1;
  double proposal_std = 1.0;             ///< σ of the component-wise normal proposal (Au & Beck: O(1) is good)
};

/// Nc = p0·N rounded: the seeds (and chains) of each level after the first.
std::size_t seeds_per_level(const Settings& s);
/// What is wrong with `s` for `dims` dimensions ("" when nothing): N ≥ 1,
/// p0 ∈ (0, 0.5], p0·N a whole number ≥ 1, max_levels ≥ 1, proposal_std > 0.
std::string check(const Settings& s, std::size_t dims);
/// The most runs a simulation can take: N + (max_levels − 1)(N − Nc).
std::size_t max_runs(const Settings& s);

/// The stream of one draw site: (seed, level, chain, step); level 0's
/// sample i is (0, i, 0). Nested run_seed (sweep/design.hpp).
std::uint64_t stream_seed(std::uint64_t seed, std::size_t level, std::size_t chain, std::size_t step);

/// One point to evaluate. Level 0: chain = the sample, step 0. Level j ≥ 1:
/// chain c's step s ≥ 1 (step 0 is its seed, evaluated in level j − 1).
struct Point {
  std::size_t level = 0, chain = 0, step = 0;
  std::vector<double> u;  ///< standard-normal coordinates, d of them
};

struct Level {
  double threshold = 0.0;   ///< b_j: level j's samples are conditional on g ≤ b_j (level 0: +inf)
  double next_threshold = 0.0;  ///< b_{j+1}, or 0 for the last level
  double probability = 0.0; ///< P_j: share of the level's N samples with g ≤ next_threshold (p0, or N_f/N last)
  double gamma = 0.0;       ///< γ_j (0 for level 0)
  double cov = 0.0;         ///< δ_j
  std::size_t runs = 0;     ///< margins evaluated in this level
  std::size_t moves = 0;    ///< level ≥ 1: Metropolis steps whose state moved
  std::size_t steps = 0;    ///< level ≥ 1: Metropolis steps (N − Nc)
  double acceptance() const { return steps ? double(moves) / double(steps) : 0.0; }
};

struct Result {
  double p_f = 0.0;
  double cov = 0.0;        ///< sqrt(Σ δ_j²); +inf when no sample failed
  double cov_upper = 0.0;  ///< Σ δ_j
  std::size_t runs = 0;
  std::size_t failures = 0;  ///< N_f of the last level
  bool converged = false;    ///< the last level reached g ≤ 0 with ≥ Nc failures (not stopped by max_levels)
  std::vector<Level> levels;
};

class Estimator {
 public:
  /// Throws std::invalid_argument when check(settings, dims) is not empty or dims is 0.
  Estimator(std::size_t dims, const Settings& settings);

  bool done() const { return done_; }
  /// The points to evaluate now (empty when done()); never empty otherwise.
  const std::vector<Point>& batch() const { return batch_; }
  /// The margins of batch(), in its order (NaN: see the file comment); then
  /// the next batch is proposed. Throws std::invalid_argument for a wrong count.
  void give(const std::vector<double>& margins);
  /// The estimate so far (final once done()).
  const Result& result() const { return result_; }
  std::size_t dims() const { return dims_; }
  const Settings& settings() const { return s_; }

 private:
  struct State {
    std::vector<double> u;
    double g = 0.0;
  };
  void start_level0();
  void finish_level();
  void propose();  // the next Metropolis step's batch (skipping steps where nothing moves)

  std::size_t dims_;
  Settings s_;
  std::size_t nc_;
  bool done_ = false;
  std::size_t level_ = 0, step_ = 0;
  double threshold_;                       // b of the current level
  std::vector<std::vector<State>> chains_;  // current level: chain c's states so far
  std::vector<std::size_t> lengths_;       // chain lengths (sum N)
  std::vector<Point> batch_;
  std::size_t moves_ = 0, level_runs_ = 0;
  Result result_;
};

/// Runs an estimator to the end on `margin` (one point at a time): for
/// tests and analytic limit states.
Result estimate(std::size_t dims, const Settings& settings, const std::function<double(const std::vector<double>&)>& margin);

}  // namespace slung::subset
