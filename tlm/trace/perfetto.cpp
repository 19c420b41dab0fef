#include "tlm/trace/perfetto.hpp"

#include <cmath>
#include <stdexcept>

namespace tlm::trace {

namespace {

constexpr std::uint64_t kFsPerUs = 1'000'000'000ULL;
constexpr std::string_view kCategory = "rtlm";

// Length of the valid UTF-8 sequence starting at s[i], or 0 if it is ill-formed
// (overlong, surrogate, beyond U+10FFFF, truncated).
std::size_t utf8_length(std::string_view s, std::size_t i) {
  const auto b = [&](std::size_t k) { return static_cast<unsigned char>(s[i + k]); };
  const auto cont = [&](std::size_t k, unsigned lo = 0x80, unsigned hi = 0xBF) {
    return i + k < s.size() && b(k) >= lo && b(k) <= hi;
  };
  const unsigned c = b(0);
  if (c >= 0xC2 && c <= 0xDF) return cont(1) ? 2 : 0;
  if (c == 0xE0) return cont(1, 0xA0) && cont(2) ? 3 : 0;
  if ((c >= 0xE1 && c <= 0xEC) || c == 0xEE || c == 0xEF) return cont(1) && cont(2) ? 3 : 0;
  if (c == 0xED) return cont(1, 0x80, 0x9F) && cont(2) ? 3 : 0;
  if (c == 0xF0) return cont(1, 0x90) && cont(2) && cont(3) ? 4 : 0;
  if (c >= 0xF1 && c <= 0xF3) return cont(1) && cont(2) && cont(3) ? 4 : 0;
  if (c == 0xF4) return cont(1, 0x80, 0x8F) && cont(2) && cont(3) ? 4 : 0;
  return 0;
}

}  // namespace

PerfettoWriter::PerfettoWriter(const std::string& path, TraceFilter filter,
                               std::string process_name)
    : sink_(path), filter_(std::move(filter)), process_name_(std::move(process_name)) {
  sink_.write("{\"traceEvents\":[\n");
  sink_.write(R"({"ph":"M","pid":1,"tid":0,"name":"process_name","args":{"name":)");
  write_string(process_name_);
  sink_.write("}}");
  first_event_ = false;
}

PerfettoWriter::~PerfettoWriter() {
  try {
    close();
  } catch (...) {
    // Destructors must not throw (we may be unwinding); close() explicitly to see errors.
  }
}

void PerfettoWriter::close() {
  if (closed_) return;
  closed_ = true;
  sink_.write(first_event_ ? "" : "\n");
  sink_.write("],\"displayTimeUnit\":\"ns\"}\n");
  sink_.close();
}

void PerfettoWriter::check_open() const {
  if (closed_) throw std::logic_error("PerfettoWriter '" + sink_.name() + "': event after close()");
}

// ------------------------------------------------------------------ tracks

int PerfettoWriter::track(std::string name) {
  if (auto it = track_index_.find(name); it != track_index_.end()) return it->second;
  const int index = static_cast<int>(tracks_.size());
  Track t;
  t.all = filter_.match(name);
  t.some = !t.all && filter_.may_match_below(name + ".");
  t.tid = std::to_string(index + 1);
  t.name = std::move(name);
  track_index_.emplace(t.name, index);
  tracks_.push_back(std::move(t));
  return index;
}

const std::string& PerfettoWriter::track_name(int track) const {
  if (track < 0 || static_cast<std::size_t>(track) >= tracks_.size())
    throw std::out_of_range("PerfettoWriter: no track " + std::to_string(track));
  return tracks_[static_cast<std::size_t>(track)].name;
}

PerfettoWriter::Track& PerfettoWriter::get(int track) {
  check_open();
  if (track < 0 || static_cast<std::size_t>(track) >= tracks_.size())
    throw std::out_of_range("PerfettoWriter: no track " + std::to_string(track));
  return tracks_[static_cast<std::size_t>(track)];
}

bool PerfettoWriter::pass(Track& t, std::string_view event) {
  if (t.all) return true;
  if (!t.some) return false;
  scratch_.assign(t.name).append(1, '.').append(event);
  return filter_.match(scratch_);
}

bool PerfettoWriter::pass_free(std::string_view group, std::string_view event) {
  if (filter_.matches_all_names() || filter_.match(group)) return true;
  scratch_.assign(group).append(1, '.').append(event);
  return filter_.match(scratch_);
}

void PerfettoWriter::announce(Track& t) {
  if (t.announced) return;
  t.announced = true;
  sink_.write(",\n{\"ph\":\"M\",\"pid\":1,\"tid\":");
  sink_.write(t.tid);
  sink_.write(",\"name\":\"thread_name\",\"args\":{\"name\":");
  write_string(t.name);
  sink_.write("}},\n{\"ph\":\"M\",\"pid\":1,\"tid\":");
  sink_.write(t.tid);
  // Keeps Perfetto's track order equal to registration order.
  sink_.write(",\"name\":\"thread_sort_index\",\"args\":{\"sort_index\":");
  sink_.write(t.tid);
  sink_.write("}}");
}

// ------------------------------------------------------------------ event text

void PerfettoWriter::begin_event(char ph, const Track* t, std::string_view name, Time ts) {
  sink_.write(first_event_ ? "{\"ph\":\"" : ",\n{\"ph\":\"");
  first_event_ = false;
  ++events_written_;
  sink_.put(ph);
  sink_.write("\",\"pid\":1,\"tid\":");
  sink_.write(t != nullptr ? std::string_view(t->tid) : std::string_view("0"));
  sink_.write(",\"ts\":");
  write_us(ts);
  sink_.write(",\"name\":");
  write_string(name);
  sink_.write(",\"cat\":\"");
  sink_.write(kCategory);
  sink_.put('"');
}

void PerfettoWriter::end_event() { sink_.put('}'); }

void PerfettoWriter::write_us(Time t) {
  // fs / 1e9 in decimal: integer part, then up to nine fraction digits without trailing
  // zeros. Exact for every tick count, unlike printing a double.
  const std::uint64_t v = t.value();
  sink_.write_uint(v / kFsPerUs);
  std::uint64_t frac = v % kFsPerUs;
  if (frac == 0) return;
  char digits[10];
  digits[0] = '.';
  for (int i = 9; i >= 1; --i) {
    digits[i] = static_cast<char>('0' + frac % 10);
    frac /= 10;
  }
  std::size_t n = 10;
  while (digits[n - 1] == '0') --n;
  sink_.write(std::string_view(digits, n));
}

void PerfettoWriter::write_string(std::string_view s) {
  sink_.put('"');
  std::size_t run = 0;  // start of the pending run of bytes copied verbatim
  auto flush_run = [&](std::size_t i) {
    if (i > run) sink_.write(s.substr(run, i - run));
  };
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x80 && c != '"' && c != '\\') {
      ++i;
      continue;
    }
    if (c >= 0x80) {
      if (const std::size_t n = utf8_length(s, i); n != 0) {
        i += n;
        continue;
      }
    }
    flush_run(i);
    switch (c) {
      case '"': sink_.write("\\\""); break;
      case '\\': sink_.write("\\\\"); break;
      case '\n': sink_.write("\\n"); break;
      case '\t': sink_.write("\\t"); break;
      case '\r': sink_.write("\\r"); break;
      case '\b': sink_.write("\\b"); break;
      case '\f': sink_.write("\\f"); break;
      default:
        if (c < 0x20) {
          static constexpr char kHex[] = "0123456789abcdef";
          const char esc[6] = {'\\', 'u', '0', '0', kHex[c >> 4], kHex[c & 15]};
          sink_.write(std::string_view(esc, 6));
        } else {
          sink_.write("\\ufffd");  // ill-formed UTF-8 would make the file unparseable
        }
    }
    run = ++i;
  }
  flush_run(s.size());
  sink_.put('"');
}

