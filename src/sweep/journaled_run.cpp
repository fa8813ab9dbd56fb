// The journaled-run engine (journaled_run.hpp) and the preparation of every
// output slung writes (runner.hpp): one place for the refusals' words.
#include <slung/sweep/journaled_run.hpp>

#include <slung/json_input.hpp>
#include <slung/sweep/checkpoint.hpp>
#include <slung/sweep/executor.hpp>

#include "progress.hpp"

#include <fcntl.h>
#include <omp.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

namespace slung::sweep {

namespace fs = std::filesystem;

// ---- preparing an output

std::string output_file(const std::string& given, const std::string& default_name) {
  std::error_code ec;
  if (given.empty()) throw InputError("--output", "no output file given");
  if (given.back() == '/') return given + default_name;
  if (fs::is_directory(given, ec))
    throw InputError("--output", "cannot write output " + given + ": it is a directory (write " + given +
                                     "/ to put " + default_name + " in it)");
  return given;
}

namespace {

// What `path` is when it exists and is not a regular file ("" otherwise; lstat: a link is not followed),
// and what to do instead.
struct NotRegular {
  std::string kind, advice;
};
NotRegular not_regular(const std::string& path) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0 || S_ISREG(st.st_mode)) return {};
  const std::string only = "slung writes only regular files, with any flags";
  if (S_ISDIR(st.st_mode)) return {"a directory", ""};
  if (S_ISCHR(st.st_mode)) return {"a character device", only};
  if (S_ISBLK(st.st_mode)) return {"a block device", only};
  if (S_ISFIFO(st.st_mode)) return {"a FIFO (named pipe)", only};
  if (S_ISSOCK(st.st_mode)) return {"a socket", only};
  if (S_ISLNK(st.st_mode)) {
    std::error_code ec;
    const fs::path to = fs::read_symlink(path, ec);
    return {"a symbolic link" + (ec ? std::string() : " (to " + shorten(to.string(), 160) + ")"),
            "slung does not follow it: the new file is renamed over this path, which would replace the link, not "
            "write where it points; give the path it points to"};
  }
  return {"not a regular file", only};
}

void create_parent(const std::string& path) {
  std::error_code ec;
  const fs::path parent = fs::path(path).parent_path();
  if (!parent.empty() && !fs::exists(parent, ec)) {
    fs::create_directories(parent, ec);
    if (ec) throw InputError("--output", "cannot write output " + path + ": cannot create " + parent.string() + ": " + ec.message());
  }
}

// The refusal of an existing output; `resumable`: the command takes --resume.
InputError output_exists(const std::string& path, bool resumable) {
  return InputError("--output", path + " exists; use --overwrite to replace it" +
                                    std::string(resumable ? " or --resume to finish it" : ""));
}

}  // namespace

void check_output_kind(const std::string& path) {
  if (path.empty()) throw InputError("--output", "no output file given");
  if (const NotRegular n = not_regular(path); !n.kind.empty())
    throw InputError("--output", "cannot write output " + path + ": it is " + n.kind +
                                     (n.advice.empty() ? "" : "; " + n.advice));
  for (const std::string& beside : {checkpoint_path(path), path + ".tmp"})
    if (const NotRegular n = not_regular(beside); !n.kind.empty())
      throw InputError("--output", "cannot write output " + path + ": " + beside + ", which slung writes beside it, is " +
                                       n.kind + "; remove it first");
}

OutputLock lock_and_prepare_output(const std::string& path, bool overwrite) {
  check_output_kind(path);
  if (path.back() == '/') throw InputError("--output", "cannot write output " + path + ": it is a directory");
  create_parent(path);
  OutputLock lock(path);
  prepare_output(path, overwrite);
  return lock;
}

void prepare_output(const std::string& path, bool overwrite) {
  std::error_code ec;
  check_output_kind(path);
  if (path.back() == '/') throw InputError("--output", "cannot write output " + path + ": it is a directory");
  if (!overwrite && fs::exists(path, ec)) throw output_exists(path, false);
  create_parent(path);
  const std::string probe = path + ".tmp";
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw InputError("--output", "cannot write output " + path + ": " + std::strerror(errno));
  ::close(fd);
  ::unlink(probe.c_str());
}

