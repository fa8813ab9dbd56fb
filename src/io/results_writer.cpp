// Writes the results file of docs/FILE_FORMAT.md in one pass, in run order.
#include <slung/io/results.hpp>

#include "h5util.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <thread>
#include <time.h>
#include <fcntl.h>
#include <filesystem>
#include <optional>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <limits>
#include <map>
#include <unordered_map>
#include <stdexcept>

namespace slung::io {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::size_t kParamBlock = 1024;  // rows of /params flattened at a time

void flatten_into(const nlohmann::json& j, const std::string& prefix,
                  std::vector<std::pair<std::string, nlohmann::json>>& out) {
  auto join = [&](const std::string& k) { return prefix.empty() ? k : prefix + "." + k; };
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) flatten_into(it.value(), join(it.key()), out);
    return;
  }
  if (j.is_array()) {
    if (j.empty()) return;
    const bool nested = std::any_of(j.begin(), j.end(),
                                    [](const nlohmann::json& e) { return e.is_object() || e.is_array(); });
    if (nested) {
      for (std::size_t i = 0; i < j.size(); ++i) flatten_into(j[i], join(std::to_string(i)), out);
      return;
    }
  }
  out.emplace_back(prefix, j);
}

// What one /params column holds, decided from every row (the union).
struct ParamColumn {
  enum Kind { f64, i64, u8, str } kind = f64;
  std::size_t width = 0;  // 0: scalar, k: (n, k)
  std::size_t present = 0;
  bool saw_f64 = false, saw_i64 = false, saw_bool = false, saw_str = false, saw_vec = false,
       saw_other = false;
  H5::DataSet ds;
  std::vector<double> f;
  std::vector<std::int64_t> i;
  std::vector<std::uint8_t> u;
  std::vector<std::string> s;
  h5::StringChecksum checksum;
};

bool numeric_array(const nlohmann::json& v) {
  return v.is_array() && std::all_of(v.begin(), v.end(), [](const nlohmann::json& e) {
           return e.is_number() || e.is_boolean() || e.is_null();
         });
}

void observe(ParamColumn& c, const nlohmann::json& v) {
  if (v.is_null()) return;  // missing
  ++c.present;
  if (v.is_boolean()) c.saw_bool = true;
  else if (v.is_number_integer()) c.saw_i64 = true;
  else if (v.is_number()) c.saw_f64 = true;
  else if (v.is_string()) c.saw_str = true;
  else if (numeric_array(v)) { c.saw_vec = true; c.width = std::max(c.width, v.size()); }
  else c.saw_other = true;
}

void decide(ParamColumn& c, std::size_t n_rows) {
  if (c.saw_str || c.saw_other) { c.kind = ParamColumn::str; c.width = 0; return; }
  if (c.saw_vec) { c.kind = ParamColumn::f64; c.width = std::max<std::size_t>(c.width, 1); return; }
  c.width = 0;
  const int kinds = int(c.saw_f64) + int(c.saw_i64) + int(c.saw_bool);
  if (c.saw_f64 || kinds > 1 || c.present < n_rows) c.kind = ParamColumn::f64;
  else if (c.saw_i64) c.kind = ParamColumn::i64;
  else c.kind = ParamColumn::u8;
}

double as_double(const nlohmann::json& v) {
  if (v.is_boolean()) return v.get<bool>() ? 1.0 : 0.0;
  if (v.is_number()) return v.get<double>();
  return kNaN;
}

void put(ParamColumn& c, std::size_t r, const nlohmann::json* v) {
  switch (c.kind) {
    case ParamColumn::str:
      c.s[r] = (!v || v->is_null()) ? std::string() : v->is_string() ? v->get<std::string>() : v->dump();
      break;
    case ParamColumn::i64: c.i[r] = v->get<std::int64_t>(); break;
    case ParamColumn::u8: c.u[r] = v->get<bool>() ? 1 : 0; break;
    case ParamColumn::f64:
      if (c.width == 0) {
        c.f[r] = v ? as_double(*v) : kNaN;
      } else {
        double* row = &c.f[r * c.width];
        std::fill(row, row + c.width, kNaN);
        if (!v) break;
        if (v->is_array()) {
          for (std::size_t k = 0; k < v->size() && k < c.width; ++k) row[k] = as_double((*v)[k]);
        } else {
          row[0] = as_double(*v);
        }
      }
      break;
  }
}

constexpr std::size_t kRowBlock = ResultsFileWriter::kRowBlock;

H5::DataSet make_dataset(const H5::Group& g, const std::string& name, const H5::DataType& type,
                         const std::vector<hsize_t>& dims) {
  H5::DataSpace space(static_cast<int>(dims.size()), dims.data());
  return g.createDataSet(name, type, space, h5::dataset_props(dims));
}

