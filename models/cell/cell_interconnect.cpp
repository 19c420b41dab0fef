#include "models/cell/cell_interconnect.hpp"

#include <algorithm>
#include <array>
#include <iterator>
#include <memory>

#include <fmt/format.h>

namespace rtlm::cell {

using tlm::Time;

namespace {
__extension__ typedef unsigned __int128 u128;

// A capacity: `units` of work per `periods` cycles of a `hz` clock: bytes for ports, XDR
// channels and the BIF; transfers for the command bus and ring starts; bus cycles of hold
// (a transfer holds its segments and ring slot for hops + beats cycles, as at `at`) for
// segments and ring slots.
struct Rate {
  std::uint64_t units = 1, periods = 1, hz = 1;
  // Time to do `work` units, rounded up to a femtosecond.
  Time time(u128 work) const {
    const u128 den = static_cast<u128>(units) * hz;
    return Time::ticks(
        static_cast<Time::rep>((work * periods * Time::kTicksPerSecond + den - 1) / den));
  }
};

// Resource slots of one chip for the loosely-timed model.
constexpr int kTx = 0;
constexpr int kRx = kTx + kRampCount;
constexpr int kSegCw = kRx + kRampCount;
constexpr int kSegCcw = kSegCw + kRampCount;
constexpr int kStartCw = kSegCcw + kRampCount;
constexpr int kStartCcw = kStartCw + 1;
constexpr int kSlotsCw = kStartCcw + 1;  // ring slots (max_per_ring per ring) of a direction
constexpr int kSlotsCcw = kSlotsCw + 1;
constexpr int kCmd = kSlotsCcw + 1;
constexpr int kXdr = kCmd + 1;     // up to 8 channels
constexpr int kBifOut = kXdr + 8;  // BIF direction leaving this chip
constexpr int kSlotsPerChip = kBifOut + 1;

struct LtWork {
  std::uint16_t slot;
  std::uint64_t work;
};
constexpr std::size_t kMaxWorks = 64;
struct Works {
  std::size_t n = 0;
  std::array<LtWork, kMaxWorks> w{};
  void add(int slot, std::uint64_t work) {
    for (std::size_t i = 0; i < n; ++i)
      if (w[i].slot == slot) {
        w[i].work += work;
        return;
      }
    w[n++] = {static_cast<std::uint16_t>(slot), work};
  }
};
// A resource's calendar at lt: the intervals [s, e) (femtoseconds) in which loosely-timed
// transfers have it at full capacity; sorted and disjoint.
struct Busy {
  std::uint64_t s, e;
};
using Calendar = std::vector<Busy>;
constexpr std::uint64_t kPruneEvery = 1'000'000'000;  // fs (1 us) of simulated time

// When `need` femtoseconds of the resource's full capacity, from `t` on, are done in the free
// gaps of `cal`. With `take`, those gaps are booked.
std::uint64_t fill(Calendar& cal, std::uint64_t t, std::uint64_t need, bool take) {
  auto it = std::upper_bound(cal.begin(), cal.end(), t, [](std::uint64_t x, const Busy& b) { return x < b.e; });
  const auto first = static_cast<std::size_t>(it - cal.begin());
  std::uint64_t x = t;
  // The booked pieces, reused between calls (a calendar update costs no allocation).
  thread_local std::vector<Busy> got;
  got.clear();
  for (; need != 0 && it != cal.end(); ++it) {
    if (it->s > x) {
      const std::uint64_t n = std::min(need, it->s - x);
      if (take) got.push_back({x, x + n});
      need -= n;
      x += n;
    }
    if (need != 0) x = std::max(x, it->e);
  }
  const auto last = static_cast<std::size_t>(it - cal.begin());  // intervals [first, last) were walked
  if (need != 0) {
    if (take) got.push_back({x, x + need});
    x += need;
  }
  if (take && !got.empty()) {
    // The pieces lie in the gaps between cal[first - 1] .. cal[last]; only that window can
    // change (pieces coalesce with their neighbours), so merge it alone and splice it back.
    const std::size_t lo = first > 0 ? first - 1 : 0;
    const std::size_t hi = std::min(cal.size(), last + 1);
    thread_local std::vector<Busy> window;
    window.clear();
    std::size_t a = lo, b = 0;
    auto push = [](std::vector<Busy>& w, const Busy& v) {
      if (!w.empty() && w.back().e >= v.s) w.back().e = std::max(w.back().e, v.e);
      else w.push_back(v);
    };
    while (a < hi || b < got.size()) {
      if (b == got.size() || (a < hi && cal[a].s < got[b].s)) push(window, cal[a++]);
      else push(window, got[b++]);
    }
    const std::size_t old_n = hi - lo, new_n = window.size();
    if (new_n <= old_n) {
      std::copy(window.begin(), window.end(), cal.begin() + static_cast<std::ptrdiff_t>(lo));
      cal.erase(cal.begin() + static_cast<std::ptrdiff_t>(lo + new_n), cal.begin() + static_cast<std::ptrdiff_t>(hi));
    } else {
      std::copy(window.begin(), window.begin() + static_cast<std::ptrdiff_t>(old_n),
                cal.begin() + static_cast<std::ptrdiff_t>(lo));
      cal.insert(cal.begin() + static_cast<std::ptrdiff_t>(hi), window.begin() + static_cast<std::ptrdiff_t>(old_n),
                 window.end());
    }
  }
  return x;
}

// The time booked on `cal` after `t`.
std::uint64_t booked_after(const Calendar& cal, std::uint64_t t) {
  std::uint64_t n = 0;
  for (auto it = std::upper_bound(cal.begin(), cal.end(), t, [](std::uint64_t x, const Busy& b) { return x < b.e; });
       it != cal.end(); ++it)
    n += it->e - std::max(it->s, t);
  return n;
}

}  // namespace

struct CellInterconnect::LtState {
  std::vector<Rate> rates;          // per slot, all chips
  std::vector<Calendar> calendars;  // per slot
  std::uint64_t pruned = 0;         // calendars hold nothing that ended before this
};

CellInterconnect::CellInterconnect(ModelContext& ctx, const std::string& prefix,
                                   const CellInterconnectConfig& cfg)
    : tlm::Module(ctx.sim, prefix + ".interconnect"),
      ctx_(ctx),
      cfg_(cfg),
      eib_prm_(EibParams::declare(ctx.params, prefix + ".eib")),
      xdr_prm_(XdrParams::declare(ctx.params, prefix + ".xdr")),
      lt_(std::make_unique<LtState>()),
      transfers_(ctx.stats.child(name()).counter("transfers", "transfers",
                                                 "bus transfers completed (at)")),
      bytes_(
          ctx.stats.child(name()).counter("bytes", "bytes", "bytes moved by bus transfers (at)")),
      cross_chip_(
          ctx.stats.child(name()).counter("cross_chip", "transfers", "transfers crossing the BIF")),
      latency_(ctx.stats.child(name()).average("latency", "ns",
                                               "bus transfer latency, command to last byte (at)")),
      lt_transfers_(
          ctx.stats.child(name()).counter("lt.transfers", "transfers", "loosely-timed transfers")),
      lt_delay_(
          ctx.stats.child(name()).average("lt.delay", "ns", "loosely-timed delay per transfer")) {
  if (cfg.chips < 1 || cfg.chips > 2)
    throw tlm::ConfigError(
        fmt::format("{}: {} chips (the Cell SMP joins 1 or 2)", prefix, cfg.chips));
  if (cfg.chips == 2) bif_prm_ = BifParams::declare(ctx.params, prefix + ".bif");
  for (int c = 0; c < cfg.chips; ++c) {
    eib_.push_back(std::make_unique<Eib>(ctx, fmt::format("{}.chip{}.eib", prefix, c), eib_prm_,
                                         cfg.core_hz, cfg.fidelity));
    xdr_.push_back(std::make_unique<Xdr>(ctx, fmt::format("{}.chip{}.xdr", prefix, c), xdr_prm_));
  }
  if (cfg.chips == 2) bif_ = std::make_unique<Bif>(ctx, prefix + ".bif", bif_prm_);

  // Capacities of the loosely-timed resources.
  const auto div = static_cast<std::uint64_t>(eib_prm_.clock_divider);
  const auto width = static_cast<std::uint64_t>(eib_prm_.ring_width);
  const auto per_dir = static_cast<std::uint64_t>(eib_prm_.rings_per_direction);
  lt_->rates.assign(static_cast<std::size_t>(kSlotsPerChip * cfg.chips), Rate{});
  lt_->calendars.resize(lt_->rates.size());
  for (int c = 0; c < cfg.chips; ++c) {
    Rate* r = &lt_->rates[static_cast<std::size_t>(c * kSlotsPerChip)];
    for (int i = 0; i < kRampCount; ++i) {
      r[kTx + i] = {width, div, cfg.core_hz};
      r[kRx + i] = {width, div, cfg.core_hz};
      r[kSegCw + i] = {per_dir, div, cfg.core_hz};
      r[kSegCcw + i] = {per_dir, div, cfg.core_hz};
    }
    r[kStartCw] = r[kStartCcw] = {
        per_dir, static_cast<std::uint64_t>(eib_prm_.ring_start_interval) * div, cfg.core_hz};
    r[kSlotsCw] = r[kSlotsCcw] = {per_dir * static_cast<std::uint64_t>(eib_prm_.max_per_ring), div,
                                  cfg.core_hz};
    r[kCmd] = {1, static_cast<std::uint64_t>(eib_prm_.command_interval) * div, cfg.core_hz};
    for (int ch = 0; ch < 8; ++ch)
      r[kXdr + ch] = {static_cast<std::uint64_t>(xdr_prm_.bytes_per_clock), 1,
                      static_cast<std::uint64_t>(xdr_prm_.clock_hz)};
    r[kBifOut] = {static_cast<std::uint64_t>(bif_prm_.bandwidth), 1, 1};
  }
}

CellInterconnect::~CellInterconnect() = default;

void CellInterconnect::validate(const BusTransfer& t) const {
  if (t.bytes == 0) throw tlm::SimulationError(name() + ": a bus transfer of 0 bytes");
  for (const Endpoint* e : {&t.src, &t.dst})
    if (e->chip < 0 || e->chip >= chips())
      throw tlm::SimulationError(
          fmt::format("{}: endpoint {} on chip {}, but the machine has {} chip(s)", name(),
                      to_string(e->ramp), e->chip, chips()));
}

int CellInterconnect::requester_chip(const BusTransfer& t) const {
  if (t.dst.ramp == Ramp::MIC && t.src.ramp != Ramp::MIC) return t.src.chip;  // a put
  return t.dst.chip;                                                          // a get
}

// ---- at / cycle --------------------------------------------------------------------------

tlm::Co<void> CellInterconnect::transfer(const BusTransfer& t) {
  validate(t);
  if (cfg_.fidelity == Fidelity::Functional) co_return;
  if (cfg_.fidelity == Fidelity::Lt) {
    const Time d = lt_delay(t, now());
    if (d > Time::zero()) co_await tlm::wait(d);
    co_return;
  }
  const auto unit = static_cast<std::uint32_t>(eib_prm_.max_transfer);
  if (t.bytes <= unit) {
    co_await piece(t);
    co_return;
  }
  // Larger than the EIB's unit: the pieces go in parallel, as an MFC would issue them.
  struct Join {
    Join(tlm::Simulation& s, int n, const std::string& nm) : left(n), done(s, nm) {}
    int left;
    tlm::Event done;
  };
  const std::uint32_t n = (t.bytes + unit - 1) / unit;
  auto join = std::make_shared<Join>(sim(), static_cast<int>(n), name() + ".pieces_done");
  for (std::uint32_t k = 0; k < n; ++k) {
    BusTransfer p = t;
    p.ea = t.ea + static_cast<std::uint64_t>(k) * unit;
    p.bytes = std::min(unit, t.bytes - k * unit);
    sim().spawn(name() + ".piece", [this, p, join]() -> tlm::Co<void> {
      co_await piece(p);
      if (--join->left == 0) join->done.notify();
    });
  }
  while (join->left > 0) co_await join->done;
}

tlm::Co<void> CellInterconnect::piece(BusTransfer t) {
  const Time t0 = now();
  const int rc = requester_chip(t);
  const bool cross = t.src.chip != t.dst.chip;
  co_await eib(rc).command();
  if (cross) {
    co_await bif_->command(rc);
    co_await eib(1 - rc).command();
  }
  // The Perfetto flow from the DMA command ends on the bus transfer's (first) ring slice.
  if (t.src.ramp == Ramp::MIC) co_await xdr(t.src.chip).access(false, t.ea, t.bytes);
  if (!cross) {
    co_await eib(t.src.chip).data(t.src.ramp, t.dst.ramp, t.bytes, t.trace_id);
  } else {
    co_await eib(t.src.chip).data(t.src.ramp, Ramp::IOIF0, t.bytes, t.trace_id);
    co_await bif_->send(t.src.chip, t.bytes);
    co_await eib(t.dst.chip).data(Ramp::IOIF0, t.dst.ramp, t.bytes);
  }
  if (t.dst.ramp == Ramp::MIC) co_await xdr(t.dst.chip).access(true, t.ea, t.bytes);
  ++transfers_;
  bytes_ += t.bytes;
  if (cross) ++cross_chip_;
  latency_.sample((now() - t0).to_ns());
}

Time CellInterconnect::idle_latency(const BusTransfer& t, Time start) const {
  validate(t);
  if (t.bytes > static_cast<std::uint64_t>(eib_prm_.max_transfer))
    throw std::invalid_argument(
        fmt::format("{}: idle_latency of {} bytes (one bus transfer is at most {})", name(),
                    t.bytes, eib_prm_.max_transfer));
  const int rc = requester_chip(t);
  const bool cross = t.src.chip != t.dst.chip;
  Time x = eib(rc).idle_command_done(start);
  if (cross) x = eib(1 - rc).idle_command_done(x + bif_->latency());
  if (t.src.ramp == Ramp::MIC) x = xdr(t.src.chip).idle_done(x, false, t.ea, t.bytes);
  if (!cross) {
    x = eib(t.src.chip).idle_data_done(x, t.src.ramp, t.dst.ramp, t.bytes);
  } else {
    x = eib(t.src.chip).idle_data_done(x, t.src.ramp, Ramp::IOIF0, t.bytes);
    x = bif_->idle_send_done(x, t.bytes);
    x = eib(t.dst.chip).idle_data_done(x, Ramp::IOIF0, t.dst.ramp, t.bytes);
  }
  if (t.dst.ramp == Ramp::MIC) x = xdr(t.dst.chip).idle_done(x, true, t.ea, t.bytes);
  return x - start;
}

// ---- lt ----------------------------------------------------------------------------------

namespace {

// The resources a transfer of `bytes` uses and how much work it puts on each. With
// `backlog`, a route exactly half way round takes the direction with less backlog on its
// segments; without, clockwise (as the at arbiter does on an idle bus).
// The time booked ahead of `te` on each slot, computed only for the slots a route choice asks about.
struct Backlog {
  const std::vector<Calendar>* calendars;
  std::uint64_t te;
  u128 operator[](std::size_t slot) const { return booked_after((*calendars)[slot], te); }
};

void build_works(const CellInterconnect& ic, const BusTransfer& t, std::uint32_t bytes,
                 int requester, const Backlog* backlog, Works& out) {
  const EibParams& ep = ic.eib_params();
  const std::uint64_t pieces = (bytes + static_cast<std::uint64_t>(ep.max_transfer) - 1) /
                               static_cast<std::uint64_t>(ep.max_transfer);
  const bool cross = t.src.chip != t.dst.chip;
  auto base = [](int chip) { return chip * kSlotsPerChip; };
  out.add(base(requester) + kCmd, pieces);
  if (cross) out.add(base(1 - requester) + kCmd, pieces);
  auto memory = [&](int chip) {
    const std::vector<std::uint64_t> per = ic.xdr(chip).split(t.ea, bytes);
    for (std::size_t c = 0; c < per.size(); ++c)
      if (per[c] > 0) out.add(base(chip) + kXdr + static_cast<int>(c), per[c]);
  };
  auto path = [&](int chip, Ramp s, Ramp d) {
    out.add(base(chip) + kTx + ramp_index(s), bytes);
    out.add(base(chip) + kRx + ramp_index(d), bytes);
    const Route r = shortest_route(s, d);
    if (r.hops == 0) return;
    Direction dir = r.dir;
    if (r.either && backlog) {
      u128 cw = 0, ccw = 0;
      const std::uint16_t mcw = route_segments(s, r.hops, Direction::Clockwise);
      const std::uint16_t mccw = route_segments(s, r.hops, Direction::CounterClockwise);
      for (int k = 0; k < kRampCount; ++k) {
        if (mcw & (1u << k)) cw += (*backlog)[static_cast<std::size_t>(base(chip) + kSegCw + k)];
        if (mccw & (1u << k)) ccw += (*backlog)[static_cast<std::size_t>(base(chip) + kSegCcw + k)];
      }
      if (ccw < cw) dir = Direction::CounterClockwise;
    }
    const bool cwd = dir == Direction::Clockwise;
    // Bus cycles the pieces hold their ring: hops + beats each.
    const auto width = static_cast<std::uint64_t>(ep.ring_width);
    const auto unit = static_cast<std::uint64_t>(ep.max_transfer);
    const std::uint64_t beats = bytes / unit * (unit / width) + (bytes % unit + width - 1) / width;
    const std::uint64_t hold = pieces * static_cast<std::uint64_t>(r.hops) + beats;
    out.add(base(chip) + (cwd ? kStartCw : kStartCcw), pieces);
    out.add(base(chip) + (cwd ? kSlotsCw : kSlotsCcw), hold);
    const std::uint16_t m = route_segments(s, r.hops, dir);
    for (int k = 0; k < kRampCount; ++k)
      if (m & (1u << k)) out.add(base(chip) + (cwd ? kSegCw : kSegCcw) + k, hold);
  };
  if (t.src.ramp == Ramp::MIC) memory(t.src.chip);
  if (!cross) {
    path(t.src.chip, t.src.ramp, t.dst.ramp);
  } else {
    path(t.src.chip, t.src.ramp, Ramp::IOIF0);
    out.add(base(t.src.chip) + kBifOut, bytes);
    path(t.dst.chip, Ramp::IOIF0, t.dst.ramp);
  }
  if (t.dst.ramp == Ramp::MIC) memory(t.dst.chip);
}

}  // namespace

Time CellInterconnect::lt_delay(const BusTransfer& t, Time now) {
  validate(t);
  if (cfg_.fidelity == Fidelity::Functional) return Time::zero();
  LtState& lt = *lt_;
  const int rc = requester_chip(t);
  const auto unit = static_cast<std::uint32_t>(eib_prm_.max_transfer);
  BusTransfer first = t;
  first.bytes = std::min(t.bytes, unit);

  // Alone on an idle machine the transfer takes the first piece's latency plus (pieces - 1)
  // times the bottleneck's time per piece: its time on the bottleneck (`alone`) less one
  // piece's share of it. (Less the first piece's own slowest stage instead undercharged
  // transfers whose first piece is slowest on a resource the others share out: two channels
  // each take one piece of a 256-byte get in parallel, and the MIC's ramp then sends them one
  // after the other.) The bottleneck starts on this transfer one share before the first
  // piece's idle end (t_eval): from there the transfer books its resources.
  const Time idle_end = now + idle_latency(first, now);
  Works wi;
  build_works(*this, t, t.bytes, rc, nullptr, wi);
  Time alone = Time::zero();
  for (std::size_t i = 0; i < wi.n; ++i)
    alone = std::max(alone, lt.rates[wi.w[i].slot].time(wi.w[i].work));
  const std::uint64_t pieces = (t.bytes + unit - 1) / unit;
  const Time one_share = Time::ticks(alone.value() / pieces);
  const Time t_eval = idle_end - one_share > now ? idle_end - one_share : now;

  // Every resource keeps a calendar of the time loosely-timed transfers have booked on it at
  // full capacity. This transfer's time on R is when R, from t_eval on, has done its work in
  // the gaps of R's calendar; its time is the largest over its resources, and it books those
  // gaps. Nothing is ever booked twice, so lt never gives out more than a resource has,
  // whatever the order of the calls (callers are decoupled and call out of time order: an
  // MFC computes a whole queue of commands at once, some far ahead of the others' SPEs).
  // Every transfer books each resource as early as its gaps allow, which shares it as a
  // fair arbiter would when the users are paced elsewhere (eight SPEs that their own ports
  // pace leave the command bus room for each other in time).
  //   History: a backlog of the others' remaining work counted as queued ahead made the
  //   command bus look full behind such SPEs (lt 10 % slow on the ring pattern); pruning
  //   against the latest caller instead of the present let eight SPEs get 35.9 GB/s out of
  //   the 25.6 GB/s XDR; shares spread over each transfer's interval could book twice
  //   (27 GB/s over the 25.6 GB/s BIF).
  const std::uint64_t te = t_eval.value();
  // Route choice for a path exactly half way round: the direction with less booked ahead.
  const Backlog backlog{&lt.calendars, te};
  Works wa;
  build_works(*this, t, t.bytes, rc, &backlog, wa);
  // The slots of a transfer's works are distinct (Works::add merges), so booking each as it is
  // evaluated gives the same result as evaluating all first.
  std::uint64_t leave = te;
  for (std::size_t i = 0; i < wa.n; ++i)
    leave = std::max(leave, fill(lt.calendars[wa.w[i].slot], te,
                                 lt.rates[wa.w[i].slot].time(wa.w[i].work).value(), true));
  const Time slowest = Time::ticks(leave - te);
  const Time delay = (idle_end - now) + (slowest > one_share ? slowest - one_share : Time::zero());

  // Drop what can no longer count: no caller asks at a time before the simulation's present.
  const std::uint64_t horizon = tlm::Module::now().value();
  if (horizon > lt.pruned + kPruneEvery) {
    lt.pruned = horizon;
    for (Calendar& cal : lt.calendars) {
      auto it = std::upper_bound(cal.begin(), cal.end(), horizon,
                                 [](std::uint64_t x, const Busy& b) { return x < b.e; });
      cal.erase(cal.begin(), it);
    }
  }

  // Accounting.
  ++lt_transfers_;
  lt_delay_.sample(delay.to_ns());
  const bool cross = t.src.chip != t.dst.chip;
  if (t.src.ramp == Ramp::MIC) xdr(t.src.chip).account_lt(false, t.ea, t.bytes);
  if (!cross) {
    eib(t.src.chip).account_lt(t.src.ramp, t.dst.ramp, t.bytes);
  } else {
    eib(t.src.chip).account_lt(t.src.ramp, Ramp::IOIF0, t.bytes);
    bif_->account_lt(t.src.chip, t.bytes);
    eib(t.dst.chip).account_lt(Ramp::IOIF0, t.dst.ramp, t.bytes);
    ++cross_chip_;
  }
  if (t.dst.ramp == Ramp::MIC) xdr(t.dst.chip).account_lt(true, t.ea, t.bytes);
  return delay;
}

}  // namespace rtlm::cell
