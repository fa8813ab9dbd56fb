#pragma once
/// \file gate.hpp
/// A finished results file as a CI gate: the spec's expectations evaluated
/// on it (`slung run`, `slung check`), and two files compared run by run
/// (`slung compare`). Both read the file only, so they give the same verdict
/// whatever made it (threads, shards + merge, kill + resume).
#include <slung/io/results.hpp>
#include <slung/sweep/spec.hpp>

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace slung::sweep {

struct ExpectationResult {
  Expectation expectation;
  double value = 0.0;        ///< the statistic (NaN when undefined)
  std::size_t runs = 0;      ///< runs selected (where, runs)
  std::size_t nan_runs = 0;  ///< of them, runs without a value of the metric
  /// failure_rate: runs of the selected that failed, and the observed rate
  /// (`value` is the upper confidence limit when the expectation has a
  /// confidence, else the rate).
  std::size_t failures = 0;
  double rate = 0.0;
  bool passed = false;
  std::string message;  ///< why it failed ("" when passed)
};

/// Evaluates each expectation on the file's rows. Throws InputError (naming
/// the file and the expectation's path) when the file has no such metric
/// column or parameter dataset.
std::vector<ExpectationResult> evaluate_expectations(const io::ResultsReader& file,
                                                     const std::vector<Expectation>& expectations);

/// The values of a /params column by dotted path, one per row: a 1-D
/// dataset, or an element of a vector dataset (`plant.air.wind.0`). Throws
/// InputError naming `what` when the file has no such numeric column.
std::vector<double> param_values(const io::ResultsReader& file, const std::string& path, const std::string& what);

struct CompareOptions {
  std::vector<std::string> metrics;  ///< empty: every deterministic /metrics and /uub column
  double rtol = 0.0, atol = 0.0;     ///< a run is within when |new − old| ≤ atol + rtol·|old|
};

/// One metric column compared over the runs (row k of both files).
struct MetricComparison {
  std::string metric;             ///< /metrics name or `uub.<name>`
  double max_abs = 0.0;           ///< largest |new − old| (inf when a value became or stopped being NaN)
  std::uint64_t max_abs_run = 0;
  double max_rel = 0.0;           ///< largest |new − old| / |old| (inf when old = 0)
  std::uint64_t max_rel_run = 0;
  double median_before = 0.0, median_after = 0.0;  ///< over runs with a finite value
  double p95_before = 0.0, p95_after = 0.0;
  std::vector<std::uint64_t> beyond;  ///< runs beyond the tolerance, ascending
};

struct Comparison {
  std::string matched_by;  ///< "spec hash" or "varied parameters"
  std::size_t runs = 0;
  /// (before, after) → runs whose status changed so.
  std::map<std::pair<RunStatus, RunStatus>, std::size_t> status_changes;
  std::vector<std::uint64_t> status_changed_runs;  ///< ascending
  std::vector<MetricComparison> metrics;
  bool within() const;  ///< no status change and no run beyond the tolerance
};

/// Compares two finished files of the same runs (same spec hash, or else the
/// same run indices and varied parameters row by row). Throws InputError with
/// the reason when they are not the same runs, or for an unknown --metrics
/// name or a negative tolerance.
Comparison compare_files(const io::ResultsReader& now, const io::ResultsReader& baseline,
                         const CompareOptions& options);

}  // namespace slung::sweep