// Rows [offset, offset + count) of a per-run dataset (whole inner dimensions).
void write_rows_block(H5::DataSet& ds, const H5::DataType& mem, const void* data, hsize_t offset, hsize_t count) {
  if (count == 0) return;
  std::vector<hsize_t> dims = h5::dims_of(ds);
  H5::DataSpace file_space = ds.getSpace();
  std::vector<hsize_t> start(dims.size(), 0);
  start[0] = offset;
  dims[0] = count;
  file_space.selectHyperslab(H5S_SELECT_SET, dims.data(), start.data());
  H5::DataSpace mem_space(static_cast<int>(dims.size()), dims.data());
  ds.write(data, mem, mem_space, file_space);
}

void describe(const H5::H5Object& obj, const std::string& unit, const std::string& description) {
  h5::attr_str(obj, "units", unit);
  h5::attr_str(obj, "description", description);
}

// Per-run datasets with the `run` dimension scale attached: extendible
// (rows appended block by block) or of `n` rows (written at the end).
// attach_all() attaches the scale to every dataset made since, in one pass
// after they exist: each attach rewrites the scale's list of attached
// datasets, and with other objects allocated between two rewrites the
// freed lists could not be reused (a 64-UAV file of 1 MB of data was
// 130 MB; docs/FILE_FORMAT.md "Size").
class PerRun {
 public:
  explicit PerRun(const H5::DataSet& run) : run_(run) {}
  H5::DataSet make(const H5::Group& g, const std::string& name, const H5::DataType& type, std::size_t width = 0,
                   std::optional<hsize_t> fixed_rows = std::nullopt) {
    std::vector<hsize_t> dims{fixed_rows.value_or(0)};
    if (width > 0) dims.push_back(width);
    std::vector<hsize_t> max_dims = dims;
    if (!fixed_rows) max_dims[0] = H5S_UNLIMITED;
    H5::DataSpace space(static_cast<int>(dims.size()), dims.data(), max_dims.data());
    const bool vlen = H5Tis_variable_str(type.getId()) > 0;
    H5::DataSet ds = g.createDataSet(name, type, space, h5::dataset_props(dims, kRowBlock, !fixed_rows, vlen));
    pending_.emplace_back(ds, name);
    return ds;
  }
  void attach_all() {
    for (const auto& [ds, name] : pending_)
      if (H5DSattach_scale(ds.getId(), run_.getId(), 0) < 0)
        throw std::runtime_error("HDF5: cannot attach the run scale to " + name + ": " + h5::error_cause());
    pending_.clear();
  }

 private:
  H5::DataSet run_;
  std::vector<std::pair<H5::DataSet, std::string>> pending_;
};

using ParamsOf = std::function<nlohmann::json(std::size_t row)>;
using LeavesOf = ResultsFileWriter::LeavesOf;
using Leaves = std::vector<std::pair<std::string, nlohmann::json>>;

// body(r) for r < count on every OpenMP thread, the first exception rethrown
// here: resolving every run's scenario for /params on one thread would make
// the file's last step long (bench/README.md "The streaming writer").
template <class Body>
void for_rows_in_parallel(std::size_t count, Body&& body) {
  std::exception_ptr error;
  const long n = static_cast<long>(count);
#pragma omp parallel for schedule(dynamic, 16)
  for (long r = 0; r < n; ++r) {
    try {
      body(static_cast<std::size_t>(r));
    } catch (...) {
#pragma omp critical(slung_params_error)
      if (!error) error = std::current_exception();
    }
  }
  if (error) std::rethrow_exception(error);
}

// The flattened /params of rows [first, first + count).
std::vector<Leaves> flatten_block(const LeavesOf& leaves, std::size_t first, std::size_t count) {
  std::vector<Leaves> out(count);
  for_rows_in_parallel(count, [&](std::size_t r) { out[r] = leaves(first + r); });
  return out;
}

