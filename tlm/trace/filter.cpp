#include "tlm/trace/filter.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "tlm/output_file.hpp"

namespace tlm::trace {

// ---------------------------------------------------------------------------- globs

bool glob_match(std::string_view pattern, std::string_view text) {
  // Greedy scan that remembers the last '*' and retries it one character further on a
  // mismatch: linear for patterns with one star, O(n*m) worst case, no allocation.
  std::size_t p = 0, t = 0;
  std::size_t star = std::string_view::npos, resume = 0;
  while (t < text.size()) {
    if (p < pattern.size() && pattern[p] == '*') {
      star = p++;
      resume = t;
    } else if (p < pattern.size() && (pattern[p] == '?' || pattern[p] == text[t])) {
      ++p;
      ++t;
    } else if (star != std::string_view::npos) {
      p = star + 1;
      t = ++resume;
    } else {
      return false;
    }
  }
  while (p < pattern.size() && pattern[p] == '*') ++p;
  return p == pattern.size();
}

bool glob_match_prefix(std::string_view pattern, std::string_view prefix) {
  // NFA simulation over pattern positions: after consuming the whole prefix, any live
  // position means the rest of the pattern can still be satisfied by some suffix.
  const std::size_t m = pattern.size();
  // std::string rather than std::vector<char>: never a null buffer, which keeps GCC's
  // -Wnull-dereference quiet at -O3.
  std::string live(m + 1, '\0'), next(m + 1, '\0');
  auto close_stars = [&](std::string& s) {
    for (std::size_t j = 0; j < m; ++j)
      if (s[j] && pattern[j] == '*') s[j + 1] = 1;
  };
  live[0] = 1;
  close_stars(live);
  for (char c : prefix) {
    std::fill(next.begin(), next.end(), '\0');
    bool any = false;
    for (std::size_t j = 0; j < m; ++j) {
      if (!live[j]) continue;
      if (pattern[j] == '*') {
        next[j] = 1;
        any = true;
      } else if (pattern[j] == '?' || pattern[j] == c) {
        next[j + 1] = 1;
        any = true;
      }
    }
    if (!any) return false;
    close_stars(next);
    live.swap(next);
  }
  return true;
}

// ---------------------------------------------------------------------------- filter

namespace {

std::string_view trim(std::string_view s) {
  auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; };
  while (!s.empty() && blank(s.front())) s.remove_prefix(1);
  while (!s.empty() && blank(s.back())) s.remove_suffix(1);
  return s;
}

[[noreturn]] void bad_window(std::string_view text, const std::string& why) {
  throw std::invalid_argument("invalid trace window '" + std::string(text) + "': " + why +
                              " (expected 'T0:T1', e.g. '5 us:1 ms', '5 us:' or ':1 ms')");
}

}  // namespace

TraceFilter::TraceFilter(Time begin, Time end, std::vector<std::string> patterns) {
  set_window(begin, end);
  for (auto& p : patterns) add_pattern(std::move(p));
}

TraceFilter TraceFilter::parse(std::string_view window, std::string_view patterns) {
  TraceFilter f;
  f.set_window(window);
  f.set_patterns(patterns);
  return f;
}

void TraceFilter::set_window(Time begin, Time end) {
  if (end <= begin)
    throw std::invalid_argument("invalid trace window [" + begin.str() + ", " + end.str() +
                                "): the end must be after the start");
  begin_ = begin;
  end_ = end;
}

void TraceFilter::set_window(std::string_view window) {
  std::string_view text = trim(window);
  if (text.empty()) {
    set_window(Time::zero(), Time::max());
    return;
  }
  const std::size_t colon = text.find(':');
  if (colon == std::string_view::npos) bad_window(window, "no ':' between start and end");
  const std::string_view lo = trim(text.substr(0, colon));
  const std::string_view hi = trim(text.substr(colon + 1));
  if (hi.find(':') != std::string_view::npos) bad_window(window, "more than one ':'");
  Time b = Time::zero(), e = Time::max();
  try {
    if (!lo.empty()) b = parse_time(std::string(lo));
    if (!hi.empty()) e = parse_time(std::string(hi));
  } catch (const std::invalid_argument& err) {
    bad_window(window, err.what());
  }
  if (e <= b) bad_window(window, "the end must be after the start");
  begin_ = b;
  end_ = e;
}