// ---- the engine

namespace {

bool failed(RunStatus s) { return s != RunStatus::ok && s != RunStatus::not_run; }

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
// the file in order. At most kWindowRows rows wait in memory; the rest wait
// as their checkpoint offsets and are read back when their turn comes.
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
    const std::uint64_t record = row.run;
    if (in_memory_ < kWindowRows) {
      w.row = std::move(row);
      ++in_memory_;
    }
    waiting_.emplace(record, std::move(w));
    peak_ = std::max(peak_, in_memory_);
  }
  /// The waiting record `record`, if it has arrived; it leaves the window.
  std::optional<Waiting> take(std::uint64_t record) {
    auto it = waiting_.find(record);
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

Progress::Style progress_style(ProgressMode mode, bool own_log) {
  switch (mode) {
    case ProgressMode::automatic: return isatty(STDERR_FILENO) && !own_log ? Progress::Style::bar : Progress::Style::plain;
    case ProgressMode::bar: return Progress::Style::bar;
    case ProgressMode::plain: return Progress::Style::plain;
    case ProgressMode::none: return Progress::Style::none;
  }
  return Progress::Style::none;
}

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace

struct JournaledRun::Impl {
  RunnerOptions opt;
  std::ostream* log = nullptr;
  std::string out, ckpt;
  io::Columns cols;
  bool resumed_journal = false, complete = false;
  std::vector<CheckpointIndex::Entry> journaled;  // sorted by record, one each
  std::optional<CheckpointWriter> journal;
  std::optional<io::ResultsFileWriter> file;
  std::optional<CheckpointReader> reader;
  std::unique_ptr<InterruptGuard> signals;
  LocalExecutor local;
  Executor* executor = nullptr;
  int threads = 1;
  std::vector<std::size_t> by_status;
  std::size_t n_failed = 0, peak_window = 0;
  double journal_cpu = 0.0, hdf5_cpu = 0.0, write_seconds = 0.0;
  std::chrono::steady_clock::time_point last_sync = std::chrono::steady_clock::now();

  const CheckpointIndex::Entry* find(std::uint64_t record) const {
    auto it = std::lower_bound(journaled.begin(), journaled.end(), record,
                               [](const CheckpointIndex::Entry& e, std::uint64_t r) { return e.run < r; });
    return it != journaled.end() && it->run == record ? &*it : nullptr;
  }

  std::string kept_hint() const {
    std::string h = "; the finished runs are kept in " + ckpt;
    if (!opt.resume_hint.empty()) h += "; when the cause is fixed, finish it with: " + opt.resume_hint;
    return h;
  }

  void preflight(const JournalIdentity& id) {
    check_threads(opt.threads);
    if (out.empty()) throw InputError("--output", "no output file given");
    check_output_kind(out);
    create_parent(out);
    if (const std::optional<long> pid = checkpoint_lock_holder(ckpt)) throw second_writer(out, *pid);
    std::error_code ec;
    const bool out_exists = fs::exists(out, ec);
    const bool ck_exists = checkpoint_exists(ckpt);
    const Shard& shard = opt.shard;
    CheckpointHeader hdr;
    hdr.spec_hash = id.journal_hash;
    hdr.n_runs_total = id.n_runs_total;
    hdr.shard_index = shard.index;
    hdr.shard_count = shard.count;
    hdr.n_uav = id.n_uav;
    hdr.n_metrics = cols.metrics.size();
    hdr.n_uub = cols.uub.size();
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
      journaled = std::move(c.runs);
      if (c.torn_tail) *log << dropped_records_note(ckpt, c.valid_end, c.file_size, journaled.size()) << '\n';
      journal.emplace(CheckpointWriter::append(ckpt, c.valid_end));
      resumed_journal = true;
      return;
    }
    if (opt.resume && out_exists) {
      io::ResultsReader r(out);
      if (r.info().spec_hash != id.file_hash)
        throw InputError("--resume", "refusing to resume: " + out + " was made by a different spec (hash " +
                                         r.info().spec_hash + ", this spec " + id.file_hash + ")");
      if (r.info().shard != shard.text())
        throw InputError("--resume", "refusing to resume: " + out + " is shard " + r.info().shard + ", not " +
                                         shard.text());
      complete = true;
      return;
    }
    if (!opt.resume && !opt.overwrite) {
      if (out_exists) throw output_exists(out, true);
      if (ck_exists)
        throw InputError("--output", "a checkpoint of unfinished runs exists: " + ckpt +
                                         "; use --resume to finish them or --overwrite to start again");
    }
    if (opt.resume) *log << "slung: nothing to resume (no " << ckpt << "); starting afresh\n";
    journal.emplace(CheckpointWriter::create(ckpt, hdr));  // an unwritable output path fails here, before any run
  }
};

