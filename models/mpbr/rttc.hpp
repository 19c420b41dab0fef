#pragma once
// RTTC: Mobile-PBR's RT token checker (JSSC 2025, Sec. III-B, Fig. 12(a)). A clock-driven
// rotating register inspects one PE per cycle -- its status for GRTS, its pending memory
// request for GMAC -- and pushes what it finds into a fixed-size FIFO (48 entries on the
// chip, one per PE). The RTTC is the clock of the scheduling model: each cycle it lets the
// array advance (RttcTarget::step) and then inspects the PE under the pointer.
//
// Two implementations behind one interface (make_rttc):
//   "cycle"  steps every cycle: the reference.
//   "at"     event-skipping: after a cycle, jumps straight to the next cycle at which either
//            the array has activity (a phase ends, a FIFO entry can be served) or the
//            rotating pointer reaches a PE with something to report. Between those cycles
//            nothing can change, so the results are identical (tested: every event at the
//            same cycle), only cheaper.
//
// Timing (both levels): at cycle c the pointer is at PE (c mod N). A report the PE raised in
// cycle c is seen in the same cycle if the pointer is there (step runs before the
// inspection), and the FIFO entry is served at c + 1 at the earliest (the consumers run in
// step, before the inspection: a registered FIFO).
//
// FIFO full: the inspection is dropped -- the PE keeps its token (its report stays
// pending) and is seen again when the pointer comes round, N cycles later. Nothing is
// lost and nothing stalls the pointer; the drop is counted and logged (RttcFull).
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "models/common/context.hpp"
#include "tlm/coro.hpp"
#include "tlm/simulation.hpp"
#include "tlm/time.hpp"
#include "tlm/trace/vcd.hpp"

namespace rtlm::mpbr {

// x mod d by a multiplication instead of a division (Lemire, Kaser & Kurz, "Faster remainder
// by direct computation", 2019): exact for x < 2^32, a plain % above. The RTTC takes a cycle
// modulo the PE count on every evaluated cycle, where a 64-bit division would be a large
// share of the event-skipping level's cost.
class FastMod {
 public:
  explicit FastMod(std::uint32_t d) : d_(d), m_(~std::uint64_t{0} / d + 1) {}
  std::uint32_t divisor() const { return d_; }
  std::uint64_t operator()(std::uint64_t x) const {
    if (x > 0xFFFF'FFFFu) return x % d_;
    __extension__ using U128 = unsigned __int128;
    return static_cast<std::uint64_t>((static_cast<U128>(m_ * x) * d_) >> 64);
  }

 private:
  std::uint32_t d_;
  std::uint64_t m_;
};

// What a FIFO entry tells the consumers.
enum class RttcKind : std::uint8_t {
  Done,   // for GRTS: the PE finished its ray task and waits for a refresh
  Write,  // for GMAC: the PE has a pending memory write
};

struct RttcEntry {
  std::uint32_t pe = 0;
  RttcKind kind = RttcKind::Done;
  std::uint64_t cycle = 0;  // when it was captured
};

// The RTTC's result FIFO: a bounded ring buffer.
class RttcFifo {
 public:
  explicit RttcFifo(std::size_t depth);
  std::size_t depth() const { return buf_.size(); }
  std::size_t size() const { return count_; }
  bool empty() const { return count_ == 0; }
  bool full() const { return count_ == buf_.size(); }
  std::size_t max_size() const { return max_; }
  // Precondition: !full() / !empty() (std::logic_error otherwise).
  void push(const RttcEntry& e);
  const RttcEntry& front() const;
  void pop();

