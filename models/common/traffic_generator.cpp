#include "models/common/traffic_generator.hpp"

#include <cstring>

#include <fmt/format.h>

namespace rtlm {

using tlm::Time;

TrafficGenerator::Params TrafficGenerator::declare(tlm::ParamRegistry& reg, const std::string& prefix,
                                                   const Params& d) {
  Params p;
  p.transactions = reg.get_int(prefix + ".transactions", d.transactions, 1, 100'000'000, "",
                               "transactions per generator per frame");
  p.bytes = reg.get_int(prefix + ".bytes", d.bytes, 1, 4096, "bytes", "bytes per transaction");
  p.write_fraction = reg.get_double(prefix + ".write_fraction", d.write_fraction, 0.0, 1.0, "",
                                    "share of transactions that are writes");
  p.think_cycles = reg.get_int(prefix + ".think_cycles", d.think_cycles, 0, 1'000'000, "cycles",
                               "compute cycles between two transactions");
  p.clock_hz = static_cast<std::uint64_t>(reg.get_int(prefix + ".clock", static_cast<std::int64_t>(d.clock_hz),
                                                      1'000'000, 10'000'000'000, "Hz", "generator clock"));
  p.quantum = reg.get_time(prefix + ".quantum", d.quantum, Time::zero(), Time::ms(10),
                           "temporal-decoupling quantum at fidelity lt (0 = sync every transaction)");
  p.seed = reg.get_int(prefix + ".seed", d.seed, 0, std::int64_t{1} << 62, "", "seed of the address sequence");
  return p;
}

TrafficGenerator::TrafficGenerator(ModelContext& ctx, const std::string& name, const Params& p, Fidelity f, int id,
                                   std::uint64_t window_base, std::uint64_t window_size)
    : tlm::Module(ctx.sim, name),
      ctx_(ctx),
      prm_(p),
      fid_(f),
      id_(id),
      base_(window_base),
      size_(window_size),
      clk_(p.clock_hz, name + ".clk"),
      at_(ctx.sim, name + ".init"),
      qk_(ctx.sim, p.quantum),
      rng_(static_cast<std::uint64_t>(p.seed) * 0x9E3779B97F4A7C15ULL + static_cast<std::uint64_t>(id) + 1),
      shadow_(window_size, 0),
      buf_(static_cast<std::size_t>(p.bytes)),
      txns_(ctx.stats.child(name).counter("transactions", "", "transactions completed")),
      bytes_(ctx.stats.child(name).counter("bytes", "bytes", "bytes moved")),
      data_errors_(ctx.stats.child(name).counter("data_errors", "", "reads that did not return the data written")),
      latency_ns_(ctx.stats.child(name).histogram("latency", 0, 200, 20, "ns",
                                                  "issue-to-completion time of a transaction")) {
  if (static_cast<std::uint64_t>(p.bytes) > window_size)
    throw tlm::ConfigError(fmt::format("{}: {} bytes per transaction do not fit its {}-byte address window", name,
                                       p.bytes, window_size));
  if (ctx.perfetto) track_ = ctx.perfetto->track(name);
  if (ctx.vcd) vcd_active_ = ctx.vcd->declare_bit(name + ".active");
}

std::uint64_t TrafficGenerator::next_random() {
  // splitmix64: small, fast, and the same sequence on every platform.
  std::uint64_t z = (rng_ += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

tlm::Co<void> TrafficGenerator::run_frame(int frame) {
  tlm::Payload p;
  Time frame_start = sim().now();
  if (ctx_.vcd) ctx_.vcd->change(vcd_active_, sim().now(), 1);
  const auto n = static_cast<std::uint64_t>(prm_.transactions);
  const Time think = clk_.cycles(static_cast<std::uint64_t>(prm_.think_cycles));
  for (std::uint64_t i = 0; i < n; ++i) {
    if (think != Time::zero()) {
      if (fid_ == Fidelity::Lt) qk_.inc(think);
      else if (fid_ != Fidelity::Functional) co_await tlm::wait(think);
    }
    co_await one(p, (static_cast<std::uint64_t>(frame) << 32) | i);
  }
  if (fid_ == Fidelity::Lt) co_await qk_.sync_if_ahead();
  if (ctx_.vcd) ctx_.vcd->change(vcd_active_, sim().now(), 0);
  if (ctx_.perfetto) ctx_.perfetto->complete(track_, fmt::format("frame {}", frame), frame_start, sim().now());
}

tlm::Co<void> TrafficGenerator::one(tlm::Payload& p, std::uint64_t id) {
  const auto len = static_cast<std::uint32_t>(prm_.bytes);
  const std::uint64_t r = next_random();
  const std::uint64_t slots = size_ / len;
  const std::uint64_t off = (r % slots) * len;
  const bool write = static_cast<double>(r >> 11) * 0x1.0p-53 < prm_.write_fraction;
  if (write) {
    for (std::uint32_t k = 0; k < len; ++k) buf_[k] = static_cast<std::uint8_t>((r >> (8 * (k % 8))) + k);
    std::memcpy(shadow_.data() + off, buf_.data(), len);
  }
  p.setup(write ? tlm::Command::Write : tlm::Command::Read, base_ + off, buf_.data(), len);
  const Time issued = sim().now() + (fid_ == Fidelity::Lt ? qk_.local_time() : Time::zero());
  TraceFlow flow;
  if (ctx_.perfetto && fid_ != Fidelity::Functional) {
    flow.id = (static_cast<std::uint64_t>(id_) << 48) ^ id;
    p.set_extension(&flow);
    ctx_.perfetto->flow_begin(track_, "txn", issued, flow.id);
  }
  switch (fid_) {
    case Fidelity::Functional: {
      // Results only: through a DMI pointer when the target grants one, else debug
      // transport; neither costs simulated time.
      const tlm::DmiData* d = socket().dmi().find(p.address(), len, p.command());
      if (!d) {
        tlm::DmiData fresh;
        if (socket().get_direct_mem_ptr(p, fresh)) d = socket().dmi().find(p.address(), len, p.command());
      }
      if (d) {
        std::uint8_t* m = d->ptr + (p.address() - d->start);
        if (write) std::memcpy(m, buf_.data(), len);
        else std::memcpy(buf_.data(), m, len);
        p.set_response(tlm::Response::Ok);
      } else {
        socket().transport_dbg(p);
      }
      break;
    }
    case Fidelity::Lt: {
      Time d = qk_.local_time();
      socket().b_transport(p, d);
      qk_.set_local_time(d);
      if (qk_.need_sync()) co_await qk_.sync_if_ahead();
      break;
    }
    case Fidelity::At:
    case Fidelity::Cycle:
      co_await at_.transport(p);
      break;
  }
  if (!p.ok()) throw tlm::SimulationError(name() + ": " + p.describe());
  if (!write && std::memcmp(buf_.data(), shadow_.data() + off, len) != 0) ++data_errors_;
  const Time done = sim().now() + (fid_ == Fidelity::Lt ? qk_.local_time() : Time::zero());
  ++txns_;
  bytes_ += len;
  latency_ns_.sample((done - issued).to_ns());
  if (ctx_.perfetto && fid_ != Fidelity::Functional) {
    ctx_.perfetto->complete(track_, write ? "write" : "read", issued, done);
    p.clear_extension<TraceFlow>();
  }
}

}  // namespace rtlm