void write_params(PerRun& pr, const H5::Group& g, const LeavesOf& params, const ParamDocs& param_docs,
                  std::size_t n, const std::function<void(std::uint64_t bytes)>& reserve) {
  std::map<std::string, ParamColumn> cols;  // by path: the datasets' order
  {
    std::unordered_map<std::string, ParamColumn*> seen;
    for (std::size_t r0 = 0; r0 < n; r0 += kParamBlock)
      for (const Leaves& row : flatten_block(params, r0, std::min(kParamBlock, n - r0)))
        for (const auto& [path, value] : row) {
          ParamColumn*& c = seen[path];
          if (!c) c = &cols[path];
          observe(*c, value);
        }
  }
  for (auto it = cols.begin(); it != cols.end();) {
    if (it->second.present == 0) it = cols.erase(it);  // null in every run: nothing to store
    else { decide(it->second, n); ++it; }
  }
  for (auto& [path, c] : cols) {
    switch (c.kind) {
      case ParamColumn::f64: c.ds = pr.make(g, path, H5::PredType::IEEE_F64LE, c.width, n); break;
      case ParamColumn::i64: c.ds = pr.make(g, path, H5::PredType::STD_I64LE, 0, n); break;
      case ParamColumn::u8: c.ds = pr.make(g, path, H5::PredType::STD_U8LE, 0, n); break;
      case ParamColumn::str: c.ds = pr.make(g, path, h5::vlen_str(), 0, n); break;
    }
    std::pair<std::string, std::string> doc{"", ""};
    if (param_docs) doc = param_docs(path);
    if (doc.second.empty()) doc.second = "scenario key " + path + " (resolved)";
    describe(c.ds, doc.first, doc.second);
  }
  pr.attach_all();
  std::unordered_map<std::string, ParamColumn*> index;
  for (auto& [path, c] : cols) index.emplace(path, &c);
  for (std::size_t r0 = 0; r0 < n; r0 += kParamBlock) {
    const std::size_t count = std::min(kParamBlock, n - r0);
    for (auto& [path, c] : cols) {
      const std::size_t w = std::max<std::size_t>(c.width, 1);
      if (c.kind == ParamColumn::f64) c.f.assign(count * w, kNaN);
      if (c.kind == ParamColumn::i64) c.i.assign(count, 0);
      if (c.kind == ParamColumn::u8) c.u.assign(count, 0);
      if (c.kind == ParamColumn::str) c.s.assign(count, std::string());
    }
    std::uint64_t bytes = 0;
    for (auto& [path, c] : cols) bytes += count * 8 * std::max<std::size_t>(c.width, 1);
    // Buffers start as "missing" (NaN, ""); int64 and uint8 columns are only chosen when every row has the leaf.
    // Rows are independent, so each thread fills its own rows of every column.
    for_rows_in_parallel(count, [&](std::size_t r) {
      for (const auto& [path, value] : params(r0 + r)) {
        const auto it = index.find(path);
        if (it != index.end() && !value.is_null()) put(*it->second, r, &value);
      }
    });
    for (auto& [path, c] : cols)
      for (const std::string& text : c.s) bytes += text.size() + 16;
    reserve(bytes);
    for (auto& [path, c] : cols) {
      switch (c.kind) {
        case ParamColumn::f64: write_rows_block(c.ds, H5::PredType::NATIVE_DOUBLE, c.f.data(), r0, count); break;
        case ParamColumn::i64: write_rows_block(c.ds, H5::PredType::NATIVE_INT64, c.i.data(), r0, count); break;
        case ParamColumn::u8: write_rows_block(c.ds, H5::PredType::NATIVE_UINT8, c.u.data(), r0, count); break;
        case ParamColumn::str: h5::write_strings(c.ds, c.s, c.s.size(), r0, &c.checksum); break;
      }
    }
  }
  for (auto& [path, c] : cols)
    if (c.kind == ParamColumn::str) h5::attr_str(c.ds, "checksum", c.checksum.text());
}

void write_trajectory(const H5::Group& parent, std::uint64_t run, RunStatus status, const Trajectory& tr) {
  H5::Group g = h5::make_group(parent, std::to_string(run));
  h5::attr_i64(g, "run", static_cast<std::int64_t>(run));
  h5::attr_str(g, "status", to_string(status));
  nlohmann::json names = nlohmann::json::array({"t"});
  for (const Series& s : tr.series) names.push_back(s.name);
  h5::attr_str(g, "series", names.dump());
  const hsize_t T = tr.t.size();
  {
    H5::DataSet ds = make_dataset(g, "t", H5::PredType::IEEE_F64LE, {T});
    if (T) ds.write(tr.t.data(), H5::PredType::NATIVE_DOUBLE);
    describe(ds, "s", "observer sample time");
  }
  for (const Series& s : tr.series) {
    std::vector<hsize_t> dims{T};
    hsize_t inner = 1;
    for (std::size_t d : s.inner_shape) { dims.push_back(d); inner *= d; }
    if (s.data.size() != T * inner)
      throw std::runtime_error("trajectory series " + s.name + " of run " + std::to_string(run) +
                               " has " + std::to_string(s.data.size()) + " values, expected " +
                               std::to_string(T * inner));
    H5::DataSet ds = make_dataset(g, s.name, H5::PredType::IEEE_F64LE, dims);
    if (!s.data.empty()) ds.write(s.data.data(), H5::PredType::NATIVE_DOUBLE);
    describe(ds, s.unit, s.description);
  }
}

void write_extra(H5::Group& root, const ExtraGroup& x) {
  H5::Group g = root;
  for (std::size_t start = 0; start <= x.path.size();) {
    const std::size_t slash = std::min(x.path.find('/', start), x.path.size());
    const std::string name = x.path.substr(start, slash - start);
    g = H5Lexists(g.getId(), name.c_str(), H5P_DEFAULT) > 0 ? g.openGroup(name) : h5::make_group(g, name);
    start = slash + 1;
  }
  for (const ExtraDataset& d : x.datasets) {
    const hsize_t n = d.values.size();
    if (d.integer) {
      std::vector<std::int64_t> v(d.values.begin(), d.values.end());
      H5::DataSet ds = make_dataset(g, d.name, H5::PredType::STD_I64LE, {n});
      if (n) ds.write(v.data(), H5::PredType::NATIVE_INT64);
      describe(ds, d.units, d.description);
    } else {
      H5::DataSet ds = make_dataset(g, d.name, H5::PredType::IEEE_F64LE, {n});
      if (n) ds.write(d.values.data(), H5::PredType::NATIVE_DOUBLE);
      describe(ds, d.units, d.description);
    }
  }
  for (const auto& [name, value] : x.text) h5::attr_str(g, name, value);
  for (const auto& [name, value] : x.numbers) {
    H5::Attribute a = g.createAttribute(name, H5::PredType::IEEE_F64LE, H5::DataSpace(H5S_SCALAR));
    a.write(H5::PredType::NATIVE_DOUBLE, &value);
  }
}

}  // namespace