JournaledRun::JournaledRun(const JournalIdentity& id, const RunnerOptions& opt) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.opt = opt;
  m.log = opt.log ? opt.log : &std::cerr;
  m.out = opt.output;
  m.ckpt = checkpoint_path(opt.output);
  m.cols = columns_for(id.n_uav);
  m.by_status.assign(all_statuses().size(), 0);
  m.preflight(id);
  if (m.complete) {
    *m.log << "slung: " << m.out << " is already complete; nothing to resume\n";
    return;
  }
  if (!m.journaled.empty()) *m.log << "slung: resuming: " << m.journaled.size() << " finished runs in " << m.ckpt << '\n';
  try {
    m.file.emplace(m.out, m.cols);
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(e.what() + m.kept_hint());
  }
  m.reader.emplace(m.ckpt);
  m.threads = opt.threads > 0 ? opt.threads : omp_get_max_threads();
  m.executor = opt.executor ? opt.executor : &m.local;
  m.signals = std::make_unique<InterruptGuard>();
}

JournaledRun::~JournaledRun() = default;

bool JournaledRun::already_complete() const { return impl_->complete; }
std::size_t JournaledRun::journaled_runs() const { return impl_->journaled.size(); }
std::string JournaledRun::kept_hint() const { return impl_->kept_hint(); }
const std::string& JournaledRun::checkpoint() const { return impl_->ckpt; }
std::size_t JournaledRun::failed_runs() const { return impl_->n_failed; }
const std::vector<std::size_t>& JournaledRun::by_status() const { return impl_->by_status; }
int JournaledRun::threads() const { return impl_->threads; }
int JournaledRun::ranks() const { return impl_->executor ? impl_->executor->ranks() : 1; }
std::size_t JournaledRun::peak_window_rows() const { return impl_->peak_window; }
double JournaledRun::journal_cpu_seconds() const { return impl_->journal_cpu; }
double JournaledRun::hdf5_cpu_seconds() const { return impl_->hdf5_cpu; }
double JournaledRun::write_seconds() const { return impl_->write_seconds; }

