#include "tlm/trace/vcd.hpp"

#include "tlm/trace/fst.hpp"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cstring>
#include <exception>
#include <map>
#include <stdexcept>

namespace tlm::trace {

namespace {

constexpr char kDate[] = "$date RenderTLM simulation (fixed text: no wall-clock date, "
                         "so identical runs give identical files) $end\n";
constexpr char kVersion[] = "$version RenderTLM tlm::trace::VcdWriter $end\n";

// k for a timescale of 10^k femtoseconds (0..17).
unsigned timescale_power(Time ts) {
  std::uint64_t v = ts.value();
  unsigned k = 0;
  while (v != 0 && v % 10 == 0) {
    v /= 10;
    ++k;
  }
  if (v != 1 || k > 17)
    throw std::invalid_argument("VCD timescale " + ts.str() +
                                " is not 1, 10 or 100 of fs/ps/ns/us/ms/s");
  return k;
}

// "1 fs", "10 ps", "100 s" ... for 10^k femtoseconds.
std::string timescale_text(unsigned k) {
  static constexpr const char* kUnits[] = {"fs", "ps", "ns", "us", "ms", "s"};
  static constexpr const char* kMult[] = {"1", "10", "100"};
  return std::string(kMult[k % 3]) + " " + kUnits[k / 3];
}

// "00000000" .. "11111111": binary text of each byte value, for fast vector output.
struct ByteDigits {
  char text[256][8];
};
constexpr ByteDigits make_byte_digits() {
  ByteDigits d{};
  for (unsigned v = 0; v < 256; ++v)
    for (unsigned b = 0; b < 8; ++b) d.text[v][b] = static_cast<char>('0' + ((v >> (7 - b)) & 1));
  return d;
}
constexpr ByteDigits kByteDigits = make_byte_digits();

void validate_name(std::string_view name) {
  auto bad = [&](const char* why) {
    throw std::invalid_argument("VCD signal name '" + std::string(name) + "': " + why);
  };
  if (name.empty()) bad("empty");
  if (name.front() == '.' || name.back() == '.' || name.find("..") != std::string_view::npos)
    bad("empty hierarchy component");
  for (char c : name)
    if (c <= ' ' || c > '~') bad("only printable ASCII without blanks is allowed");
}

}  // namespace

VcdWriter::VcdWriter(const std::string& path, TraceFilter filter, Time timescale)
    : VcdWriter(Files{.vcd = path, .fst = {}}, std::move(filter), timescale) {}

VcdWriter::VcdWriter(const Files& files, TraceFilter filter, Time timescale)
    : filter_(std::move(filter)), scale_(timescale.value()),
      timescale_text_(timescale_text(timescale_power(timescale))),
      timescale_exponent_(static_cast<int>(timescale_power(timescale)) - 15),
      name_(files.vcd.empty() ? files.fst : files.vcd) {
  if (files.vcd.empty() && files.fst.empty())
    throw std::invalid_argument("VcdWriter: neither a VCD nor an FST path given");
  if (!files.vcd.empty()) text_.emplace(files.vcd);
  if (!files.fst.empty()) fst_ = std::make_unique<FstFile>(files.fst, timescale_exponent_);
}

VcdWriter::~VcdWriter() {
  try {
    close();
  } catch (...) {
    // Destructors must not throw (we may be unwinding); close() explicitly to see errors.
  }
}

// ------------------------------------------------------------------ declarations

VcdHandle VcdWriter::declare(std::string_view name, Kind kind, unsigned width) {
  if (started_ || closed_)
    throw std::logic_error("VcdWriter: signal '" + std::string(name) +
                           "' declared after the first value change");
  validate_name(name);
  if (names_.contains(name))
    throw std::invalid_argument("VCD signal '" + std::string(name) + "' declared twice");
  // A name may not also be a scope: "a.b" and "a.b.c" cannot both be signals.
  for (std::size_t dot = name.find('.'); dot != std::string_view::npos;
       dot = name.find('.', dot + 1)) {
    if (names_.contains(name.substr(0, dot)))
      throw std::invalid_argument("VCD signal '" + std::string(name) + "' lies below signal '" +
                                  std::string(name.substr(0, dot)) + "'");
  }
  const std::string below = std::string(name) + ".";
  if (auto it = names_.lower_bound(below); it != names_.end() && it->starts_with(below))
    throw std::invalid_argument("VCD signal '" + std::string(name) + "' is the scope of signal '" +
                                *it + "'");
  names_.emplace(name);

  if (!filter_.match(name)) return VcdHandle{};

  const auto index = static_cast<std::uint32_t>(signals_.size());
  if (index == VcdHandle::kDisabled) throw std::length_error("VcdWriter: too many signals");
  Signal s;
  s.kind = kind;
  s.width = static_cast<std::uint8_t>(width);
  s.mask = width >= 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << width) - 1;
  s.known = kind == Kind::Real;  // Verilog reals start at 0.0; everything else at x
  // Identifier: index in base 94 over '!'..'~' (at most 5 digits for 32-bit indices).
  std::uint32_t n = index;
  do {
    s.id[s.id_len++] = static_cast<char>('!' + n % 94);
    n /= 94;
  } while (n != 0);
  signals_.push_back(s);
  decls_.push_back(Decl{std::string(name), kind, width});
  return VcdHandle{index};
}