bool is_nondeterministic_column(const std::string& name) { return name.find("wall") != std::string::npos; }

bool is_design_bookkeeping(const std::string& path) { return !path.empty() && path[0] == '_'; }

ResultRow make_row(std::uint64_t run, std::uint64_t seed, const RunResult& result) {
  ResultRow r;
  r.run = run;
  r.seed = seed;
  r.status = result.status;
  r.message = result.message;
  r.t_fail = result.t_fail < 0.0 ? kNaN : result.t_fail;
  r.metrics = result.metrics;
  r.uub = result.uub;
  return r;
}

std::vector<std::pair<std::string, nlohmann::json>> flatten_params(const nlohmann::json& resolved) {
  std::vector<std::pair<std::string, nlohmann::json>> out;
  flatten_into(resolved, "", out);
  return out;
}

std::string utc_now_iso8601() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// ---------------------------------------------------------------- writer

namespace {
std::atomic<int> g_abandoned_files{0};
}  // namespace

bool hdf5_file_abandoned() { return g_abandoned_files.load() > 0; }

double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Up to kRowBlock rows, column by column, as the datasets take them: append
// copies a row's values in (no allocation once the block exists), and the
// HDF5 thread writes each column from one buffer. Blocks are reused.
struct ColumnBlock {
  std::size_t count = 0;
  std::vector<std::int64_t> runs;
  std::vector<std::int8_t> statuses;
  std::vector<std::string> messages;
  std::vector<double> t_fail;
  std::vector<std::uint64_t> seeds;
  std::vector<double> metrics, uub;  // column k of row r at [k * kRowBlock + r]
  std::uint64_t bytes = 0;           // what the rows take in the file, roughly (for reserve)

  ColumnBlock(std::size_t n_metrics, std::size_t n_uub)
      : runs(kRowBlock), statuses(kRowBlock), messages(kRowBlock), t_fail(kRowBlock), seeds(kRowBlock),
        metrics(n_metrics * kRowBlock), uub(n_uub * kRowBlock) {}
  std::size_t n_metrics() const { return metrics.size() / kRowBlock; }
  std::size_t n_uub() const { return uub.size() / kRowBlock; }
  void add(const ResultRow& row) {
    const std::size_t r = count++;
    runs[r] = static_cast<std::int64_t>(row.run);
    statuses[r] = static_cast<std::int8_t>(row.status);
    messages[r] = row.message;
    t_fail[r] = row.t_fail;
    seeds[r] = row.seed;
    auto put = [r](std::vector<double>& cols, std::size_t n_cols, const std::vector<double>& values) {
      for (std::size_t k = 0; k < n_cols; ++k) cols[k * kRowBlock + r] = k < values.size() ? values[k] : kNaN;
    };
    put(metrics, n_metrics(), row.metrics);
    put(uub, n_uub(), row.uub);
    bytes += 8 * (5 + n_metrics() + n_uub()) + row.message.size() + 32;
  }
  void clear() {
    count = 0;
    bytes = 0;
  }
};

// The HDF5 half of the writer on a thread of its own: deflate and HDF5's
// calls per column per block overlap the caller's half (the runner's
// journal and reorder window, an MPI root's receiving), so the writing
// process's rate is that of the slower half, not of their sum
// (bench/README.md "The streaming writer").
// Tasks run one at a time in submission order, so the file is the one a
// single thread would write; at most kMaxPendingBytes of them wait. The
// first failure stops the rest and is rethrown to the caller.
class WriteBehind {
 public:
  static constexpr std::uint64_t kMaxPendingBytes = 16u << 20;

  ~WriteBehind() { stop(true); }

