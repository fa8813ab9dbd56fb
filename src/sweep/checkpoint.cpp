// The checkpoint journal (checkpoint.hpp, docs/FILE_FORMAT.md "Checkpoint").
#include <slung/sweep/checkpoint.hpp>
#include <slung/sweep/executor.hpp>

#include <slung/scenario.hpp>

#include <zlib.h>

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <sys/file.h>
#include <sys/stat.h>
#include <sstream>
#include <unistd.h>

namespace slung::sweep {

namespace {

constexpr char kMagic[8] = {'S', 'L', 'U', 'N', 'G', 'C', 'K', '1'};
constexpr std::uint64_t kNone = std::numeric_limits<std::uint64_t>::max();
constexpr std::uint32_t kMaxRecord = 1u << 30;

std::uint32_t crc32(const char* data, std::size_t n) {
  return static_cast<std::uint32_t>(crc32_z(0, reinterpret_cast<const Bytef*>(data), n));
}

// Little-endian encoding (x86 and ARM are little endian; memcpy keeps bits).
class Out {
 public:
  void u8(std::uint8_t v) { s_.push_back(static_cast<char>(v)); }
  void u32(std::uint32_t v) { raw(&v, 4); }
  void u64(std::uint64_t v) { raw(&v, 8); }
  void i64(std::int64_t v) { raw(&v, 8); }
  void f64(double v) { raw(&v, 8); }
  void str(const std::string& v) { u64(v.size()); s_.append(v); }
  void f64s(const std::vector<double>& v) {
    u64(v.size());
    if (!v.empty()) raw(v.data(), v.size() * 8);
  }
  std::string& data() { return s_; }

 private:
  void raw(const void* p, std::size_t n) { s_.append(static_cast<const char*>(p), n); }
  std::string s_;
};

class In {
 public:
  explicit In(const std::string& s) : s_(s) {}
  std::uint8_t u8() { std::uint8_t v; raw(&v, 1); return v; }
  std::uint32_t u32() { std::uint32_t v; raw(&v, 4); return v; }
  std::uint64_t u64() { std::uint64_t v; raw(&v, 8); return v; }
  std::int64_t i64() { std::int64_t v; raw(&v, 8); return v; }
  double f64() { double v; raw(&v, 8); return v; }
  std::string str() {
    const std::uint64_t n = u64();
    need(n);
    std::string v = s_.substr(pos_, n);
    pos_ += n;
    return v;
  }
  std::vector<double> f64s() {
    const std::uint64_t n = u64();
    need(n * 8);
    std::vector<double> v(n);
    if (n) std::memcpy(v.data(), s_.data() + pos_, n * 8);
    pos_ += n * 8;
    return v;
  }

 private:
  void need(std::uint64_t n) const {
    if (n > s_.size() - pos_) throw std::runtime_error("checkpoint record too short");
  }
  void raw(void* p, std::size_t n) {
    need(n);
    std::memcpy(p, s_.data() + pos_, n);
    pos_ += n;
  }
  const std::string& s_;
  std::size_t pos_ = 0;
};

void write_all(int fd, const char* p, std::size_t n, const std::string& path) {
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error("cannot write checkpoint " + path + ": " + std::strerror(errno));
    }
    p += w;
    n -= static_cast<std::size_t>(w);
  }
}

// Reads the record at `pos`; false at EOF or on a torn/corrupt record.
bool read_record(std::ifstream& f, std::uint64_t pos, std::uint64_t file_size, std::string& payload) {
  if (pos + 8 > file_size) return false;
  f.seekg(static_cast<std::streamoff>(pos));
  std::uint32_t len = 0, crc = 0;
  f.read(reinterpret_cast<char*>(&len), 4);
  f.read(reinterpret_cast<char*>(&crc), 4);
  if (!f || len > kMaxRecord || pos + 8 + len > file_size) return false;
  payload.resize(len);
  f.read(payload.data(), len);
  if (!f) return false;
  return crc32(payload.data(), payload.size()) == crc;
}

