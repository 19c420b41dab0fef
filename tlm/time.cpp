#include "tlm/time.hpp"

#include <algorithm>
#include <cctype>
#include <stdexcept>

namespace tlm {

namespace {
__extension__ typedef unsigned __int128 u128;
}

std::string Time::str() const {
  struct Unit { rep scale; const char* name; };
  static constexpr Unit kUnits[] = {{1'000'000'000'000'000ULL, "s"}, {1'000'000'000'000ULL, "ms"},
                                    {1'000'000'000ULL, "us"},        {1'000'000ULL, "ns"},
                                    {1'000ULL, "ps"},                {1ULL, "fs"}};
  if (t_ == 0) return "0 s";
  for (const auto& u : kUnits) {
    if (t_ >= u.scale) {
      std::string s = std::to_string(t_ / u.scale);
      rep frac = t_ % u.scale;
      if (frac != 0) {
        std::string f = std::to_string(frac);
        f.insert(0, std::to_string(u.scale).size() - 1 - f.size(), '0');
        while (!f.empty() && f.back() == '0') f.pop_back();
        s += "." + f;
      }
      return s + " " + u.name;
    }
  }
  return std::to_string(t_) + " fs";
}

Time parse_time(const std::string& text) {
  // The text in messages is clipped: a 10 MB value is not echoed back whole.
  auto fail = [&](const char* why) {
    const std::string shown = text.size() > 60 ? text.substr(0, 40) + "...(" + std::to_string(text.size()) + " chars)" : text;
    throw std::invalid_argument("invalid time '" + shown + "': " + why +
                                " (expected e.g. '10 ns', '2.5 us', '1e3 ns'; units fs ps ns us ms s)");
  };
  std::size_t i = 0;
  while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
  std::string whole, frac;
  while (i < text.size() && std::isdigit(static_cast<unsigned char>(text[i]))) whole += text[i++];
  if (i < text.size() && text[i] == '.') {
    ++i;
    while (i < text.size() && std::isdigit(static_cast<unsigned char>(text[i]))) frac += text[i++];
  }
  if (whole.empty() && frac.empty()) fail("no number");
  // An optional decimal exponent: 1e3 ns, 2.5E-1 us.
  long exponent = 0;
  if (i < text.size() && (text[i] == 'e' || text[i] == 'E')) {
    std::size_t j = i + 1;
    bool neg = false;
    if (j < text.size() && (text[j] == '+' || text[j] == '-')) neg = text[j++] == '-';
    std::string ed;
    while (j < text.size() && std::isdigit(static_cast<unsigned char>(text[j]))) ed += text[j++];
    if (ed.empty()) fail("exponent without digits");
    if (ed.size() > 4) fail(neg ? "finer than 1 fs" : "too large");
    exponent = std::stol(ed) * (neg ? -1 : 1);
    i = j;
  }
  while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
  std::string unit = text.substr(i);
  while (!unit.empty() && std::isspace(static_cast<unsigned char>(unit.back()))) unit.pop_back();
  int exp10;  // ticks per unit as a power of ten
  if (unit.empty() || unit == "fs") exp10 = 0;
  else if (unit == "ps") exp10 = 3;
  else if (unit == "ns") exp10 = 6;
  else if (unit == "us") exp10 = 9;
  else if (unit == "ms") exp10 = 12;
  else if (unit == "s") exp10 = 15;
  else { fail("unknown unit"); return {}; }
  // The value is digits x 10^shift ticks.
  std::string digits = (whole.empty() ? "0" : whole) + frac;
  long shift = exp10 + exponent - static_cast<long>(frac.size());
  if (shift < 0) {
    // Allow trailing zeros beyond tick resolution, reject real sub-femtosecond parts.
    const auto drop = static_cast<std::size_t>(-shift);
    if (drop >= digits.size()) {
      if (digits.find_first_not_of('0') != std::string::npos) fail("finer than 1 fs");
      digits = "0";
    } else {
      for (std::size_t k = digits.size() - drop; k < digits.size(); ++k)
        if (digits[k] != '0') fail("finer than 1 fs");
      digits.resize(digits.size() - drop);
    }
    shift = 0;
  }
  const std::size_t first = std::min(digits.find_first_not_of('0'), digits.size());
  if (first < digits.size() && digits.size() - first + static_cast<std::size_t>(shift) > 20) fail("too large");
  digits.append(static_cast<std::size_t>(shift), '0');
  u128 v = 0;
  for (char c : digits) {
    v = v * 10 + static_cast<unsigned>(c - '0');
    if (v > std::numeric_limits<Time::rep>::max()) fail("too large");
  }
  return Time::ticks(static_cast<Time::rep>(v));
}

Clock::Clock(std::uint64_t hz, std::string name) : hz_(hz), name_(std::move(name)) {
  if (hz_ == 0 || hz_ > Time::kTicksPerSecond)
    throw std::invalid_argument("clock '" + name_ + "': frequency " + std::to_string(hz_) +
                                " Hz out of range [1, 1e15]");
}

Time Clock::cycle_start(std::uint64_t n) const {
  u128 t = static_cast<u128>(n) * Time::kTicksPerSecond / hz_;
  return Time::ticks(static_cast<Time::rep>(t));
}

std::uint64_t Clock::cycle_at(Time t) const {
  // Largest n with floor(n * P / f) <= t, P = ticks per second.
  u128 n = (static_cast<u128>(t.value()) + 1) * hz_;
  std::uint64_t c = static_cast<std::uint64_t>((n + Time::kTicksPerSecond - 1) / Time::kTicksPerSecond);
  // c is the first n with n*P/f > t in real arithmetic; step back to a floor-consistent one.
  while (c > 0 && cycle_start(c - 1) > t) --c;
  while (cycle_start(c) <= t) ++c;
  return c - 1;
}

Time Clock::next_edge(Time t) const {
  std::uint64_t c = cycle_at(t);
  Time s = cycle_start(c);
  return s == t ? s : cycle_start(c + 1);
}

Time Clock::delay_cycles_from(Time t, std::uint64_t n) const {
  Time e = next_edge(t);
  std::uint64_t c = cycle_at(e);
  return cycle_start(c + n) - t;
}

Time Clock::period() const {
  return Time::ticks(static_cast<Time::rep>((Time::kTicksPerSecond + hz_ / 2) / hz_));
}

}  // namespace tlm