  void submit(std::function<void()> task, std::uint64_t bytes) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (!thread_.joinable()) thread_ = std::thread([this] { work(); });
    space_.wait(lock, [&] { return error_ || tasks_.empty() || pending_bytes_ + bytes <= kMaxPendingBytes; });
    if (error_) std::rethrow_exception(error_);
    tasks_.push_back({std::move(task), bytes});
    pending_bytes_ += bytes;
    ready_.notify_one();
  }
  // Waits until every task ran; rethrows the first failure.
  void drain() {
    std::unique_lock<std::mutex> lock(mutex_);
    space_.wait(lock, [&] { return error_ || (tasks_.empty() && !busy_); });
    if (error_) std::rethrow_exception(error_);
  }
  // Runs what is queued, then ends the thread; with `drop_pending`, drops it
  // instead (the file is being thrown away).
  void stop(bool drop_pending = false) noexcept {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stopping_ = true;
      if (drop_pending) {
        tasks_.clear();
        pending_bytes_ = 0;
      }
    }
    ready_.notify_all();
    if (thread_.joinable()) thread_.join();
  }
  double cpu_seconds() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return cpu_seconds_;
  }

 private:
  void work() {
    h5::capture_errors();  // HDF5's error handler is per thread (a thread-safe build)
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      ready_.wait(lock, [&] { return stopping_ || !tasks_.empty(); });
      if (tasks_.empty() || error_) return;
      Task t = std::move(tasks_.front());
      tasks_.pop_front();
      busy_ = true;
      lock.unlock();
      std::exception_ptr failed;
      const double t0 = thread_cpu_seconds();
      try {
        t.run();
      } catch (...) {
        failed = std::current_exception();
      }
      const double used = thread_cpu_seconds() - t0;
      lock.lock();
      busy_ = false;
      cpu_seconds_ += used;
      pending_bytes_ -= std::min(pending_bytes_, t.bytes);  // 0 after a drop
      if (failed && !error_) error_ = failed;
      space_.notify_all();
      if (error_) return;
    }
  }

  struct Task {
    std::function<void()> run;
    std::uint64_t bytes = 0;
  };
  mutable std::mutex mutex_;
  std::condition_variable ready_, space_;
  std::deque<Task> tasks_;
  std::uint64_t pending_bytes_ = 0;
  bool busy_ = false, stopping_ = false;
  std::exception_ptr error_;
  double cpu_seconds_ = 0.0;
  std::thread thread_;
};

struct ResultsFileWriter::Impl {
  std::string path, tmp;
  Columns columns;
  H5::H5File file;
  H5::DataSet run, status, message, t_fail, seed;
  std::vector<H5::DataSet> metric_ds, uub_ds;
  H5::Group trajectories;
  h5::StringChecksum message_checksum;
  std::unique_ptr<ColumnBlock> collecting;  // rows not yet handed to the HDF5 thread
  std::uint64_t submitted = 0;              // rows handed to it
  std::mutex spare_mutex;
  std::vector<std::unique_ptr<ColumnBlock>> spare;  // written blocks, for reuse
  std::uint64_t n = 0;                // rows in the file (the HDF5 thread's count)
  std::uint64_t n_ok = 0, n_failed = 0, last_run = 0;
  bool finished = false;
  WriteBehind behind;

  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error("cannot write " + path + ": " + what);
  }
  // Runs `body`, turning an HDF5 failure into one message naming the file and the cause.
  template <class F>
  void checked(const std::string& doing, F&& body) {
    h5::reset_error_cause();
    try {
      body();
    } catch (const H5::Exception&) {
      broken = true;
      fail(doing + ": " + h5::error_cause());
    }
  }
  void write_block(const ColumnBlock& block);
  std::unique_ptr<ColumnBlock> fresh_block() {
    {
      std::lock_guard<std::mutex> lock(spare_mutex);
      if (!spare.empty()) {
        std::unique_ptr<ColumnBlock> b = std::move(spare.back());
        spare.pop_back();
        b->clear();
        return b;
      }
    }
    return std::make_unique<ColumnBlock>(columns.metrics.size(), columns.uub.size());
  }
  // Hands the rows collected so far to the HDF5 thread.
  void submit_block() {
    if (!collecting || collecting->count == 0) return;
    submitted += collecting->count;
    const std::uint64_t bytes = collecting->bytes;
    std::shared_ptr<ColumnBlock> block(collecting.release());
    collecting = fresh_block();
    behind.submit(
        [this, block] {
          checked("writing rows", [&] { write_block(*block); });
          std::lock_guard<std::mutex> lock(spare_mutex);
          if (block.use_count() == 1) spare.push_back(std::make_unique<ColumnBlock>(std::move(*block)));
        },
        bytes);
  }
  // Each write reaches the disk while its reservation covers it (see reserve).
  int trajectories_unflushed = 0;
  void flush_to_disk() {
    if (H5Fflush(file.getId(), H5F_SCOPE_LOCAL) < 0) throw H5::FileIException("H5Fflush", "flush failed");
    trajectories_unflushed = 0;
  }

  // HDF5 1.10 cannot recover from a failed write: a later flush or close
  // fails again ("slist already enabled?") or crashes. So HDF5 never meets a
  // full disk: before each write the file's blocks are reserved ahead
  // (fallocate, KEEP_SIZE) for that write plus a margin for the metadata a
  // close flushes, each write is flushed at once, and a full disk is found
  // here, by slung, with the file still closable. Filesystems without
  // fallocate go without (hdf5_file_abandoned).
  static constexpr std::uint64_t kMargin = 512u << 10;
  static constexpr std::uint64_t kReserveStep = 4u << 20;
  int fd = -1;
  bool can_reserve = true;
  std::uint64_t reserved = 0;  // bytes from offset 0 known to be allocated
  void reserve(std::uint64_t bytes) {
    if (!can_reserve) return;
    if (fd < 0) {
      void* handle = nullptr;
      if (H5Fget_vfd_handle(file.getId(), H5P_DEFAULT, &handle) < 0 || !handle) {
        can_reserve = false;
        return;
      }
      fd = *static_cast<int*>(handle);
    }
    hsize_t size = 0;
    if (H5Fget_filesize(file.getId(), &size) < 0) size = reserved;
    const std::uint64_t need = size + bytes + kMargin;
    if (need <= reserved) return;
    const std::uint64_t target = need + kReserveStep;
    const int rc = ::fallocate(fd, FALLOC_FL_KEEP_SIZE, 0, static_cast<off_t>(target));
    if (rc == 0) {
      reserved = target;
      return;
    }
    if (errno == EOPNOTSUPP || errno == ENOSYS) {
      can_reserve = false;
      return;
    }
    // Could the bare need fit without the step ahead?
    if (::fallocate(fd, FALLOC_FL_KEEP_SIZE, 0, static_cast<off_t>(need)) == 0) {
      reserved = need;
      return;
    }
    fail(std::string(std::strerror(errno)) + " (" + std::to_string((need - size) >> 10) + " KiB more needed)");
  }
  // Frees the reserved blocks past the end of the closed file.
  static void release_reservation(int file_fd) {
    struct stat st {};
    if (::fstat(file_fd, &st) == 0)
      ::fallocate(file_fd, FALLOC_FL_PUNCH_HOLE | FALLOC_FL_KEEP_SIZE, st.st_size, off_t{1} << 40);
  }
  // Throws the unfinished file away. Its descriptor is first pointed at an
  // anonymous in-memory file, so that the close's last writes cannot meet
  // the full disk that may have stopped it.
  void discard() noexcept {
    if (!broken) {
      void* handle = nullptr;
      if (file.getId() >= 0 && H5Fget_vfd_handle(file.getId(), H5P_DEFAULT, &handle) >= 0 && handle) {
        const int mem = ::memfd_create("slung-discarded", MFD_CLOEXEC);
        if (mem >= 0) {
          ::dup2(mem, *static_cast<int*>(handle));
          ::close(mem);
        }
      }
      try {
        file.close();  // strong close: every open object goes with it
      } catch (...) {
        broken = true;
      }
    }
    if (broken) abandon();
    std::remove(tmp.c_str());
  }
  // Once HDF5 itself met a write error it cannot close the file again (a
  // second close of a failed one crashes HDF5 1.10): every object stays open.
  void abandon() {
    auto keep = [](const H5::IdComponent& obj) {
      const hid_t id = obj.getId();
      if (id >= 0 && H5Iis_valid(id) > 0) H5Iinc_ref(id);
    };
    keep(run), keep(status), keep(message), keep(t_fail), keep(seed), keep(trajectories), keep(file);
    for (const H5::DataSet& d : metric_ds) keep(d);
    for (const H5::DataSet& d : uub_ds) keep(d);
    g_abandoned_files.fetch_add(1);
  }
  bool broken = false;
};

