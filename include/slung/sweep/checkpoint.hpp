#pragma once
/// \file checkpoint.hpp
/// The sweep's checkpoint journal `OUT.h5.ckpt` (docs/FILE_FORMAT.md
/// "Checkpoint"): an append-only file of framed records
/// `[u32 payload length][u32 CRC-32 of payload][payload]`, little endian.
/// Every finished run is one `write()` (so `kill -9` loses at most the run
/// being written), fdatasync'ed every few seconds (power loss). A torn or
/// corrupt tail is detected by length/CRC and dropped on resume. Doubles are
/// stored as their bits, so resumed rows are bit-identical.
#include <slung/input_error.hpp>
#include <slung/io/results.hpp>

#include <cstdint>
#include <fstream>
#include <optional>
#include <map>
#include <string>
#include <vector>

namespace slung::sweep {

/// The first record: what the journal belongs to.
struct CheckpointHeader {
  std::string spec_hash;
  std::uint64_t n_runs_total = 0;
  std::uint64_t shard_index = 0;  ///< 0-based
  std::uint64_t shard_count = 1;
  std::int64_t n_uav = 0;
  std::uint64_t n_metrics = 0;
  std::uint64_t n_uub = 0;
};

/// What a journal holds: its header, completed rows (journal order), where
/// each completed run's trajectory record starts, and the end of the last
/// intact record.
struct CheckpointContents {
  CheckpointHeader header;
  std::vector<io::ResultRow> rows;
  std::map<std::uint64_t, std::uint64_t> trajectory_offsets;
  std::uint64_t valid_end = 0;
  bool torn_tail = false;  ///< bytes after valid_end were dropped
  std::uint64_t file_size = 0;
};

/// Reads a journal. Throws InputError if it is not a slung checkpoint.
CheckpointContents read_checkpoint(const std::string& path);

/// Where each finished run's records are, without holding the rows: what a
/// resume needs (16 bytes a run instead of a row's ~2 KiB).
struct CheckpointIndex {
  CheckpointHeader header;
  struct Entry {
    std::uint64_t run;
    std::uint64_t row_offset;
    std::uint64_t trajectory_offset;  ///< kNoRecord if none
  };
  std::vector<Entry> runs;  ///< sorted by run, one per run (its first row record)
  std::uint64_t valid_end = 0;
  bool torn_tail = false;
  std::uint64_t file_size = 0;
};

/// What a resume says when a journal's records stop at `valid_end` before
/// its end (torn_tail): reading stops at the first record that is cut short
/// or fails its CRC, wherever it is, so every record after it is dropped
/// too, and their runs run again. `kept_runs`: the runs read before it.
std::string dropped_records_note(const std::string& path, std::uint64_t valid_end, std::uint64_t file_size,
                                 std::size_t kept_runs);
inline constexpr std::uint64_t kNoRecord = ~std::uint64_t{0};
/// Reads a journal's index. Throws InputError if it is not a slung checkpoint.
CheckpointIndex scan_checkpoint(const std::string& path);

/// Reads records by offset, also while the journal grows.
class CheckpointReader {
 public:
  explicit CheckpointReader(const std::string& path);
  io::ResultRow row(std::uint64_t offset);
  Trajectory trajectory(std::uint64_t offset);

 private:
  std::string payload_at(std::uint64_t offset, char type);
  std::string path_;
  std::ifstream f_;
};

/// The pid of the process holding the journal's lock (-1 if it cannot be
/// told), or nothing when it is not locked or does not exist.
std::optional<long> checkpoint_lock_holder(const std::string& path);

/// A journal that holds a record: an empty one (left by a writer killed
/// before its header, or an OutputLock's lock file) is no journal.
bool checkpoint_exists(const std::string& path);

/// The refusal of a second writer of `output` while `pid` (-1: unknown)
/// holds its lock: the same words from every command (exit 2).
InputError second_writer(const std::string& output, long pid);

/// The one-writer lock of an output file for the commands that write it
/// without a journal (`sim`, `replay`, `merge`): the same exclusive flock on
/// checkpoint_path(output) that a sweep's or a tuning's journal holds, so a
/// second writer of the same output is refused whichever command each is.
/// The lock file is created empty when there is none and removed again by
/// the destructor while it is still empty (a journal found there is kept).
class OutputLock {
 public:
  /// Throws second_writer() when another process holds the lock.
  explicit OutputLock(const std::string& output);
  OutputLock(OutputLock&&) noexcept;
  OutputLock& operator=(OutputLock&&) = delete;
  OutputLock(const OutputLock&) = delete;
  OutputLock& operator=(const OutputLock&) = delete;
  ~OutputLock();

 private:
  int fd_ = -1;
  std::string path_;
};

/// Appends records. Not thread-safe: one writer thread owns it. Holds an
/// exclusive flock on the journal from open to close: a second writer of
/// the same output is refused (InputError naming the holder's pid).
class CheckpointWriter {
 public:
  /// Creates (truncating) a journal with `header`. Throws InputError if the
  /// file cannot be created (the output path is not writable).
  static CheckpointWriter create(const std::string& path, const CheckpointHeader& header);
  /// Opens an existing journal for appending after `valid_end` (a torn tail
  /// is cut off first).
  static CheckpointWriter append(const std::string& path, std::uint64_t valid_end);

  CheckpointWriter(CheckpointWriter&&) noexcept;
  CheckpointWriter& operator=(CheckpointWriter&&) noexcept;
  CheckpointWriter(const CheckpointWriter&) = delete;
  CheckpointWriter& operator=(const CheckpointWriter&) = delete;
  ~CheckpointWriter();

  /// A run's trajectory (written before its row, so a row never points at a
  /// missing trajectory). Returns the record's offset.
  std::uint64_t write_trajectory(std::uint64_t run, const Trajectory& tr);
  /// A finished run; `has_trajectory` links it to its trajectory record.
  /// Returns the record's offset.
  std::uint64_t write_row(const io::ResultRow& row, bool has_trajectory);
  /// From here to flush(), records collect in memory and go out in one
  /// write(): a batch of finished runs costs one system call, and a kill
  /// loses at most the batch (a torn tail is cut on resume).
  void begin_batch();
  void flush();    ///< writes the batch (no sync)
  void sync();     ///< flush + fdatasync; throws on failure
  void close();    ///< sync and close (releases the lock); throws on failure
  void release();  ///< close without sync (after the journal is removed)

 private:
  explicit CheckpointWriter(int fd, std::uint64_t end, std::string path);
  void write_record(const std::string& payload);
  int fd_ = -1;
  std::uint64_t end_ = 0;  ///< offset of the next record, batch included
  std::string path_;
  bool batching_ = false;
  std::string batch_;
};

/// The journal path of an output file.
inline std::string checkpoint_path(const std::string& output) { return output + ".ckpt"; }

}  // namespace slung::sweep