Trajectory decode_trajectory(In& in) {
  Trajectory tr;
  tr.t = in.f64s();
  const std::uint64_t ns = in.u64();
  for (std::uint64_t k = 0; k < ns; ++k) {
    Series s;
    s.name = in.str();
    s.unit = in.str();
    s.description = in.str();
    const std::uint64_t nd = in.u64();
    for (std::uint64_t d = 0; d < nd; ++d) s.inner_shape.push_back(in.u64());
    s.data = in.f64s();
    tr.series.push_back(std::move(s));
  }
  return tr;
}

std::string trajectory_payload(std::uint64_t run, const Trajectory& tr) {
  Out o;
  o.u8('T');
  o.u64(run);
  o.f64s(tr.t);
  o.u64(tr.series.size());
  for (const Series& s : tr.series) {
    o.str(s.name);
    o.str(s.unit);
    o.str(s.description);
    o.u64(s.inner_shape.size());
    for (std::size_t d : s.inner_shape) o.u64(d);
    o.f64s(s.data);
  }
  return std::move(o.data());
}

std::string row_payload(const io::ResultRow& r, bool has_trajectory) {
  Out o;
  o.u8('R');
  o.u64(r.run);
  o.u64(r.seed);
  o.u8(static_cast<std::uint8_t>(static_cast<std::int8_t>(r.status)));
  o.f64(r.t_fail);
  o.str(r.message);
  o.f64s(r.metrics);
  o.f64s(r.uub);
  o.u8(has_trajectory ? 1 : 0);
  return std::move(o.data());
}

// The fields after a row record's type byte.
io::ResultRow decode_row(In& in, bool& has_trajectory) {
  io::ResultRow r;
  r.run = in.u64();
  r.seed = in.u64();
  r.status = static_cast<RunStatus>(static_cast<std::int8_t>(in.u8()));
  r.t_fail = in.f64();
  r.message = in.str();
  r.metrics = in.f64s();
  r.uub = in.f64s();
  has_trajectory = in.u8() != 0;
  return r;
}

std::uint64_t file_size_of(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return 0;
  return static_cast<std::uint64_t>(st.st_size);
}

}  // namespace

namespace {

// Walks the intact records of a journal: the header into `header`, then
// on_row(row, row offset, its trajectory's offset or kNone) per row record.
template <class OnRow>
void walk_checkpoint(const std::string& path, CheckpointHeader& header, std::uint64_t& valid_end, bool& torn_tail,
                     std::uint64_t& size, OnRow&& on_row) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError("", "cannot read checkpoint " + path);
  size = file_size_of(path);
  char magic[8] = {};
  f.read(magic, 8);
  if (!f || std::memcmp(magic, kMagic, 8) != 0) throw InputError("", path + ": not a slung checkpoint");
  std::uint64_t pos = 8;
  std::string payload;
  bool have_header = false;
  std::uint64_t last_traj_run = kNone, last_traj_off = kNone;
  while (read_record(f, pos, size, payload)) {
    const std::uint64_t here = pos;
    try {
      In in(payload);
      const char type = static_cast<char>(in.u8());
      if (type == 'H') {
        header.spec_hash = in.str();
        header.n_runs_total = in.u64();
        header.shard_index = in.u64();
        header.shard_count = in.u64();
        header.n_uav = in.i64();
        header.n_metrics = in.u64();
        header.n_uub = in.u64();
        have_header = true;
      } else if (type == 'T') {
        last_traj_run = in.u64();
        last_traj_off = here;
      } else if (type == 'R') {
        bool has_traj = false;
        io::ResultRow r = decode_row(in, has_traj);
        const std::uint64_t traj = has_traj && last_traj_run == r.run ? last_traj_off : kNone;
        on_row(std::move(r), here, traj);
      } else {
        break;  // unknown record type: treat as a corrupt tail
      }
    } catch (const std::runtime_error&) {
      break;
    }
    pos += 8 + payload.size();
  }
  if (!have_header) throw InputError("", path + ": checkpoint has no intact header");
  valid_end = pos;
  torn_tail = pos < size;
}

