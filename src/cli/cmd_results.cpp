// slung run / replay / info / merge: sweeps and their results files.
#include "cli.hpp"
#include <slung/default_spec.hpp>
#include <slung/io/results.hpp>
#include <slung/scenario.hpp>
#include <slung/sweep/checkpoint.hpp>
#ifdef SLUNG_HAVE_MPI
#include <slung/sweep/mpi.hpp>
#endif
#include <slung/sweep/runner.hpp>
#include <slung/sweep/spec.hpp>
#include <slung/sweep/statistics.hpp>
#include <slung/subset/subset.hpp>
#include <slung/tune/tune.hpp>
#include <slung/boundary/boundary.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <regex>
#include <sstream>

namespace slung::cli {

namespace {

namespace fs = std::filesystem;

constexpr const char* kDefaultSpecFile = "sweeps/default.json";  // the text compiled in as kDefaultSpec

// ------------------------------------------------------------------ run
struct RunOpts {
  std::string spec, output, shard, junit;
  int threads = 0;
  bool resume = false, overwrite = false, dry_run = false, quiet = false, force = false;
};

std::string shard_file(const std::string& file, const sweep::Shard& sh) {
  if (sh.count == 1) return file;
  const fs::path p(file);
  return (p.parent_path() / (p.stem().string() + ".shard-" + std::to_string(sh.index + 1) + "-of-" +
                             std::to_string(sh.count) + p.extension().string()))
      .string();
}

// What every rank of a run needs: the plan, its source and the runner's options.
struct PreparedRun {
  sweep::SweepPlan plan;
  sweep::SweepSource src;
  sweep::RunnerOptions ro;
};

// Reads and validates the spec (InputError -> exit 2) and, for --dry-run,
// prints what would run and returns nothing. `speak`: print at all (MPI: rank 0 only).
std::optional<PreparedRun> prepare_run(const RunOpts& o, bool speak) {
  sweep::check_threads(o.threads);
  const sweep::Shard shard = o.shard.empty() ? sweep::Shard{} : sweep::parse_shard(o.shard);
  const bool embedded = o.spec.empty();
  const std::string spec_name = embedded ? std::string(kDefaultSpecFile) + " (embedded)" : o.spec;
  const sweep::SweepPlan plan = embedded ? sweep::SweepPlan::from_json(nlohmann::json::parse(kDefaultSpec), spec_name)
                                  : sweep::SweepPlan::from_file(o.spec);
  if (embedded && !o.quiet && speak)
    std::fprintf(stderr, "slung: no spec given: running the default sweep (%s, %zu runs)\n", spec_name.c_str(),
                 plan.size());
  plan.validate_all(o.force);
  const boundary::BoundarySpec* search = boundary::boundary_spec(plan);
  if (search && shard.count > 1)
    throw InputError("--shard", spec_name + ": a boundary search chooses each round's runs from the last round's: it "
                                "cannot be split into shards; spread it over MPI ranks (mpirun/srun) instead",
                     InputError::Verbatim{});
  if (search && tune::tune_spec(plan))
    throw InputError("boundary", spec_name + ": `boundary` and `tune` in one spec: a search inside a tuning is not "
                                 "supported; tune first, then search the boundary of the tuned gains",
                     InputError::Verbatim{});
  if (!o.junit.empty()) {  // refused now, not after the sweep
    const bool existed = fs::exists(o.junit);
    if (!std::ofstream(o.junit, std::ios::app))
      throw InputError("--junit", o.junit + ": cannot write the JUnit report", InputError::Verbatim{});
    if (!existed) fs::remove(o.junit);
  }
  const sweep::SweepSource src = sweep::source_from_plan(plan);
  const std::string output = sweep::output_file(o.output.empty() ? shard_file(plan.output().file, shard) : o.output,
                                               shard_file(plan.name() + ".h5", shard));
  std::size_t mine = 0;
  for (std::size_t i = 0; i < src.size; ++i) mine += shard.contains(i);

  if (o.dry_run) {
    if (!speak) return std::nullopt;
    std::printf("spec %s (%s), hash %s\n", plan.name().c_str(), spec_name.c_str(), plan.hash().c_str());
    if (search)
      std::printf("boundary search of %s in [%g, %g] to %g: at most %zu runs (%zu points x (a scan of %zu + up to %zu "
                  "x %zu bisection steps)); the first runs below are the points, each scanned along the axis\n",
                  search->axis.path.c_str(), search->lo, search->hi, search->tolerance, boundary::max_runs(plan),
                  src.size, search->scan, search->scan - 1, search->bisection_steps());
    std::printf("%s: %zu", search ? "points" : "runs", src.size);
    if (shard.count > 1) std::printf(" (shard %s: %zu of them)", shard.text().c_str(), mine);
    std::printf(", n_uav %d, all valid\n", src.n_uav);
    std::printf("varied: ");
    for (std::size_t k = 0; k < src.varied.size(); ++k) std::printf("%s%s", k ? ", " : "", src.varied[k].c_str());
    std::printf("%s\n", src.varied.empty() ? "(nothing: one run of the base scenario)" : "");
    std::printf("output: %s%s\n", output.c_str(),
                fs::exists(output) ? " (exists: needs --overwrite or --resume)"
                : sweep::checkpoint_exists(sweep::checkpoint_path(output)) ? " (an unfinished checkpoint exists: --resume)"
                                                              : "");
    std::size_t ntraj = 0;
    for (std::size_t i = 0; i < src.size; ++i) ntraj += shard.contains(i) && src.trajectories.keeps(i, false);
    std::printf("trajectories kept: %zu%s, every %d sample(s)\n", ntraj,
                src.trajectories.kind == sweep::TrajectorySelection::Kind::failed ? " (plus every failed run)" : "",
                std::max(1, src.trajectories.every));
    std::printf("first runs:\n");
    std::size_t shown = 0;
    for (std::size_t i = 0; i < src.size && shown < 5; ++i) {
      if (!shard.contains(i)) continue;
      const sweep::PlannedRun pr = plan.run(i);
      std::printf("  %zu:", i);
      for (const auto& [path, value] : pr.varied) std::printf(" %s=%s", path.c_str(), value.dump().c_str());
      std::printf("\n");
      ++shown;
    }
    std::printf("(dry run: nothing was run; `slung expand %s` lists every run)\n",
                embedded ? kDefaultSpecFile : o.spec.c_str());
    return std::nullopt;
  }

  sweep::RunnerOptions ro;
  ro.output = output;
  ro.threads = o.threads;
  ro.resume = o.resume;
  ro.overwrite = o.overwrite;
  ro.shard = shard;
  ro.progress = o.quiet ? sweep::ProgressMode::none : sweep::ProgressMode::automatic;
  std::ostringstream hint;
  hint << "slung run " << o.spec << (embedded ? "" : " ") << "--resume";
  if (!o.output.empty()) hint << " -o " << o.output;
  if (!o.shard.empty()) hint << " --shard " << o.shard;
  if (o.force) hint << " --force";
  ro.resume_hint = hint.str();
  return PreparedRun{plan, src, ro};
}

// The summary and the exit code of a finished run_sweep.
int report_run(const RunOpts& o, const PreparedRun& p, const sweep::SweepSummary& s) {
  if (s.interrupted) return 130;
  if (!s.already_complete && !o.quiet) sweep::print_summary(std::cerr, s, find_python({"h5py", "pandas"}));
  // From the finished file, as `slung check` does, also on a finished file
  // (--resume); a shard holds only some runs: no expectations there.
  const bool shard = p.ro.shard.count > 1;
  if (shard && !p.plan.expectations().empty())
    std::fprintf(stderr, "slung: expectations are not checked on a shard: `slung check` the merged file\n");
  if (p.plan.expectations().empty() && o.junit.empty() && !p.plan.fail_on_failed_runs()) return 0;
  return file_verdict(p.plan, io::ResultsReader(p.ro.output), o.junit, !shard || p.plan.expectations().empty());
}

}  // namespace

#ifdef SLUNG_HAVE_MPI
int run_over_mpi(const std::function<bool(bool root)>& prepare, const std::function<int(sweep::Executor*)>& lead,
                 const std::function<int(const sweep::mpi::Session&)>& serve) {
  sweep::mpi::Session mpi;
  const bool root = mpi.rank() == 0;
  bool go = false;
  std::exception_ptr error;
  int code = 0;
  try {
    go = prepare(root);
  } catch (const InputError&) {
    error = std::current_exception();
    code = 2;
  } catch (const std::exception&) {
    error = std::current_exception();
    code = 1;
  }
  const std::vector<int> codes = mpi.allgather(code);
  if (const int worst = *std::max_element(codes.begin(), codes.end()); worst != 0) {
    if (code != 0 && (root || codes[0] == 0)) std::rethrow_exception(error);  // one message, not one per rank
    return worst;
  }
  if (!go) return 0;
  if (mpi.size() == 1) return lead(nullptr);
  if (!root) return serve(mpi);
  sweep::mpi::MpiExecutor executor(mpi);
  int rc = 1;
  try {
    rc = lead(&executor);
  } catch (const InputError&) {
    executor.release(2);  // a refusal before any run (output exists, ...): the workers must not wait
    throw;
  } catch (...) {
    executor.release(1);
    throw;
  }
  executor.release(rc);
  return rc;
}

#endif

namespace {

// A spec with a `boundary` block: the search (boundary.hpp) instead of one batch of the plan's runs.
int lead_boundary(const RunOpts& o, const PreparedRun& p, sweep::Executor* executor) {
  boundary::BoundaryOptions bo = p.ro;
  bo.executor = executor;
  std::ostringstream quiet;
  if (o.quiet) bo.log = &quiet;
  const boundary::BoundarySummary s = boundary::run_boundary(p.plan, bo);
  if (s.interrupted) return 130;
  if (!s.already_complete && !o.quiet) boundary::print_summary(std::cerr, p.plan, s);
  if (p.plan.expectations().empty() && o.junit.empty()) return 0;
  return file_verdict(p.plan, io::ResultsReader(p.ro.output), o.junit, true);
}

#ifdef SLUNG_HAVE_MPI
int cmd_run_mpi(const RunOpts& o) {
  std::optional<PreparedRun> p;
  return run_over_mpi(
      [&](bool root) {
        p = prepare_run(o, root);
        return p.has_value();  // not for --dry-run
      },
      [&](sweep::Executor* executor) {
        if (boundary::boundary_spec(p->plan)) return lead_boundary(o, *p, executor);
        p->ro.executor = executor;
        return report_run(o, *p, sweep::run_sweep(p->src, p->ro));
      },
      [&](const sweep::mpi::Session& mpi) {
        if (boundary::boundary_spec(p->plan)) {
          boundary::RoundSources rounds(p->plan);
          return sweep::mpi::serve(
              mpi, [&rounds](const std::string& key) -> const sweep::SweepSource& { return rounds(key); }, {},
              o.threads);
        }
        return sweep::mpi::serve(mpi, p->src, {}, o.threads);
      });
}
#endif

// A spec with a `subset` block: the subset simulation instead of the design's
// rows (subset/subset.hpp); under mpirun/srun rank 0 drives it and every rank
// runs each batch (keyed sources, as `slung tune`). Nothing for any other spec.
struct PreparedSubset {
  sweep::SweepPlan plan;
  subset::SubsetOptions so;
  std::ostringstream quiet_log;
};

// Every rank reads and checks the spec; nothing (exit 0) for --dry-run, printed when `speak`.
std::unique_ptr<PreparedSubset> prepare_subset(const RunOpts& o, sweep::SweepPlan plan, bool speak) {
  if (tune::tune_spec(plan))
    throw InputError("tune", o.spec + ": a spec has a `subset` block or a `tune` block, not both",
                     InputError::Verbatim{});
  if (boundary::boundary_spec(plan))
    throw InputError("boundary", o.spec + ": a spec has a `subset` block or a `boundary` block, not both: a boundary "
                                          "search runs at the points of a design, a subset simulation draws its own",
                     InputError::Verbatim{});
  if (!o.shard.empty())
    throw InputError("--shard", o.spec + ": a subset simulation chooses each level's runs from the last: it cannot "
                                          "be sharded", InputError::Verbatim{});
  if (!o.junit.empty())
    throw InputError("--junit", o.spec + ": a subset simulation has no expectations to report",
                     InputError::Verbatim{});
  sweep::check_threads(o.threads);
  plan.validate_all(o.force);  // the design's rows: every distribution's range makes valid scenarios there
  auto p = std::make_unique<PreparedSubset>(PreparedSubset{std::move(plan), {}, {}});
  subset::SubsetOptions& so = p->so;
  so.output = sweep::output_file(o.output.empty() ? p->plan.output().file : o.output, p->plan.name() + ".h5");
  if (o.dry_run) {
    if (speak)
      std::printf("spec %s (%s), hash %s\n%s\noutput: %s%s\n(dry run: nothing was run)\n", p->plan.name().c_str(),
                  o.spec.c_str(), p->plan.hash().c_str(), subset::describe(p->plan).c_str(), so.output.c_str(),
                  fs::exists(so.output) ? " (exists: needs --overwrite or --resume)" : "");
    return nullptr;
  }
  so.threads = o.threads;
  so.resume = o.resume;
  so.overwrite = o.overwrite;
  if (o.quiet) so.log = &p->quiet_log;
  std::ostringstream hint;
  hint << "slung run " << o.spec << " --resume";
  if (!o.output.empty()) hint << " -o " << o.output;
  so.resume_hint = hint.str();
  return p;
}

int lead_subset(const RunOpts& o, PreparedSubset& p, sweep::Executor* executor) {
  p.so.executor = executor;
  const subset::SubsetSummary s = subset::run_subset(p.plan, p.so);
  if (s.interrupted) return 130;
  if (!s.already_complete && !o.quiet) subset::print_summary(std::cerr, p.plan, s);
  return 0;
}

std::optional<int> run_subset(const RunOpts& o) {
  if (o.spec.empty()) return std::nullopt;
  std::optional<sweep::SweepPlan> read;
  try {
    read = sweep::SweepPlan::from_file(o.spec);
  } catch (const InputError&) {
    return std::nullopt;  // the sweep's path refuses it in the same words, once under MPI
  }
  if (!subset::subset_spec(*read)) return std::nullopt;
  sweep::SweepPlan plan = std::move(*read);
#ifdef SLUNG_HAVE_MPI
  if (sweep::mpi::launched()) {
    std::unique_ptr<PreparedSubset> p;
    return run_over_mpi(
        [&](bool root) {
          p = prepare_subset(o, plan, root);
          return p != nullptr;
        },
        [&](sweep::Executor* executor) { return lead_subset(o, *p, executor); },
        [&](const sweep::mpi::Session& mpi) {
          subset::BatchSources sources(p->plan);
          return sweep::mpi::serve(
              mpi, [&sources](const std::string& key) -> const sweep::SweepSource& { return sources(key); }, {},
              o.threads);
        });
  }
#else
  refuse_parallel_launch("this slung was built without MPI: each task would run the whole simulation into the same "
                         "file; rebuild with libopenmpi-dev installed, or run one task with -j");
#endif
  const std::unique_ptr<PreparedSubset> p = prepare_subset(o, std::move(plan), true);
  return p ? lead_subset(o, *p, nullptr) : 0;
}

int cmd_run(const RunOpts& o) {
  if (const std::optional<int> rc = run_subset(o)) return *rc;
#ifdef SLUNG_HAVE_MPI
  if (sweep::mpi::launched()) return cmd_run_mpi(o);
#else
  refuse_parallel_launch("this slung was built without MPI: each task would run the whole sweep into the same "
                         "file; rebuild with libopenmpi-dev installed, or run one task");
#endif
  const std::optional<PreparedRun> p = prepare_run(o, true);
  if (p && boundary::boundary_spec(p->plan)) return lead_boundary(o, *p, nullptr);
  return p ? report_run(o, *p, sweep::run_sweep(p->src, p->ro)) : 0;
}

// --------------------------------------------------------------- replay
struct ReplayOpts {
  std::string file, output = "run.h5";
  std::size_t run = 0;
  int every = 1;
  bool overwrite = false;
};

int cmd_replay(const ReplayOpts& opts) {
  ReplayOpts o = opts;
  if (o.every < 1) throw InputError("--every", "must be >= 1");
  o.output = sweep::output_file(o.output, fs::path(o.file).stem().string() + ".run-" + std::to_string(o.run) + ".h5");
  std::error_code ec;
  if (fs::equivalent(o.file, o.output, ec)) throw InputError("--output", "the output is the input file");
  const sweep::OutputLock lock = sweep::lock_and_prepare_output(o.output, o.overwrite);  // until the file is written
  const sweep::ReplayResult r = sweep::replay_run(o.file, o.run, o.every);
  sweep::write_single_run(o.output, r.source, r.run, o.file);
  std::printf("run %zu of %s: status %s", o.run, o.file.c_str(), to_string(r.run.row.status));
  if (!std::isnan(r.run.row.t_fail)) std::printf(" at t = %.3f s", r.run.row.t_fail);
  std::printf("\nwrote %s (run %zu of %s, trajectory under /trajectories/%zu; figures: slung plot %s -o figures/)\n",
              o.output.c_str(), o.run, o.file.c_str(), o.run, o.output.c_str());
  if (r.identical) {
    std::printf("metrics identical to the stored row: yes (%zu columns compared bit for bit; wall-time columns "
                "excluded)\n",
                r.compared);
    return 0;
  }
  std::printf("metrics identical to the stored row: NO; %zu of %zu columns differ:", r.differences.size(),
              r.compared);
  for (const std::string& d : r.differences) std::printf(" %s", d.c_str());
  std::printf("\n(another slung version or machine made the file?)\n");
  return 1;
}

// ----------------------------------------------------------------- info
using stats::quantile;

void print_quantiles(const io::ResultsReader& rd, const std::string& group, const std::vector<ColumnInfo>& cols,
                     const std::vector<std::string>& wanted) {
  for (const std::string& w : wanted)
    for (const ColumnInfo& c : cols) {
      if (c.name != w) continue;
      std::vector<double> v = rd.numeric_column("/" + group + "/" + c.name);
      const std::size_t n = v.size();
      v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
      double scale = 1.0;
      std::string unit = c.unit;
      if (unit == "rad") { scale = 180.0 / M_PI; unit = "deg"; }
      if (unit == "1") unit.clear();
      for (double& x : v) x *= scale;
      std::printf("  %-24s %10.4g %10.4g %10.4g %10.4g %10.4g  %-7s %zu/%zu\n", c.name.c_str(), quantile(v, 0),
                  quantile(v, 0.05), quantile(v, 0.5), quantile(v, 0.95), quantile(v, 1), unit.c_str(), v.size(), n);
    }
}

int info_checkpoint(const std::string& path) {
  const sweep::CheckpointContents c = sweep::read_checkpoint(path);
  std::vector<std::size_t> counts(all_statuses().size(), 0);
  for (const io::ResultRow& r : c.rows) ++counts[static_cast<std::size_t>(r.status)];
  const bool tuning = tune::is_tuning_journal(c.header.spec_hash);
  const bool search = c.header.spec_hash.rfind(boundary::kJournalHashPrefix, 0) == 0;
  if (search) {
    std::printf("%s: checkpoint of an unfinished boundary search (spec hash %s)\n", path.c_str(),
                c.header.spec_hash.c_str() + sizeof boundary::kJournalHashPrefix - 1);
    std::printf("runs done: %zu of at most %llu%s\n", c.rows.size(), (unsigned long long)c.header.n_runs_total,
                c.torn_tail ? " (torn or damaged at a record: it and every record after it will be dropped)" : "");
  } else if (tuning) {
    const std::size_t inner = std::max<std::size_t>(1, c.header.n_runs_total);
    std::size_t search_runs = 0;
    for (const io::ResultRow& r : c.rows) search_runs += r.run < tune::kOutOfSampleBase;
    std::printf("%s: checkpoint of an unfinished tuning (spec hash %s)\n", path.c_str(),
                c.header.spec_hash.c_str() + sizeof tune::kJournalHashPrefix - 1);
    std::printf("inner runs done: %zu (%zu candidates of %zu runs; %zu out-of-sample runs)%s\n", c.rows.size(),
                search_runs / inner, inner, c.rows.size() - search_runs,
                c.torn_tail ? " (torn or damaged at a record: it and every record after it will be dropped)" : "");
  } else if (c.header.spec_hash.rfind(subset::kJournalHashPrefix, 0) == 0) {
    std::printf("%s: checkpoint of an unfinished subset simulation (spec hash %s)\n", path.c_str(),
                c.header.spec_hash.c_str() + sizeof subset::kJournalHashPrefix - 1);
    std::printf("runs done: %zu (the simulation takes at most %llu)%s\n", c.rows.size(),
                static_cast<unsigned long long>(c.header.n_runs_total),
                c.torn_tail ? " (torn or damaged at a record: it and every record after it will be dropped)" : "");
  } else {
    std::size_t mine = 0;
    for (std::size_t i = 0; i < c.header.n_runs_total; ++i) mine += (i % c.header.shard_count == c.header.shard_index);
    std::printf("%s: checkpoint of an unfinished sweep (spec hash %s, shard %s)\n", path.c_str(),
                c.header.spec_hash.c_str(), sweep::Shard{c.header.shard_index, c.header.shard_count}.text().c_str());
    std::printf("runs done: %zu of %zu%s\n", c.rows.size(), mine, c.torn_tail ? " (torn or damaged at a record: it and every record after it will be dropped)" : "");
  }
  for (std::size_t k = 0; k < counts.size(); ++k)
    if (counts[k]) std::printf("  %-20s %zu\n", to_string(all_statuses()[k]), counts[k]);
  std::printf("finish it with: slung %s SPEC.json --resume (the spec it was made from)\n",
              tuning ? "tune" : "run");
  return 0;
}

int cmd_info(const std::string& file) {
  if (file.size() > 5 && file.compare(file.size() - 5, 5, ".ckpt") == 0) return info_checkpoint(file);
  const std::string ckpt = sweep::checkpoint_path(file);
  if (!fs::exists(file) && sweep::checkpoint_exists(ckpt)) return info_checkpoint(ckpt);
  // An empty one is the lock file of a writer without a journal (sim, replay, merge), or nothing.
  if (std::error_code ec; !fs::exists(file) && fs::is_regular_file(ckpt, ec))
    if (const std::optional<long> pid = sweep::checkpoint_lock_holder(ckpt))
      throw InputError("", file + " is being written: another slung" +
                               (*pid > 0 ? " (pid " + std::to_string(*pid) + ")" : std::string()) +
                               " holds its lock " + ckpt + "; wait for it to finish",
                       InputError::Verbatim{});
  const io::ResultsReader rd(file);
  const io::FileInfo& fi = rd.info();
  std::printf("%s: spec `%s`, %llu runs", file.c_str(), fi.spec_name.c_str(), (unsigned long long)fi.n_runs);
  if (fi.shard != "1/1") std::printf(" (shard %s of a %llu-run sweep)", fi.shard.c_str(), (unsigned long long)fi.n_runs_total);
  if (!fi.replay_of.empty())
    std::printf(" (replay of run %llu of %s)", (unsigned long long)fi.replay_run, fi.replay_of.c_str());
  std::printf(", n_uav %lld\n", (long long)fi.n_uav);
  std::printf("made by slung %s (%s) on %s with %lld rank(s) x %lld threads; spec hash %s\n",
              fi.tool_version.c_str(), fi.git_sha.c_str(), fi.created.c_str(), (long long)fi.ranks,
              (long long)fi.threads, fi.spec_hash.c_str());
  const std::vector<io::ResultRow> rows = rd.rows();
  std::vector<std::size_t> counts(all_statuses().size(), 0);
  for (const io::ResultRow& r : rows) ++counts[static_cast<std::size_t>(r.status)];
  std::printf("status:\n");
  for (std::size_t k = 0; k < counts.size(); ++k)
    if (counts[k])
      std::printf("  %-20s %8zu  (%.1f%%)\n", to_string(all_statuses()[k]), counts[k],
                  100.0 * double(counts[k]) / double(std::max<std::size_t>(rows.size(), 1)));
  std::vector<RunStatus> statuses;
  for (const io::ResultRow& r : rows) statuses.push_back(r.status);
  if (const std::size_t done = stats::runs_done(statuses); done > 0) {  // the runs done, as expect and report count
    const std::size_t failed = stats::failures(statuses);
    std::printf("failure rate (status not ok): %zu of %zu = %s (95%% Clopper-Pearson interval)\n", failed, done,
                stats::rate_text(failed, done).c_str());
  }
  std::printf("varied parameters:\n");
  if (fi.varied_params.empty()) std::printf("  (none)\n");
  const std::vector<std::string> names = rd.param_names();
  for (const std::string& p : fi.varied_params) {
    std::string ds = p;
    std::size_t col = 0;
    bool element = false;
    if (!std::binary_search(names.begin(), names.end(), p)) {
      const auto dot = p.rfind('.');
      if (dot != std::string::npos && std::binary_search(names.begin(), names.end(), p.substr(0, dot)) &&
          p.find_first_not_of("0123456789", dot + 1) == std::string::npos) {
        ds = p.substr(0, dot);
        col = std::stoul(p.substr(dot + 1));
        element = true;
      } else {
        std::printf("  %s (no /params dataset)\n", p.c_str());
        continue;
      }
    }
    const auto shape = rd.shape("/params/" + ds);
    std::vector<double> v;
    try {
      v = rd.numeric_column("/params/" + ds);
    } catch (const std::exception&) {
      std::printf("  %s (text)\n", p.c_str());
      continue;
    }
    const std::size_t width = shape.size() > 1 ? shape[1] : 1;
    std::vector<double> x;
    for (std::size_t r = 0; r < shape[0]; ++r)
      if (!element && width > 1) {
        for (std::size_t k = 0; k < width; ++k) x.push_back(v[r * width + k]);
      } else {
        x.push_back(v[r * width + (element ? col : 0)]);
      }
    std::vector<double> u = x;
    std::sort(u.begin(), u.end());
    u.erase(std::unique(u.begin(), u.end()), u.end());
    std::printf("  %-32s %zu distinct value(s) in [%g, %g]%s\n", p.c_str(), u.size(), u.empty() ? NAN : u.front(),
                u.empty() ? NAN : u.back(), width > 1 && !element ? " (all components)" : "");
  }
  std::printf("metrics (finite values)      min         5%%        50%%        95%%        max  unit    n\n");
  print_quantiles(rd, "metrics", rd.columns().metrics,
                  {"tracking_settled_max", "tracking_rms", "consensus_settled_max", "distance_min", "distance_max",
                   "swing_max_settled", "tension_max", "clearance_min_uav", "clearance_min_load", "effort",
                   "liftoff_time", "wall_seconds"});
  print_quantiles(rd, "uub", rd.columns().uub, {"lambda_min_C", "conditions_hold", "B_s", "B_37", "ratio_e1_B_s"});
  const auto truns = rd.trajectory_runs();
  std::printf("trajectories: %zu run(s)", truns.size());
  for (std::size_t k = 0; k < truns.size() && k < 10; ++k) std::printf("%s%llu", k ? ", " : ": ", (unsigned long long)truns[k]);
  std::printf("%s\n", truns.size() > 10 ? ", ..." : "");
  std::printf("columns: %zu params, %zu metrics, %zu uub (h5ls -r %s lists them)\n", names.size(),
              rd.columns().metrics.size(), rd.columns().uub.size(), file.c_str());
  std::fflush(stdout);
  tune::print_tuning_file(std::cout, rd);  // a tuning file: its best candidate and verdict
  boundary::print_boundary_file(std::cout, rd);  // a boundary search: its brackets
  subset::print_subset_file(std::cout, rd);  // a subset simulation's file: P_f, its CoV, the levels
  return 0;
}

// ---------------------------------------------------------------- merge
struct MergeOpts {
  std::vector<std::string> shards;
  std::string output;
  bool overwrite = false;
};

int cmd_merge(const MergeOpts& opts) {
  MergeOpts o = opts;
  if (!o.shards.empty())  // in a directory: the first shard's name without .shard-K-of-N
    o.output = sweep::output_file(
        o.output, std::regex_replace(fs::path(o.shards.front()).filename().string(), std::regex("\\.shard-[0-9]+-of-[0-9]+"), ""));
  const sweep::OutputLock lock = sweep::lock_and_prepare_output(o.output, o.overwrite);  // until the file is written
  const sweep::MergeSummary m = sweep::merge_files(o.shards, o.output, o.overwrite);
  std::printf("merged %zu shard file(s): %zu runs, %zu trajectories -> %s\n", o.shards.size(), m.runs,
              m.trajectories, o.output.c_str());
  return 0;
}

}  // namespace

// Started as one of several tasks (mpirun -n N, srun -n N) where that cannot work.
void refuse_parallel_launch(const std::string& why) {
  for (const char* var : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "SLURM_STEP_NUM_TASKS"}) {
    const char* v = std::getenv(var);
    if (v != nullptr && std::atoi(v) > 1)
      throw InputError(var, std::string("started as one of ") + v + " tasks, but " + why);
  }
}

