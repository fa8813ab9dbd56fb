// The failure-boundary search through the journaled-run engine
// (include/slung/boundary/boundary.hpp).
#include <slung/boundary/boundary.hpp>

#include <slung/scenario.hpp>
#include <slung/number_text.hpp>
#include <slung/sweep/journaled_run.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <limits>
#include <sstream>

namespace slung::boundary {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
using clock_type = std::chrono::steady_clock;

struct Interrupted {};

}  // namespace

// The outer points, expanded once: every round's source shares them.
struct OuterPoints {
  explicit OuterPoints(const sweep::SweepPlan& p) : plan(p), spec(*boundary_spec(plan)) {
    runs.reserve(plan.size());
    for (std::size_t i = 0; i < plan.size(); ++i) runs.push_back(plan.run(i));
  }
  sweep::SweepPlan plan;
  const BoundarySpec& spec;
  std::vector<sweep::PlannedRun> runs;
};

namespace {

sweep::SweepSource source_of(std::shared_ptr<const OuterPoints> points, std::vector<Probe> probes) {
  sweep::SweepSource s = sweep::source_from_plan(points->plan);
  s.size = probes.size();
  s.trajectories = {};  // a search keeps none: `slung replay FILE RUN` gives any row's
  auto shared = std::make_shared<const std::vector<Probe>>(std::move(probes));
  s.scenario = [points, shared](std::size_t i) {
    const Probe& p = shared->at(i);
    return scenario_from_json(
        points->plan.with_values(points->runs.at(p.point), {{points->spec.axis, nlohmann::json(p.value)}}).scenario);
  };
  s.seed = [points, shared](std::size_t i) { return points->runs.at(shared->at(i).point).seed; };
  s.extra_params = [points, shared](std::size_t i) {
    nlohmann::json o = points->runs.at(shared->at(i).point).varied_object();
    o[points->spec.axis.path] = shared->at(i).value;
    return o;
  };
  s.varied.push_back(points->spec.axis.path);
  return s;
}

}  // namespace

sweep::SweepSource probe_source(const sweep::SweepPlan& plan, const std::vector<Probe>& probes) {
  return source_of(std::make_shared<const OuterPoints>(plan), probes);
}

std::string RoundSources::key(const std::vector<Probe>& probes) {
  std::string k(1, 'b');
  for (const Probe& p : probes) {
    const std::uint64_t point = p.point;
    const auto stage = static_cast<char>(p.stage);
    k.append(reinterpret_cast<const char*>(&point), sizeof point);
    k.append(reinterpret_cast<const char*>(&p.value), sizeof p.value);
    k.push_back(stage);
  }
  return k;
}

RoundSources::RoundSources(const sweep::SweepPlan& plan) : plan_(plan) {}

const sweep::SweepSource& RoundSources::operator()(const std::string& key) {
  if (key == key_ && !key_.empty()) return source_;
  constexpr std::size_t kProbeBytes = sizeof(std::uint64_t) + sizeof(double) + 1;
  if (key.empty() || key[0] != 'b' || (key.size() - 1) % kProbeBytes != 0)
    throw std::invalid_argument("not a boundary round's key");
  std::vector<Probe> probes((key.size() - 1) / kProbeBytes);
  for (std::size_t i = 0; i < probes.size(); ++i) {
    const char* at = key.data() + 1 + i * kProbeBytes;
    std::uint64_t point = 0;
    std::memcpy(&point, at, sizeof point);
    std::memcpy(&probes[i].value, at + sizeof point, sizeof(double));
    probes[i].point = point;
    probes[i].stage = at[sizeof point + sizeof(double)];
  }
  if (!points_) points_ = std::make_shared<const OuterPoints>(plan_);
  source_ = source_of(points_, std::move(probes));
  key_ = key;
  return source_;
}