VcdHandle VcdWriter::declare_bit(std::string_view name) { return declare(name, Kind::Bit, 1); }

VcdHandle VcdWriter::declare_vector(std::string_view name, unsigned width) {
  if (width < 1 || width > 64)
    throw std::invalid_argument("VCD vector '" + std::string(name) + "': width " +
                                std::to_string(width) + " not in 1..64");
  return declare(name, Kind::Vector, width);
}

VcdHandle VcdWriter::declare_int(std::string_view name, unsigned bits) {
  if (bits != 32 && bits != 64)
    throw std::invalid_argument("VCD integer '" + std::string(name) + "': " +
                                std::to_string(bits) + " bits (32 or 64 supported)");
  return declare(name, Kind::Integer, bits);
}

VcdHandle VcdWriter::declare_real(std::string_view name) { return declare(name, Kind::Real, 64); }

// ------------------------------------------------------------------ changes

void VcdWriter::start() {
  if (closed_) throw std::logic_error("VcdWriter: value change after close()");
  write_header();
  started_ = true;
}

void VcdWriter::backwards(Time t) const {
  throw std::logic_error("VcdWriter '" + name_ + "': time went backwards (change at " +
                         t.str() + " after one at " + Time::fs(now_).str() + ")");
}

VcdWriter::Phase VcdWriter::advance(Time t) {
  if (!started_ || closed_) [[unlikely]]
    start();
  if (t.value() != now_) {
    if (t.value() < now_) backwards(t);
    now_ = t.value();
    if (step_pending_ && tick_of(t) != step_tick_) flush_step();
  }
  if (t < filter_.begin()) return Phase::Before;
  if (!filter_.in_window(t)) return Phase::After;
  return Phase::Inside;
}

void VcdWriter::store(Phase ph, std::uint32_t index, std::uint64_t v, bool known) {
  Signal& s = signals_[index];
  if (ph == Phase::Inside) {
    if (!dumped_ && !dump_in_step_) [[unlikely]]
      first_inside();  // must see the values as they were before this change
    if (!step_pending_) {
      step_pending_ = true;
      step_tick_ = tick_of(Time::fs(now_));
    }
    if (!s.dirty) {
      s.dirty = true;
      dirty_.push_back(index);
    }
  }
  s.value = v;
  s.known = known;
}

void VcdWriter::change_unsigned(VcdHandle h, Time t, std::uint64_t v) {
  const Phase ph = advance(t);
  if (ph == Phase::After || h.index >= signals_.size()) return;  // also rejects disabled
  const Signal& s = signals_[h.index];
  switch (s.kind) {
    case Kind::Bit: v = v != 0; break;
    case Kind::Real: v = std::bit_cast<std::uint64_t>(static_cast<double>(v)); break;
    case Kind::Vector:
    case Kind::Integer: v &= s.mask; break;
  }
  store(ph, h.index, v, true);
}

void VcdWriter::change_signed(VcdHandle h, Time t, std::int64_t v) {
  const Phase ph = advance(t);
  if (ph == Phase::After || h.index >= signals_.size()) return;
  const Signal& s = signals_[h.index];
  std::uint64_t u = static_cast<std::uint64_t>(v);  // two's complement
  switch (s.kind) {
    case Kind::Bit: u = v != 0; break;
    case Kind::Real: u = std::bit_cast<std::uint64_t>(static_cast<double>(v)); break;
    case Kind::Vector:
    case Kind::Integer: u &= s.mask; break;
  }
  store(ph, h.index, u, true);
}

void VcdWriter::change(VcdHandle h, Time t, double value) {
  const Phase ph = advance(t);
  if (ph == Phase::After || h.index >= signals_.size()) return;
  if (signals_[h.index].kind != Kind::Real)
    throw std::logic_error("VcdWriter: floating-point value for non-real signal '" +
                           decls_[h.index].name + "'");
  store(ph, h.index, std::bit_cast<std::uint64_t>(value), true);
}