void ResultsFileWriter::Impl::write_block(const ColumnBlock& block) {
  const std::size_t count = block.count;
  if (count == 0) return;
  reserve(block.bytes);
  const hsize_t rows = n + count;
  auto write_column = [&](H5::DataSet& ds, const H5::DataType& mem, const void* data) {
    h5::extend_rows(ds, rows);
    write_rows_block(ds, mem, data, n, count);
  };
  write_column(run, H5::PredType::NATIVE_INT64, block.runs.data());
  write_column(status, h5::status_enum(), block.statuses.data());
  h5::extend_rows(message, rows);
  h5::write_strings(message, block.messages, count, n, &message_checksum);
  write_column(t_fail, H5::PredType::NATIVE_DOUBLE, block.t_fail.data());
  write_column(seed, H5::PredType::NATIVE_UINT64, block.seeds.data());
  for (std::size_t k = 0; k < metric_ds.size(); ++k)
    write_column(metric_ds[k], H5::PredType::NATIVE_DOUBLE, &block.metrics[k * kRowBlock]);
  for (std::size_t k = 0; k < uub_ds.size(); ++k)
    write_column(uub_ds[k], H5::PredType::NATIVE_DOUBLE, &block.uub[k * kRowBlock]);
  flush_to_disk();
  n = rows;
}

ResultsFileWriter::ResultsFileWriter(const std::string& path, Columns columns) : impl_(std::make_unique<Impl>()) {
  Impl& w = *impl_;
  w.path = path;
  w.tmp = path + ".tmp";
  w.columns = std::move(columns);
  w.collecting = w.fresh_block();
  std::remove(w.tmp.c_str());
  h5::capture_errors();
  try {
    create();
  } catch (...) {
    w.discard();
    throw;
  }
}

