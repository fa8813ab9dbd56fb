// `slung tune` (include/slung/tune/tune.hpp).
#include <slung/tune/optimizer.hpp>
#include <slung/tune/tune.hpp>

#include <slung/scenario.hpp>
#include <slung/number_text.hpp>
#include <slung/sweep/executor.hpp>
#include <slung/sweep/journaled_run.hpp>

#include <algorithm>
#include <limits>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <optional>
#include <sstream>

namespace slung::tune {

using clock_type = std::chrono::steady_clock;

namespace {

struct Interrupted {};

double seconds_since(clock_type::time_point t) { return std::chrono::duration<double>(clock_type::now() - t).count(); }

std::vector<double> column(const std::string& metric, const std::vector<io::ResultRow>& rows, const io::Columns& cols,
                           bool ok_only) {
  const bool uub = metric.rfind("uub.", 0) == 0;
  const std::string name = uub ? metric.substr(4) : metric;
  const auto& list = uub ? cols.uub : cols.metrics;
  std::size_t k = 0;
  while (k < list.size() && list[k].name != name) ++k;
  std::vector<double> out;
  for (const io::ResultRow& r : rows) {
    if (ok_only && r.status != RunStatus::ok) continue;
    const auto& v = uub ? r.uub : r.metrics;
    out.push_back(k < v.size() ? v[k] : std::numeric_limits<double>::quiet_NaN());
  }
  return out;
}

// `confidence` > 0 (a failure-rate constraint's): the upper confidence limit
// instead of the rate, so the constraint is on the bound.
double statistic_of(const std::string& metric, const stats::Statistic& st, bool ok_only,
                    const std::vector<io::ResultRow>& rows, const io::Columns& cols, double confidence = 0.0) {
  if (metric == "failure_rate") {
    std::vector<RunStatus> s;
    for (const io::ResultRow& r : rows)
      if (!ok_only || r.status == RunStatus::ok) s.push_back(r.status);
    if (confidence > 0.0) return stats::upper_limit(double(stats::failures(s)), double(stats::runs_done(s)), confidence);
    return stats::failure_rate(s);
  }
  return st(column(metric, rows, cols, ok_only));
}

std::string point_text(const TuneSpec& t, const std::vector<double>& x) {
  std::string s;
  for (std::size_t i = 0; i < x.size(); ++i) s += (i ? ", " : "") + t.vary[i].path + " = " + format_number(x[i]);
  return s;
}

Options optimizer_options(const TuneSpec& t) {
  Options o;
  static_cast<TuneSettings&>(o) = t.settings;
  if (!algorithm_from_string(t.algorithm, o.algorithm)) throw std::logic_error("unknown algorithm " + t.algorithm);
  return o;
}

// The /params of a tuning file's rows without resolving every row's
// scenario (docs/DECISIONS.md "Tuning"): row (c, j) is row (0, j) with
// candidate c's values at the decision keys, read from one resolved row of
// c, and flattened once per inner run, not per row. Exact when every
// decision key resolves independently (scenario.hpp): then the two rows
// differ only there. Otherwise, and for rows of a candidate or inner run
// that does not resolve, the row's scenario is resolved as before.
class FileParams {
 public:
  using Leaves = std::vector<std::pair<std::string, nlohmann::json>>;

