#include "models/cell/mfc.hpp"

#include <algorithm>
#include <cstring>

#include <fmt/format.h>

namespace rtlm::cell {

using tlm::Time;

const char* to_string(MfcOpcode op) {
  switch (op) {
    case MfcOpcode::Put: return "PUT";
    case MfcOpcode::PutB: return "PUTB";
    case MfcOpcode::PutF: return "PUTF";
    case MfcOpcode::PutL: return "PUTL";
    case MfcOpcode::PutLB: return "PUTLB";
    case MfcOpcode::PutLF: return "PUTLF";
    case MfcOpcode::Get: return "GET";
    case MfcOpcode::GetB: return "GETB";
    case MfcOpcode::GetF: return "GETF";
    case MfcOpcode::GetL: return "GETL";
    case MfcOpcode::GetLB: return "GETLB";
    case MfcOpcode::GetLF: return "GETLF";
    case MfcOpcode::Barrier: return "BARRIER";
    case MfcOpcode::Eieio: return "EIEIO";
    case MfcOpcode::Sync: return "SYNC";
  }
  return "?";
}

bool is_valid(MfcOpcode op) { return std::string_view(to_string(op)) != "?"; }

// One queue entry.
struct Mfc::Cmd {
  std::uint64_t seq = 0;
  MfcOpcode op = MfcOpcode::Get;
  MfcQueue q = MfcQueue::Spu;
  CommandParameters prm;
  bool get = false, list = false, fence = false, barrier = false, barrier_class = false;
  enum class St : std::uint8_t { Queued, Active, Stalled } st = St::Queued;
  Time issued, started;
  // functional / lt: completion known (`scheduled`) at `done`, or a list stall due at `stall_at`.
  bool scheduled = false;
  bool stall_due = false;
  Time done, stall_at;
  // Element cursor (a plain command is a list of one element).
  std::uint32_t elem = 0, elems = 1;
  std::uint32_t next_lsa = 0;  // 16-byte aligned LS base of the next list element
  std::uint32_t cur_lsa = 0;
  std::uint64_t cur_ea = 0;
  std::uint32_t cur_left = 0;
  std::uint32_t region = kNoRegion;
  bool stall_after = false;  // the current element carries stall-and-notify
  std::uint32_t inflight = 0;
  std::uint64_t bytes = 0;
  int lane = -1;
};

// One bus transfer in flight (at).
struct Mfc::Piece {
  Cmd* c = nullptr;
  std::uint32_t region = kNoRegion;
  std::uint32_t lsa = 0;
  std::uint64_t ea = 0;
  std::uint32_t bytes = 0;
  Time at;
  std::uint64_t id = 0;
};

Mfc::Params Mfc::declare(tlm::ParamRegistry& reg, const std::string& prefix) {
  return declare(reg, prefix, Params{});
}

Mfc::Params Mfc::declare(tlm::ParamRegistry& reg, const std::string& prefix, const Params& d) {
  Params p;
  auto u32 = [](std::int64_t v) { return static_cast<std::uint32_t>(v); };
  p.spu_queue_depth = u32(reg.get_int(
      prefix + ".spu_queue_depth", d.spu_queue_depth, 1, 64, "entries",
      "SPU command queue entries; a full queue stalls the SPU (published.json cell.mfc.spu_queue = 16: "
      "CBE SDK 3.0 guide, RPCS3 MFC.h)"));
  p.proxy_queue_depth = u32(reg.get_int(
      prefix + ".proxy_queue_depth", d.proxy_queue_depth, 1, 64, "entries",
      "proxy (PPE-issued) command queue entries (published.json cell.mfc.proxy_queue = 8: CBE SDK 3.0 "
      "guide, RPCS3 MFC.h)"));
  p.max_outstanding = u32(reg.get_int(
      prefix + ".max_outstanding", d.max_outstanding, 1, 256, "transfers",
      "bus transfers (<= 128 B) one MFC keeps in flight at `at`; assumed equal to the SPU queue depth "
      "(not in the published sources; calibrate against Kistler 2006's 25.6 GB/s point to point)"));
  p.issue_cycles = u32(reg.get_int(
      prefix + ".issue_cycles", d.issue_cycles, 0, 100000, "core cycles",
      "SPU time to issue one command (channel writes + enqueue): 10 cycles = 3.1 ns at 3.2 GHz, inside "
      "the published DMA issue time < 4 ns (Kistler et al. 2006, published.json cell.dma_measured)"));
  p.setup_cycles = u32(reg.get_int(
      prefix + ".setup_cycles", d.setup_cycles, 0, 100000, "core cycles",
      "MFC time from a command's start to its first bus request (decode, translation); assumed, "
      "bounded by the published < 100 ns single-cache-line DMA latency (Kistler et al. 2006)"));
  p.transfer_interval_cycles = u32(reg.get_int(
      prefix + ".transfer_interval_cycles", d.transfer_interval_cycles, 0, 100000, "core cycles",
      "minimum spacing of one MFC's bus requests: one per EIB bus cycle (bus clock = core/2, "
      "published.json cell.eib.bus_clock); assumed"));
  return p;
}

Mfc::Mfc(ModelContext& ctx, const std::string& name, const Params& p, Fidelity fidelity,
         const tlm::Clock& clock, std::span<std::uint8_t> local_store, Interconnect& ic,
         const AddressMap& map, Endpoint self, const std::string& track)
    : tlm::Module(ctx.sim, name),
      ctx_(ctx),
      prm_(p),
      fidelity_(fidelity == Fidelity::Cycle ? Fidelity::At : fidelity),
      clock_(clock),
      ls_(local_store),
      ic_(ic),
      map_(map),
      self_(self),
      tag_ev_(ctx.sim, name + ".tag_update"),
      stall_ev_(ctx.sim, name + ".list_stall"),
      work_ev_(ctx.sim, name + ".work"),
      retire_ev_(ctx.sim, name + ".retire"),
      track_name_(track),
      st_(ctx.stats.child(name)),
      n_get_(st_.counter("commands.get", "", "get commands (plain, fenced, barriered; both queues)")),
      n_put_(st_.counter("commands.put", "", "put commands (plain, fenced, barriered; both queues)")),
      n_getl_(st_.counter("commands.getl", "", "getl list commands")),
      n_putl_(st_.counter("commands.putl", "", "putl list commands")),
      n_order_(st_.counter("commands.ordering", "", "barrier, sync and eieio commands")),
      n_proxy_(st_.counter("commands.proxy", "", "commands queued by the PPE (proxy queue)")),
      bytes_get_(st_.counter("bytes.get", "bytes", "bytes moved into the local store")),
      bytes_put_(st_.counter("bytes.put", "bytes", "bytes moved out of the local store")),
      list_elements_(st_.counter("list_elements", "", "list elements processed")),
      bus_transfers_(st_.counter("bus_transfers", "",
                                 "<= 128-byte bus transfers (at: issued; functional/lt: the same split, counted)")),
      queue_full_stalls_(st_.counter("queue_full.stalls", "", "issues that found their queue full and waited")),
      queue_full_time_(st_.average("queue_full.wait", "ns", "time an issue waited for a free queue entry")),
      tag_waits_(st_.counter("tag_waits.count", "", "tag-status waits (SPU and proxy)")),
      tag_waits_blocked_(st_.counter("tag_waits.blocked", "", "tag-status waits that had to wait")),
      tag_wait_time_(st_.average("tag_waits.wait", "ns", "time per tag-status wait (0 when satisfied at once)")),
      cmd_latency_(st_.average("command_latency", "ns", "command issue (queued) to completion")),
      list_stalls_(st_.counter("list_stalls", "", "list commands stalled at a stall-and-notify element")),
      proxy_full_(st_.counter("proxy_full", "", "proxy commands refused because the proxy queue was full")) {
  issue_cost_ = clock.cycles(p.issue_cycles);
  setup_cost_ = clock.cycles(p.setup_cycles);
  interval_ = clock.cycles(p.transfer_interval_cycles);
  piece_time_ = clock.cycles(kPieceCycles);
  lt_slots_.assign(p.max_outstanding, Time::zero());
  depth_limit_ = {p.spu_queue_depth, p.proxy_queue_depth};
  slot_ev_[0] = std::make_unique<tlm::Event>(ctx.sim, name + ".spu_queue_slot");
  slot_ev_[1] = std::make_unique<tlm::Event>(ctx.sim, name + ".proxy_queue_slot");
  trace_base_ = static_cast<std::uint64_t>(self.chip * kRampCount + ramp_index(self.ramp) + 1) << 40;

  if (fidelity_ == Fidelity::At) {
    for (std::uint32_t i = 0; i < p.max_outstanding; ++i)
      ctx.sim.spawn(fmt::format("{}.xfer{}", name, i), [this]() { return worker_loop(); }, true);
  } else {
    ctx.sim.method(name + ".retire", [this] { retire_due(); }, {&retire_ev_}, true).set_daemon(true);
  }
  if (ctx.perfetto) track_ = ctx.perfetto->track(track_name_);
  if (ctx.vcd) {
    vcd_depth_[0] = ctx.vcd->declare_int(name + ".spu_queue");
    vcd_depth_[1] = ctx.vcd->declare_int(name + ".proxy_queue");
    vcd_tags_ = ctx.vcd->declare_vector(name + ".tag_status", 32);
    vcd_inflight_ = ctx.vcd->declare_int(name + ".outstanding");
  }
}

Mfc::~Mfc() = default;

std::uint32_t Mfc::queue_space() const {
  return depth_limit_[0] - static_cast<std::uint32_t>(order_[0].size());
}
std::uint32_t Mfc::proxy_queue_space() const {
  return depth_limit_[1] - static_cast<std::uint32_t>(order_[1].size());
}
std::uint32_t Mfc::queue_depth(MfcQueue q) const {
  return static_cast<std::uint32_t>(order_[static_cast<int>(q)].size());
}

// ---- Checks -------------------------------------------------------------------------------

void Mfc::fault(MfcRule rule, MfcOpcode op, MfcQueue q, std::uint32_t lsa, std::uint64_t ea,
                std::uint32_t size, std::uint32_t tag, int element, int elements) const {
  MfcFault::Info i;
  i.mfc = name();
  i.command = std::string(to_string(op)) + (q == MfcQueue::Proxy ? " (proxy)" : "");
  i.rule = rule;
  i.lsa = lsa;
  i.ea = ea;
  i.size = size;
  i.tag = tag;
  i.list_element = element;
  i.list_elements = elements;
  throw MfcFault(std::move(i));
}

std::uint32_t Mfc::check_transfer(MfcOpcode op, MfcQueue q, std::uint32_t lsa, std::uint64_t ea,
                                  std::uint32_t size, std::uint32_t tag, int element,
                                  int elements) const {
  if (tag >= kTagGroups) fault(MfcRule::TagRange, op, q, lsa, ea, size, tag, element, elements);
  if (element >= 0 && size > kMaxTransfer)
    fault(MfcRule::ListElementSize, op, q, lsa, ea, size, tag, element, elements);
  if (size == 0) return kNoRegion;  // a no-op (RPCS3 do_mfc treats size 0 so)
  if (size < 16) {
    if (size != 1 && size != 2 && size != 4 && size != 8)
      fault(MfcRule::Size, op, q, lsa, ea, size, tag, element, elements);
    if (ea % size != 0) fault(MfcRule::NaturalAlignment, op, q, lsa, ea, size, tag, element, elements);
    if ((lsa & 15u) != (ea & 15u)) fault(MfcRule::LowBitsMismatch, op, q, lsa, ea, size, tag, element, elements);
  } else {
    if (size % 16 != 0 || size > kMaxTransfer) fault(MfcRule::Size, op, q, lsa, ea, size, tag, element, elements);
    if ((lsa & 15u) != 0 || (ea & 15u) != 0)
      fault(MfcRule::QuadwordAlignment, op, q, lsa, ea, size, tag, element, elements);
  }
  if (lsa >= ls_.size() || size > ls_.size() - lsa) fault(MfcRule::LsRange, op, q, lsa, ea, size, tag, element, elements);
  const EaRegion* r = map_.find(ea, size);
  if (r == nullptr) fault(MfcRule::EaUnmapped, op, q, lsa, ea, size, tag, element, elements);
  if (r->mmio || r->bytes == nullptr) fault(MfcRule::EaNotMemory, op, q, lsa, ea, size, tag, element, elements);
  return static_cast<std::uint32_t>(r - map_.regions().data());
}

void Mfc::validate(MfcQueue q, MfcOpcode op, const CommandParameters& prm) const {
  if (!is_valid(op))
    throw tlm::SimulationError(fmt::format("{}: MFC fault: unknown command opcode 0x{:02x}", name(),
                                           static_cast<unsigned>(op)));
  const std::uint64_t ea = (static_cast<std::uint64_t>(prm.eah) << 32) | prm.eal;
  if (is_barrier_class(op)) {
    if (prm.tag >= kTagGroups) fault(MfcRule::TagRange, op, q, prm.lsa, ea, prm.size, prm.tag);
    return;
  }
  if (!is_list(op)) {
    check_transfer(op, q, prm.lsa, ea, prm.size, prm.tag, -1, 0);
    return;
  }
  if (q == MfcQueue::Proxy) fault(MfcRule::ListOnProxy, op, q, prm.lsa, ea, prm.size, prm.tag);
  if (prm.tag >= kTagGroups) fault(MfcRule::TagRange, op, q, prm.lsa, ea, prm.size, prm.tag);
  if (prm.size == 0 || prm.size % 8 != 0 || prm.size > kMaxListElements * 8)
    fault(MfcRule::ListSize, op, q, prm.lsa, ea, prm.size, prm.tag);
  if (prm.eal % 8 != 0) fault(MfcRule::ListAlignment, op, q, prm.lsa, ea, prm.size, prm.tag);
  if (prm.eal >= ls_.size() || prm.size > ls_.size() - prm.eal)
    fault(MfcRule::LsRange, op, q, prm.lsa, ea, prm.size, prm.tag);
  // Every element, as load_element will walk them (nothing moves unless all are legal).
  const int n = static_cast<int>(prm.size / 8);
  std::uint32_t base = prm.lsa & ~15u;
  for (int k = 0; k < n; ++k) {
    MfcListElement e;
    std::memcpy(&e, ls_.data() + prm.eal + 8u * static_cast<std::uint32_t>(k), sizeof e);
    const std::uint32_t s = e.size();
    const std::uint32_t lsa = base | (e.eal & 15u);
    check_transfer(op, q, lsa, (static_cast<std::uint64_t>(prm.eah) << 32) | e.eal, s, prm.tag, k, n);
    if (s != 0) base = (base + std::max<std::uint32_t>(s, 16)) & ~15u;
  }
}

MfcListElement Mfc::read_element(const Cmd& c, std::uint32_t index) const {
  MfcListElement e;
  std::memcpy(&e, ls_.data() + c.prm.eal + 8u * index, sizeof e);
  return e;
}

bool Mfc::load_element(Cmd& c) {
  if (c.elem >= c.elems) return false;
  if (!c.list) {
    c.cur_lsa = c.prm.lsa;
    c.cur_ea = (static_cast<std::uint64_t>(c.prm.eah) << 32) | c.prm.eal;
    c.cur_left = c.prm.size;
    c.region = c.prm.size ? static_cast<std::uint32_t>(map_.find(c.cur_ea, c.cur_left) - map_.regions().data())
                          : kNoRegion;
  } else {
    const MfcListElement e = read_element(c, c.elem);
    const std::uint32_t s = e.size();
    const std::uint64_t ea = (static_cast<std::uint64_t>(c.prm.eah) << 32) | e.eal;
    const std::uint32_t lsa = c.next_lsa | (e.eal & 15u);
    // Checked again: firmware may rewrite elements while the list is stalled.
    c.region = check_transfer(c.op, c.q, lsa, ea, s, c.prm.tag, static_cast<int>(c.elem),
                              static_cast<int>(c.elems));
    c.cur_lsa = lsa;
    c.cur_ea = ea;
    c.cur_left = s;
    c.stall_after = e.stall_notify();
    if (s != 0) c.next_lsa = (c.next_lsa + std::max<std::uint32_t>(s, 16)) & ~15u;
    ++list_elements_;
  }
  ++c.elem;
  c.bytes += c.cur_left;
  (c.get ? bytes_get_ : bytes_put_) += c.cur_left;
  return true;
}

Mfc::Next Mfc::next_of(Cmd& c) {
  while (c.cur_left == 0) {
    if (c.stall_after && c.elem < c.elems) return Next::Stall;
    if (!load_element(c)) return Next::Done;
  }
  return Next::Piece;
}

void Mfc::copy_bytes(bool get, std::uint32_t region, std::uint32_t lsa, std::uint64_t ea,
                     std::uint32_t bytes) const {
  const EaRegion& r = map_.regions()[region];
  std::uint8_t* mem = r.bytes + (ea - r.base);
  std::uint8_t* ls = ls_.data() + lsa;
  if (get) std::memmove(ls, mem, bytes);
  else std::memmove(mem, ls, bytes);
}

// ---- Issue --------------------------------------------------------------------------------

tlm::Co<void> Mfc::write_cmd(MfcOpcode op) { return issue(MfcQueue::Spu, op, spu_params); }

tlm::Co<void> Mfc::command(MfcOpcode op, std::uint32_t lsa, std::uint64_t ea, std::uint32_t size,
                           std::uint32_t tag) {
  CommandParameters prm;
  prm.lsa = lsa;
  prm.eah = static_cast<std::uint32_t>(ea >> 32);
  prm.eal = static_cast<std::uint32_t>(ea);
  prm.size = size;
  prm.tag = tag;
  return issue(MfcQueue::Spu, op, prm);
}

tlm::Co<void> Mfc::list(MfcOpcode op, std::uint32_t lsa, std::uint64_t ea, std::uint32_t list_lsa,
                        std::uint32_t list_bytes, std::uint32_t tag) {
  return command(op, lsa, (ea & 0xFFFF'FFFF'0000'0000ULL) | list_lsa, list_bytes, tag);
}

tlm::Co<void> Mfc::issue(MfcQueue q, MfcOpcode op, CommandParameters prm) {
  validate(q, op, prm);
  if (q == MfcQueue::Spu && fidelity_ != Fidelity::Functional) {
    if (issuer_ != nullptr) {
      issuer_->inc(issue_cost_);
      co_await issuer_->sync_if_ahead();
    } else if (issue_cost_ != Time::zero()) {
      co_await tlm::wait(issue_cost_);
    }
  }
  const int qi = static_cast<int>(q);
  if (order_[qi].size() >= depth_limit_[qi]) {
    ++queue_full_stalls_;
    const Time t0 = now();
    while (order_[qi].size() >= depth_limit_[qi]) co_await *slot_ev_[qi];
    queue_full_time_.sample((now() - t0).to_ns());
  }
  enqueue(q, op, prm);
}

bool Mfc::try_proxy_cmd(MfcOpcode op) {
  validate(MfcQueue::Proxy, op, proxy_params);
  if (order_[1].size() >= depth_limit_[1]) {
    ++proxy_full_;
    return false;
  }
  enqueue(MfcQueue::Proxy, op, proxy_params);
  return true;
}

bool Mfc::try_proxy(MfcOpcode op, std::uint32_t lsa, std::uint64_t ea, std::uint32_t size, std::uint32_t tag) {
  proxy_params = {lsa, static_cast<std::uint32_t>(ea >> 32), static_cast<std::uint32_t>(ea), size, tag};
  return try_proxy_cmd(op);
}

tlm::Co<void> Mfc::proxy(MfcOpcode op, std::uint32_t lsa, std::uint64_t ea, std::uint32_t size,
                         std::uint32_t tag) {
  CommandParameters prm{lsa, static_cast<std::uint32_t>(ea >> 32), static_cast<std::uint32_t>(ea), size, tag};
  proxy_params = prm;
  return issue(MfcQueue::Proxy, op, prm);
}

void Mfc::enqueue(MfcQueue q, MfcOpcode op, const CommandParameters& prm) {
  Cmd* c;
  if (!free_.empty()) {
    c = free_.back();
    free_.pop_back();
    *c = Cmd{};
  } else {
    pool_.push_back(std::make_unique<Cmd>());
    c = pool_.back().get();
  }
  c->seq = seq_++;
  c->op = op;
  c->q = q;
  c->prm = prm;
  c->get = is_get(op);
  c->list = is_list(op);
  c->fence = has_fence(op);
  c->barrier = has_barrier(op);
  c->barrier_class = is_barrier_class(op);
  c->issued = now();
  c->elems = c->barrier_class ? 0 : c->list ? prm.size / 8 : 1;
  c->next_lsa = prm.lsa & ~15u;

  const int qi = static_cast<int>(q);
  order_[qi].push_back(c);
  if (tag_count_[qi][prm.tag]++ == 0) {
    tag_status_[qi] &= ~(1u << prm.tag);
    trace_tags();
  }
  if (c->barrier_class) ++n_order_;
  else if (c->list) ++(c->get ? n_getl_ : n_putl_);
  else ++(c->get ? n_get_ : n_put_);
  if (q == MfcQueue::Proxy) ++n_proxy_;
  if (ctx_.perfetto) c->lane = take_lane();
  trace_depth(q);

  if (fidelity_ == Fidelity::At) {
    wake_engine();
  } else {
    schedule_analytic();
    if (fidelity_ == Fidelity::Functional) retire_due();
  }
}

// ---- Ordering -----------------------------------------------------------------------------

// True when an earlier command that `c` depends on is still pending (at), or has no known
// completion yet (functional / lt; otherwise *dep_done becomes the latest such completion).
bool Mfc::blocked(const Cmd& c, Time* dep_done) const {
  const auto& ord = order_[static_cast<int>(c.q)];
  std::size_t pos = 0, last_barrier = 0;
  bool have_barrier = false;
  for (; pos < ord.size() && ord[pos] != &c; ++pos)
    if (ord[pos]->barrier && ord[pos]->prm.tag == c.prm.tag) {
      last_barrier = pos;
      have_barrier = true;
    }
  for (std::size_t i = 0; i < pos; ++i) {
    const Cmd& e = *ord[i];
    const bool same_tag = e.prm.tag == c.prm.tag;
    const bool dep = e.barrier_class || c.barrier_class ||
                     (same_tag && (c.fence || c.barrier || (have_barrier && i < last_barrier)));
    if (!dep) continue;
    if (dep_done == nullptr || !e.scheduled) return true;
    *dep_done = std::max(*dep_done, e.done);
  }
  return false;
}

void Mfc::complete(Cmd& c) {
  const int qi = static_cast<int>(c.q);
  auto& ord = order_[qi];
  ord.erase(std::find(ord.begin(), ord.end(), &c));
  cmd_latency_.sample((now() - c.issued).to_ns());
  if (--tag_count_[qi][c.prm.tag] == 0) {
    tag_status_[qi] |= 1u << c.prm.tag;
    trace_tags();
    tag_ev_.notify();
  }
  if (ctx_.perfetto && c.lane >= 0) {
    const std::uint64_t ea = (static_cast<std::uint64_t>(c.prm.eah) << 32) | c.prm.eal;
    const std::string args =
        fmt::format(R"({{"tag":{},"lsa":{},"ea":{},"bytes":{},"queue":"{}","start_ns":{}}})", c.prm.tag,
                    c.prm.lsa, ea, c.bytes, c.q == MfcQueue::Spu ? "spu" : "proxy", c.started.to_ns());
    ctx_.perfetto->complete(lane_tracks_[static_cast<std::size_t>(c.lane)], to_string(c.op), c.issued,
                            now(), tlm::trace::RawJson{args});
    lane_busy_[static_cast<std::size_t>(c.lane)] = false;
  }
  trace_depth(c.q);
  slot_ev_[qi]->notify();
  release(&c);
  if (fidelity_ == Fidelity::At) wake_engine();
}

void Mfc::release(Cmd* c) { free_.push_back(c); }

void Mfc::set_stalled(Cmd& c) {
  c.st = Cmd::St::Stalled;
  list_stall_status_ |= 1u << c.prm.tag;
  ++list_stalls_;
  if (ctx_.perfetto && c.lane >= 0)
    ctx_.perfetto->instant(lane_tracks_[static_cast<std::size_t>(c.lane)], "list_stall", now());
  stall_ev_.notify();
}

tlm::Co<std::uint32_t> Mfc::wait_list_stall() {
  if (issuer_ != nullptr && fidelity_ != Fidelity::Functional) co_await issuer_->sync_if_ahead();
  while (list_stall_status_ == 0) co_await stall_ev_;
  const std::uint32_t s = list_stall_status_;
  list_stall_status_ = 0;
  co_return s;
}

void Mfc::ack_list_stall(std::uint32_t tag) {
  for (Cmd* c : order_[0]) {
    if (c->st != Cmd::St::Stalled || c->prm.tag != tag) continue;
    c->st = Cmd::St::Active;
    c->stall_after = false;
    if (fidelity_ == Fidelity::At) {
      wake_engine();
    } else {
      run_elements_analytic(*c, now());
      schedule_analytic();
      if (fidelity_ == Fidelity::Functional) retire_due();
      else arm_retire();
    }
    return;
  }
}

// ---- Tag waits ----------------------------------------------------------------------------

tlm::Co<std::uint32_t> Mfc::wait_tags(std::uint32_t mask, bool all) {
  tag_mask = mask;
  return wait_tags_in(0, mask, all);
}

tlm::Co<std::uint32_t> Mfc::wait_proxy_tags(std::uint32_t mask, bool all) { return wait_tags_in(1, mask, all); }

tlm::Co<std::uint32_t> Mfc::wait_tags_in(int q, std::uint32_t mask, bool all) {
  if (q == 0 && issuer_ != nullptr && fidelity_ != Fidelity::Functional) co_await issuer_->sync_if_ahead();
  ++tag_waits_;
  auto satisfied = [this, q, mask, all] {
    const std::uint32_t s = tag_status_[q] & mask;
    return mask == 0 || (all ? s == mask : s != 0);
  };
  const Time t0 = now();
  if (!satisfied()) {
    ++tag_waits_blocked_;
    while (!satisfied()) co_await tag_ev_;
    if (ctx_.perfetto && q == 0)
      ctx_.perfetto->complete(track_, all ? "wait_tags_all" : "wait_tags_any", t0, now(),
                              nlohmann::json{{"mask", mask}});
  }
  tag_wait_time_.sample((now() - t0).to_ns());
  co_return tag_status_[q] & mask;
}

// ---- functional / lt: computed completion -------------------------------------------------

void Mfc::schedule_analytic() {
  for (int qi = 0; qi < 2; ++qi) {
    // schedule_one never removes entries, so indices stay valid.
    for (std::size_t i = 0; i < order_[qi].size(); ++i) {
      Cmd& c = *order_[qi][i];
      if (c.st != Cmd::St::Queued) continue;
      Time dep = now();
      if (blocked(c, &dep)) continue;
      schedule_one(c, dep);
    }
  }
  if (fidelity_ == Fidelity::Lt) arm_retire();
}

void Mfc::schedule_one(Cmd& c, Time dep) {
  c.st = Cmd::St::Active;
  c.started = dep;
  run_elements_analytic(c, dep);
}

// Moves the remaining elements of `c` (all, or up to a stall-and-notify element) and computes
// when they are done. lt: the command starts when the MFC's issue pipeline is free, pays the
// setup cost, then each element is one lt_delay, successive elements (and commands) spaced by
// the transfer interval per 128-byte piece.
void Mfc::run_elements_analytic(Cmd& c, Time begin) {
  const bool lt = fidelity_ == Fidelity::Lt;
  Time t = begin;
  if (lt && c.elems != 0) t = std::max(begin, issue_free_) + setup_cost_;
  Time done = begin;
  c.scheduled = false;
  while (load_element(c)) {
    if (c.cur_left != 0) {
      copy_bytes(c.get, c.region, c.cur_lsa, c.cur_ea, c.cur_left);
      // The pieces the at level would issue (for the statistic and the pipeline spacing).
      std::uint64_t pieces = 0;
      for (std::uint64_t ea = c.cur_ea, left = c.cur_left; left != 0;) {
        const std::uint64_t n = std::min<std::uint64_t>(left, kBusTransfer - ea % kBusTransfer);
        ea += n;
        left -= n;
        ++pieces;
      }
      bus_transfers_ += pieces;
      if (lt) {
        const EaRegion& r = map_.regions()[c.region];
        BusTransfer bt;
        bt.src = c.get ? r.home : self_;
        bt.dst = c.get ? self_ : r.home;
        bt.bytes = c.cur_left;
        bt.ea = c.cur_ea;
        // (No Perfetto flow at lt: there are no bus-transfer slices for it to end on.)
        bt.trace_id = next_trace_id();
        // The outstanding-transfer window, computed: piece k issues when the pipeline reaches it
        // and one of the max_outstanding slots is free; a piece holds its slot for the unloaded
        // piece latency: queueing is already in the interconnect's delay, counting it again in
        // the window would charge it twice. The interconnect says that latency when it can
        // (set_idle_latency). Otherwise it is estimated as the least (delay - port time of the
        // other pieces) seen for this region, exact for a command that met no other traffic
        // but inflated by queueing when every command meets some: with eight SPEs starting
        // together on the XDR the last one's window then held each slot for microseconds.
        const Time d = ic_.lt_delay(bt, t);
        Time lpiece;
        if (idle_latency_) {
          BusTransfer one = bt;
          one.bytes = static_cast<std::uint32_t>(
              std::min<std::uint64_t>(bt.bytes, kBusTransfer - bt.ea % kBusTransfer));
          lpiece = std::max(piece_time_, idle_latency_(one, t));
        } else {
          const Time others = piece_time_ * (pieces - 1);
          if (lt_lat_min_.size() <= c.region) lt_lat_min_.resize(c.region + 1, Time::max());
          Time& lmin = lt_lat_min_[c.region];
          lmin = std::min(lmin, d > others + piece_time_ ? d - others : piece_time_);
          lpiece = lmin;
        }
        Time last = t + d;
        for (std::uint64_t k = 0; k < pieces; ++k) {
          Time& slot = lt_slots_[lt_slot_];
          lt_slot_ = (lt_slot_ + 1) % lt_slots_.size();
          t = std::max(t, slot);
          slot = t + lpiece;
          last = std::max(last, slot);
          t += interval_;
        }
        done = std::max(done, last);
      }
    }
    c.cur_left = 0;
    if (c.stall_after && c.elem < c.elems) {
      if (lt) issue_free_ = std::max(issue_free_, t);
      c.stall_due = true;
      c.stall_at = done;
      return;
    }
  }
  if (lt) issue_free_ = std::max(issue_free_, t);
  c.done = done;
  c.scheduled = true;
}

void Mfc::retire_due() {
  const Time t = now();
  for (int qi = 0; qi < 2; ++qi) {
    for (std::size_t i = 0; i < order_[qi].size();) {
      Cmd& c = *order_[qi][i];
      if (c.stall_due && c.stall_at <= t) {
        c.stall_due = false;
        set_stalled(c);
      } else if (c.scheduled && c.done <= t) {
        complete(c);
        continue;  // erased: same index holds the next entry
      }
      ++i;
    }
  }
  arm_retire();
}

void Mfc::arm_retire() {
  if (fidelity_ != Fidelity::Lt) return;
  Time next = Time::max();
  for (const auto& ord : order_)
    for (const Cmd* c : ord) {
      if (c->scheduled) next = std::min(next, c->done);
      if (c->stall_due) next = std::min(next, c->stall_at);
    }
  retire_ev_.cancel();
  if (next != Time::max()) retire_ev_.notify(next > now() ? next - now() : Time::zero());
}

// ---- at: bus transfers --------------------------------------------------------------------

void Mfc::wake_engine() {
  if (idle_workers_ != 0) work_ev_.notify();
}

bool Mfc::take_piece(Piece& out) {
  for (unsigned pass = 0; pass < 2; ++pass) {
    const int qi = static_cast<int>((rr_ + pass) % 2);
    auto& ord = order_[qi];
    for (std::size_t i = 0; i < ord.size(); ++i) {
      Cmd& c = *ord[i];
      if (c.st == Cmd::St::Stalled) continue;
      if (c.st == Cmd::St::Queued) {
        if (blocked(c, nullptr)) continue;
        c.st = Cmd::St::Active;
        c.started = now();
        if (c.elems != 0) issue_free_ = std::max(issue_free_, now()) + setup_cost_;
      }
      const Next n = next_of(c);
      if (n == Next::Done || n == Next::Stall) {
        if (c.inflight == 0) {
          if (n == Next::Stall) {
            set_stalled(c);
          } else {
            complete(c);  // erases entry i
            i = static_cast<std::size_t>(-1);  // rescan: the order changed and may unblock others
          }
        }
        continue;
      }
      const std::uint32_t bytes =
          static_cast<std::uint32_t>(std::min<std::uint64_t>(c.cur_left, kBusTransfer - c.cur_ea % kBusTransfer));
      out.c = &c;
      out.region = c.region;
      out.lsa = c.cur_lsa;
      out.ea = c.cur_ea;
      out.bytes = bytes;
      out.id = next_trace_id();
      c.cur_lsa += bytes;
      c.cur_ea += bytes;
      c.cur_left -= bytes;
      ++c.inflight;
      ++inflight_;
      ++bus_transfers_;
      out.at = std::max(now(), issue_free_);
      issue_free_ = out.at + interval_;
      rr_ = static_cast<unsigned>(qi ^ 1);
      return true;
    }
  }
  return false;
}

tlm::Co<void> Mfc::worker_loop() {
  for (;;) {
    Piece p;
    while (!take_piece(p)) {
      ++idle_workers_;
      co_await work_ev_;
      --idle_workers_;
    }
    if (p.at > now()) co_await tlm::wait(p.at - now());
    const EaRegion& r = map_.regions()[p.region];
    BusTransfer bt;
    bt.src = p.c->get ? r.home : self_;
    bt.dst = p.c->get ? self_ : r.home;
    bt.bytes = p.bytes;
    bt.ea = p.ea;
    bt.trace_id = p.id;
    if (ctx_.perfetto && p.c->lane >= 0)
      ctx_.perfetto->flow_begin(lane_tracks_[static_cast<std::size_t>(p.c->lane)], "dma", now(), p.id);
    if (ctx_.vcd) ctx_.vcd->change(vcd_inflight_, now(), inflight_);
    co_await ic_.transfer(bt);
    copy_bytes(p.c->get, p.region, p.lsa, p.ea, p.bytes);
    piece_done(p);
  }
}

void Mfc::piece_done(const Piece& p) {
  Cmd& c = *p.c;
  --c.inflight;
  --inflight_;
  if (ctx_.vcd) ctx_.vcd->change(vcd_inflight_, now(), inflight_);
  if (c.inflight != 0 || c.cur_left != 0) return;
  if (c.stall_after && c.elem < c.elems) set_stalled(c);
  else if (c.elem >= c.elems) complete(c);
}

// ---- Traces -------------------------------------------------------------------------------

int Mfc::take_lane() {
  for (std::size_t i = 0; i < lane_busy_.size(); ++i)
    if (!lane_busy_[i]) {
      lane_busy_[i] = true;
      return static_cast<int>(i);
    }
  lane_tracks_.push_back(ctx_.perfetto->track(fmt::format("{}.dma{}", track_name_, lane_busy_.size())));
  lane_busy_.push_back(true);
  return static_cast<int>(lane_busy_.size() - 1);
}

void Mfc::trace_depth(MfcQueue q) {
  if (ctx_.vcd) {
    const int qi = static_cast<int>(q);
    ctx_.vcd->change(vcd_depth_[qi], now(), static_cast<std::uint32_t>(order_[qi].size()));
  }
}

void Mfc::trace_tags() {
  if (ctx_.vcd) ctx_.vcd->change(vcd_tags_, now(), tag_status_[0]);
}

}  // namespace rtlm::cell