 private:
  std::vector<RttcEntry> buf_;
  std::size_t head_ = 0;
  std::size_t count_ = 0;
  std::size_t max_ = 0;
};

// The array the RTTC watches and clocks.
class RttcTarget {
 public:
  static constexpr std::uint64_t kNever = ~std::uint64_t{0};
  virtual ~RttcTarget() = default;
  virtual std::uint32_t pe_count() const = 0;
  // Everything except the inspection at `cycle`: PE phases, memory ports, FIFO consumers.
  // step() is the reference (evaluates every PE); step_due() must do exactly the same but
  // may touch only what is due, after begin_event_driven() (the event-skipping level).
  virtual void step(std::uint64_t cycle, RttcFifo& fifo) = 0;
  virtual void begin_event_driven() {}
  virtual void step_due(std::uint64_t cycle, RttcFifo& fifo) { step(cycle, fifo); }
  // The first cycle after `cycle` at which the pointer reaches a PE with a pending report
  // (kNever if none); the default scans has_report.
  virtual std::uint64_t next_report(std::uint64_t cycle) const;
  // Whether PE `pe` has a report not yet captured, and which.
  virtual bool has_report(std::uint32_t pe, RttcKind* kind) const = 0;
  // The RTTC captured the report of `pe` into the FIFO / dropped it because it was full.
  virtual void captured(std::uint32_t pe, RttcKind kind, std::uint64_t cycle) = 0;
  virtual void dropped_full(std::uint32_t pe, RttcKind kind, std::uint64_t cycle) = 0;
  // The earliest cycle after `cycle` at which step() can change anything assuming no new
  // capture (kNever if none). Only the event-skipping level asks.
  virtual std::uint64_t next_activity(std::uint64_t cycle, const RttcFifo& fifo) const = 0;
  // The run is over (checked after each inspected cycle).
  virtual bool finished() const = 0;
  // Event-skipping level, after the inspection of `cycle`: the target may process, ahead of
  // the RTTC, anything that happens before the next cycle at which the RTTC has something to
  // inspect, provided no RTTC evaluation of those cycles could see or change it.
  virtual void settle(std::uint64_t cycle) { (void)cycle; }
};

// The rotating-register token checker (interface; implementations "cycle" and "at").
class Rttc {
 public:
  Rttc(std::size_t fifo_depth, std::uint32_t pes);
  virtual ~Rttc() = default;
  Rttc(const Rttc&) = delete;
  Rttc& operator=(const Rttc&) = delete;

  virtual const char* level() const = 0;
  // The clock process: drives `target` from cycle 0 until it is finished. Spawn it with
  // sim.spawn(name, [&] { return rttc.run(sim, clock, target); }).
  virtual tlm::Co<void> run(tlm::Simulation& sim, const tlm::Clock& clock, RttcTarget& target) = 0;
  // The event-skipping level runs ahead of kernel time by up to this many cycles (temporal
  // decoupling: nothing else in the simulation reads the array's state between syncs);
  // the run ends synchronised. The cycle level waits every cycle.
  void set_quantum(std::uint64_t cycles) { quantum_ = cycles == 0 ? 1 : cycles; }

  RttcFifo& fifo() { return fifo_; }
  const RttcFifo& fifo() const { return fifo_; }
  std::uint32_t pes() const { return pes_; }
  // Cycles at which the model was evaluated (every cycle for "cycle").
  std::uint64_t visited_cycles() const { return visited_; }
  std::uint64_t last_cycle() const { return last_cycle_; }
  // Optional VCD signals: the pointer (every cycle, both levels: the event-skipping level
  // fills in the cycles it skipped, so traces are identical) and the FIFO depth, declared
  // here as mpbr.rttc.pointer / mpbr.rttc.fifo_depth. Cycle c is at origin + clock start(c).
  void trace(tlm::trace::VcdWriter* vcd, const tlm::Clock* clock);
  struct TraceHandles {
    tlm::trace::VcdHandle pointer, depth;
  };
  static TraceHandles declare_trace(tlm::trace::VcdWriter& vcd);
  // With signals declared once (several runs into one file, one after another in time).
  void trace(tlm::trace::VcdWriter* vcd, const tlm::Clock* clock, TraceHandles h,
             tlm::Time origin);

 protected:
  // The inspection of cycle `c` (pointer = c mod N).
  void inspect(std::uint64_t c, RttcTarget& target);
  // Pointer/FIFO trace for every cycle in (traced_, c].
  void trace_upto(std::uint64_t c) {
    if (vcd_ != nullptr) trace_fill(c);
  }
  void trace_fill(std::uint64_t c);

  RttcFifo fifo_;
  std::uint32_t pes_;
  FastMod mod_pes_;
  std::uint64_t visited_ = 0;
  std::uint64_t last_cycle_ = 0;
  tlm::trace::VcdWriter* vcd_ = nullptr;
  const tlm::Clock* clock_ = nullptr;
  tlm::trace::VcdHandle h_ptr_, h_depth_;
  tlm::Time origin_ = tlm::Time::zero();
  std::uint64_t traced_ = RttcTarget::kNever;  // last cycle whose pointer was traced
  std::uint64_t quantum_ = 4096;
};

// The registered levels, and a factory naming the valid ones on error (tlm::ConfigError).
std::vector<std::string> rttc_levels();
std::unique_ptr<Rttc> make_rttc(const std::string& level, std::size_t fifo_depth,
                                std::uint32_t pes);
// The design ladder's names: Fidelity::Cycle -> "cycle", Fidelity::At -> "at" (the
// RTTC has no functional or lt level: tlm::ConfigError).
std::unique_ptr<Rttc> make_rttc(Fidelity level, std::size_t fifo_depth, std::uint32_t pes);

}  // namespace rtlm::mpbr