void ResultsFileWriter::create() {
  Impl& w = *impl_;
  w.checked("creating the file", [&] {
    H5::FileCreatPropList fcpl;
    H5Pset_obj_track_times(fcpl.getId(), false);
    fcpl.setUserblock(h5::kUserBlock);  // for the whole-file checksum
    w.file = H5::H5File(w.tmp, H5F_ACC_TRUNC, fcpl, h5::file_access_props());
    H5::Group root = w.file.openGroup("/");
    {
      // Dense attribute storage from the first attribute: the scale's list of
      // attached datasets outgrows an object header with large teams.
      H5::DSetCreatPropList p = h5::dataset_props({0}, kRowBlock, true);
      H5Pset_attr_phase_change(p.getId(), 0, 0);
      const hsize_t zero = 0, unlimited = H5S_UNLIMITED;
      w.run = root.createDataSet("run", H5::PredType::STD_I64LE, H5::DataSpace(1, &zero, &unlimited), p);
    }
    describe(w.run, "", "run index in the sweep (dimension scale)");
    if (H5DSset_scale(w.run.getId(), "run") < 0) throw std::runtime_error("HDF5: cannot make /run a scale");
    PerRun pr(w.run);
    w.status = pr.make(root, "status", h5::status_enum());
    describe(w.status, "", "run status (MODEL.md §8)");
    w.message = pr.make(root, "status_message", h5::vlen_str());
    describe(w.message, "", "why the run failed, or warnings (empty if none)");
    w.t_fail = pr.make(root, "t_fail", H5::PredType::IEEE_F64LE);
    describe(w.t_fail, "s", "time of failure (NaN if the run did not fail)");
    w.seed = pr.make(root, "seed", H5::PredType::STD_U64LE);
    describe(w.seed, "", "the run's random stream seed, from (spec seed, run index)");
    auto make_columns = [&](const char* group, const std::vector<ColumnInfo>& cols, std::vector<H5::DataSet>& out) {
      H5::Group g = h5::make_group(root, group);
      nlohmann::json order = nlohmann::json::array();
      for (const ColumnInfo& c : cols) order.push_back(c.name);
      h5::attr_str(g, "columns", order.dump());
      for (const ColumnInfo& c : cols) {
        out.push_back(pr.make(g, c.name, H5::PredType::IEEE_F64LE));
        describe(out.back(), c.unit, c.description);
        if (is_nondeterministic_column(c.name)) h5::attr_i64(out.back(), "nondeterministic", 1);
      }
    };
    make_columns("metrics", w.columns.metrics, w.metric_ds);
    make_columns("uub", w.columns.uub, w.uub_ds);
    pr.attach_all();
    w.trajectories = h5::make_group(root, "trajectories");
  });
  w.reserve(0);
}

ResultsFileWriter::~ResultsFileWriter() {
  if (!impl_) return;
  impl_->behind.stop(!impl_->finished);
  if (!impl_->finished) impl_->discard();
}

std::uint64_t ResultsFileWriter::rows() const { return impl_->submitted + impl_->collecting->count; }

double ResultsFileWriter::hdf5_cpu_seconds() const { return impl_->behind.cpu_seconds(); }

void ResultsFileWriter::append(const ResultRow& row) {
  Impl& w = *impl_;
  if (rows() > 0 && row.run <= w.last_run)
    throw std::logic_error("ResultsFileWriter: rows not in ascending run order");
  w.last_run = row.run;
  w.n_ok += row.status == RunStatus::ok;
  w.n_failed += row.status != RunStatus::ok && row.status != RunStatus::not_run;
  w.collecting->add(row);
  if (w.collecting->count >= kRowBlock) w.submit_block();
}

void ResultsFileWriter::append_trajectory(std::uint64_t run, RunStatus status, Trajectory trajectory) {
  Impl& w = *impl_;
  std::uint64_t bytes = 8 * trajectory.t.size() + (64u << 10);
  for (const Series& sr : trajectory.series) bytes += 8 * sr.data.size();
  auto tr = std::make_shared<Trajectory>(std::move(trajectory));
  w.behind.submit(
      [&w, run, status, tr, bytes] {
        w.reserve(bytes);
        w.checked("writing the trajectory of run " + std::to_string(run), [&] {
          write_trajectory(w.trajectories, run, status, *tr);
          // An HDF5 flush costs time in proportion to the metadata cache
          // (H5C_set_slist_enabled walks it), so kept trajectories are
          // flushed in eights: their unflushed metadata (a few KiB each)
          // stays well inside the reservation's margin.
          if (++w.trajectories_unflushed >= 8) w.flush_to_disk();
        });
      },
      bytes);
}

void ResultsFileWriter::finish(const FileInfo& in, const ParamsOf& params, const ParamDocs& param_docs,
                               const std::vector<ExtraGroup>& extra) {
  finish(in, params, params ? LeavesOf([&params](std::size_t r) { return flatten_params(params(r)); }) : LeavesOf(),
         param_docs, extra);
}