// The pid holding a flock on `fd`'s file, from /proc/locks; -1 if unknown.
long lock_pid(int fd) {
  struct stat st {};
  if (::fstat(fd, &st) != 0) return -1;
  std::ifstream locks("/proc/locks");
  std::string line;
  while (std::getline(locks, line)) {
    std::istringstream in(line);
    std::string id, kind, advisory, mode, dev;
    long pid = -1;
    if (!(in >> id >> kind) || kind != "FLOCK" || !(in >> advisory >> mode >> pid >> dev)) continue;
    const auto last = dev.rfind(':');
    if (last != std::string::npos && dev.substr(last + 1) == std::to_string(st.st_ino)) return pid;
  }
  return -1;
}

// The output whose journal or lock file `path` is (checkpoint_path's inverse).
std::string output_of(const std::string& path) {
  const std::string suffix = checkpoint_path("");
  return path.size() > suffix.size() && path.compare(path.size() - suffix.size(), suffix.size(), suffix) == 0
             ? path.substr(0, path.size() - suffix.size())
             : path;
}

int open_locked(const std::string& path, int flags) {
  // A writer that ends removes its journal (or lock file) while it holds the
  // lock: a lock won on a file that no longer has this name is on nothing,
  // so open the name again.
  for (int attempt = 0;; ++attempt) {
    const int fd = ::open(path.c_str(), flags, 0644);
    if (fd < 0) throw InputError("--output", "cannot write checkpoint " + path + ": " + std::strerror(errno));
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const long pid = errno == EWOULDBLOCK ? lock_pid(fd) : -1;
      ::close(fd);
      throw second_writer(output_of(path), pid);
    }
    struct stat held {}, named {};
    if (::fstat(fd, &held) == 0 && ::stat(path.c_str(), &named) == 0 && held.st_ino == named.st_ino &&
        held.st_dev == named.st_dev)
      return fd;
    ::close(fd);
    if (attempt >= 100 || !(flags & O_CREAT))
      throw InputError("--output", "cannot lock checkpoint " + path + ": it is removed and made again meanwhile "
                                   "(another slung is writing the same output?)");
  }
}

}  // namespace

CheckpointContents read_checkpoint(const std::string& path) {
  CheckpointContents c;
  walk_checkpoint(path, c.header, c.valid_end, c.torn_tail, c.file_size,
                  [&](io::ResultRow&& r, std::uint64_t, std::uint64_t traj) {
                    if (traj != kNone) c.trajectory_offsets[r.run] = traj;
                    c.rows.push_back(std::move(r));
                  });
  return c;
}

CheckpointIndex scan_checkpoint(const std::string& path) {
  CheckpointIndex c;
  walk_checkpoint(path, c.header, c.valid_end, c.torn_tail, c.file_size,
                  [&](io::ResultRow&& r, std::uint64_t row, std::uint64_t traj) {
                    c.runs.push_back({r.run, row, traj});
                  });
  // The first record of a run wins (a run appears twice only after a crash between two writes of it).
  std::stable_sort(c.runs.begin(), c.runs.end(),
                   [](const CheckpointIndex::Entry& a, const CheckpointIndex::Entry& b) { return a.run < b.run; });
  c.runs.erase(std::unique(c.runs.begin(), c.runs.end(),
                           [](const CheckpointIndex::Entry& a, const CheckpointIndex::Entry& b) { return a.run == b.run; }),
               c.runs.end());
  c.runs.shrink_to_fit();
  return c;
}

CheckpointReader::CheckpointReader(const std::string& path) : path_(path), f_(path, std::ios::binary) {
  if (!f_) throw std::runtime_error("cannot read checkpoint " + path);
}

