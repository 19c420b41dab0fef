#include "models/mpbr/rttc.hpp"

#include <algorithm>
#include <stdexcept>

#include "tlm/config.hpp"

namespace rtlm::mpbr {

RttcFifo::RttcFifo(std::size_t depth) : buf_(depth) {
  if (depth == 0) throw std::invalid_argument("RTTC FIFO depth must be >= 1");
}

void RttcFifo::push(const RttcEntry& e) {
  if (full()) throw std::logic_error("RTTC FIFO push while full");
  std::size_t i = head_ + count_;
  if (i >= buf_.size()) i -= buf_.size();
  buf_[i] = e;
  ++count_;
  if (count_ > max_) max_ = count_;
}

const RttcEntry& RttcFifo::front() const {
  if (empty()) throw std::logic_error("RTTC FIFO front while empty");
  return buf_[head_];
}

void RttcFifo::pop() {
  if (empty()) throw std::logic_error("RTTC FIFO pop while empty");
  if (++head_ == buf_.size()) head_ = 0;
  --count_;
}

std::uint64_t RttcTarget::next_report(std::uint64_t cycle) const {
  const std::uint32_t n = pe_count();
  const std::uint64_t first = cycle + 1;
  const std::uint64_t base = first % n;
  std::uint64_t next = kNever;
  RttcKind kind{};
  for (std::uint32_t pe = 0; pe < n; ++pe)
    if (has_report(pe, &kind)) next = std::min(next, first + (pe + n - base) % n);
  return next;
}

Rttc::Rttc(std::size_t fifo_depth, std::uint32_t pes)
    : fifo_(fifo_depth), pes_(pes), mod_pes_(pes == 0 ? 1 : pes) {
  if (pes == 0) throw std::invalid_argument("RTTC needs at least one PE");
}

Rttc::TraceHandles Rttc::declare_trace(tlm::trace::VcdWriter& vcd) {
  return {vcd.declare_int("mpbr.rttc.pointer"), vcd.declare_int("mpbr.rttc.fifo_depth")};
}

void Rttc::trace(tlm::trace::VcdWriter* vcd, const tlm::Clock* clock) {
  if (vcd == nullptr) {
    vcd_ = nullptr;
    return;
  }
  trace(vcd, clock, declare_trace(*vcd), tlm::Time::zero());
}

void Rttc::trace(tlm::trace::VcdWriter* vcd, const tlm::Clock* clock, TraceHandles h,
                 tlm::Time origin) {
  vcd_ = vcd;
  clock_ = clock;
  h_ptr_ = h.pointer;
  h_depth_ = h.depth;
  origin_ = origin;
}

void Rttc::trace_fill(std::uint64_t c) {
  for (std::uint64_t k = traced_ == RttcTarget::kNever ? 0 : traced_ + 1; k <= c; ++k)
    vcd_->change(h_ptr_, origin_ + clock_->cycle_start(k), mod_pes_(k));
  traced_ = c;
}

void Rttc::inspect(std::uint64_t c, RttcTarget& target) {
  ++visited_;
  last_cycle_ = c;
  const auto pe = static_cast<std::uint32_t>(mod_pes_(c));
  RttcKind kind{};
  if (target.has_report(pe, &kind)) {
    if (fifo_.full()) {
      target.dropped_full(pe, kind, c);
    } else {
      fifo_.push({pe, kind, c});
      target.captured(pe, kind, c);
    }
  }
  if (vcd_ != nullptr) vcd_->change(h_depth_, origin_ + clock_->cycle_start(c), fifo_.size());
}

namespace {

// The reference: one evaluation per clock cycle.
class CycleRttc final : public Rttc {
 public:
  using Rttc::Rttc;
  const char* level() const override { return "cycle"; }
  tlm::Co<void> run(tlm::Simulation& sim, const tlm::Clock& clock, RttcTarget& target) override {
    (void)sim;
    for (std::uint64_t c = 0;; ++c) {
      trace_upto(c);
      target.step(c, fifo_);
      inspect(c, target);
      if (target.finished()) co_return;
      co_await tlm::wait(clock.cycle_start(c + 1) - clock.cycle_start(c));
    }
  }
};

// Event-skipping: the next cycle worth evaluating is the earlier of the array's next
// activity and the first cycle at which the pointer reaches a PE with a pending report.
class SkippingRttc final : public Rttc {
 public:
  using Rttc::Rttc;
  const char* level() const override { return "at"; }
  tlm::Co<void> run(tlm::Simulation& sim, const tlm::Clock& clock, RttcTarget& target) override {
    (void)sim;
    target.begin_event_driven();
    std::uint64_t c = 0, synced = 0;
    for (;;) {
      trace_upto(c);
      target.step_due(c, fifo_);
      inspect(c, target);
      if (target.finished()) break;
      target.settle(c);
      const std::uint64_t next = std::min(target.next_activity(c, fifo_), target.next_report(c));
      if (next == RttcTarget::kNever)
        throw tlm::SimulationError("RTTC: the array is not finished but nothing can happen");
      if (next - synced >= quantum_) {
        co_await tlm::wait(clock.cycle_start(next) - clock.cycle_start(synced));
        synced = next;
      }
      c = next;
    }
    if (c != synced) co_await tlm::wait(clock.cycle_start(c) - clock.cycle_start(synced));
  }
};

}  // namespace

std::vector<std::string> rttc_levels() {
  return {"cycle", "at"};
}

std::unique_ptr<Rttc> make_rttc(const std::string& level, std::size_t fifo_depth,
                                std::uint32_t pes) {
  if (level == "cycle") return std::make_unique<CycleRttc>(fifo_depth, pes);
  if (level == "at") return std::make_unique<SkippingRttc>(fifo_depth, pes);
  throw tlm::ConfigError("RTTC level '" + level + "' is not one of: cycle, at");
}

std::unique_ptr<Rttc> make_rttc(Fidelity level, std::size_t fifo_depth, std::uint32_t pes) {
  if (level == Fidelity::Cycle || level == Fidelity::At)
    return make_rttc(std::string(to_string(level)), fifo_depth, pes);
  throw tlm::ConfigError(std::string("RTTC has no '") + to_string(level) +
                         "' level; valid: cycle, at");
}

}  // namespace rtlm::mpbr