void register_results(CLI::App& app, Action& action) {
  {
    auto o = std::make_shared<RunOpts>();
    CLI::App* c = app.add_subcommand(
        "run", "Run a sweep spec in parallel into one HDF5 file (checkpointed: kill it, then --resume).");
    c->add_option("SPEC", o->spec,
                  "sweep spec JSON file (see sweeps/ and sweeps/schema.json); none: the default sweep compiled in "
                  "from sweeps/default.json (240 runs of the paper's obstacle scenario -> results/default.h5)");
    c->add_option("-o,--output", o->output,
                  "output HDF5 file (default: the spec's output.file; with --shard K/N, NAME.shard-K-of-N.h5)");
    c->add_option("-j,--threads", o->threads, "worker threads (default: all cores, or OMP_NUM_THREADS)");
    auto* resume = c->add_flag("--resume", o->resume,
                               "finish an interrupted sweep from OUTPUT.ckpt (refused if the spec changed)");
    c->add_flag("--overwrite", o->overwrite, "replace an existing output (and checkpoint)")->excludes(resume);
    c->add_option("--shard", o->shard,
                  "run only runs with index % N == K-1 (K is 1-based); join the files with `slung merge`");
    c->add_flag("--dry-run", o->dry_run, "validate the spec and every run, print what would run, run nothing");
    c->add_flag("-q,--quiet", o->quiet, "no progress and no summary");
    c->add_flag("--force", o->force, "allow a spec that expands past 1,000,000 runs");
    c->add_option("--junit", o->junit, "write the spec's expectations as a JUnit XML report (one test case each)");
    c->footer("Exit codes: 0 done and every expectation of the spec's `expect` list met, 1 error (or a failed\n"
              "run with fail_on_failed_runs), 2 bad input (nothing ran), 3 an expectation not met, 130\n"
              "interrupted (finish with --resume).");
    c->callback([o, &action] { action = [o] { return cmd_run(*o); }; });
  }
  {
    auto o = std::make_shared<ReplayOpts>();
    CLI::App* c = app.add_subcommand(
        "replay", "Re-run one run of a results file alone, with its trajectory, and check that its metrics\n"
                  "are bit-identical to the stored row (exit 1 if not).");
    c->add_option("FILE", o->file, "results file (its `spec` attribute is re-expanded)")->required()->check(CLI::ExistingFile);
    c->add_option("--run", o->run, "run index I")->required();
    c->add_option("-o,--output", o->output, "output HDF5 file (one row, trajectory under /trajectories/I)")
        ->capture_default_str();
    c->add_option("--every", o->every, "keep every K-th observer sample")->capture_default_str();
    c->add_flag("--overwrite", o->overwrite, "replace an existing output file");
    c->callback([o, &action] { action = [o] { return cmd_replay(*o); }; });
  }
  {
    auto file = std::make_shared<std::string>();
    CLI::App* c = app.add_subcommand(
        "info", "Summarise a results file: counts by status, varied parameters, quantiles of the main metrics\n"
                "and UUB columns, attributes. On OUT.h5.ckpt (or OUT.h5 with only a checkpoint): the progress.");
    c->add_option("FILE", *file, "results file (.h5) or checkpoint (.h5.ckpt)")->required();
    c->callback([file, &action] { action = [file] { return cmd_info(*file); }; });
  }
  {
    auto o = std::make_shared<MergeOpts>();
    CLI::App* c = app.add_subcommand(
        "merge", "Join the shard files of one sweep (slung run --shard K/N) into the file one machine writes.");
    c->add_option("SHARDS", o->shards, "shard files")->required()->check(CLI::ExistingFile);
    c->add_option("-o,--output", o->output, "merged HDF5 file")->required();
    c->add_flag("--overwrite", o->overwrite, "replace an existing output file");
    c->callback([o, &action] { action = [o] { return cmd_merge(*o); }; });
  }
}

}  // namespace slung::cli