std::string CheckpointReader::payload_at(std::uint64_t offset, char type) {
  f_.clear();  // the journal grows while it is read: an earlier EOF is not final
  std::string payload;
  if (!read_record(f_, offset, file_size_of(path_), payload) || payload.empty() || payload[0] != type)
    throw std::runtime_error(path_ + ": no intact record at offset " + std::to_string(offset));
  return payload;
}

io::ResultRow CheckpointReader::row(std::uint64_t offset) {
  const std::string payload = payload_at(offset, 'R');
  In in(payload);
  in.u8();
  bool has_traj = false;
  return decode_row(in, has_traj);
}

Trajectory CheckpointReader::trajectory(std::uint64_t offset) {
  const std::string payload = payload_at(offset, 'T');
  In in(payload);
  in.u8();
  in.u64();  // run
  return decode_trajectory(in);
}

CheckpointWriter::CheckpointWriter(int fd, std::uint64_t end, std::string path)
    : fd_(fd), end_(end), path_(std::move(path)) {}

CheckpointWriter::CheckpointWriter(CheckpointWriter&& o) noexcept
    : fd_(o.fd_), end_(o.end_), path_(std::move(o.path_)) {
  o.fd_ = -1;
}

CheckpointWriter& CheckpointWriter::operator=(CheckpointWriter&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = o.fd_;
    end_ = o.end_;
    path_ = std::move(o.path_);
    o.fd_ = -1;
  }
  return *this;
}

CheckpointWriter::~CheckpointWriter() {
  if (fd_ >= 0) ::close(fd_);
}

CheckpointWriter CheckpointWriter::create(const std::string& path, const CheckpointHeader& h) {
  // Locked before it is emptied: a second writer must not truncate the first one's journal.
  const int fd = open_locked(path, O_WRONLY | O_CREAT | O_CLOEXEC);
  CheckpointWriter w(fd, 0, path);
  if (::ftruncate(fd, 0) != 0) throw std::runtime_error("cannot truncate checkpoint " + path + ": " + std::strerror(errno));
  write_all(fd, kMagic, 8, path);
  w.end_ = 8;
  Out o;
  o.u8('H');
  o.str(h.spec_hash);
  o.u64(h.n_runs_total);
  o.u64(h.shard_index);
  o.u64(h.shard_count);
  o.i64(h.n_uav);
  o.u64(h.n_metrics);
  o.u64(h.n_uub);
  w.write_record(o.data());
  w.sync();
  return w;
}

CheckpointWriter CheckpointWriter::append(const std::string& path, std::uint64_t valid_end) {
  const int fd = open_locked(path, O_WRONLY | O_CLOEXEC);
  if (::ftruncate(fd, static_cast<off_t>(valid_end)) != 0 ||
      ::lseek(fd, static_cast<off_t>(valid_end), SEEK_SET) < 0) {
    ::close(fd);
    throw std::runtime_error("cannot truncate checkpoint " + path + ": " + std::strerror(errno));
  }
  return CheckpointWriter(fd, valid_end, path);
}

void CheckpointWriter::write_record(const std::string& payload) {
  char head[8];
  const std::uint32_t len = static_cast<std::uint32_t>(payload.size());
  const std::uint32_t crc = crc32(payload.data(), payload.size());
  std::memcpy(&head[0], &len, 4);
  std::memcpy(&head[4], &crc, 4);
  end_ += 8 + payload.size();
  if (batching_) {
    batch_.append(head, 8);
    batch_ += payload;
    return;
  }
  std::string rec(head, 8);
  rec += payload;
  write_all(fd_, rec.data(), rec.size(), path_);  // one write: a kill leaves a whole or a torn record
}

std::uint64_t CheckpointWriter::write_trajectory(std::uint64_t run, const Trajectory& tr) {
  const std::uint64_t at = end_;
  write_record(trajectory_payload(run, tr));
  return at;
}