BoundarySummary run_boundary(const sweep::SweepPlan& plan, const BoundaryOptions& opt) {
  const auto t_start = clock_type::now();
  const BoundarySpec* bp = boundary_spec(plan);
  if (!bp) throw std::logic_error("run_boundary: the spec has no boundary block");
  const BoundarySpec& b = *bp;
  std::ostream& log = opt.log ? *opt.log : std::cerr;
  auto points = std::make_shared<const OuterPoints>(plan);
  const sweep::SweepSource plan_src = sweep::source_from_plan(plan);
  const io::Columns cols = sweep::columns_for(plan_src.n_uav);

  BoundarySummary sum;
  sum.output = opt.output;
  sweep::RunnerOptions ro = opt;
  ro.progress = sweep::ProgressMode::none;  // a line per round instead
  sweep::JournaledRun engine(
      sweep::JournalIdentity{kJournalHashPrefix + plan.hash(), plan.hash(), max_runs(plan), plan_src.n_uav}, ro);
  if (engine.already_complete()) {
    sum.already_complete = true;
    return sum;
  }
  sum.threads = engine.threads();

  Search search(plan.size(), b.lo, b.hi, b.scan, b.tolerance);
  std::vector<Probe> all;  // every row's probe, in file order
  for (std::vector<Probe> probes = search.next(); !probes.empty(); probes = search.next()) {
    const auto t0 = clock_type::now();
    const sweep::SweepSource src = source_of(points, probes);
    sweep::Batch batch;
    batch.source = &src;
    batch.key = RoundSources::key(probes);
    batch.journal_base = batch.file_base = all.size();
    batch.trajectories = false;
    for (std::size_t i = 0; i < probes.size(); ++i) batch.runs.push_back(i);
    std::vector<bool> failed;
    failed.reserve(probes.size());
    const sweep::BatchResult r =
        engine.run(batch, [&](const io::ResultRow& row) { failed.push_back(b.fails.fails(row, cols)); });
    sum.resumed += r.resumed;
    if (!r.complete) {
      engine.keep_journal();
      if (!sweep::InterruptGuard::requested())
        throw std::runtime_error("the boundary search's round " + std::to_string(sum.rounds) + " ended short" +
                                 engine.kept_hint());
      sum.interrupted = true;
      sum.runs = all.size() + r.resumed + r.ran;
      sum.wall_seconds = std::chrono::duration<double>(clock_type::now() - t_start).count();
      log << "slung: interrupted in round " << sum.rounds << " after " << sum.runs << " runs, kept in "
          << engine.checkpoint() << '\n';
      if (!opt.resume_hint.empty()) log << "slung: finish the search with: " << opt.resume_hint << '\n';
      return sum;
    }
    search.tell(failed);
    all.insert(all.end(), probes.begin(), probes.end());
    std::size_t n_failed = 0;
    for (const bool f : failed) n_failed += f;
    log << "boundary: round " << sum.rounds << (sum.rounds == 0 ? " (scan)" : " (bisection)") << ": " << probes.size()
        << " runs, " << n_failed << " failed";
    if (r.ran == 0) log << " | from the checkpoint";
    else log << " | " << format_number(std::chrono::duration<double>(clock_type::now() - t0).count()) << " s";
    log << '\n' << std::flush;
    ++sum.rounds;
  }
  sum.points = search.results();
  sum.runs = all.size();
  sum.by_status = engine.by_status();
  for (const PointResult& p : sum.points) sum.nonmonotone += !p.monotone();

  // ---- the file: the rows (in already), /params, /boundary
  const sweep::SweepSource file_src = source_of(points, all);
  const auto [axis_units, axis_doc] = sweep::param_doc(b.axis.path);
  const std::size_t n = sum.points.size();
  std::vector<io::ExtraGroup> groups;
  io::ExtraGroup g{"boundary", {}, {}, {}};
  std::vector<double> last_ok, first_failed, edge, monotone, changes, runs;
  for (const PointResult& p : sum.points) {
    last_ok.push_back(p.last_ok);
    first_failed.push_back(p.first_failed);
    edge.push_back(std::isnan(p.last_ok) || std::isnan(p.first_failed) ? kNaN : 0.5 * (p.last_ok + p.first_failed));
    monotone.push_back(p.monotone());
    changes.push_back(double(p.changes));
    runs.push_back(double(p.runs));
  }
  const std::string at = " (" + b.axis.path + ")";
  g.datasets = {
      {"last_ok", last_ok, false, axis_units,
       "per outer point: the highest axis value below the lowest failure whose run held; NaN when the range's low end "
       "fails" + at},
      {"first_failed", first_failed, false, axis_units,
       "per outer point: the lowest axis value whose run failed; NaN when nothing in the range fails" + at},
      {"edge", edge, false, axis_units, "per outer point: (last_ok + first_failed) / 2, the lowest failure's edge" + at},
      {"monotone", monotone, true, "1",
       "per outer point: 1 when the scan changed at most once (ok to failed or failed to ok); 0: see /boundary/brackets"},
      {"changes", changes, true, "1", "per outer point: ok/failed changes between neighbouring scan values"},
      {"runs", runs, true, "1", "per outer point: the runs the search took"}};
  g.text = {{"axis", b.axis.path}, {"axis_units", axis_units}, {"fails", b.fails.text()}};
  g.numbers = {{"tolerance", b.tolerance},
               {"range_lo", b.lo},
               {"range_hi", b.hi},
               {"scan_points", double(b.scan)},
               {"scan_step", (b.hi - b.lo) / double(b.scan - 1)},
               {"n_points", double(n)},
               {"n_nonmonotone", double(sum.nonmonotone)},
               {"rounds", double(sum.rounds)},
               {"max_runs", double(max_runs(plan))},
               {"dense_grid_runs", double(n) * (std::floor((b.hi - b.lo) / b.tolerance) + 1)}};
  groups.push_back(g);
  io::ExtraGroup go{"boundary/outer", {}, {}, {}};
  for (const std::string& path : plan.varied_paths()) {
    if (path.rfind('_', 0) == 0) continue;  // design bookkeeping, not a parameter
    std::vector<double> v;
    bool numeric = true;
    for (const sweep::PlannedRun& r : points->runs) {
      for (const auto& [p, value] : r.varied)
        if (p == path) {
          numeric = numeric && value.is_number();
          v.push_back(value.is_number() ? value.get<double>() : kNaN);
        }
    }
    if (!numeric || v.size() != n) continue;  // a vector or choice value: see /params of the point's rows
    const auto [units, doc] = sweep::param_doc(path);
    go.datasets.push_back({path, v, false, units, "per outer point: " + doc});
  }
  groups.push_back(go);
  io::ExtraGroup gb{"boundary/brackets", {}, {}, {}};
  std::vector<double> bp_point, bp_lo, bp_hi, bp_dir;
  for (std::size_t p = 0; p < n; ++p)
    for (const Bracket& k : sum.points[p].brackets) {
      bp_point.push_back(double(p));
      bp_lo.push_back(k.lo);
      bp_hi.push_back(k.hi);
      bp_dir.push_back(k.direction);
    }
  gb.datasets = {{"point", bp_point, true, "1", "the outer point of each bracket (index into /boundary datasets)"},
                 {"lo", bp_lo, false, axis_units, "the bracket's low end after bisection" + at},
                 {"hi", bp_hi, false, axis_units, "the bracket's high end after bisection" + at},
                 {"direction", bp_dir, true, "1", "+1: ok at lo, failed at hi; -1: failed at lo, ok at hi"}};
  groups.push_back(gb);
  io::ExtraGroup gr{"boundary/rows", {}, {}, {}};
  std::vector<double> r_point, r_stage, r_value;
  for (const Probe& p : all) {
    r_point.push_back(double(p.point));
    r_stage.push_back(p.stage);
    r_value.push_back(p.value);
  }
  gr.datasets = {{"point", r_point, true, "1", "the outer point of each row (a run index of the spec's other designs)"},
                 {"stage", r_stage, true, "1", "0: the scan, 1: a bisection step"},
                 {"value", r_value, false, axis_units, "the axis value of each row" + at}};
  groups.push_back(gr);
  engine.finish(sweep::base_file_info(file_src), [&](std::size_t i) { return sweep::run_params(file_src, i); }, {},
                sweep::param_doc, groups);
  sum.wall_seconds = std::chrono::duration<double>(clock_type::now() - t_start).count();
  return sum;
}

