// The parallel sweep runner (runner.hpp; docs/DECISIONS.md "Runner and HDF5").
#include <slung/sweep/runner.hpp>

#include <slung/scenario_schema.hpp>
#include <slung/sweep/checkpoint.hpp>
#include <slung/sweep/executor.hpp>
#include <slung/sweep/statistics.hpp>
#include <slung/version.hpp>

#include "progress.hpp"

#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <map>
#include <csignal>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <iostream>
#include <limits>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

namespace slung::sweep {

namespace fs = std::filesystem;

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

// Finished runs on their way from the workers to the writer thread. Bounded:
// a worker waits while the writer is kQueueRuns behind (memory stays flat
// even when runs finish faster than rows can be written).
class Queue {
 public:
  static constexpr std::size_t kQueueRuns = 4096;
  void push(OneRun r) {
    {
      std::unique_lock<std::mutex> lk(m_);
      space_.wait(lk, [&] { return q_.size() < kQueueRuns || closed_; });
      q_.push_back(std::move(r));
    }
    ready_.notify_one();
  }
  void close() {
    {
      std::lock_guard<std::mutex> lk(m_);
      closed_ = true;
    }
    ready_.notify_one();
    space_.notify_all();
  }
  // Waits up to `wait` for items; returns false when closed and drained.
  bool pop_all(std::deque<OneRun>& out, std::chrono::milliseconds wait) {
    std::unique_lock<std::mutex> lk(m_);
    ready_.wait_for(lk, wait, [&] { return !q_.empty() || closed_; });
    std::swap(out, q_);
    lk.unlock();
    space_.notify_all();
    return !(closed_ && out.empty());
  }

 private:
  std::mutex m_;
  std::condition_variable ready_, space_;
  std::deque<OneRun> q_;
  bool closed_ = false;
};

// Finished runs that wait for an earlier, slower one before they can go to
// the file in run order. At most kWindowRows rows wait in memory; the rest
// wait as their checkpoint offsets and are read back when their turn comes.
class ReorderWindow {
 public:
  static constexpr std::size_t kWindowRows = 1024;
  struct Waiting {
    std::optional<io::ResultRow> row;
    std::uint64_t row_offset = kNoRecord;
    std::uint64_t trajectory_offset = kNoRecord;
  };
  void add(io::ResultRow&& row, std::uint64_t row_offset, std::uint64_t trajectory_offset) {
    Waiting w;
    w.row_offset = row_offset;
    w.trajectory_offset = trajectory_offset;
    const std::uint64_t run = row.run;
    if (in_memory_ < kWindowRows) {
      w.row = std::move(row);
      ++in_memory_;
    }
    waiting_.emplace(run, std::move(w));
    peak_ = std::max(peak_, in_memory_);
  }
  /// The waiting run `run`, if it has arrived; it leaves the window.
  std::optional<Waiting> take(std::uint64_t run) {
    auto it = waiting_.find(run);
    if (it == waiting_.end()) return std::nullopt;
    Waiting w = std::move(it->second);
    waiting_.erase(it);
    if (w.row) --in_memory_;
    return w;
  }
  std::size_t peak_in_memory() const { return peak_; }

 private:
  std::map<std::uint64_t, Waiting> waiting_;
  std::size_t in_memory_ = 0, peak_ = 0;
};

bool failed(RunStatus s) { return s != RunStatus::ok && s != RunStatus::not_run; }

}  // namespace