void ResultsFileWriter::finish(const FileInfo& in, const ParamsOf& params, const LeavesOf& leaves,
                               const ParamDocs& param_docs, const std::vector<ExtraGroup>& extra) {
  Impl& w = *impl_;
  w.submit_block();
  w.behind.drain();
  w.behind.stop();  // HDF5 from this thread only, from here on
  w.checked("writing /params and the attributes", [&] {
    H5::Group root = w.file.openGroup("/");
    FileInfo info = in;
    info.n_runs = w.n;
    info.n_ok = w.n_ok;
    info.n_failed = w.n_failed;
    h5::attr_i64(root, "format_version", kFormatVersion);
    h5::attr_str(root, "tool_version", info.tool_version);
    h5::attr_str(root, "git_sha", info.git_sha);
    h5::attr_str(root, "spec", info.spec);
    h5::attr_str(root, "spec_hash", info.spec_hash);
    h5::attr_str(root, "spec_name", info.spec_name);
    h5::attr_str(root, "created", info.created.empty() ? utc_now_iso8601() : info.created);
    h5::attr_i64(root, "threads", info.threads);
    h5::attr_i64(root, "ranks", info.ranks);
    h5::attr_u64(root, "n_runs", info.n_runs);
    h5::attr_u64(root, "n_runs_total", info.n_runs_total);
    h5::attr_u64(root, "n_ok", info.n_ok);
    h5::attr_u64(root, "n_failed", info.n_failed);
    h5::attr_i64(root, "n_uav", info.n_uav);
    h5::attr_str(root, "varied_params", nlohmann::json(info.varied_params).dump());
    h5::attr_str(root, "shard", info.shard);
    if (!info.replay_of.empty()) {
      h5::attr_str(root, "replay_of", info.replay_of);
      h5::attr_u64(root, "replay_run", info.replay_run);
    }
    h5::attr_str(root, "nondeterministic_attributes", R"(["created","threads","ranks"])");
    h5::attr_str(w.message, "checksum", w.message_checksum.text());
    const H5::Group group = h5::make_group(root, "params");
    if (params) {
      PerRun pr(w.run);
      write_params(pr, group, leaves, param_docs, w.n, [&w](std::uint64_t b) { w.reserve(b); });
      // A one-run file (sim, replay) also keeps its resolved scenario as one JSON text: `slung sim` takes it
      // back, so without the design's bookkeeping columns (`_saltelli.*`), which are no scenario keys.
      if (w.n == 1) {
        nlohmann::json scenario = params(0);
        for (auto it = scenario.begin(); it != scenario.end();)
          it = is_design_bookkeeping(it.key()) ? scenario.erase(it) : std::next(it);
        h5::attr_str(group, "scenario", scenario.dump(2) + "\n");
      }
    }
    for (const ExtraGroup& x : extra) write_extra(root, x);
  });
  w.checked("closing the file", [&] {
    if (H5Fflush(w.file.getId(), H5F_SCOPE_GLOBAL) < 0) throw H5::FileIException("H5Fflush", "flush failed");
    w.run.close();
    w.status.close();
    w.message.close();
    w.t_fail.close();
    w.seed.close();
    for (H5::DataSet& d : w.metric_ds) d.close();
    for (H5::DataSet& d : w.uub_ds) d.close();
    w.trajectories.close();
    w.file.close();
  });
  // On disk before it takes the name, and the name on disk before the caller drops the checkpoint.
  const int fd = ::open(w.tmp.c_str(), O_RDWR | O_CLOEXEC);
  if (fd >= 0) {
    Impl::release_reservation(fd);
    try {
      h5::stamp_file_checksum(fd, w.path);
    } catch (...) {
      ::close(fd);
      std::remove(w.tmp.c_str());
      w.finished = true;  // closed already: nothing left to discard
      throw;
    }
  }
  if (fd < 0 || ::fsync(fd) != 0) {
    const std::string why = std::strerror(errno);
    if (fd >= 0) ::close(fd);
    w.fail("syncing " + w.tmp + ": " + why);
  }
  ::close(fd);
  if (std::rename(w.tmp.c_str(), w.path.c_str()) != 0) w.fail("renaming " + w.tmp + ": " + std::strerror(errno));
  w.finished = true;
  const std::filesystem::path dir = std::filesystem::path(w.path).parent_path();
  const int dfd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    const bool synced = ::fsync(dfd) == 0;
    ::close(dfd);
    if (!synced) w.fail(std::string("syncing its directory: ") + std::strerror(errno));
  }
}

void write_results_file(const std::string& path, const WriteInput& in) {
  if (!in.rows) throw std::logic_error("write_results_file: no rows");
  const std::vector<ResultRow>& rows = *in.rows;
  for (std::size_t r = 1; r < rows.size(); ++r)
    if (rows[r].run <= rows[r - 1].run)
      throw std::logic_error("write_results_file: rows not sorted by run or duplicated");
  ResultsFileWriter writer(path, in.columns);
  for (const ResultRow& row : rows) writer.append(row);
  std::vector<std::uint64_t> truns = in.trajectory_runs;
  std::sort(truns.begin(), truns.end());
  truns.erase(std::unique(truns.begin(), truns.end()), truns.end());
  for (std::uint64_t tr : truns) {
    auto it = std::lower_bound(rows.begin(), rows.end(), tr,
                               [](const ResultRow& r, std::uint64_t v) { return r.run < v; });
    const RunStatus st = (it != rows.end() && it->run == tr) ? it->status : RunStatus::not_run;
    writer.append_trajectory(tr, st, in.load_trajectory(tr));
  }
  writer.finish(in.info, in.params, in.param_docs, in.extra);
}

}  // namespace slung::io