BatchResult JournaledRun::run(const Batch& b, const RowSink& sink) {
  Impl& m = *impl_;
  if (m.complete || !m.journal) throw std::logic_error("JournaledRun::run after the file is complete");
  CheckpointWriter& journal = *m.journal;
  CheckpointReader& journal_reader = *m.reader;
  io::ResultsFileWriter& file = *m.file;
  const std::size_t total = b.runs.size();
  BatchResult res;
  std::vector<std::size_t> todo;
  for (std::size_t run : b.runs) {
    if (m.find(b.journal_base + run)) ++res.resumed;
    else todo.push_back(run);
  }
  Progress progress(*m.log, b.progress ? progress_style(m.opt.progress, m.opt.log != nullptr) : Progress::Style::none,
                    total, res.resumed);
  Queue queue;
  std::exception_ptr writer_error;
  std::atomic<bool> writer_failed{false};
  std::size_t done = res.resumed, n_failed = 0, written = 0;
  ReorderWindow window;
  // Rows go to the file as soon as every earlier run of the batch is there.
  auto write_ready = [&] {
    while (written < total) {
      const std::size_t run = b.runs[written];
      const std::uint64_t record = b.journal_base + run;
      io::ResultRow row;
      std::uint64_t traj = kNoRecord;
      if (const CheckpointIndex::Entry* e = m.find(record)) {
        row = journal_reader.row(e->row_offset);
        traj = e->trajectory_offset;
        n_failed += failed(row.status);
      } else if (std::optional<ReorderWindow::Waiting> w = window.take(record)) {
        row = w->row ? std::move(*w->row) : journal_reader.row(w->row_offset);
        traj = w->trajectory_offset;
      } else {
        break;
      }
      row.run = b.file_base + run;
      ++m.by_status[static_cast<std::size_t>(row.status)];
      m.n_failed += failed(row.status);
      file.append(row);
      if (traj != kNoRecord && b.trajectories) file.append_trajectory(row.run, row.status, journal_reader.trajectory(traj));
      if (sink) sink(row);
      ++written;
    }
  };
  std::thread writer([&] {
    try {
      write_ready();
      std::deque<OneRun> batch;
      bool more = true;
      while (more) {
        more = queue.pop_all(batch, std::chrono::milliseconds(200));
        journal.begin_batch();
        for (OneRun& r : batch) {
          r.row.run += b.journal_base;
          const bool keep = r.has_trajectory && b.trajectories;
          const std::uint64_t traj = keep ? journal.write_trajectory(r.row.run, r.trajectory) : kNoRecord;
          const std::uint64_t at = journal.write_row(r.row, keep);
          ++done;
          n_failed += failed(r.row.status);
          window.add(std::move(r.row), at, traj);
        }
        journal.flush();  // before any of these rows is read back
        batch.clear();
        write_ready();
        const auto now = std::chrono::steady_clock::now();
        if (std::chrono::duration<double>(now - m.last_sync).count() >= m.opt.sync_seconds) {
          journal.sync();
          m.last_sync = now;
        }
        progress.update(done, n_failed);
      }
      journal.sync();
      m.journal_cpu += io::thread_cpu_seconds();
    } catch (...) {
      writer_error = std::current_exception();
      writer_failed = true;
      queue.close();  // releases workers waiting for space
    }
  });

  ExecutionContext ctx;
  ctx.source = b.source;
  ctx.source_key = b.key;
  ctx.run = &m.opt.run;
  ctx.threads = m.threads;
  ctx.stop_requested = [&] { return InterruptGuard::requested() || writer_failed.load(); };
  try {
    if (!todo.empty()) m.executor->execute(todo, ctx, [&queue](OneRun&& r) { queue.push(std::move(r)); });
  } catch (...) {
    queue.close();
    writer.join();
    throw;
  }
  queue.close();
  writer.join();
  progress.finish(done, n_failed);
  m.peak_window = std::max(m.peak_window, window.peak_in_memory());
  if (writer_error) {
    try {
      std::rethrow_exception(writer_error);
    } catch (const InputError&) {
      throw;
    } catch (const std::exception& e) {
      throw std::runtime_error(e.what() + m.kept_hint());
    }
  }
  res.ran = done - res.resumed;
  res.complete = written == total;
  return res;
}

void JournaledRun::finish(io::FileInfo info, const std::function<nlohmann::json(std::size_t)>& params,
                          const io::ResultsFileWriter::LeavesOf& leaves, const io::ParamDocs& docs,
                          const std::vector<io::ExtraGroup>& extra) {
  Impl& m = *impl_;
  info.threads = m.threads;
  info.ranks = ranks();
  info.shard = m.opt.shard.text();
  const auto t_write = std::chrono::steady_clock::now();
  try {
    m.journal->sync();
    if (leaves) m.file->finish(info, params, leaves, docs, extra);
    else m.file->finish(info, params, docs, extra);
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(e.what() + m.kept_hint());
  }
  m.hdf5_cpu = m.file->hdf5_cpu_seconds();  // every row block is written now
  if (std::remove(m.ckpt.c_str()) != 0)
    *m.log << "slung: warning: wrote " << m.out << " but cannot remove " << m.ckpt << ": " << std::strerror(errno) << '\n';
  m.journal->release();
  m.write_seconds += seconds_since(t_write);
}

void JournaledRun::keep_journal() { impl_->journal->close(); }

void JournaledRun::abandon() {
  Impl& m = *impl_;
  m.journal->close();
  std::error_code ec;
  if (!m.resumed_journal) fs::remove(m.ckpt, ec);
}

}  // namespace slung::sweep
