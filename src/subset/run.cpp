// `slung run` of a subset simulation (include/slung/subset/subset.hpp).
#include <slung/subset/subset.hpp>

#include <slung/scenario.hpp>
#include <slung/sweep/journaled_run.hpp>
#include <slung/sweep/statistics.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <limits>
#include <sstream>

namespace slung::subset {

namespace {

using clock_type = std::chrono::steady_clock;

std::string number(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", x);
  return buf;
}

// The name of each design dimension: the path, `.k` for a vector's component k.
std::vector<std::string> dimension_names(const sweep::SweepPlan& plan) {
  std::vector<std::string> out;
  const sweep::PlannedRun r = plan.run(0);
  for (const auto& [path, value] : r.varied) {
    if (value.is_array())
      for (std::size_t k = 0; k < value.size(); ++k) out.push_back(path + "." + std::to_string(k));
    else
      out.push_back(path);
  }
  return out;
}

void level_line(std::ostream& log, std::size_t j, const Level& l, bool last) {
  log << "subset: level " << j << ": " << l.runs << " runs";
  if (j > 0) log << " (acceptance " << number(l.acceptance()) << ") within margin <= " << number(l.threshold);
  log << "; P(margin <= " << number(l.next_threshold) << ") = " << number(l.probability) << ", CoV "
      << number(l.cov) << (j > 0 ? " (gamma " + number(l.gamma) + ")" : std::string()) << (last ? ", last level" : "")
      << '\n'
      << std::flush;
}

}  // namespace

sweep::SweepSource points_source(const sweep::SweepPlan& plan, std::vector<Point> points) {
  sweep::SweepSource s = sweep::source_from_plan(plan);
  auto pts = std::make_shared<const std::vector<Point>>(std::move(points));
  const std::uint64_t seed = plan.seed();
  s.size = pts->size();
  s.scenario = [plan, pts](std::size_t i) { return scenario_from_json(plan.run_at(0, unit_point((*pts)[i].u)).scenario); };
  s.seed = [pts, seed](std::size_t i) {
    const Point& p = (*pts)[i];
    return stream_seed(seed, p.level, p.chain, p.step);
  };
  s.extra_params = [plan, pts](std::size_t i) { return plan.run_at(0, unit_point((*pts)[i].u)).varied_object(); };
  return s;
}

std::string batch_key(const std::vector<Point>& points) {
  std::string k(1, 's');
  for (const Point& p : points) {
    const std::uint64_t ids[3] = {p.level, p.chain, p.step};
    k.append(reinterpret_cast<const char*>(ids), sizeof ids);
    k.append(reinterpret_cast<const char*>(p.u.data()), p.u.size() * sizeof(double));
  }
  return k;
}

BatchSources::BatchSources(const sweep::SweepPlan& plan) : plan_(plan) {
  const SubsetSpec* s = subset_spec(plan_);
  if (!s) throw std::logic_error("BatchSources: the plan has no subset block");
  dims_ = s->dims;
}

const sweep::SweepSource& BatchSources::operator()(const std::string& key) {
  if (key == key_ && !key_.empty()) return source_;
  const std::size_t each = 3 * sizeof(std::uint64_t) + dims_ * sizeof(double);
  if (key.empty() || key[0] != 's' || (key.size() - 1) % each != 0)
    throw std::invalid_argument("not a subset simulation batch's key");
  std::vector<Point> points((key.size() - 1) / each);
  const char* at = key.data() + 1;
  for (Point& p : points) {
    std::uint64_t ids[3];
    std::memcpy(ids, at, sizeof ids);
    p.level = ids[0];
    p.chain = ids[1];
    p.step = ids[2];
    p.u.resize(dims_);
    std::memcpy(p.u.data(), at + sizeof ids, dims_ * sizeof(double));
    at += each;
  }
  source_ = points_source(plan_, std::move(points));
  key_ = key;
  return source_;
}

SubsetSummary run_subset(const sweep::SweepPlan& plan, const SubsetOptions& opt) {
  const auto t_start = clock_type::now();
  const SubsetSpec* sp = subset_spec(plan);
  if (!sp) throw InputError("subset", plan.source() + ": the spec has no `subset` block", InputError::Verbatim{});
  const SubsetSpec& spec = *sp;
  std::ostream& log = opt.log ? *opt.log : std::cerr;
  const sweep::SweepSource plan_src = sweep::source_from_plan(plan);
  const io::Columns cols = sweep::columns_for(plan_src.n_uav);

  SubsetSummary sum;
  sum.output = opt.output;
  sweep::RunnerOptions ro = opt;
  ro.progress = sweep::ProgressMode::none;  // a line per level instead
  sweep::JournaledRun engine(
      sweep::JournalIdentity{kJournalHashPrefix + plan.hash(), plan.hash(), max_runs(spec.settings), plan_src.n_uav},
      ro);
  if (engine.already_complete()) {
    sum.already_complete = true;
    return sum;
  }
  sum.threads = engine.threads();

  Estimator est(spec.dims, spec.settings);
  std::vector<Point> all;
  std::vector<double> margins_all;
  std::size_t levels_logged = 0;
  while (!est.done()) {
    const std::vector<Point>& b = est.batch();
    const std::size_t first = all.size();
    const sweep::SweepSource src = points_source(plan, b);
    sweep::Batch batch;
    batch.source = &src;
    batch.key = batch_key(b);
    batch.journal_base = first;
    batch.file_base = first;
    batch.trajectories = false;
    for (std::size_t k = 0; k < b.size(); ++k) batch.runs.push_back(k);
    std::vector<double> margins;
    margins.reserve(b.size());
    const sweep::BatchResult r =
        engine.run(batch, [&](const io::ResultRow& row) { margins.push_back(margin(spec, row, cols)); });
    sum.resumed += r.resumed;
    sum.ran += r.ran;
    if (!r.complete) {
      engine.keep_journal();
      sum.interrupted = true;
      sum.wall_seconds = std::chrono::duration<double>(clock_type::now() - t_start).count();
      log << "slung: interrupted after " << all.size() << " runs, kept in " << engine.checkpoint() << '\n';
      if (!opt.resume_hint.empty()) log << "slung: finish the simulation with: " << opt.resume_hint << '\n';
      return sum;
    }
    all.insert(all.end(), b.begin(), b.end());
    margins_all.insert(margins_all.end(), margins.begin(), margins.end());
    est.give(margins);
    const auto& levels = est.result().levels;
    for (; levels_logged < levels.size(); ++levels_logged)
      level_line(log, levels_logged, levels[levels_logged], est.done() && levels_logged + 1 == levels.size());
  }
  sum.result = est.result();
  const Result& res = sum.result;

  // ---- the file: every run a row, then /params and /subset
  const sweep::SweepSource file_src = points_source(plan, all);
  std::vector<io::ExtraGroup> groups;
  io::ExtraGroup g{"subset", {}, {}, {}};
  std::vector<double> level, chain, step, threshold, next_threshold, probability, gamma, cov, runs, acceptance;
  for (const Point& p : all) {
    level.push_back(double(p.level));
    chain.push_back(double(p.chain));
    step.push_back(double(p.step));
  }
  for (const Level& l : res.levels) {
    threshold.push_back(l.threshold);
    next_threshold.push_back(l.next_threshold);
    probability.push_back(l.probability);
    gamma.push_back(l.gamma);
    cov.push_back(l.cov);
    runs.push_back(double(l.runs));
    acceptance.push_back(l.acceptance());
  }
  const std::string margin_text = spec.upper ? "above - " + spec.metric : spec.metric + " - below";
  g.datasets = {
      {"level", level, true, "", "level of each row (0: the i.i.d. sample)"},
      {"chain", chain, true, "", "Markov chain of each row in its level (level 0: the sample)"},
      {"step", step, true, "", "step of each row in its chain (seeds, step 0, are rows of the level before)"},
      {"margin", margins_all, false, "", "each row's margin " + margin_text + " (failure <= 0; -inf: run not ok)"},
      {"threshold", threshold, false, "", "per level: the margin bound its samples are conditional on (level 0: inf)"},
      {"next_threshold", next_threshold, false, "", "per level: the next level's bound (0 for the last level)"},
      {"probability", probability, false, "1", "per level: share of its samples within next_threshold (p0 but last)"},
      {"gamma", gamma, false, "1", "per level: chain correlation factor (Au & Beck 2001 eq. 29)"},
      {"cov", cov, false, "1", "per level: coefficient of variation of its probability"},
      {"runs", runs, true, "", "per level: runs (candidates equal to their state are not run)"},
      {"acceptance", acceptance, false, "1", "per level: share of Metropolis steps whose state moved"}};
  g.text = {{"method", "subset simulation, modified Metropolis (Au & Beck 2001)"},
            {"fails", spec.fails_text()},
            {"margin", margin_text}};
  g.numbers = {{"p_f", res.p_f},
               {"cov", res.cov},
               {"cov_upper", res.cov_upper},
               {"runs", double(res.runs)},
               {"levels", double(res.levels.size())},
               {"converged", res.converged ? 1.0 : 0.0},
               {"failures", double(res.failures)},
               {"samples_per_level", double(spec.settings.samples_per_level)},
               {"p0", spec.settings.p0},
               {"max_levels", double(spec.settings.max_levels)},
               {"proposal_std", spec.settings.proposal_std},
               {"max_runs", double(max_runs(spec.settings))}};
  groups.push_back(g);
  io::ExtraGroup gu{"subset/u", {}, {}, {}};
  const std::vector<std::string> names = dimension_names(plan);
  for (std::size_t k = 0; k < spec.dims; ++k) {
    std::vector<double> v;
    for (const Point& p : all) v.push_back(p.u[k]);
    gu.datasets.push_back({std::to_string(k), v, false, "1",
                           "standard-normal coordinate of " + (k < names.size() ? names[k] : std::to_string(k)) +
                               " (the parameter is its distribution's quantile at Phi(u))"});
  }
  gu.text = {{"dimensions", nlohmann::json(names).dump()}};
  groups.push_back(gu);
  engine.finish(sweep::base_file_info(file_src), [&](std::size_t i) { return sweep::run_params(file_src, i); },
                [&](std::size_t i) { return io::flatten_params(sweep::run_params(file_src, i)); }, sweep::param_doc,
                groups);
  sum.wall_seconds = std::chrono::duration<double>(clock_type::now() - t_start).count();
  return sum;
}

void print_summary(std::ostream& os, const sweep::SweepPlan& plan, const SubsetSummary& s) {
  const SubsetSpec& spec = *subset_spec(plan);
  const Result& r = s.result;
  os << "slung: subset simulation of P(" << spec.fails_text() << "): " << r.runs << " runs";
  if (s.resumed) os << " (" << s.resumed << " from the checkpoint)";
  os << " in " << number(s.wall_seconds) << " s (" << s.threads << " threads), " << r.levels.size() << " levels\n";
  os << "  P_f = " << number(r.p_f) << ", CoV " << number(r.cov) << " (levels taken as uncorrelated; "
     << number(r.cov_upper) << " if fully correlated)\n";
  if (!r.converged)
    os << "  NOT CONVERGED: max_levels (" << spec.settings.max_levels << ") reached before " << r.failures
       << " of the last level's " << spec.settings.samples_per_level << " runs failed (fewer than p0 x samples); "
       << "P_f is at most about " << number(r.p_f > 0 ? r.p_f : std::pow(spec.settings.p0, double(r.levels.size())))
       << "\n";
  if (r.p_f > 0 && r.p_f < 1 && std::isfinite(r.cov) && r.cov > 0)
    os << "  plain Monte Carlo would need about " << number((1 - r.p_f) / (r.p_f * r.cov * r.cov))
       << " runs for the same CoV\n";
  os << "  output: " << s.output << "\n  look at it:\n    slung info " << s.output << '\n';
}

std::optional<sweep::SweepSource> subset_file_source(const sweep::SweepPlan& plan, const io::ResultsReader& reader) {
  const SubsetSpec* s = subset_spec(plan);
  if (!s) return std::nullopt;
  std::vector<std::vector<double>> u;
  for (std::size_t k = 0; k < s->dims; ++k) u.push_back(reader.numeric_column("/subset/u/" + std::to_string(k)));
  const std::vector<double> level = reader.numeric_column("/subset/level");
  const std::vector<double> chain = reader.numeric_column("/subset/chain");
  const std::vector<double> step = reader.numeric_column("/subset/step");
  std::vector<Point> points(level.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    points[i].level = static_cast<std::size_t>(level[i]);
    points[i].chain = static_cast<std::size_t>(chain.at(i));
    points[i].step = static_cast<std::size_t>(step.at(i));
    for (const auto& col : u) points[i].u.push_back(col.at(i));
  }
  return points_source(plan, std::move(points));
}

bool print_subset_file(std::ostream& os, const io::ResultsReader& reader) {
  const io::ResultsReader::GroupAttributes g = reader.group_attributes("/subset");
  if (!g.exists) return false;
  auto num = [&](const std::string& k) {
    const auto it = g.numbers.find(k);
    return it == g.numbers.end() ? std::numeric_limits<double>::quiet_NaN() : it->second;
  };
  auto text = [&](const std::string& k) {
    const auto it = g.text.find(k);
    return it == g.text.end() ? std::string() : it->second;
  };
  os << "subset simulation of P(" << text("fails") << "): P_f = " << number(num("p_f")) << ", CoV "
     << number(num("cov")) << " (" << number(num("cov_upper")) << " if the levels are fully correlated); "
     << number(num("runs")) << " runs, " << number(num("levels")) << " levels of " << number(num("samples_per_level"))
     << " samples, p0 " << number(num("p0")) << (num("converged") == 1.0 ? "" : "; NOT CONVERGED (max_levels)") << '\n';
  const std::vector<double> b = reader.numeric_column("/subset/next_threshold");
  const std::vector<double> p = reader.numeric_column("/subset/probability");
  const std::vector<double> a = reader.numeric_column("/subset/acceptance");
  for (std::size_t j = 0; j < b.size() && j < p.size() && j < a.size(); ++j)
    os << "  level " << j << ": P(margin <= " << number(b[j]) << ") = " << number(p[j])
       << (j ? ", acceptance " + number(a[j]) : std::string()) << '\n';
  return true;
}

std::string describe(const sweep::SweepPlan& plan) {
  const SubsetSpec* s = subset_spec(plan);
  if (!s) return "";
  std::ostringstream o;
  o << "subset simulation of P(" << s->fails_text() << ") over " << s->dims << " random dimensions: "
    << s->settings.samples_per_level << " samples per level, p0 " << s->settings.p0 << ", at most "
    << s->settings.max_levels << " levels: at most " << max_runs(s->settings) << " runs ("
    << s->settings.samples_per_level << " + " << (s->settings.max_levels - 1) << " x "
    << s->settings.samples_per_level - seeds_per_level(s->settings)
    << "), fewer when it reaches the failures early; the design's rows are not run";
  return o.str();
}

}  // namespace slung::subset