// ------------------------------------------------------------------ events

bool PerfettoWriter::want_complete(Track& t, std::string_view name, Time begin, Time end) {
  if (end < begin)
    throw std::invalid_argument("PerfettoWriter: slice '" + std::string(name) + "' on '" +
                                t.name + "' ends (" + end.str() + ") before it begins (" +
                                begin.str() + ")");
  return filter_.overlaps(begin, end) && pass(t, name);
}

void PerfettoWriter::write_complete(Track& t, std::string_view name, Time begin, Time end,
                                    std::string_view args) {
  announce(t);
  begin_event('X', &t, name, begin);
  sink_.write(",\"dur\":");
  write_us(end - begin);
  if (!args.empty()) {
    sink_.write(",\"args\":");
    sink_.write(args);
  }
  end_event();
}

void PerfettoWriter::complete(int track, std::string_view name, Time begin, Time end) {
  Track& t = get(track);
  if (want_complete(t, name, begin, end)) write_complete(t, name, begin, end, {});
}

void PerfettoWriter::complete(int track, std::string_view name, Time begin, Time end,
                              RawJson args) {
  Track& t = get(track);
  if (want_complete(t, name, begin, end)) write_complete(t, name, begin, end, args.text);
}

void PerfettoWriter::complete(int track, std::string_view name, Time begin, Time end,
                              const nlohmann::json& args) {
  Track& t = get(track);
  if (!args.is_object())
    throw std::invalid_argument("PerfettoWriter: args of slice '" + std::string(name) +
                                "' must be a JSON object");
  if (!want_complete(t, name, begin, end)) return;
  // std::map-ordered keys make the text deterministic; bad UTF-8 becomes U+FFFD.
  const std::string text = args.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  write_complete(t, name, begin, end, text);
}

