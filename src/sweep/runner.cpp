// The parallel sweep runner (runner.hpp; docs/DECISIONS.md "Runner and HDF5").
#include <slung/sweep/runner.hpp>

#include <slung/scenario_schema.hpp>
#include <slung/sweep/executor.hpp>
#include <slung/sweep/journaled_run.hpp>
#include <slung/sweep/statistics.hpp>
#include <slung/version.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <limits>
#include <sstream>

namespace slung::sweep {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// SIGINT/SIGTERM/SIGHUP: stop launching runs; a second signal kills at once
// (the journal survives that too).
std::atomic<int> g_signal{0};

extern "C" void on_signal(int sig) {
  if (g_signal.exchange(sig) != 0) {
    std::signal(sig, SIG_DFL);
    std::raise(sig);
  }
}

bool failed(RunStatus s) { return s != RunStatus::ok && s != RunStatus::not_run; }

}  // namespace

std::pair<std::string, std::string> param_doc(const std::string& path) {
  if (const ParamInfo* p = find_parameter(path)) return {p->unit, p->description};
  if (path.rfind("_saltelli.", 0) == 0) return {"", "Saltelli design bookkeeping (see FILE_FORMAT.md)"};
  if (path.rfind("_morris.", 0) == 0) return {"", "Morris design bookkeeping (see FILE_FORMAT.md)"};
  return {"", ""};
}

InterruptGuard::InterruptGuard() {
  g_signal = 0;
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, &old_int_);
  sigaction(SIGTERM, &sa, &old_term_);
  sigaction(SIGHUP, &sa, &old_hup_);  // a closed terminal or ssh session: as SIGTERM
}

InterruptGuard::~InterruptGuard() {
  sigaction(SIGINT, &old_int_, nullptr);
  sigaction(SIGTERM, &old_term_, nullptr);
  sigaction(SIGHUP, &old_hup_, nullptr);
}

bool InterruptGuard::requested() { return g_signal.load() != 0; }

std::string Shard::text() const { return std::to_string(index + 1) + "/" + std::to_string(count); }

Shard parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  std::size_t k = 0, n = 0;
  try {
    if (slash == std::string::npos) throw std::invalid_argument("no slash");
    std::size_t used = 0;
    k = std::stoul(text.substr(0, slash), &used);
    if (used != slash) throw std::invalid_argument("junk");
    const std::string rest = text.substr(slash + 1);
    n = std::stoul(rest, &used);
    if (used != rest.size()) throw std::invalid_argument("junk");
  } catch (const std::exception&) {
    throw InputError("--shard", "expected K/N with 1 <= K <= N (e.g. 2/8), got `" + text + "`");
  }
  if (n < 1 || k < 1 || k > n)
    throw InputError("--shard", "expected K/N with 1 <= K <= N (e.g. 2/8), got `" + text + "`");
  return Shard{k - 1, n};
}

namespace {

/// SweepSource::extra_params into a resolved scenario's JSON.
void merge_extra_params(nlohmann::json& resolved, const nlohmann::json& extra) {
  for (const auto& [path, value] : extra.items()) {
    if (io::is_design_bookkeeping(path)) {
      resolved[path] = value;
      continue;
    }
    std::string pointer = "/" + path;
    std::replace(pointer.begin(), pointer.end(), '.', '/');
    try {
      const nlohmann::json::json_pointer ptr(pointer);
      if (!resolved.contains(ptr) || resolved.at(ptr).is_null()) resolved[ptr] = value;
    } catch (const nlohmann::json::exception&) {
      // a path through an array element the resolved scenario lacks: nothing to add
    }
  }
}

}  // namespace

nlohmann::json run_params(const SweepSource& source, std::size_t run) {
  nlohmann::json j;
  try {
    j = scenario_to_json(source.scenario(run));
  } catch (const std::exception&) {
    j = nlohmann::json::object();  // an invalid run: no parameters to show
  }
  if (source.extra_params) merge_extra_params(j, source.extra_params(run));
  return j;
}

nlohmann::json run_params(const SweepSource& source, std::size_t run, const Scenario& scenario) {
  nlohmann::json j = scenario_to_json(scenario);
  if (source.extra_params) merge_extra_params(j, source.extra_params(run));
  return j;
}