  FileParams(const sweep::SweepSource& file, const TuneSpec& t, std::size_t n_cand, std::size_t n_inner)
      : file_(file), n_search_(n_cand * n_inner), n_inner_(n_inner) {
    bool independent = true;
    for (const TuneVariable& v : t.vary) {
      independent = independent && resolves_independently(v.path);
      keys_.push_back(v.path);
    }
    if (!independent || n_cand < 2) return;
    first_.resize(n_inner);
    at_keys_.resize(n_inner);
    for (std::size_t j = 0; j < n_inner; ++j) {
      first_[j] = resolved(j);
      if (!first_[j]) continue;
      for (std::size_t k = 0; k < first_[j]->size(); ++k)
        if (is_decision((*first_[j])[k].first)) at_keys_[j].push_back(k);
    }
    values_.resize(n_cand);
#pragma omp parallel for schedule(dynamic, 4)
    for (long c = 1; c < static_cast<long>(n_cand); ++c) {
      std::optional<Leaves> row = resolved(static_cast<std::size_t>(c) * n_inner);
      if (!row) continue;
      Leaves at_keys;
      for (auto& leaf : *row)
        if (is_decision(leaf.first)) at_keys.push_back(std::move(leaf));
      values_[static_cast<std::size_t>(c)] = std::move(at_keys);
    }
  }

  nlohmann::json json(std::size_t i) const { return sweep::run_params(file_, i); }

  Leaves leaves(std::size_t i) const {
    if (i < n_search_ && !first_.empty()) {
      const std::size_t c = i / n_inner_, j = i % n_inner_;
      if (first_[j] && c == 0) return *first_[j];
      if (first_[j] && values_[c] && values_[c]->size() == at_keys_[j].size()) {
        Leaves out = *first_[j];
        bool same_leaves = true;
        for (std::size_t m = 0; m < at_keys_[j].size(); ++m) {
          auto& leaf = out[at_keys_[j][m]];
          same_leaves = same_leaves && leaf.first == (*values_[c])[m].first;
          leaf.second = (*values_[c])[m].second;
        }
        if (same_leaves) return out;
      }
    }
    return io::flatten_params(json(i));
  }

 private:
  bool is_decision(const std::string& leaf) const {
    for (const std::string& k : keys_)
      if (leaf.compare(0, k.size(), k) == 0 && (leaf.size() == k.size() || leaf[k.size()] == '.')) return true;
    return false;
  }
  // Row i's flattened /params if its scenario resolves.
  std::optional<Leaves> resolved(std::size_t i) const {
    std::optional<Scenario> s;
    try {
      s = file_.scenario(i);
    } catch (const std::exception&) {
      return std::nullopt;
    }
    return io::flatten_params(sweep::run_params(file_, i, *s));
  }