void VcdWriter::change_x(VcdHandle h, Time t) {
  const Phase ph = advance(t);
  if (ph == Phase::After || h.index >= signals_.size()) return;
  if (signals_[h.index].kind == Kind::Real)
    throw std::logic_error("VcdWriter: real signal '" + decls_[h.index].name +
                           "' cannot be x");
  store(ph, h.index, 0, false);
}

// ------------------------------------------------------------------ output

void VcdWriter::first_inside() {
  const std::uint64_t t0 = tick_of(filter_.begin());
  if (tick_of(Time::fs(now_)) > t0) {
    write_dump(t0);  // values as of the window start, before this step's changes
    dumped_ = true;
  } else {
    dump_in_step_ = true;  // changes at t0 itself are folded into the $dumpvars block
  }
}

void VcdWriter::flush_step() {
  if (dump_in_step_) {
    write_dump(step_tick_);
    dump_in_step_ = false;
    dumped_ = true;
  } else {
    bool stamped = false;
    for (std::uint32_t i : dirty_) {
      Signal& s = signals_[i];
      s.dirty = false;
      const bool same = s.known == s.written_known && (!s.known || s.value == s.written);
      if (same) continue;  // compression: back to the value already in the file
      if (!stamped) {
        write_stamp(step_tick_);
        stamped = true;
      }
      write_value(s);
      s.written = s.value;
      s.written_known = s.known;
    }
  }
  dirty_.clear();
  step_pending_ = false;
  if (flush_each_step_ && text_) text_->flush();
}

void VcdWriter::write_stamp(std::uint64_t tick) {
  if (have_stamp_ && tick == last_stamp_) return;
  if (text_) {
    char* const begin = text_->reserve(32);
    char* p = begin;
    *p++ = '#';
    p = std::to_chars(p, begin + 31, tick).ptr;
    *p++ = '\n';
    text_->commit(static_cast<std::size_t>(p - begin));
  }
  if (fst_) fst_->time(tick);
  last_stamp_ = tick;
  have_stamp_ = true;
}

void VcdWriter::write_dump(std::uint64_t tick) {
  write_stamp(tick);
  // FST has no $dumpvars: the values at its first time stamp are the initial ones.
  if (text_) text_->write("$dumpvars\n");
  for (Signal& s : signals_) {
    write_value(s);
    s.written = s.value;
    s.written_known = s.known;
    s.dirty = false;
  }
  if (text_) text_->write("$end\n");
}

void VcdWriter::write_fst(const Signal& s) {
  if (s.kind == Kind::Real)
    fst_->real(s.fst, std::bit_cast<double>(s.value));
  else if (!s.known)
    fst_->unknown(s.fst, s.width);
  else
    fst_->bits(s.fst, s.width, s.value);
}

void VcdWriter::write_text(const Signal& s) {
  FileSink& sink = *text_;
  // Longest line: 'b' + 64 digits + ' ' + 6-char id + '\n'.
  char* const begin = sink.reserve(80);
  char* p = begin;
  switch (s.kind) {
    case Kind::Bit:
      *p++ = !s.known ? 'x' : (s.value != 0 ? '1' : '0');
      break;
    case Kind::Vector:
    case Kind::Integer:
      *p++ = 'b';
      if (!s.known) {
        *p++ = 'x';
      } else if (s.value == 0) {
        *p++ = '0';
      } else {
        // Leading zeros are implied by VCD's left-extension rule, so skip them: the top
        // partial byte bit by bit, then whole bytes from the table.
        int bits = 64 - std::countl_zero(s.value);
        while (bits % 8 != 0) {
          --bits;
          *p++ = static_cast<char>('0' + ((s.value >> bits) & 1));
        }
        while (bits != 0) {
          bits -= 8;
          std::memcpy(p, kByteDigits.text[(s.value >> bits) & 0xFF], 8);
          p += 8;
        }
      }
      *p++ = ' ';
      break;
    case Kind::Real:
      sink.put('r');
      sink.write_double(std::bit_cast<double>(s.value));
      sink.put(' ');
      sink.write(std::string_view(s.id, s.id_len));
      sink.put('\n');
      return;
  }
  std::memcpy(p, s.id, sizeof s.id);  // fixed size: cheaper than id_len bytes
  p += s.id_len;
  *p++ = '\n';
  sink.commit(static_cast<std::size_t>(p - begin));
}