SweepSource source_from_plan(const SweepPlan& plan) {
  SweepSource s;
  s.size = plan.size();
  s.scenario = [plan](std::size_t i) { return plan.scenario(i); };
  s.seed = [plan](std::size_t i) { return plan.run(i).seed; };
  s.extra_params = [plan](std::size_t i) { return plan.run(i).varied_object(); };
  s.spec_text = plan.canonical_text();
  s.spec_hash = plan.hash();
  s.spec_name = plan.name();
  s.varied = plan.varied_paths();
  s.trajectories = plan.output().trajectories;
  for (const std::string& p : s.varied)
    if (p == "n_uav" || p.rfind("n_uav.", 0) == 0)
      throw InputError(p, "n_uav cannot be varied within one sweep (the metric columns depend on it); "
                          "run one sweep per team size");
  s.n_uav = s.size > 0 ? plan.scenario(0).n_uav : 0;
  return s;
}

io::Columns columns_for(int n_uav) { return io::Columns{metric_columns(n_uav), uub_columns()}; }

io::FileInfo base_file_info(const SweepSource& src) {
  io::FileInfo fi;
  fi.tool_version = kVersion;
  fi.git_sha = kGitSha;
  fi.spec = src.spec_text;
  fi.spec_hash = src.spec_hash;
  fi.spec_name = src.spec_name;
  fi.n_runs_total = src.size;
  fi.n_uav = src.n_uav;
  fi.varied_params = src.varied;
  return fi;
}

// A run whose scenario or simulation threw: a row of status invalid, NaN metrics.
OneRun invalid_run(const SweepSource& src, std::size_t run, std::uint64_t seed, const std::string& message) {
  const io::Columns cols = columns_for(src.n_uav);
  OneRun o;
  o.row.run = run;
  o.row.seed = seed;
  o.row.status = RunStatus::invalid;
  o.row.message = message;
  o.row.t_fail = kNaN;
  o.row.metrics.assign(cols.metrics.size(), kNaN);
  o.row.uub.assign(cols.uub.size(), kNaN);
  o.has_trajectory = false;
  return o;
}

OneRun run_one(const SweepSource& src, std::size_t run, const RunFunction& fn, bool force_trajectory,
               int every_override) {
  OneRun o;
  const std::uint64_t seed = src.seed ? src.seed(run) : 0;
  const int every = every_override > 0 ? every_override : std::max(1, src.trajectories.every);
  try {
    const Scenario sc = src.scenario(run);
    bool keep = force_trajectory || src.trajectories.keeps(run, false);
    RunResult r = fn ? fn(sc, RunOptions{keep, every, {}}) : simulate(sc, RunOptions{keep, every, {}});
    if (!keep && src.trajectories.keeps(run, failed(r.status))) {
      // "failed" selections: the run is deterministic, so rerunning it with
      // the recorder gives this run's trajectory without recording every run.
      RunResult again = fn ? fn(sc, RunOptions{true, every, {}}) : simulate(sc, RunOptions{true, every, {}});
      r.trajectory = std::move(again.trajectory);
      keep = true;
    }
    o.row = io::make_row(run, seed, r);
    o.has_trajectory = keep;
    if (keep) o.trajectory = std::move(r.trajectory);
  } catch (const std::exception& e) {
    o = invalid_run(src, run, seed, e.what());
  } catch (...) {
    o = invalid_run(src, run, seed, "unknown error");
  }
  return o;
}

void check_threads(int threads) {
  if (threads < 0) throw InputError("-j", "must be >= 1 (omit it, or 0, for one per core), got " + std::to_string(threads));
  if (threads > kMaxThreads)
    throw InputError("-j", std::to_string(threads) + " threads: at most " + std::to_string(kMaxThreads) +
                               " (omit it, or 0, for one per core)");
}