void TraceFilter::set_patterns(std::string_view comma_separated) {
  patterns_.clear();
  std::string_view rest = comma_separated;
  while (true) {
    const std::size_t comma = rest.find(',');
    add_pattern(std::string(trim(rest.substr(0, comma))));
    if (comma == std::string_view::npos) break;
    rest.remove_prefix(comma + 1);
  }
}

void TraceFilter::add_pattern(std::string pattern) {
  // Empty entries ("a,,b", a trailing comma) would match nothing but the empty name;
  // dropping them keeps "" meaning "everything".
  if (!pattern.empty()) patterns_.push_back(std::move(pattern));
}

bool TraceFilter::overlaps(Time b, Time e) const {
  if (e <= b) return in_window(b);
  return e > begin_ && (b < end_ || end_ == Time::max());
}

bool TraceFilter::match(std::string_view name) const {
  if (patterns_.empty()) return true;
  for (const auto& p : patterns_)
    if (glob_match(p, name)) return true;
  return false;
}

bool TraceFilter::may_match_below(std::string_view prefix) const {
  if (patterns_.empty()) return true;
  for (const auto& p : patterns_)
    if (glob_match_prefix(p, prefix)) return true;
  return false;
}

// ---------------------------------------------------------------------------- sink

FileSink::FileSink(const std::string& path)
    : name_(path), owned_(true), buf_(std::make_unique<char[]>(kBufferSize)) {
  const std::string partial = partial_name(path).string();
  file_ = std::fopen(partial.c_str(), "wb");
  if (file_ == nullptr)
    throw std::runtime_error("cannot open trace file '" + path + "' (written as '" + partial +
                             "'): " + std::strerror(errno));
  // Our buffer is the only one: no second copy inside stdio.
  std::setvbuf(file_, nullptr, _IONBF, 0);
}

FileSink::FileSink(std::FILE* stream)
    : name_("<stream>"), file_(stream), owned_(false),
      buf_(std::make_unique<char[]>(kBufferSize)) {
  if (stream == nullptr) throw std::invalid_argument("FileSink: null stream");
}

FileSink::~FileSink() {
  try {
    close();
  } catch (...) {
    // A destructor must not throw; callers that care call close() themselves.
  }
}

void FileSink::write_slow(std::string_view s) {
  drain();
  if (s.size() >= kBufferSize) {
    if (file_ == nullptr || std::fwrite(s.data(), 1, s.size(), file_) != s.size()) failed_ = true;
  } else {
    s.copy(buf_.get(), s.size());
    used_ = s.size();
  }
}

void FileSink::drain() {
  if (used_ == 0) return;
  if (file_ == nullptr || std::fwrite(buf_.get(), 1, used_, file_) != used_) failed_ = true;
  used_ = 0;
}

void FileSink::write_uint(std::uint64_t v) {
  if (kBufferSize - used_ < 24) drain();
  char* p = buf_.get() + used_;
  used_ += static_cast<std::size_t>(std::to_chars(p, p + 24, v).ptr - p);
}

void FileSink::write_int(std::int64_t v) {
  if (kBufferSize - used_ < 24) drain();
  char* p = buf_.get() + used_;
  used_ += static_cast<std::size_t>(std::to_chars(p, p + 24, v).ptr - p);
}

void FileSink::write_double(double v) {
  if (std::isnan(v)) {
    write("nan");
    return;
  }
  if (std::isinf(v)) {
    write(v > 0 ? "inf" : "-inf");
    return;
  }
  constexpr std::size_t kMax = 32;  // shortest round-trip double is at most 24 chars
  if (kBufferSize - used_ < kMax) drain();
  char* p = buf_.get() + used_;
  used_ += static_cast<std::size_t>(std::to_chars(p, p + kMax, v).ptr - p);
}

void FileSink::check_error() const {
  if (failed_) throw std::runtime_error("write error on trace file '" + name_ + "'");
}

void FileSink::flush() {
  drain();
  if (file_ != nullptr && std::fflush(file_) != 0) failed_ = true;
  check_error();
}

void FileSink::close() {
  if (file_ == nullptr) return;
  drain();
  if (std::fflush(file_) != 0) failed_ = true;
  if (owned_ && std::fclose(file_) != 0) failed_ = true;
  file_ = nullptr;
  if (owned_) {
    if (failed_) std::remove(partial_name(name_).c_str());  // never published half-written
    else publish(partial_name(name_), name_);
  }
  check_error();
}

}  // namespace tlm::trace