namespace {

// The rows of a boundary file, from /boundary/rows.
std::optional<sweep::SweepSource> boundary_file_source(const sweep::SweepPlan& plan, const io::ResultsReader& reader) {
  if (!boundary_spec(plan)) return std::nullopt;
  const std::vector<double> point = reader.numeric_column("/boundary/rows/point");
  const std::vector<double> stage = reader.numeric_column("/boundary/rows/stage");
  const std::vector<double> value = reader.numeric_column("/boundary/rows/value");
  if (point.size() != value.size() || stage.size() != value.size())
    throw std::runtime_error(reader.path() + ": /boundary/rows: point, stage and value differ in length");
  std::vector<Probe> probes;
  for (std::size_t i = 0; i < point.size(); ++i) {
    if (!(point[i] >= 0 && point[i] < double(plan.size())))
      throw std::runtime_error(reader.path() + ": /boundary/rows/point names a point the spec does not have");
    probes.push_back({static_cast<std::size_t>(point[i]), value[i], static_cast<int>(stage[i])});
  }
  return probe_source(plan, probes);
}

const bool registered = [] {
  sweep::register_file_source(boundary_file_source);
  return true;
}();

}  // namespace

void print_summary(std::ostream& os, const sweep::SweepPlan& plan, const BoundarySummary& s) {
  (void)registered;
  const BoundarySpec& b = *boundary_spec(plan);
  const double dense = double(s.points.size()) * (std::floor((b.hi - b.lo) / b.tolerance) + 1);
  os << "slung: boundary of " << b.axis.path << " in [" << format_number(b.lo) << ", " << format_number(b.hi) << "] to "
     << format_number(b.tolerance) << " at " << s.points.size() << " point" << (s.points.size() == 1 ? "" : "s") << ": "
     << s.runs << " runs in " << s.rounds << " rounds";
  if (s.resumed) os << " (" << s.resumed << " from the checkpoint)";
  os << ", " << format_number(s.wall_seconds) << " s, " << s.threads << " threads (a grid of that resolution: "
     << format_number(dense) << " runs)\n  fails: " << b.fails.text() << "; scan step " << format_number((b.hi - b.lo) / double(b.scan - 1))
     << " (changes closer than that are not seen)\n";
  const std::vector<std::string> outer = plan.varied_paths();
  const std::size_t shown = std::min<std::size_t>(s.points.size(), 20);
  for (std::size_t p = 0; p < shown; ++p) {
    const PointResult& r = s.points[p];
    os << "  point " << p;
    const sweep::PlannedRun run = plan.run(p);
    for (const auto& [path, value] : run.varied)
      if (path.rfind('_', 0) != 0) os << " " << path << "=" << (value.is_number() ? format_number(value.get<double>()) : value.dump());
    os << ": ";
    if (std::isnan(r.first_failed)) os << "no failure in range";
    else if (std::isnan(r.last_ok)) os << "fails from the range's low end " << format_number(b.lo);
    else os << "ok at " << format_number(r.last_ok) << ", failed at " << format_number(r.first_failed);
    if (!r.monotone()) {
      os << "; NOT MONOTONE, " << r.changes << " changes:";
      for (const Bracket& k : r.brackets)
        os << " [" << format_number(k.lo) << ", " << format_number(k.hi) << "]" << (k.direction > 0 ? "↑" : "↓");
    }
    os << " (" << r.runs << " runs)\n";
  }
  if (shown < s.points.size()) os << "  ... " << s.points.size() - shown << " more points in the file\n";
  if (s.nonmonotone)
    os << "  " << s.nonmonotone << " of " << s.points.size()
       << " points are not monotone along the axis: every bracket is in /boundary/brackets\n";
  os << "  output: " << s.output << "\n  look at it:\n    slung info " << s.output << "\n    slung report " << s.output
     << " -o report/\n";
}