SweepSummary run_sweep(const SweepSource& src, const RunnerOptions& opt) {
  const auto t_start = std::chrono::steady_clock::now();
  std::ostream& log = opt.log ? *opt.log : std::cerr;
  const Shard shard = opt.shard;
  SweepSummary sum;
  sum.output = opt.output;
  sum.by_status.assign(all_statuses().size(), 0);
  sum.total = src.size > shard.index ? (src.size - shard.index + shard.count - 1) / shard.count : 0;

  JournaledRun engine(JournalIdentity{src.spec_hash, src.spec_hash, src.size, src.n_uav}, opt);
  if (engine.already_complete()) {
    sum.already_complete = true;
    sum.done = sum.resumed = sum.total;
    return sum;
  }
  // The runs of this shard, in order: one batch, journaled and stored under their own index.
  Batch batch;
  batch.source = &src;
  batch.progress = true;
  for (std::size_t k = 0; k < sum.total; ++k) batch.runs.push_back(shard.index + k * shard.count);
  sum.threads = engine.threads();
  sum.ranks = engine.ranks();
  const BatchResult r = engine.run(batch);
  sum.resumed = r.resumed;
  sum.done = r.resumed + r.ran;
  sum.by_status = engine.by_status();
  sum.peak_window_rows = engine.peak_window_rows();
  sum.journal_cpu_seconds = engine.journal_cpu_seconds();
  sum.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  if (!r.complete) {
    engine.keep_journal();
    if (!InterruptGuard::requested())
      throw std::runtime_error("the sweep ended with " + std::to_string(sum.total - sum.done) + " of " +
                               std::to_string(sum.total) + " runs not done" + engine.kept_hint());
    sum.interrupted = true;
    log << "slung: interrupted: " << sum.done << " of " << sum.total << " runs done, kept in " << engine.checkpoint()
        << '\n';
    if (!opt.resume_hint.empty()) log << "slung: finish the sweep with: " << opt.resume_hint << '\n';
    return sum;
  }
  engine.finish(base_file_info(src), [&](std::size_t row) { return run_params(src, batch.runs[row]); }, {},
                opt.param_docs ? opt.param_docs : io::ParamDocs(param_doc));
  sum.hdf5_cpu_seconds = engine.hdf5_cpu_seconds();
  sum.write_seconds = engine.write_seconds();
  sum.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return sum;
}

void LocalExecutor::execute(const std::vector<std::size_t>& todo, const ExecutionContext& ctx,
                            const Deliver& deliver) {
  const long n_todo = static_cast<long>(todo.size());
#pragma omp parallel for schedule(dynamic, 1) num_threads(ctx.threads)
  for (long k = 0; k < n_todo; ++k) {
    if (ctx.stop_requested && ctx.stop_requested()) continue;  // stop launching runs
    deliver(run_one(*ctx.source, todo[static_cast<std::size_t>(k)], *ctx.run));
  }
}

void print_summary(std::ostream& os, const SweepSummary& s, const std::string& python) {
  const std::size_t ran = s.done - s.resumed;
  std::ostringstream line;
  line << "slung: " << s.done << " runs";
  if (s.resumed) line << " (" << s.resumed << " resumed)";
  char rate[64];
  std::snprintf(rate, sizeof rate, " in %.1f s (%.1f runs/s, %d threads):", s.wall_seconds,
                s.wall_seconds > 0 ? double(ran) / s.wall_seconds : 0.0, s.threads);
  line << rate;
  const auto& st = all_statuses();
  bool any = false;
  for (std::size_t k = 0; k < st.size() && k < s.by_status.size(); ++k)
    if (s.by_status[k]) {
      line << (any ? ", " : " ") << to_string(st[k]) << ' ' << s.by_status[k];
      any = true;
    }
  os << line.str() << '\n';
  std::size_t failed = 0;
  for (std::size_t k = 0; k < st.size() && k < s.by_status.size(); ++k)
    if (st[k] != RunStatus::ok) failed += s.by_status[k];
  if (s.done > 0)
    os << "  failure rate (status not ok): " << failed << " of " << s.done << " = "
       << stats::rate_text(failed, s.done) << " (95% Clopper-Pearson interval)\n";
  char w[96];
  std::snprintf(w, sizeof w, "  (%.1f s running, %.1f s writing the file)\n", s.wall_seconds - s.write_seconds, s.write_seconds);
  os << w;
  os << "  output: " << s.output << '\n'
     << "  look at it:\n"
     << "    slung info " << s.output << '\n'
     << "    slung report " << s.output << " -o report/\n";
  if (!python.empty())
    os << "    " << python << " -c \"import h5py, pandas; f = h5py.File('" << s.output
       << "'); print(pandas.DataFrame({k: f['metrics'][k][:] for k in f['metrics']}).describe().T)\"\n";
}

}  // namespace slung::sweep