void VcdWriter::write_header() {
  FileSink* const text = text_ ? &*text_ : nullptr;
  if (text) {
    text->write(kDate);
    text->write(kVersion);
    text->write("$timescale ");
    text->write(timescale_text_);
    text->write(" $end\n");
  }

  // Scope tree from the dotted names; children keep first-declaration order so the
  // viewer lists signals as the model declared them.
  struct Node {
    std::string name;
    std::vector<std::pair<bool, std::size_t>> entries;  // {is_scope, node or signal index}
    std::map<std::string, std::size_t, std::less<>> scopes;
  };
  std::vector<Node> nodes(1);
  std::vector<std::string_view> leaf(decls_.size());
  for (std::size_t i = 0; i < decls_.size(); ++i) {
    std::string_view rest = decls_[i].name;
    std::size_t cur = 0;
    for (std::size_t dot = rest.find('.'); dot != std::string_view::npos; dot = rest.find('.')) {
      const std::string_view comp = rest.substr(0, dot);
      auto it = nodes[cur].scopes.find(comp);
      std::size_t child;
      if (it == nodes[cur].scopes.end()) {
        child = nodes.size();
        nodes[cur].scopes.emplace(std::string(comp), child);
        nodes[cur].entries.emplace_back(true, child);
        nodes.push_back(Node{std::string(comp), {}, {}});
      } else {
        child = it->second;
      }
      cur = child;
      rest.remove_prefix(dot + 1);
    }
    leaf[i] = rest;
    nodes[cur].entries.emplace_back(false, i);
  }

  auto write_var = [&](std::size_t i) {
    Signal& s = signals_[i];
    const Kind kind = decls_[i].kind;
    // The range is part of the name in both formats ("depth [5:0]"), as VCD writers and
    // Verilator's FST tracer spell vectors.
    std::string name(leaf[i]);
    if (kind == Kind::Vector) name += " [" + std::to_string(s.width - 1u) + ":0]";
    if (text) {
      switch (kind) {
        case Kind::Bit: text->write("$var wire 1 "); break;
        case Kind::Vector:
          text->write("$var wire ");
          text->write_uint(s.width);
          text->put(' ');
          break;
        case Kind::Integer:
          text->write("$var integer ");
          text->write_uint(s.width);
          text->put(' ');
          break;
        case Kind::Real: text->write("$var real 64 "); break;
      }
      text->write(std::string_view(s.id, s.id_len));
      text->put(' ');
      text->write(name);
      text->write(" $end\n");
    }
    if (fst_) {
      const FstFile::Var type = kind == Kind::Real      ? FstFile::Var::Real
                                : kind == Kind::Integer ? FstFile::Var::Integer
                                                        : FstFile::Var::Wire;
      s.fst = fst_->var(type, s.width, name);
    }
  };
  // Depth-first walk with an explicit stack (names may nest deeply).
  std::vector<std::pair<std::size_t, std::size_t>> stack{{0, 0}};  // {node, next entry}
  while (!stack.empty()) {
    auto& [node, next] = stack.back();
    if (next == nodes[node].entries.size()) {
      if (node != 0) {
        if (text) text->write("$upscope $end\n");
        if (fst_) fst_->upscope();
      }
      stack.pop_back();
      continue;
    }
    const auto [is_scope, idx] = nodes[node].entries[next++];
    if (is_scope) {
      if (text) {
        text->write("$scope module ");
        text->write(nodes[idx].name);
        text->write(" $end\n");
      }
      if (fst_) fst_->scope(nodes[idx].name);
      stack.emplace_back(idx, 0);  // invalidates node/next, which are not used again
    } else {
      write_var(idx);
    }
  }
  if (text) text->write("$enddefinitions $end\n");
}

void VcdWriter::flush() {
  if (closed_) return;
  if (step_pending_) flush_step();
  if (text_) text_->flush();
}

void VcdWriter::close() { close(Time::zero()); }

void VcdWriter::close(Time end) {
  if (closed_) return;
  closed_ = true;  // first: a failing write below must not make the destructor retry
  // Every output is closed even if one fails; the first error is rethrown.
  std::exception_ptr error;
  auto attempt = [&error](auto&& step) {
    try {
      step();
    } catch (...) {
      if (!error) error = std::current_exception();
    }
  };
  attempt([&] {
    if (!started_) {
      write_header();
      started_ = true;
    }
    if (step_pending_) flush_step();
    Time last = std::max(Time::fs(now_), end);
    if (!filter_.unbounded_end() && last > filter_.end()) last = filter_.end();
    // A run that reached the window but changed nothing inside it still gets its values.
    if (!dumped_ && last >= filter_.begin()) {
      write_dump(tick_of(filter_.begin()));
      dumped_ = true;
    }
    if (dumped_) write_stamp(tick_of(last));
  });
  attempt([&] {
    if (text_) text_->close();
  });
  attempt([&] {
    if (fst_) fst_->close();
  });
  if (error) std::rethrow_exception(error);
}

}  // namespace tlm::trace