std::pair<std::string, std::string> param_doc(const std::string& path) {
  if (const ParamInfo* p = find_parameter(path)) return {p->unit, p->description};
  if (path.rfind("_saltelli.", 0) == 0) return {"", "Saltelli design bookkeeping (see FILE_FORMAT.md)"};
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
  check_threads(opt.threads);
  const auto t_start = std::chrono::steady_clock::now();
  std::ostream& log = opt.log ? *opt.log : std::cerr;
  const std::string& out = opt.output;
  const std::string ckpt = checkpoint_path(out);
  const io::Columns cols = columns_for(src.n_uav);
  const Shard shard = opt.shard;
  // The runs of this shard, in order: run_at(k) for k < total.
  auto run_at = [&shard](std::size_t k) { return shard.index + k * shard.count; };

  SweepSummary sum;
  sum.output = out;
  sum.by_status.assign(all_statuses().size(), 0);
  sum.total = src.size > shard.index ? (src.size - shard.index + shard.count - 1) / shard.count : 0;

  // ---- preflight: every refusal happens before any run
  if (out.empty()) throw InputError("--output", "no output file given");
  std::error_code ec;
  check_output_kind(out);
  const fs::path parent = fs::path(out).parent_path();
  if (!parent.empty() && !fs::exists(parent, ec)) {
    fs::create_directories(parent, ec);
    if (ec) throw InputError("--output", "cannot write output " + out + ": cannot create " + parent.string() + ": " + ec.message());
  }
  if (const std::optional<long> pid = checkpoint_lock_holder(ckpt)) throw second_writer(out, *pid);
  const bool out_exists = fs::exists(out, ec);
  const bool ck_exists = checkpoint_exists(ckpt);

  CheckpointHeader hdr;
  hdr.spec_hash = src.spec_hash;
  hdr.n_runs_total = src.size;
  hdr.shard_index = shard.index;
  hdr.shard_count = shard.count;
  hdr.n_uav = src.n_uav;
  hdr.n_metrics = cols.metrics.size();
  hdr.n_uub = cols.uub.size();

  std::vector<CheckpointIndex::Entry> resumed;  // finished runs of this shard in the journal, by run
  std::optional<CheckpointWriter> journal_opt = [&]() -> std::optional<CheckpointWriter> {
    if (opt.resume && ck_exists) {
      CheckpointIndex c = scan_checkpoint(ckpt);
      const CheckpointHeader& h = c.header;
      if (h.spec_hash != hdr.spec_hash)
        throw InputError("--resume", "refusing to resume: " + ckpt + " was made by a different spec (hash " +
                                         h.spec_hash + ", this spec " + hdr.spec_hash +
                                         "); use --overwrite to start again");
      if (h.shard_index != hdr.shard_index || h.shard_count != hdr.shard_count)
        throw InputError("--resume", "refusing to resume: " + ckpt + " belongs to shard " +
                                         Shard{h.shard_index, h.shard_count}.text() + ", not " + shard.text());
      if (h.n_runs_total != hdr.n_runs_total || h.n_uav != hdr.n_uav || h.n_metrics != hdr.n_metrics ||
          h.n_uub != hdr.n_uub)
        throw InputError("--resume", "refusing to resume: " + ckpt +
                                         " has other columns or run count (made by another slung version?)");
      for (const CheckpointIndex::Entry& e : c.runs)
        if (shard.contains(e.run) && e.run < src.size) resumed.push_back(e);
      if (c.torn_tail) log << dropped_records_note(ckpt, c.valid_end, c.file_size, c.runs.size()) << '\n';
      return CheckpointWriter::append(ckpt, c.valid_end);
    }
    if (opt.resume && out_exists) {
      io::ResultsReader r(out);
      if (r.info().spec_hash != src.spec_hash)
        throw InputError("--resume", "refusing to resume: " + out + " was made by a different spec (hash " +
                                         r.info().spec_hash + ", this spec " + src.spec_hash + ")");
      if (r.info().shard != shard.text())
        throw InputError("--resume", "refusing to resume: " + out + " is shard " + r.info().shard + ", not " +
                                         shard.text());
      sum.already_complete = true;
      return std::nullopt;
    }
    if (!opt.resume && !opt.overwrite) {
      if (out_exists) throw InputError("--output", out + " exists; use --overwrite to replace it or --resume to finish it");
      if (ck_exists)
        throw InputError("--output", "a checkpoint of an unfinished sweep exists: " + ckpt +
                                         "; use --resume to finish it or --overwrite to start again");
    }
    if (opt.resume) log << "slung: nothing to resume (no " << ckpt << "); starting the sweep\n";
    return CheckpointWriter::create(ckpt, hdr);  // an unwritable output path fails here, before any run
  }();
  if (sum.already_complete) {
    sum.done = sum.resumed = sum.total;
    log << "slung: " << out << " is already complete; nothing to resume\n";
    return sum;
  }
  CheckpointWriter& journal = *journal_opt;
  sum.resumed = resumed.size();
  std::vector<std::size_t> todo;
  {
    std::vector<bool> is_done(src.size, false);
    for (const CheckpointIndex::Entry& e : resumed) is_done[e.run] = true;
    for (std::size_t k = 0; k < sum.total; ++k)
      if (!is_done[run_at(k)]) todo.push_back(run_at(k));
  }
  if (sum.resumed) log << "slung: resuming: " << sum.resumed << " of " << sum.total << " runs already done\n";

  // Where the run finished since the last sync is, if this process dies: the journal.
  auto kept_hint = [&] {
    std::string h = "; the finished runs are kept in " + ckpt;
    if (!opt.resume_hint.empty()) h += "; when the cause is fixed, finish the sweep with: " + opt.resume_hint;
    return h;
  };
  std::optional<io::ResultsFileWriter> file_opt;
  try {
    file_opt.emplace(out, cols);
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(e.what() + kept_hint());
  }
  io::ResultsFileWriter& file = *file_opt;
  CheckpointReader journal_reader(ckpt);

  // ---- the sweep: an executor runs, one writer thread journals, puts rows in run order and shows progress
  const int threads = opt.threads > 0 ? opt.threads : omp_get_max_threads();
  sum.threads = threads;
  Progress::Style style = Progress::Style::none;
  switch (opt.progress) {
    case ProgressMode::automatic: style = isatty(STDERR_FILENO) && opt.log == nullptr ? Progress::Style::bar : Progress::Style::plain; break;
    case ProgressMode::bar: style = Progress::Style::bar; break;
    case ProgressMode::plain: style = Progress::Style::plain; break;
    case ProgressMode::none: style = Progress::Style::none; break;
  }
  Progress progress(log, style, sum.total, sum.resumed);
  InterruptGuard signals;
  Queue queue;
  std::exception_ptr writer_error;
  std::atomic<bool> writer_failed{false};
  std::size_t done = sum.resumed, n_failed = 0, written = 0;
  ReorderWindow window;
  // Rows go to the file as soon as every earlier run of the shard is there.
  std::size_t resumed_pos = 0;
  auto write_ready = [&] {
    while (written < sum.total) {
      const std::uint64_t run = run_at(written);
      io::ResultRow row;
      std::uint64_t traj = kNoRecord;
      if (resumed_pos < resumed.size() && resumed[resumed_pos].run == run) {
        row = journal_reader.row(resumed[resumed_pos].row_offset);
        traj = resumed[resumed_pos].trajectory_offset;
        ++resumed_pos;
        n_failed += failed(row.status);
      } else if (std::optional<ReorderWindow::Waiting> w = window.take(run)) {
        row = w->row ? std::move(*w->row) : journal_reader.row(w->row_offset);
        traj = w->trajectory_offset;
      } else {
        break;
      }
      const RunStatus status = row.status;
      ++sum.by_status[static_cast<std::size_t>(status)];
      file.append(row);
      if (traj != kNoRecord) file.append_trajectory(run, status, journal_reader.trajectory(traj));
      ++written;
    }
  };
  std::thread writer([&] {
    try {
      auto last_sync = std::chrono::steady_clock::now();
      write_ready();
      std::deque<OneRun> batch;
      bool more = true;
      while (more) {
        more = queue.pop_all(batch, std::chrono::milliseconds(200));
        journal.begin_batch();
        for (OneRun& r : batch) {
          const std::uint64_t traj =
              r.has_trajectory ? journal.write_trajectory(r.row.run, r.trajectory) : kNoRecord;
          const std::uint64_t at = journal.write_row(r.row, r.has_trajectory);
          ++done;
          n_failed += failed(r.row.status);
          window.add(std::move(r.row), at, traj);
        }
        journal.flush();  // before any of these rows is read back
        batch.clear();
        write_ready();
        const auto now = std::chrono::steady_clock::now();
        if (std::chrono::duration<double>(now - last_sync).count() >= opt.sync_seconds) {
          journal.sync();
          last_sync = now;
        }
        progress.update(done, n_failed);
      }
      journal.sync();
      sum.journal_cpu_seconds = io::thread_cpu_seconds();
    } catch (...) {
      writer_error = std::current_exception();
      writer_failed = true;
      queue.close();  // releases workers waiting for space
    }
  });

  LocalExecutor local;
  Executor& executor = opt.executor ? *opt.executor : local;
  sum.ranks = executor.ranks();
  ExecutionContext ctx;
  ctx.source = &src;
  ctx.run = &opt.run;
  ctx.threads = threads;
  ctx.stop_requested = [&] { return g_signal.load() != 0 || writer_failed.load(); };
  try {
    executor.execute(todo, ctx, [&queue](OneRun&& r) { queue.push(std::move(r)); });
  } catch (...) {
    queue.close();
    writer.join();
    throw;
  }
  queue.close();
  writer.join();
  progress.finish(done, n_failed);
  sum.peak_window_rows = window.peak_in_memory();
  if (writer_error) {
    try {
      std::rethrow_exception(writer_error);
    } catch (const InputError&) {
      throw;
    } catch (const std::exception& e) {
      throw std::runtime_error(e.what() + kept_hint());
    }
  }
  sum.done = done;
  sum.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();

  if (written < sum.total) {
    journal.close();
    if (g_signal.load() == 0)
      throw std::runtime_error("the sweep ended with " + std::to_string(sum.total - done) + " of " +
                               std::to_string(sum.total) + " runs not done" + kept_hint());
    sum.interrupted = true;
    log << "slung: interrupted: " << sum.done << " of " << sum.total << " runs done, kept in " << ckpt << '\n';
    if (!opt.resume_hint.empty()) log << "slung: finish the sweep with: " << opt.resume_hint << '\n';
    return sum;
  }

  // ---- the file: /params and attributes, close, sync, rename; the checkpoint goes last
  io::FileInfo info = base_file_info(src);
  info.threads = threads;
  info.ranks = sum.ranks;
  info.shard = shard.text();
  const auto t_write = std::chrono::steady_clock::now();
  try {
    journal.sync();
    file.finish(info, [&](std::size_t row) { return run_params(src, run_at(row)); },
                opt.param_docs ? opt.param_docs : io::ParamDocs(param_doc));
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(e.what() + kept_hint());
  }
  sum.hdf5_cpu_seconds = file.hdf5_cpu_seconds();  // every row block is written now
  if (std::remove(ckpt.c_str()) != 0)
    log << "slung: warning: wrote " << out << " but cannot remove " << ckpt << ": " << std::strerror(errno) << '\n';
  journal.release();
  sum.write_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_write).count();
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
