#include "models/cell/spe.hpp"

#include <stdexcept>

#include <fmt/format.h>

namespace rtlm::cell {

using tlm::Time;

namespace {
__extension__ typedef unsigned __int128 u128;

SignalNotification::Mode parse_mode(const std::string& s) {
  return s == "or" ? SignalNotification::Mode::Or : SignalNotification::Mode::Overwrite;
}
const char* mode_name(SignalNotification::Mode m) {
  return m == SignalNotification::Mode::Or ? "or" : "overwrite";
}
}  // namespace

const char* to_string(LsKind k) {
  switch (k) {
    case LsKind::Code: return "code";
    case LsKind::Buffer: return "buffer";
    case LsKind::Stack: return "stack";
  }
  return "?";
}

// ---- LocalStore ---------------------------------------------------------------------------

LocalStore::LocalStore(std::string owner, std::uint32_t size)
    : owner_(std::move(owner)), mem_(size, 0), high_(size) {}

void LocalStore::check_range(std::uint32_t lsa, std::size_t bytes) const {
  if (lsa > mem_.size() || bytes > mem_.size() - lsa)
    throw std::out_of_range(fmt::format("{}: local-store access [0x{:05x}, +{}) outside {} bytes", owner_,
                                        lsa, bytes, mem_.size()));
}

std::uint32_t LocalStore::alloc(std::string_view name, std::uint32_t bytes, LsKind kind, std::uint32_t align) {
  if (align == 0 || (align & (align - 1)) != 0)
    throw std::invalid_argument(fmt::format("{}: alloc '{}': alignment {} is not a power of two", owner_, name, align));
  auto overflow = [&]() {
    LocalStoreOverflow::Info i;
    i.spe = owner_;
    i.request = std::string(name);
    i.kind = to_string(kind);
    i.bytes = bytes;
    i.align = align;
    i.code = used_[0];
    i.buffer = used_[1];
    i.stack = used_[2];
    i.capacity = size();
    return LocalStoreOverflow(std::move(i));
  };
  std::uint32_t start;
  if (kind == LsKind::Stack) {
    if (bytes > high_) throw overflow();
    start = (high_ - bytes) & ~(align - 1);
    if (start < low_) throw overflow();
    used_[2] += high_ - start;
    high_ = start;
  } else {
    const std::uint64_t s = (static_cast<std::uint64_t>(low_) + align - 1) & ~static_cast<std::uint64_t>(align - 1);
    const std::uint64_t end = s + bytes;
    if (end > high_) throw overflow();
    start = static_cast<std::uint32_t>(s);
    used_[static_cast<std::size_t>(kind)] += static_cast<std::uint32_t>(end) - low_;
    low_ = static_cast<std::uint32_t>(end);
  }
  blocks_.push_back({std::string(name), start, bytes, align, kind});
  return start;
}

void LocalStore::reset() {
  blocks_.clear();
  low_ = 0;
  high_ = size();
  used_ = {};
}

LsUsage LocalStore::usage() const {
  LsUsage u;
  u.code = used_[0];
  u.buffer = used_[1];
  u.stack = used_[2];
  u.capacity = size();
  return u;
}

std::string LocalStore::report() const {
  std::string r = fmt::format("{} local store: {} bytes\n  {:<8} {:>7}  {:<6} {:>5}  {}\n", owner_, size(), "lsa",
                              "bytes", "kind", "align", "name");
  for (const auto& b : blocks_)
    r += fmt::format("  0x{:05x}  {:>7}  {:<6} {:>5}  {}\n", b.lsa, b.bytes, to_string(b.kind), b.align, b.name);
  const LsUsage u = usage();
  r += fmt::format("  code {} + buffer {} + stack {} = {} used, {} free\n", u.code, u.buffer, u.stack, u.used(),
                   u.free());
  return r;
}

// ---- Mailbox ------------------------------------------------------------------------------

Mailbox::Mailbox(tlm::Simulation& sim, const std::string& name, std::uint32_t capacity, tlm::StatGroup& stats)
    : sim_(sim),
      name_(name),
      capacity_(capacity),
      data_ev_(sim, name + ".data"),
      space_ev_(sim, name + ".space"),
      writes_(stats.child(name).counter("writes", "", "words written")),
      reader_stalls_(stats.child(name).counter("reader_stalls", "", "reads that found the mailbox empty and waited")),
      writer_stalls_(stats.child(name).counter("writer_stalls", "", "writes that found the mailbox full and waited")),
      reader_wait_(stats.child(name).average("reader_wait", "ns", "time a blocked read waited")),
      writer_wait_(stats.child(name).average("writer_wait", "ns", "time a blocked write waited")) {}

bool Mailbox::try_write(std::uint32_t v) {
  if (fifo_.size() >= capacity_) return false;
  fifo_.push_back(v);
  ++writes_;
  data_ev_.notify();
  return true;
}

std::optional<std::uint32_t> Mailbox::try_read() {
  if (fifo_.empty()) return std::nullopt;
  const std::uint32_t v = fifo_.front();
  fifo_.pop_front();
  space_ev_.notify();
  return v;
}

tlm::Co<void> Mailbox::write(std::uint32_t v) {
  if (fifo_.size() >= capacity_) {
    ++writer_stalls_;
    const Time t0 = sim_.now();
    while (fifo_.size() >= capacity_) co_await space_ev_;
    writer_wait_.sample((sim_.now() - t0).to_ns());
  }
  try_write(v);
}

tlm::Co<std::uint32_t> Mailbox::read() {
  if (fifo_.empty()) {
    ++reader_stalls_;
    const Time t0 = sim_.now();
    while (fifo_.empty()) co_await data_ev_;
    reader_wait_.sample((sim_.now() - t0).to_ns());
  }
  co_return *try_read();
}

// ---- SignalNotification -------------------------------------------------------------------

SignalNotification::SignalNotification(tlm::Simulation& sim, const std::string& name, Mode mode)
    : mode_(mode), ev_(sim, name + ".write") {}

void SignalNotification::write(std::uint32_t v) {
  value_ = mode_ == Mode::Or ? (value_ | v) : v;
  if (value_ != 0) ev_.notify();
}

tlm::Co<std::uint32_t> SignalNotification::read() {
  while (value_ == 0) co_await ev_;
  const std::uint32_t v = value_;
  value_ = 0;
  co_return v;
}

// ---- Decrementer --------------------------------------------------------------------------

Decrementer::Decrementer(tlm::Simulation& sim, const std::string& name, std::uint64_t timebase_hz)
    : sim_(sim), tb_(timebase_hz, name + ".timebase"), ev_(sim, name + ".expired") {}

void Decrementer::write(std::uint32_t v) {
  value_ = v;
  base_tick_ = tb_.cycle_at(sim_.now());
  // It passes 0 -> 0xFFFFFFFF on tick v + 1 after the write.
  const Time at = tb_.cycle_start(base_tick_ + static_cast<std::uint64_t>(v) + 1);
  ev_.cancel();
  ev_.notify(at - sim_.now());
}

std::uint32_t Decrementer::read() const {
  const std::uint64_t elapsed = tb_.cycle_at(sim_.now()) - base_tick_;
  return value_ - static_cast<std::uint32_t>(elapsed);
}

// ---- Spe ----------------------------------------------------------------------------------

Spe::Params Spe::declare(tlm::ParamRegistry& reg, const std::string& prefix) {
  return declare(reg, prefix, Params{});
}

Spe::Params Spe::declare(tlm::ParamRegistry& reg, const std::string& prefix, const Params& d) {
  Params p;
  p.ls_size = static_cast<std::uint32_t>(reg.get_int(
      prefix + ".ls_size", d.ls_size, 16 * 1024, 16 * 1024 * 1024, "bytes",
      "local store per SPE (published.json cell.spu.local_store_kb = 256: CBE SDK 3.0 guide)"));
  p.timebase_hz = static_cast<std::uint64_t>(reg.get_int(
      prefix + ".timebase_hz", static_cast<std::int64_t>(d.timebase_hz), 1000, 4'000'000'000, "Hz",
      "timebase the SPU decrementer counts at; board-specific and not in the published sources: "
      "14.318 MHz assumed (Cell blades; the PS3 runs it at 79.8 MHz)"));
  const std::vector<std::string> modes{"overwrite", "or"};
  p.sig1_mode = parse_mode(reg.get_enum(prefix + ".sig1_mode", mode_name(d.sig1_mode), modes,
                                        "signal-notification register 1: a write overwrites it or ORs into "
                                        "it (SPU configuration register, CBEA; overwrite is the reset state)"));
  p.sig2_mode = parse_mode(reg.get_enum(prefix + ".sig2_mode", mode_name(d.sig2_mode), modes,
                                        "signal-notification register 2 write mode (as sig1_mode)"));
  p.quantum = reg.get_time(prefix + ".quantum", d.quantum, Time::zero(), Time::s(1),
                           "lt: how far an SPU's compute may run ahead of simulated time before it "
                           "synchronises (temporal decoupling); assumed, any MFC or channel access "
                           "synchronises first");
  return p;
}

Spe::Spe(ModelContext& ctx, const std::string& name, int index, const Params& p, const Mfc::Params& mfc,
         const SpuCostTable& costs, Fidelity fidelity, const tlm::Clock& clock, Interconnect& ic,
         const AddressMap& map, Endpoint self)
    : tlm::Module(ctx.sim, name),
      ctx_(ctx),
      index_(index),
      prm_(p),
      fidelity_(fidelity == Fidelity::Cycle ? Fidelity::At : fidelity),
      clock_(clock),
      costs_(costs),
      ls_(name, p.ls_size),
      mfc_(ctx, name + ".mfc", mfc, fidelity, clock, ls_.span(), ic, map, self, name),
      qk_(ctx.sim, p.quantum),
      in_mbox_(ctx.sim, name + ".in_mbox", kInMboxDepth, ctx.stats),
      out_mbox_(ctx.sim, name + ".out_mbox", kOutMboxDepth, ctx.stats),
      out_intr_mbox_(ctx.sim, name + ".out_intr_mbox", kOutIntrMboxDepth, ctx.stats),
      sig1_(ctx.sim, name + ".sig1", p.sig1_mode),
      sig2_(ctx.sim, name + ".sig2", p.sig2_mode),
      dec_(ctx.sim, name + ".decrementer", p.timebase_hz),
      st_(ctx.stats.child(name)),
      cycles_(st_.counter("spu.cycles", "cycles", "SPU cycles charged by compute calls")),
      compute_calls_(st_.counter("spu.compute_calls", "", "compute calls")),
      ls_code_(st_.scalar("ls.code_bytes", "bytes", "local store allocated to code")),
      ls_buffer_(st_.scalar("ls.buffer_bytes", "bytes", "local store allocated to buffers")),
      ls_stack_(st_.scalar("ls.stack_bytes", "bytes", "local store allocated to stack")),
      ls_free_(st_.scalar("ls.free_bytes", "bytes", "local store not allocated")),
      ls_allocs_(st_.counter("ls.allocations", "", "local-store allocations")) {
  if (fidelity_ == Fidelity::Lt) mfc_.set_issuer(&qk_);
  if (ctx.perfetto) track_ = ctx.perfetto->track(name);
  update_ls_stats();
}

Spe::~Spe() = default;

std::uint32_t Spe::alloc(std::string_view name, std::uint32_t bytes, LsKind kind, std::uint32_t align) {
  const std::uint32_t lsa = ls_.alloc(name, bytes, kind, align);
  ++ls_allocs_;
  update_ls_stats();
  return lsa;
}

void Spe::update_ls_stats() {
  const LsUsage u = ls_.usage();
  ls_code_ = u.code;
  ls_buffer_ = u.buffer;
  ls_stack_ = u.stack;
  ls_free_ = u.free();
}

tlm::Co<void> Spe::compute(SpuOp op, std::uint64_t count) {
  return charge(costs_.throughput_units(op), static_cast<int>(op), count);
}

tlm::Co<void> Spe::compute_dependent(SpuOp op, std::uint64_t count) {
  return charge(costs_.latency_units(op), static_cast<int>(op), count);
}

tlm::Co<void> Spe::compute_cycles(std::uint64_t cycles) {
  return charge(std::uint64_t{1} << SpuCostTable::kFracBits, -1, cycles);
}

tlm::Co<void> Spe::charge(std::uint64_t units, int op, std::uint64_t count) {
  const u128 total = static_cast<u128>(units) * count + frac_;
  const auto cyc = static_cast<std::uint64_t>(total >> SpuCostTable::kFracBits);
  frac_ = static_cast<std::uint64_t>(total & ((u128{1} << SpuCostTable::kFracBits) - 1));
  cycles_ += cyc;
  ++compute_calls_;
  if (op >= 0) {
    const auto i = static_cast<std::size_t>(op);
    if (op_counts_.size() <= i) op_counts_.resize(i + 1, nullptr);
    if (op_counts_[i] == nullptr)
      op_counts_[i] = &st_.counter("spu.ops." + costs_.entry(static_cast<SpuOp>(op)).name, "ops",
                                   "operations charged from this cost-table entry");
    *op_counts_[i] += count;
  }
  if (fidelity_ == Fidelity::Functional || cyc == 0) co_return;
  const Time d = clock_.cycles(cyc);
  if (ctx_.perfetto) {
    const Time t = local_time();
    if (!compute_open_ || compute_end_ != t) {
      flush_compute_trace();
      compute_begin_ = t;
      compute_open_ = true;
    }
    compute_end_ = t + d;
  }
  if (fidelity_ == Fidelity::Lt) {
    qk_.inc(d);
    if (qk_.need_sync()) co_await qk_.sync_if_ahead();
  } else {
    co_await tlm::wait(d);
  }
}

void Spe::flush_compute_trace() {
  if (!compute_open_) return;
  compute_open_ = false;
  ctx_.perfetto->complete(track_, "compute", compute_begin_, compute_end_);
}

tlm::Co<void> Spe::sync() {
  if (ctx_.perfetto) flush_compute_trace();
  // With nothing to catch up, no delta-cycle yield: the SPE's channel accesses keep their
  // order among the processes of the same time, as the calibration saw them.
  if (fidelity_ == Fidelity::Lt) co_await qk_.sync_if_ahead();
}

tlm::Co<std::uint32_t> Spe::read_in_mbox() {
  co_await sync();
  const Time t0 = now();
  const std::uint32_t v = co_await in_mbox_.read();
  if (ctx_.perfetto && now() != t0) ctx_.perfetto->complete(track_, "read_in_mbox", t0, now());
  co_return v;
}

tlm::Co<void> Spe::write_out_mbox(std::uint32_t v) {
  co_await sync();
  const Time t0 = now();
  co_await out_mbox_.write(v);
  if (ctx_.perfetto && now() != t0) ctx_.perfetto->complete(track_, "write_out_mbox", t0, now());
}

tlm::Co<void> Spe::write_out_intr_mbox(std::uint32_t v) {
  co_await sync();
  const Time t0 = now();
  co_await out_intr_mbox_.write(v);
  if (ctx_.perfetto && now() != t0) ctx_.perfetto->complete(track_, "write_out_intr_mbox", t0, now());
}

SignalNotification& Spe::signal(int which) {
  if (which == 1) return sig1_;
  if (which == 2) return sig2_;
  throw std::out_of_range(fmt::format("{}: signal-notification register {} (valid: 1, 2)", name(), which));
}

tlm::Co<std::uint32_t> Spe::read_signal(int which) {
  SignalNotification& s = signal(which);
  co_await sync();
  const Time t0 = now();
  const std::uint32_t v = co_await s.read();
  if (ctx_.perfetto && now() != t0) ctx_.perfetto->complete(track_, "read_signal", t0, now());
  co_return v;
}

tlm::Co<void> Spe::wait_decrementer() {
  co_await sync();
  co_await dec_.expired();
}

}  // namespace rtlm::cell
