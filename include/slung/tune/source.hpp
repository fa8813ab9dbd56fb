#pragma once
/// \file source.hpp
/// The rows of a `slung tune` file as a sweep source (docs/FILE_FORMAT.md
/// "Tuning files"): what the tuning runs through the journaled-run engine,
/// and what replay and merge rebuild from a tuning file (the file's /tune
/// group read back, through sweep::register_file_source).
#include <slung/io/results.hpp>
#include <slung/sweep/runner.hpp>
#include <slung/sweep/spec.hpp>

#include <memory>
#include <optional>
#include <vector>

namespace slung::tune {

/// A plan with its runs expanded once (SweepPlan::run): the sources of a
/// tuning's candidates share it, so no candidate or row expands a run again
/// (docs/DECISIONS.md "Tuning").
struct ExpandedPlan {
  explicit ExpandedPlan(const sweep::SweepPlan& p);
  sweep::SweepPlan plan;
  std::vector<sweep::PlannedRun> runs;
};

/// The rows of a tuning file: candidate c's inner runs are rows c·R + j (the
/// plan's run j with the decision values xs[c] set, with_values), then, with
/// `oos_x`, the out-of-sample runs (out_of_sample_spec) with those values.
/// The decision variables are appended to `varied`.
sweep::SweepSource tuning_source(const sweep::SweepPlan& plan, const std::vector<std::vector<double>>& xs,
                                 const std::vector<double>* oos_x = nullptr);
/// tuning_source over expanded plans: `oos` is the out-of-sample plan, needed with `oos_x`.
sweep::SweepSource tuning_source(std::shared_ptr<const ExpandedPlan> inner, const std::vector<std::vector<double>>& xs,
                                 std::shared_ptr<const ExpandedPlan> oos = nullptr,
                                 const std::vector<double>* oos_x = nullptr);

/// The rows of a tuning file (its candidates from /tune/x, the best one's
/// out-of-sample rows from /tune/sample and /tune/candidate), or nothing for
/// a plan without a tune block.
std::optional<sweep::SweepSource> tuning_file_source(const sweep::SweepPlan& plan, const io::ResultsReader& reader);

}  // namespace slung::tune
