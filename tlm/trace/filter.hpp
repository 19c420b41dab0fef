#pragma once
// Pieces shared by the trace writers (vcd.hpp, perfetto.hpp): which part of a run to
// record (TraceFilter) and a bounded-memory file sink (FileSink). The Ctrl-C/SIGTERM request
// that lets a simulation end normally, so every writer closes its file, is tlm/interrupt.hpp.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "tlm/time.hpp"

namespace tlm::trace {

// Glob match of a whole name: '*' matches any run of characters (dots included), '?'
// exactly one character; everything else matches itself (case-sensitive).
bool glob_match(std::string_view pattern, std::string_view text);

// True if some continuation s exists such that glob_match(pattern, prefix + s). Lets a
// writer decide once per track or scope whether any name below it can pass the filter.
bool glob_match_prefix(std::string_view pattern, std::string_view prefix);

// What a trace records: the time window [begin, end) and the names matching any glob.
class TraceFilter {
 public:
  // Everything: all time, all names.
  TraceFilter() = default;
  TraceFilter(Time begin, Time end, std::vector<std::string> patterns = {});

  // "T0:T1", either side a time as parse_time accepts ("10 us") or empty for unbounded:
  // "5 us:", ":1 ms", ":" or "" (all time). Throws std::invalid_argument naming the text.
  static TraceFilter parse(std::string_view window, std::string_view patterns = {});
  void set_window(std::string_view window);
  void set_window(Time begin, Time end);
  // Comma-separated globs, blanks around entries ignored; an empty list matches all.
  void set_patterns(std::string_view comma_separated);
  void add_pattern(std::string pattern);

  // Inclusive start, exclusive end; an end of Time::max() means unbounded (so even
  // Time::max() itself is inside).
  bool in_window(Time t) const { return t >= begin_ && (t < end_ || end_ == Time::max()); }
  // [b, e) intersects the window; a zero-length interval counts as the instant b.
  bool overlaps(Time b, Time e) const;
  // Full hierarchical name ("cell.eib.ring0.occupancy") against the globs.
  bool match(std::string_view name) const;
  // Some name starting with `prefix` may match (see glob_match_prefix).
  bool may_match_below(std::string_view prefix) const;

  Time begin() const { return begin_; }
  Time end() const { return end_; }
  bool unbounded_end() const { return end_ == Time::max(); }
  bool matches_all_names() const { return patterns_.empty(); }
  const std::vector<std::string>& patterns() const { return patterns_; }

 private:
  Time begin_ = Time::zero();
  Time end_ = Time::max();
  std::vector<std::string> patterns_;
};

// An output file written through one fixed-size buffer: memory stays at kBufferSize
// however long the run, and the C library's own buffering is switched off so data is
// copied once. Write errors (disk full) are remembered and reported by flush()/close().
// A sink on a path writes PATH.tmp and renames it to PATH when closed (tlm/output_file.hpp),
// so PATH only ever holds a whole file; after a write error PATH.tmp is removed instead.
class FileSink {
 public:
  static constexpr std::size_t kBufferSize = 64 * 1024;

  // Creates/truncates PATH.tmp; throws std::runtime_error naming `path` if it cannot.
  explicit FileSink(const std::string& path);
  // Writes to an already open stream (e.g. stdout); the sink does not close it.
  explicit FileSink(std::FILE* stream);
  FileSink(const FileSink&) = delete;
  FileSink& operator=(const FileSink&) = delete;
  ~FileSink();  // close(), errors swallowed

  void write(std::string_view s) {
    if (s.size() <= kBufferSize - used_) {
      s.copy(buf_.get() + used_, s.size());
      used_ += s.size();
    } else {
      write_slow(s);
    }
  }
  void put(char c) {
    if (used_ == kBufferSize) drain();
    buf_[used_++] = c;
  }
  // Room for n <= kBufferSize bytes at the end of the buffer, for formatting in place;
  // commit(k) then keeps the first k of them. Saves a copy on the hottest paths.
  char* reserve(std::size_t n) {
    if (kBufferSize - used_ < n) drain();
    return buf_.get() + used_;
  }
  void commit(std::size_t k) { used_ += k; }
  // Decimal text of v, formatted straight into the buffer.
  void write_uint(std::uint64_t v);
  void write_int(std::int64_t v);
  // Shortest text that reads back as exactly v (std::to_chars), "nan"/"inf" as such.
  void write_double(double v);

  // Hands the buffer to the OS (write + fflush); throws std::runtime_error on an error.
  void flush();
  // flush(), release the file and rename PATH.tmp to PATH; idempotent.
  void close();
  bool is_open() const { return file_ != nullptr; }
  const std::string& name() const { return name_; }

 private:
  void write_slow(std::string_view s);
  void drain();  // buffer -> FILE*, no fflush
  void check_error() const;

  std::string name_;
  std::FILE* file_ = nullptr;
  bool owned_ = false;
  bool failed_ = false;
  std::unique_ptr<char[]> buf_;
  std::size_t used_ = 0;
};

}  // namespace tlm::trace