  const sweep::SweepSource& file_;
  std::size_t n_search_, n_inner_;
  std::vector<std::string> keys_;
  std::vector<std::optional<Leaves>> first_;           // row (0, j)
  std::vector<std::vector<std::size_t>> at_keys_;      // its leaves at the decision keys
  std::vector<std::optional<Leaves>> values_;          // candidate c's leaves there
};

}  // namespace

CandidateSources::CandidateSources(const sweep::SweepPlan& plan) : inner_(std::make_shared<ExpandedPlan>(plan)) {}

std::string CandidateSources::key(const std::vector<double>& x, bool out_of_sample) {
  std::string k(1, out_of_sample ? 'o' : 'c');
  k.append(reinterpret_cast<const char*>(x.data()), x.size() * sizeof(double));
  return k;
}

const sweep::SweepSource& CandidateSources::operator()(const std::string& key) {
  if (key == key_ && !key_.empty()) return source_;
  const sweep::SweepPlan& plan = inner_->plan;
  const std::size_t dims = tune_spec(plan) ? tune_spec(plan)->vary.size() : 0;
  if (key.size() != 1 + dims * sizeof(double) || (key[0] != 'c' && key[0] != 'o'))
    throw std::invalid_argument("not a tuning candidate's key");
  std::vector<double> x(dims);
  std::memcpy(x.data(), key.data() + 1, dims * sizeof(double));
  if (key[0] == 'o' && !oos_)
    oos_ = std::make_shared<ExpandedPlan>(sweep::SweepPlan::from_json(out_of_sample_spec(plan), plan.source()));
  source_ = tuning_source(key[0] == 'o' ? oos_ : inner_, {x});
  key_ = key;
  return source_;
}

double scaled_violation(const stats::Bound& bound, double value) {
  double v = -std::numeric_limits<double>::infinity();
  if (std::isfinite(bound.max)) v = std::max(v, (value - bound.max) / std::max(1.0, std::fabs(bound.max)));
  if (std::isfinite(bound.min)) v = std::max(v, (bound.min - value) / std::max(1.0, std::fabs(bound.min)));
  return std::isnan(value) ? value : v;
}

Figures evaluate(const TuneSpec& t, const std::vector<io::ResultRow>& rows, const io::Columns& cols) {
  Figures f;
  f.runs = rows.size();
  for (const io::ResultRow& r : rows) f.not_ok += r.status != RunStatus::ok;
  f.objective = statistic_of(t.objective.metric, t.objective.statistic, t.objective.ok_runs_only, rows, cols);
  f.feasible = true;
  for (const sweep::Expectation& c : t.constraints) {
    f.constraints.push_back(statistic_of(c.metric, c.statistic, c.ok_runs_only, rows, cols, c.confidence));
    f.feasible = f.feasible && c.bound.holds(f.constraints.back());
  }
  return f;
}

TuneSummary run_tune(const sweep::SweepPlan& plan, const TuneOptions& opt) {
  const auto t_start = clock_type::now();
  const TuneSpec* tp = tune_spec(plan);
  if (!tp) throw InputError("tune", plan.source() + ": the spec has no `tune` block: nothing to tune (slung run runs it)");
  const TuneSpec& t = *tp;
  std::ostream& log = opt.log ? *opt.log : std::cerr;
  const sweep::SweepSource plan_src = sweep::source_from_plan(plan);
  const int n_uav = plan_src.n_uav;
  const io::Columns cols = sweep::columns_for(n_uav);
  const std::size_t n_inner = plan.size();

  TuneSummary sum;
  sum.output = opt.output;
  sum.inner_runs = n_inner;

  // ---- the output, the journal, the resume decision: the engine's (every refusal before any run)
  sweep::RunnerOptions ro;
  ro.output = opt.output;
  ro.threads = opt.threads;
  ro.resume = opt.resume;
  ro.overwrite = opt.overwrite;
  ro.progress = sweep::ProgressMode::none;  // a line per candidate instead
  ro.run = opt.run;
  ro.log = opt.log;
  ro.resume_hint = opt.resume_hint;
  ro.executor = opt.executor;
  sweep::JournaledRun engine(sweep::JournalIdentity{kJournalHashPrefix + plan.hash(), plan.hash(), n_inner, n_uav}, ro);
  if (engine.already_complete()) {
    sum.already_complete = true;
    return sum;
  }
  sum.threads = engine.threads();
  CandidateSources sources(plan);
  // One batch: every run of `src`, journaled from `journal_base`, rows
  // `file_base` + j of the file (the search visits candidates in order, so
  // memory holds one candidate's rows, not the tuning's). Throws Interrupted
  // when the batch did not finish.
  const auto run_batch = [&](const sweep::SweepSource& src, const std::string& key, std::uint64_t journal_base,
                             std::uint64_t file_base, std::size_t& ran) {
    sweep::Batch b;
    b.source = &src;
    b.key = key;
    b.journal_base = journal_base;
    b.file_base = file_base;
    b.trajectories = false;
    for (std::size_t j = 0; j < src.size; ++j) b.runs.push_back(j);
    std::vector<io::ResultRow> rows;
    rows.reserve(src.size);
    const auto t0 = clock_type::now();
    const sweep::BatchResult r = engine.run(b, [&rows](const io::ResultRow& row) { rows.push_back(row); });
    if (r.ran) sum.run_seconds += seconds_since(t0);
    ran = r.ran;
    sum.runs_done += r.ran;
    if (!r.complete) throw Interrupted{};
    return rows;
  };

  // ---- the search: one problem call per distinct candidate, in NLopt's order
  std::vector<std::vector<double>> xs;
  std::vector<Figures> figures;
  std::size_t best_so_far = 0;
  const double sign = t.objective.maximize ? -1.0 : 1.0;
  const Problem problem = [&](const std::vector<double>& x) {
    const std::size_t c = xs.size();
    const auto t0 = clock_type::now();
    xs.push_back(x);
    const std::string key = CandidateSources::key(x, false);
    std::size_t ran = 0;
    const std::vector<io::ResultRow> cand = run_batch(sources(key), key, c * n_inner, c * n_inner, ran);
    const bool from_journal = ran == 0;
    sum.resumed_candidates += from_journal;
    figures.push_back(evaluate(t, cand, cols));
    const Figures& f = figures.back();
    Evaluation e;
    e.objective = sign * f.objective;
    for (std::size_t k = 0; k < t.constraints.size(); ++k)
      e.constraints.push_back(scaled_violation(t.constraints[k].bound, f.constraints[k]));
    // Best so far by the optimiser's own rule (optimizer.hpp best_of).
    std::vector<Evaluation> seen;
    for (const Figures& g : figures) {
      Evaluation s{sign * g.objective, {}};
      for (std::size_t k = 0; k < t.constraints.size(); ++k)
        s.constraints.push_back(scaled_violation(t.constraints[k].bound, g.constraints[k]));
      seen.push_back(s);
    }
    bool best_feasible = false;
    best_so_far = best_of(seen, best_feasible);
    std::ostringstream line;
    line << "tune: candidate " << c << " [" << point_text(t, x) << "]: " << t.objective.metric << " "
         << format_number(f.objective) << (f.feasible ? " feasible" : " infeasible");
    if (f.not_ok) line << " (" << f.not_ok << " of " << f.runs << " runs not ok)";
    line << " | best " << format_number(figures[best_so_far].objective) << " (candidate " << best_so_far << ", "
         << (best_feasible ? "feasible" : "infeasible") << ")";
    if (from_journal) line << " | from the checkpoint";
    else line << " | " << n_inner << " runs, " << format_number(seconds_since(t0)) << " s";
    log << line.str() << '\n' << std::flush;
    return e;
  };
  Result result;
  try {
    result = minimize(t.vary, t.constraints.size(), problem, optimizer_options(t),
                      [] { return sweep::InterruptGuard::requested(); });
  } catch (const Interrupted&) {
    result.stop_reason = "stopped";
  } catch (const std::invalid_argument& e) {
    // NLopt refused the arguments before the first candidate: nothing ran, so
    // bad input (exit 2), and a journal this call made goes again.
    if (!xs.empty()) throw;
    engine.abandon();
    throw InputError("tune", plan.source() + ": the search cannot start: " + e.what() + "; nothing ran",
                     InputError::Verbatim{});
  }
  sum.candidates = xs.size();
  sum.calls = result.calls;
  sum.stop_reason = result.stop_reason;
  // "Interrupted" only after a signal; a search that ends short otherwise is an error, not a pause.
  if (!sweep::InterruptGuard::requested() && (figures.size() < xs.size() || xs.empty())) {
    engine.keep_journal();
    throw std::runtime_error("the search ended after " + std::to_string(figures.size()) +
                             " candidates with no signal received (NLopt: " + result.stop_reason + ")" +
                             engine.kept_hint());
  }
  if (sweep::InterruptGuard::requested() || figures.size() < xs.size() || xs.empty()) {
    engine.keep_journal();
    sum.interrupted = true;
    sum.wall_seconds = seconds_since(t_start);
    log << "slung: interrupted after " << figures.size() << " candidates, kept in " << engine.checkpoint() << '\n';
    if (!opt.resume_hint.empty()) log << "slung: finish the tuning with: " << opt.resume_hint << '\n';
    return sum;
  }
  sum.best = result.best;
  sum.best_feasible = result.best_feasible;
  sum.best_x = xs[sum.best];
  sum.in_sample = figures[sum.best];

  // ---- the out-of-sample check: the best candidate on fresh inner runs
  const std::size_t n_cand = xs.size(), n_search = n_cand * n_inner;
  std::vector<io::ResultRow> oos_rows;
  if (t.out_of_sample_samples > 0) {
    try {
      const std::string key = CandidateSources::key(sum.best_x, true);
      std::size_t ran = 0;
      oos_rows = run_batch(sources(key), key, kOutOfSampleBase, n_search, ran);
    } catch (const Interrupted&) {
      engine.keep_journal();
      sum.interrupted = true;
      log << "slung: interrupted in the out-of-sample check, kept in " << engine.checkpoint() << '\n';
      if (!opt.resume_hint.empty()) log << "slung: finish the tuning with: " << opt.resume_hint << '\n';
      return sum;
    }
    sum.has_out_of_sample = true;
    sum.out_of_sample = evaluate(t, oos_rows, cols);
  }

  // ---- the file: candidates' runs, then the out-of-sample runs (in the file already), /params, /tune
  const std::size_t n_oos = oos_rows.size();
  const sweep::SweepSource file_src =
      tuning_source(sources.inner(), xs, sources.out_of_sample(), sum.has_out_of_sample ? &sum.best_x : nullptr);
  std::vector<std::string> decision_paths;
  for (const TuneVariable& v : t.vary) decision_paths.push_back(v.path);

  std::vector<io::ExtraGroup> groups;
  io::ExtraGroup g{"tune", {}, {}, {}};
  std::vector<double> objective, feasible, candidate_of_run, sample_of_run;
  for (const Figures& f : figures) {
    objective.push_back(f.objective);
    feasible.push_back(f.feasible);
  }
  for (std::size_t i = 0; i < n_search + n_oos; ++i) {
    candidate_of_run.push_back(static_cast<double>(i < n_search ? i / n_inner : sum.best));
    sample_of_run.push_back(i < n_search ? 0 : 1);
  }
  std::vector<double> phase(result.phase.begin(), result.phase.end());
  g.datasets.push_back({"objective", objective, false, "", "objective of each candidate: " + t.objective.name});
  g.datasets.push_back({"feasible", feasible, true, "1", "1 if every constraint holds for the candidate"});
  g.datasets.push_back({"phase", phase, true, "", "0: found by " + t.algorithm + ", 1: by the COBYLA refinement"});
  g.datasets.push_back({"candidate", candidate_of_run, true, "", "candidate of each row (the best one for the out-of-sample rows)"});
  g.datasets.push_back({"sample", sample_of_run, true, "", "0: the search's inner runs, 1: the out-of-sample check"});
  nlohmann::json names = nlohmann::json::array();
  for (const sweep::Expectation& c : t.constraints) names.push_back(c.name + " " + c.bound.text());
  g.text = {{"algorithm", t.algorithm},
            {"objective", t.objective.name},
            {"sense", t.objective.maximize ? "maximize" : "minimize"},
            {"constraints", names.dump()},
            {"variables", nlohmann::json(decision_paths).dump()},
            {"stop_reason", result.stop_reason}};
  g.numbers = {{"n_candidates", double(n_cand)},
               {"best_feasible_out_of_sample", sum.has_out_of_sample ? (sum.out_of_sample.feasible ? 1.0 : 0.0)
                                                                    : std::numeric_limits<double>::quiet_NaN()},
               {"inner_runs", double(n_inner)},
               {"calls", double(result.calls)},
               {"best_candidate", double(sum.best)},
               {"best_feasible", sum.best_feasible ? 1.0 : 0.0},
               {"best_objective", sum.in_sample.objective}};
  for (std::size_t i = 0; i < t.vary.size(); ++i) g.numbers.push_back({"best." + t.vary[i].path, sum.best_x[i]});
  for (std::size_t k = 0; k < t.constraints.size(); ++k) {  // which constraints the best candidate meets
    g.numbers.push_back({"best_constraint." + std::to_string(k), sum.in_sample.constraints[k]});
    g.numbers.push_back({"best_holds." + std::to_string(k), t.constraints[k].bound.holds(sum.in_sample.constraints[k]) ? 1.0 : 0.0});
  }
  groups.push_back(g);
  io::ExtraGroup gx{"tune/x", {}, {}, {}};
  for (std::size_t i = 0; i < t.vary.size(); ++i) {
    std::vector<double> v;
    for (const auto& x : xs) v.push_back(x[i]);
    gx.datasets.push_back({t.vary[i].path, v, t.vary[i].integer, sweep::param_doc(t.vary[i].path).first,
                           "decision variable of each candidate: " + sweep::param_doc(t.vary[i].path).second});
  }
  groups.push_back(gx);
  io::ExtraGroup gc{"tune/constraints", {}, {}, {}};
  for (std::size_t k = 0; k < t.constraints.size(); ++k) {
    std::vector<double> v;
    for (const Figures& f : figures) v.push_back(f.constraints[k]);
    gc.datasets.push_back({std::to_string(k), v, false, "", names[k].get<std::string>()});
  }
  groups.push_back(gc);
  if (sum.has_out_of_sample) {
    io::ExtraGroup go{"tune/out_of_sample", {}, {}, {}};
    go.numbers = {{"runs", double(n_oos)},
                  {"seed", double(t.out_of_sample_seed)},
                  {"objective", sum.out_of_sample.objective},
                  {"feasible", sum.out_of_sample.feasible ? 1.0 : 0.0}};
    for (std::size_t k = 0; k < t.constraints.size(); ++k) {
      go.numbers.push_back({"constraint." + std::to_string(k), sum.out_of_sample.constraints[k]});
      go.numbers.push_back(
          {"holds." + std::to_string(k), t.constraints[k].bound.holds(sum.out_of_sample.constraints[k]) ? 1.0 : 0.0});
    }
    groups.push_back(go);
  }

  const auto t_write = clock_type::now();
  const FileParams params(file_src, t, n_cand, n_inner);
  engine.finish(sweep::base_file_info(file_src), [&](std::size_t i) { return params.json(i); },
                [&](std::size_t i) { return params.leaves(i); }, sweep::param_doc, groups);
  sum.write_seconds = seconds_since(t_write);
  sum.wall_seconds = seconds_since(t_start);
  return sum;
}

bool print_tuning_file(std::ostream& os, const io::ResultsReader& reader) {
  const io::ResultsReader::GroupAttributes g = reader.group_attributes("/tune");
  if (!g.exists) return false;
  const io::ResultsReader::GroupAttributes oos = reader.group_attributes("/tune/out_of_sample");
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  auto num = [](const io::ResultsReader::GroupAttributes& a, const std::string& k) {
    const auto it = a.numbers.find(k);
    return it == a.numbers.end() ? kNaN : it->second;
  };
  auto text = [&](const std::string& k) {
    const auto it = g.text.find(k);
    return it == g.text.end() ? std::string() : it->second;
  };
  auto list = [&](const std::string& k) {
    const nlohmann::json j = nlohmann::json::parse(text(k), nullptr, false);
    std::vector<std::string> out;
    if (j.is_array())
      for (const auto& e : j)
        if (e.is_string()) out.push_back(e.get<std::string>());
    return out;
  };
  auto holds = [](double flag) { return std::isnan(flag) ? "?" : flag != 0.0 ? "holds" : "BROKEN"; };
  os << "tuning: " << text("algorithm") << ", " << text("sense") << " " << text("objective") << "; "
     << format_number(num(g, "n_candidates")) << " candidates x " << format_number(num(g, "inner_runs")) << " inner runs; stopped by: "
     << text("stop_reason") << '\n';
  os << "  best: candidate " << format_number(num(g, "best_candidate")) << " [";
  const std::vector<std::string> vars = list("variables");
  for (std::size_t i = 0; i < vars.size(); ++i) os << (i ? ", " : "") << vars[i] << " = " << format_number(num(g, "best." + vars[i]));
  os << "]\n  objective " << text("objective") << ": " << format_number(num(g, "best_objective")) << " in sample";
  if (oos.exists) os << ", " << format_number(num(oos, "objective")) << " out of sample (" << format_number(num(oos, "runs")) << " runs)";
  os << '\n';
  const std::vector<std::string> cons = list("constraints");
  for (std::size_t k = 0; k < cons.size(); ++k) {
    const std::string key = std::to_string(k);
    os << "  constraint " << cons[k] << ": " << format_number(num(g, "best_constraint." + key)) << " in sample ("
       << holds(num(g, "best_holds." + key)) << ")";
    if (oos.exists)
      os << ", " << format_number(num(oos, "constraint." + key)) << " out of sample (" << holds(num(oos, "holds." + key)) << ")";
    os << '\n';
  }
  const bool feasible = num(g, "best_feasible") == 1.0;
  const double feasible_oos = num(g, "best_feasible_out_of_sample");
  os << "  verdict: "
     << (!feasible                 ? "no candidate met the constraints (exit 3)"
         : feasible_oos == 0.0     ? "NOT a feasible best: it breaks a constraint out of sample (exit 4)"
         : std::isnan(feasible_oos) && oos.exists ? "feasible in sample (this file predates the out-of-sample verdict)"
                                                  : "a feasible best (exit 0)")
     << '\n';
  return true;
}

void print_summary(std::ostream& os, const sweep::SweepPlan& plan, const TuneSummary& s) {
  const TuneSpec& t = *tune_spec(plan);
  os << "slung: tuned " << s.candidates << " candidates x " << s.inner_runs << " inner runs";
  if (s.resumed_candidates) os << " (" << s.resumed_candidates << " from the checkpoint)";
  os << " in " << format_number(s.wall_seconds) << " s (" << format_number(s.run_seconds) << " s running, " << format_number(s.write_seconds)
     << " s writing the file, " << s.threads << " threads); stopped by: " << s.stop_reason << '\n';
  os << "  best: candidate " << s.best << " [" << point_text(t, s.best_x) << "]"
     << (s.best_feasible ? "" : " -- NO CANDIDATE MET THE CONSTRAINTS; this one violates them least") << '\n';
  if (!std::isfinite(s.in_sample.objective))
    os << "  warning: " << t.objective.name << " is not a number for the best candidate (a metric undefined on "
       << "these runs?): no usable optimum; exit 3\n";
  const auto figures = [&](const char* label, const Figures& f) {
    os << "  " << label << " (" << f.runs << " runs, " << f.not_ok << " not ok): " << t.objective.name << " = "
       << format_number(f.objective);
    for (std::size_t k = 0; k < t.constraints.size(); ++k)
    {
      const sweep::Expectation& c = t.constraints[k];
      os << "; " << c.name << " = " << format_number(f.constraints[k]);
      if (c.is_failure_rate() && !c.ok_runs_only && f.runs > 0)
        os << " (" << f.not_ok << " of " << f.runs << " failed: " << stats::rate_text(f.not_ok, f.runs)
           << ", 95% interval)";
      os << (c.bound.holds(f.constraints[k]) ? " ok" : " VIOLATED");
    }
    os << '\n';
  };
  figures("in sample", s.in_sample);
  if (s.has_out_of_sample) figures("out of sample", s.out_of_sample);
  if (s.breaks_out_of_sample())
    os << "  NOT A FEASIBLE BEST: the best candidate meets the constraints on the runs searched but breaks them on "
          "the out-of-sample check; exit 4\n";
  os << "  output: " << s.output << "\n  look at it:\n    slung info " << s.output << "\n    slung report "
     << s.output << " -o report/\n";
}

}  // namespace slung::tune