std::uint64_t CheckpointWriter::write_row(const io::ResultRow& r, bool has_trajectory) {
  const std::uint64_t at = end_;
  write_record(row_payload(r, has_trajectory));
  return at;
}

void CheckpointWriter::begin_batch() { batching_ = true; }

void CheckpointWriter::flush() {
  batching_ = false;
  if (batch_.empty()) return;
  write_all(fd_, batch_.data(), batch_.size(), path_);
  // The buffer is kept for the next batch (no reallocation per batch), unless
  // trajectories made it large.
  if (batch_.capacity() > (16u << 20)) std::string().swap(batch_);
  else batch_.clear();
}

void CheckpointWriter::sync() {
  flush();
  if (fd_ >= 0 && ::fdatasync(fd_) != 0)
    throw std::runtime_error("cannot sync checkpoint " + path_ + ": " + std::strerror(errno));
}

void CheckpointWriter::close() {
  if (fd_ < 0) return;
  flush();
  const int fd = fd_;
  fd_ = -1;
  const bool synced = ::fdatasync(fd) == 0;
  const int err = errno;
  if (::close(fd) != 0 || !synced)
    throw std::runtime_error("cannot sync checkpoint " + path_ + ": " + std::strerror(synced ? errno : err));
}

void CheckpointWriter::release() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

std::string dropped_records_note(const std::string& path, std::uint64_t valid_end, std::uint64_t file_size,
                                 std::size_t kept_runs) {
  return "slung: " + path + " is torn or damaged at byte " + std::to_string(valid_end) + " of " +
         std::to_string(file_size) + " (a write cut short, or a flipped bit): kept the " + std::to_string(kept_runs) +
         " runs recorded before it; dropped the " + std::to_string(file_size - valid_end) +
         " bytes from there to the end, every record after it with them (those runs run again)";
}

bool checkpoint_exists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && st.st_size > 0;
}

InputError second_writer(const std::string& output, long pid) {
  return InputError("--output", "another slung" + (pid > 0 ? " (pid " + std::to_string(pid) + ")" : std::string()) +
                                    " is writing " + output + " (it holds the lock " + checkpoint_path(output) +
                                    "); wait for it to finish or stop it first");
}

OutputLock::OutputLock(const std::string& output)
    : fd_(open_locked(checkpoint_path(output), O_WRONLY | O_CREAT | O_CLOEXEC)), path_(checkpoint_path(output)) {}

OutputLock::OutputLock(OutputLock&& o) noexcept : fd_(o.fd_), path_(std::move(o.path_)) { o.fd_ = -1; }

OutputLock::~OutputLock() {
  if (fd_ < 0) return;
  struct stat st {};
  if (::fstat(fd_, &st) == 0 && st.st_size == 0) ::unlink(path_.c_str());  // still locked: nobody took it meanwhile
  ::close(fd_);
}

std::optional<long> checkpoint_lock_holder(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return std::nullopt;
  std::optional<long> holder;
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) holder = errno == EWOULDBLOCK ? lock_pid(fd) : -1;
  ::close(fd);  // also drops the probe's own lock
  return holder;
}

}  // namespace slung::sweep

namespace slung::sweep {

std::string encode_run(const OneRun& run) {
  Out o;
  if (run.has_trajectory) o.str(trajectory_payload(run.row.run, run.trajectory));
  o.str(row_payload(run.row, run.has_trajectory));
  return std::move(o.data());
}

OneRun decode_run(const std::string& bytes) {
  In outer(bytes);
  OneRun run;
  std::string payload = outer.str();
  {
    In in(payload);
    if (static_cast<char>(in.u8()) == 'T') {
      in.u64();
      run.trajectory = decode_trajectory(in);
      payload = outer.str();
    }
  }
  In in(payload);
  if (static_cast<char>(in.u8()) != 'R') throw std::runtime_error("run record: no row");
  run.row = decode_row(in, run.has_trajectory);
  return run;
}

}  // namespace slung::sweep
