#pragma once
/// \file spec.hpp
/// The `subset` block of a sweep spec (docs/DECISIONS.md "Subset
/// simulation"): a rare failure probability over the spec's `random.vary`
/// distributions, estimated by subset simulation (estimator.hpp) instead of
/// running the design's i.i.d. rows. This layer owns the block
/// (sweep::register_spec_block).
///
/// `"subset": {"fails": {"metric": M, "max": B}, "p0": 0.1, "max_levels": 10,
/// "proposal_std": 1}`: a run fails when metric M reaches B (`max`: margin
/// g = B − M; `min`: g = M − B; failure g ≤ 0), or when its status is not ok
/// (margin −∞, whatever M). The samples per level are `random.samples`, the
/// seed is the spec's: one number of each, as for the random design.
#include <slung/io/results.hpp>
#include <slung/subset/estimator.hpp>
#include <slung/sweep/spec.hpp>

#include <string>

namespace slung::subset {

struct SubsetSpec : sweep::SpecExtension {
  std::string metric;  ///< a /metrics column or `uub.<column>`
  bool upper = true;   ///< `above` (fails at M ≥ bound) or `below` (fails at M ≤ bound)
  double bound = 0.0;
  Settings settings;   ///< samples_per_level = random.samples, seed = the spec's
  std::size_t dims = 0;  ///< design dimensions (of random.vary)
  std::string fails_text() const;  ///< "tension_max >= 20 or a failed run"
};

/// The spec's `subset` block, or nullptr without one.
const SubsetSpec* subset_spec(const sweep::SweepPlan& plan);

/// A row's margin (failure ≤ 0): −∞ for a status that is not ok, else from
/// the metric (NaN when the row lacks it; the estimator counts NaN failed).
double margin(const SubsetSpec& s, const io::ResultRow& row, const io::Columns& columns);

/// The unit coordinates Φ(u_k) of a standard-normal point (what
/// SweepPlan::run_at takes).
std::vector<double> unit_point(const std::vector<double>& u);

}  // namespace slung::subset