bool print_boundary_file(std::ostream& os, const io::ResultsReader& reader) {
  const io::ResultsReader::GroupAttributes g = reader.group_attributes("/boundary");
  if (!g.exists) return false;
  const auto num = [&](const std::string& k) {
    const auto it = g.numbers.find(k);
    return it == g.numbers.end() ? kNaN : it->second;
  };
  const auto text = [&](const std::string& k) {
    const auto it = g.text.find(k);
    return it == g.text.end() ? std::string() : it->second;
  };
  const std::vector<double> last_ok = reader.numeric_column("/boundary/last_ok");
  const std::vector<double> first_failed = reader.numeric_column("/boundary/first_failed");
  const std::vector<double> monotone = reader.numeric_column("/boundary/monotone");
  os << "boundary: " << text("axis") << " in [" << format_number(num("range_lo")) << ", " << format_number(num("range_hi")) << "] "
     << text("axis_units") << " to " << format_number(num("tolerance")) << ", scan step " << format_number(num("scan_step"))
     << "; fails: " << text("fails") << "\n  " << format_number(num("n_points")) << " points, "
     << format_number(num("n_nonmonotone")) << " not monotone; " << reader.info().n_runs << " runs (a grid of that resolution: "
     << format_number(num("dense_grid_runs")) << ")\n";
  for (std::size_t p = 0; p < last_ok.size() && p < 10; ++p)
    os << "  point " << p << ": last ok " << format_number(last_ok[p]) << ", first failed " << format_number(first_failed[p])
       << (p < monotone.size() && monotone[p] == 0.0 ? " (not monotone)" : "") << '\n';
  if (last_ok.size() > 10) os << "  ... " << last_ok.size() - 10 << " more in /boundary\n";
  return true;
}

}  // namespace slung::boundary