void PerfettoWriter::instant(int track, std::string_view name, Time t) {
  Track& tr = get(track);
  if (!filter_.in_window(t) || !pass(tr, name)) return;
  announce(tr);
  begin_event('i', &tr, name, t);
  sink_.write(",\"s\":\"t\"");
  end_event();
}

void PerfettoWriter::instant(int track, std::string_view name, Time t, const nlohmann::json& args) {
  Track& tr = get(track);
  if (!args.is_object())
    throw std::invalid_argument("PerfettoWriter: args of instant '" + std::string(name) +
                                "' must be a JSON object");
  if (!filter_.in_window(t) || !pass(tr, name)) return;
  announce(tr);
  begin_event('i', &tr, name, t);
  sink_.write(",\"s\":\"t\",\"args\":");
  sink_.write(args.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
  end_event();
}

void PerfettoWriter::counter(int track, std::string_view name, Time t, double value) {
  Track& tr = get(track);
  Number n;
  n.real = value;
  counter_sample(&tr, tr.name, name, t, n);
}

void PerfettoWriter::counter(std::string_view group, std::string_view name, Time t,
                             double value) {
  check_open();
  Number n;
  n.real = value;
  counter_sample(nullptr, group, name, t, n);
}

void PerfettoWriter::counter_sample(Track* tr, std::string_view group, std::string_view name,
                                    Time t, Number v) {
  if (!filter_.in_window(t)) return;
  if (tr != nullptr ? !pass(*tr, name) : !pass_free(group, name)) return;
  if (tr != nullptr) announce(*tr);
  // Perfetto keys counter tracks by name per process, so the name is the full
  // hierarchical one ("cell.eib.ring0.occupancy").
  scratch_.assign(group).append(1, '.').append(name);  // pass() is done with scratch_
  begin_event('C', tr, scratch_, t);
  sink_.write(",\"args\":{\"value\":");
  if (v.is_int) {
    if (v.negative) sink_.put('-');
    sink_.write_uint(v.magnitude);
  } else if (std::isfinite(v.real)) {
    sink_.write_double(v.real);
  } else {
    sink_.write("null");
  }
  sink_.put('}');
  end_event();
}

void PerfettoWriter::flow_begin(int track, std::string_view name, Time t, std::uint64_t id) {
  Track& tr = get(track);
  if (!filter_.in_window(t) || !pass(tr, name)) return;
  announce(tr);
  begin_event('s', &tr, name, t);
  sink_.write(",\"id\":");
  sink_.write_uint(id);
  end_event();
}

void PerfettoWriter::flow_end(int track, std::string_view name, Time t, std::uint64_t id) {
  Track& tr = get(track);
  if (!filter_.in_window(t) || !pass(tr, name)) return;
  announce(tr);
  begin_event('f', &tr, name, t);
  sink_.write(",\"id\":");
  sink_.write_uint(id);
  sink_.write(",\"bp\":\"e\"");
  end_event();
}

}  // namespace tlm::trace
