#pragma once
// Temporal decoupling (like tlm_quantumkeeper): an initiator runs ahead of simulated time by
// a local offset and synchronises when it reaches the next quantum boundary. Boundaries sit
// at multiples of the quantum, so initiators with the same quantum meet at the same times.
#include "tlm/simulation.hpp"

namespace tlm {

class QuantumKeeper {
 public:
  QuantumKeeper(Simulation& sim, Time quantum) : sim_(sim), quantum_(quantum) { reset(); }

  void set_quantum(Time q) {
    quantum_ = q;
    reset();
  }
  Time quantum() const { return quantum_; }
  void inc(Time t) { local_ += t; }
  void set_local_time(Time t) { local_ = t; }
  Time local_time() const { return local_; }
  Time current_time() const { return sim_.now() + local_; }
  // The rule: sync once now + local offset reaches the next quantum boundary.
  bool need_sync() const { return sim_.now() + local_ >= next_sync_; }
  Time next_sync_point() const { return next_sync_; }
  std::uint64_t syncs() const { return syncs_; }

  // Zero local offset and recompute the next boundary from the current time.
  void reset() {
    local_ = Time::zero();
    Time now = sim_.now();
    next_sync_ = quantum_ == Time::zero() ? now : now + (quantum_ - now % quantum_);
  }

  // `co_await qk.sync()`: wait the local offset, then start a new quantum. As with
  // tlm_quantumkeeper::sync (`wait(m_local_time)`), a zero offset still waits: one delta cycle.
  struct SyncAwaiter {
    QuantumKeeper& qk;
    bool await_ready() const { return false; }
    template <class P>
    void await_suspend(std::coroutine_handle<P> h) {
      Time t = qk.local_;
      ++qk.syncs_;
      Simulation::TimeAwaiter{t}.await_suspend(h);
    }
    void await_resume() { qk.reset(); }
  };
  SyncAwaiter sync() { return {*this}; }

  // A sync() only when a condition holds (the derived awaiter's await_ready says when not);
  // the keeper is reset after a sync, and otherwise only where await_ready does it.
  struct ConditionalSync {
    QuantumKeeper& qk;
    bool synced = false;
    template <class P>
    void await_suspend(std::coroutine_handle<P> h) {
      synced = true;
      SyncAwaiter{qk}.await_suspend(h);
    }
    void await_resume() {
      if (synced) qk.reset();
    }
  };

  // `co_await qk.sync_if_ahead()` (not in tlm_quantumkeeper): sync() when the local offset is
  // not zero; with none, start a new quantum at once, without sync()'s delta-cycle yield. The
  // Cell models use it so that a catch-up with nothing to catch up keeps same-time processes
  // in their order.
  struct SyncIfAheadAwaiter : ConditionalSync {
    bool await_ready() {
      if (qk.local_ != Time::zero()) return false;
      qk.reset();
      return true;
    }
  };
  SyncIfAheadAwaiter sync_if_ahead() { return {{*this}}; }

  // `co_await qk.maybe_sync()`: sync only if the rule says so (`if (qk.need_sync())
  // qk.sync();` with tlm_quantumkeeper); without a sync the local offset is kept.
  struct MaybeSyncAwaiter : ConditionalSync {
    bool await_ready() const { return !qk.need_sync(); }
  };
  MaybeSyncAwaiter maybe_sync() { return {{*this}}; }

 private:
  Simulation& sim_;
  Time quantum_;
  Time local_;
  Time next_sync_;
  std::uint64_t syncs_ = 0;
};

}  // namespace tlm
