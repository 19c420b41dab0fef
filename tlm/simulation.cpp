#include "tlm/simulation.hpp"

#include <algorithm>
#include <sstream>

namespace tlm {

// The kernel's hot paths, inlined into the scheduler loop.
#define RTLM_HOT [[gnu::always_inline]] inline
// Kernel invariants, checked in debug and sanitizer builds only.
#if !defined(NDEBUG) || defined(__SANITIZE_ADDRESS__)
#include <cstdio>
#include <cstdlib>
#define RTLM_KERNEL_ASSERT(c)                                                              \
  do {                                                                                     \
    if (!(c)) {                                                                            \
      std::fprintf(stderr, "%s:%d: kernel invariant broken: %s\n", __FILE__, __LINE__, #c); \
      std::abort();                                                                        \
    }                                                                                      \
  } while (0)
#else
#define RTLM_KERNEL_ASSERT(c) ((void)0)
#endif

// ---------------------------------------------------------------- Event
Event::Event(Simulation& sim, std::string name) : sim_(&sim), name_(std::move(name)) {}

Event::~Event() {
  if (sim_->tearing_down_) return;
  cancel();
  // cancel() made a live timed entry stale.
  RTLM_KERNEL_ASSERT(sim_->timed_entries_of(this) == stale_refs_);
  if (stale_refs_ > 0) sim_->drop_timed_entries(this);
  for (const Waiter& w : waiters_) {
    if (w.gen != w.p->wait_gen_) continue;
    if (w.p->waiting_one_ == this) w.p->waiting_one_ = nullptr;
    std::replace(w.p->waiting_on_.begin(), w.p->waiting_on_.end(), static_cast<const Event*>(this),
                 static_cast<const Event*>(nullptr));
  }
}

void Event::notify() {
  cancel();
  trigger();
}

void Event::notify_pending(Time delay) {
  // A delta notification overrides a timed one; a pending delta one wins over anything but
  // an immediate notification; of two timed ones the earlier stays.
  if (pending_ == Pending::Delta) return;
  Time at = sim_->now_ + delay;
  if (delay != Time::zero() && pending_time_ <= at) return;
  sim_->unschedule(*this);
  if (delay == Time::zero())
    sim_->schedule_delta(*this);
  else
    sim_->schedule_timed(*this, at);
}

void Event::cancel_pending() { sim_->unschedule(*this); }


void Event::trigger() {
  Process* first = nullptr;
  sim_->trigger<false>(*this, static_first_, first);
}

// ---------------------------------------------------------------- Process
Process::Process(Simulation& sim, std::string name, Kind kind)
    : sim_(&sim), name_(std::move(name)), kind_(kind) {}

std::string Process::waiting_description() const {
  auto quoted = [](const Event* e) { return e ? "'" + e->name() + "'" : std::string("<destroyed event>"); };
  switch (wait_) {
    case Wait::None: return terminated_ ? "nothing (terminated)" : "nothing (runnable)";
    case Wait::Static: return "its static sensitivity";
    case Wait::Time: return "time";
    case Wait::One: return "event " + quoted(waiting_one_);
    case Wait::Any:
    case Wait::All: {
      std::string s = wait_ == Wait::Any ? "any_of(" : "all_of(";
      for (std::size_t i = 0; i < waiting_on_.size(); ++i) s += (i ? ", " : "") + quoted(waiting_on_[i]);
      s += ")";
      if (wait_ == Wait::All)
        s += " with " + std::to_string(all_remaining_) + " of " + std::to_string(waiting_on_.size()) +
             " still to trigger";
      return s;
    }
  }
  return "?";
}

void on_process_body_done(Process* p) noexcept {
  p->terminated_ = true;
  p->wait_ = Process::Wait::None;
}

// ---------------------------------------------------------------- Simulation
Simulation::Simulation(std::string name) : name_(std::move(name)) {}

Simulation::~Simulation() {
  tearing_down_ = true;
  procs_.clear();
}

Process& Simulation::spawn(std::string name, Co<void> body, bool daemon) {
  procs_.push_back(std::unique_ptr<Process>(new Process(*this, std::move(name), Process::Kind::Thread)));
  Process* p = procs_.back().get();
  p->daemon_ = daemon;
  p->body_ = std::move(body);
  p->body_.handle().promise().process = p;
  p->resume_point_ = p->body_.handle();
  make_runnable(p);
  return *p;
}

Process& Simulation::add_method(std::string name, std::initializer_list<Event*> sensitivity,
                                bool dont_initialize) {
  procs_.push_back(std::unique_ptr<Process>(new Process(*this, std::move(name), Process::Kind::Method)));
  Process* p = procs_.back().get();
  for (Event* e : sensitivity) e->add_static(p);
  if (dont_initialize)
    p->wait_ = Process::Wait::Static;
  else
    make_runnable(p);  // Wait::None: runnable
  return *p;
}

void Simulation::next_trigger(Event& e) {
  Process* p = current_;
  if (!p || p->kind_ != Process::Kind::Method)
    throw std::logic_error("next_trigger(event '" + e.name() + "') called outside a method process");
  ++p->wait_gen_;
  if (p->timeout_) p->timeout_->cancel();
  p->wait_ = Process::Wait::One;
  e.waiters_.push({p, p->wait_gen_});
  p->waiting_one_ = &e;
}

void Simulation::next_trigger(Time delay) {
  Process* p = current_;
  if (!p || p->kind_ != Process::Kind::Method)
    throw std::logic_error("next_trigger(" + delay.str() + ") called outside a method process");
  if (!p->timeout_) p->timeout_ = std::make_unique<Event>(*this, p->name_ + ".timeout");
  next_trigger(*p->timeout_);
  p->timeout_->notify(delay);
}

Event& Simulation::make_timeout(Process* p) {
  p->timeout_ = std::make_unique<Event>(*this, p->name_ + ".timeout");
  return *p->timeout_;
}

void Simulation::wait_multi(Process* p, const Event* const* evs, std::size_t n, bool all,
                            std::coroutine_handle<> h) {
  p->begin_wait(all ? Process::Wait::All : Process::Wait::Any, h);
  p->waiting_on_.clear();
  for (std::size_t i = 0; i < n; ++i) {
    if (std::find(p->waiting_on_.begin(), p->waiting_on_.end(), evs[i]) != p->waiting_on_.end()) continue;
    p->waiting_on_.push_back(evs[i]);
    const_cast<Event*>(evs[i])->waiters_.push({p, p->wait_gen_});
  }
  p->all_remaining_ = static_cast<int>(p->waiting_on_.size());
}

Simulation::TimeAwaiter wait_cycles(Simulation& sim, const Clock& clock, std::uint64_t n) {
  return {clock.delay_cycles_from(sim.now(), n)};
}

void Simulation::request_update(Updatable& u) {
  if (u.update_requested_) return;
  u.update_requested_ = true;
  rare_ |= kRareUpdates;
  updates_.push(&u);
}

void Simulation::push_timed_slow(const Timed& e) {
  if (fifo_last_ <= e.t) {
    fifo_last_ = e.t;
    *fifo_.push() = e;
  } else
    heap_push(e);
}

void Simulation::heap_push(const Timed& t) {
  timed_.push(t);
  std::push_heap(timed_.begin(), timed_.end(), Later{});
}

void Simulation::TimedFifo::grow() {
  const std::size_t n = static_cast<std::size_t>(tail_ - head_);
  const std::size_t cap = static_cast<std::size_t>(cap_ - buf_);
  if (head_ != buf_ && n * 2 <= cap) {
    // Half the array or more is consumed: slide the live entries down instead.
    std::copy(head_, tail_, buf_);
  } else {
    const std::size_t new_cap = cap ? cap * 2 : 64;
    Timed* b = new Timed[new_cap];
    std::copy(head_, tail_, b);
    delete[] buf_;
    buf_ = b;
    cap_ = b + new_cap;
  }
  head_ = buf_;
  tail_ = buf_ + n;
}

RTLM_HOT void Simulation::pop_timed(const Timed* top) {
  if (!timed_.empty() && top == &timed_.front()) {
    std::pop_heap(timed_.begin(), timed_.end(), Later{});
    timed_.pop_back();
    return;
  }
  fifo_.pop_to(fifo_.begin() + 1);
}

// One compare says whether an entry is live: an event records the number of the entry that
// carries its pending notification (unique, and reset on every unschedule; the entry is
// consumed when it fires), and a thread's wait generation changes on every wake-up.
RTLM_HOT bool Simulation::live(const Timed& e) const {
  if (!e.is_process()) {
    const Event* ev = e.event();
    bool l = e.seq == ev->live_seq_;
    RTLM_KERNEL_ASSERT(!l || ev->pending_ == Event::Pending::Timed);
    return l;
  }
  const Process* p = e.process();
  bool l = e.aux == p->wait_gen_;
  RTLM_KERNEL_ASSERT(!l || p->wait_ == Process::Wait::Time);
  return l;
}

RTLM_HOT void Simulation::release(const Timed& e) {
  if (!e.is_process()) --e.event()->stale_refs_;
}

Process* Simulation::take_first_runnable() {
  Process* p = runnable_[0];
  std::copy(runnable_.begin() + 1, runnable_.end(), runnable_.begin());
  runnable_.pop_back();
  return p;
}

template <bool kInRegister>
RTLM_HOT void Simulation::trigger(Event& e, Process* stat, Process*& first) {
  auto queue = [&](Process* p) {
    if constexpr (kInRegister)
      make_runnable(p, first);
    else
      make_runnable(p);
  };
  // Only methods wait on static sensitivity, and they never end.
  auto wake_static = [&](Process* p) {
    if (p->wait_ != Process::Wait::Static) [[unlikely]]
      return;
    p->woken_by_ = &e;
    p->wait_ = Process::Wait::None;
    queue(p);
  };
  RTLM_KERNEL_ASSERT(stat == e.static_first_);
  ++events_triggered_;
  // The usual event has no dynamic waiter and at most one static process: one test for both
  // lists.
  if ((e.waiters_.size() | e.static_.size()) == 0) [[likely]] {
    if (stat) wake_static(stat);
    return;
  }
  if (!e.waiters_.empty()) {
    // A process is not triggered by its own immediate notification (IEEE 1666-2011; SystemC's
    // trigger_dynamic): a method that called next_trigger(e) and then e.notify() keeps waiting
    // for e. Only a running method can be current and waiting (a running thread waits on
    // nothing), and only an immediate notification runs inside a process.
    Event::Waiter self{nullptr, 0};
    for (const Event::Waiter& w : e.waiters_) {
      Process* p = w.p;
      if (w.gen != p->wait_gen_) continue;  // woken by something else since it waited here
      if constexpr (!kInRegister) {
        if (p == current_) [[unlikely]] {
          self = w;
          continue;
        }
      }
      if (p->wait_ == Process::Wait::All && --p->all_remaining_ > 0) continue;
      p->woken_by_ = &e;
      ++p->wait_gen_;
      p->wait_ = Process::Wait::None;
      queue(p);
    }
    e.waiters_.clear();
    if constexpr (!kInRegister) {
      if (self.p) e.waiters_.push(self);
    }
  }
  if (stat) {
    wake_static(stat);
    for (Process* q : e.static_) wake_static(q);
  }
}

RTLM_HOT void Simulation::dispatch(const Timed& e, Process*& first) {
  if (live(e))
    fire_live(e.target, e.aux, first);
  else
    release(e);
}

RTLM_HOT void Simulation::fire_live(std::uintptr_t target, std::uintptr_t aux, Process*& first) {
  const Timed e{Time::zero(), 0, target, 0};
  if (!e.is_process()) {
    Event* ev = e.event();
    ev->pending_ = Event::Pending::None;
    // The entry's copy of the first static process, or the event's when it had none yet.
    Process* stat = __builtin_expect(aux != 0, 1) ? reinterpret_cast<Process*>(aux) : ev->static_first_;
    trigger<true>(*ev, stat, first);
    return;
  }
  Process* p = e.process();
  ++events_triggered_;
  ++p->wait_gen_;
  p->wait_ = Process::Wait::None;
  p->woken_by_ = nullptr;
  make_runnable(p, first);
}

std::size_t Simulation::timed_entries_of(const Event* e) const {
  auto refers = [e](const Timed& t) { return !t.is_process() && t.event() == e; };
  return static_cast<std::size_t>(std::count_if(timed_.begin(), timed_.end(), refers) +
                                  std::count_if(fifo_.begin(), fifo_.end(), refers));
}

void Simulation::drop_timed_entries(const Event* e) {
  auto refers = [e](const Timed& t) { return !t.is_process() && t.event() == e; };
  timed_.truncate(std::remove_if(timed_.begin(), timed_.end(), refers));
  std::make_heap(timed_.begin(), timed_.end(), Later{});
  fifo_.erase_from(std::remove_if(fifo_.begin(), fifo_.end(), refers));
  fifo_last_ = fifo_.empty() ? Time::zero() : fifo_.back().t;
}

void Simulation::unschedule(Event& e) {
  if (e.pending_ == Event::Pending::Timed) ++e.stale_refs_;
  if (e.pending_ == Event::Pending::Delta) delta_[e.delta_slot_] = nullptr;
  e.pending_ = Event::Pending::None;
  e.live_seq_ = 0;
}

// current_ stays set after the process returns: evaluate() clears it once per phase.
RTLM_HOT void Simulation::run_process(Process* p) {
  current_ = p;
  ++activations_;
  if (p->kind_ == Process::Kind::Thread) {
    std::coroutine_handle<> h = p->resume_point_;
    p->resume_point_ = {};
    h.resume();
    if (p->terminated_) [[unlikely]] {
      auto& promise = p->body_.handle().promise();
      if (promise.exception) {
        auto ex = promise.exception;
        promise.exception = nullptr;
        std::rethrow_exception(ex);
      }
    }
  } else {
    // Woken methods are in Wait::None already.
    p->call_(p);
    // Back to static sensitivity unless it called next_trigger.
    if (p->wait_ == Process::Wait::None) [[likely]]
      p->wait_ = Process::Wait::Static;
  }
}

// Runs `first`, then every process in the runnable list, including those made runnable
// meanwhile (immediate notifications): the list may grow, so it is walked by index.
RTLM_HOT void Simulation::evaluate(Process* first) {
  std::size_t next = 0;  // the list entry to run after the current process
  try {
    run_process(first);
    if (!runnable_.empty()) [[unlikely]] {
      while (next < runnable_.size()) {
        Process* p = runnable_[next++];
        run_process(p);
      }
      runnable_.clear();
    }
  } catch (...) {
    // Leave the queue consistent so the simulation can be inspected or destroyed.
    // The processes not run yet wait again: methods on their static sensitivity.
    for (std::size_t j = next; j < runnable_.size(); ++j)
      if (runnable_[j]->kind_ == Process::Kind::Method) runnable_[j]->wait_ = Process::Wait::Static;
    runnable_.clear();
    current_ = nullptr;
    throw;
  }
  current_ = nullptr;
}

void Simulation::check_deadlock() {
  std::vector<const Process*> stuck;
  for (const auto& p : procs_)
    if (p->kind_ == Process::Kind::Thread && !p->terminated_ && !p->daemon_ &&
        p->wait_ != Process::Wait::None)
      stuck.push_back(p.get());
  if (stuck.empty()) return;
  std::ostringstream os;
  os << "deadlock at " << now_.str() << " (delta " << delta_count_
     << "): no process can run and no event is pending, but " << stuck.size()
     << (stuck.size() == 1 ? " process still waits:" : " processes still wait:");
  for (const Process* p : stuck) os << "\n  '" << p->name() << "' waits on " << p->waiting_description();
  throw DeadlockError(os.str());
}

// No event is pending: a deadlock if a thread still waits; otherwise a bounded run ends at
// its bound, as sc_start(until) does (SC_RUN_TO_TIME), and an unbounded one where it is.
Time Simulation::next_event_time() {
  for (const Timed* top = top_timed(); top; top = top_timed()) {
    if (live(*top)) return top->t;
    release(*top);
    pop_timed(top);
  }
  return Time::max();
}

void Simulation::starved(Time until) {
  check_deadlock();
  if (until != Time::max()) now_ = until;
}

void Simulation::run_updates() {
  for (std::size_t i = 0; i < updates_.size(); ++i) {
    updates_[i]->update_requested_ = false;
    updates_[i]->update();
  }
  updates_.clear();
  rare_ &= static_cast<std::uint8_t>(~kRareUpdates);
}

void Simulation::run(Time until) {
  rare_ &= static_cast<std::uint8_t>(~kRareStop);
  interrupted_ = false;
  // The first process of the runnable list when a phase has just queued it: the evaluation
  // starts from this register copy instead of loading back what was just stored (a
  // store-to-load round trip on the path from one event to the next).
  Process* first = nullptr;
  for (;;) {
    if (!first) {
      if (runnable_.empty()) goto evaluated;
      first = take_first_runnable();
    }
    evaluate(first);
    // The delta count counts evaluation phases that ran a process, as SystemC's does
    // (sc_simcontext::crunch advances it after every non-empty evaluation phase): a delta
    // cycle or a time step that wakes nobody does not count.
    ++delta_count_;
    first = nullptr;
  evaluated:
    // Between phases, in this order: a stop request, the update phase, a delta cycle, the
    // interrupt poll, a time step. Without a stop, an update or a poll (one byte says so)
    // only the delta list is looked at.
    if (rare_) [[unlikely]] {
      if (rare_ & kRareStop) return;
      if (rare_ & kRareUpdates) {
        run_updates();
        // Immediate notifications from the update phase: evaluate them unless a delta cycle
        // (which evaluates them too) follows.
        if (delta_.empty() && !runnable_.empty()) continue;
      }
      if (!delta_.empty()) {
        if ((rare_ & kRarePoll) && ++deltas_unpolled_ == kDeltaPollInterval) {
          deltas_unpolled_ = 0;
          polling_between_steps_ = false;
          const bool stop = interrupt_poll_();
          polling_between_steps_ = true;
          if (stop) {
            interrupted_ = true;
            return;
          }
        }
        goto delta_cycle;
      }
      if ((rare_ & kRarePoll) && interrupt_poll_()) {
        interrupted_ = true;
        return;
      }
      goto time_step;
    }
    if (!delta_.empty()) {
    delta_cycle:
      // The update phase may have queued processes already.
      if (!runnable_.empty()) [[unlikely]] first = take_first_runnable();
      // Triggering runs no process, so the list does not change under the loop.
      for (Event* e : delta_) {
        if (!e) continue;
        e->pending_ = Event::Pending::None;
        trigger<true>(*e, e->static_first_, first);
      }
      delta_.clear();
      continue;
    }
  time_step:
    if (timed_.empty()) [[likely]] {
      // Only the FIFO holds entries (the usual case). Drop stale entries (cancelled or
      // overridden notifications), then fire every entry of the earliest time. Triggering
      // runs no process, so nothing is queued while this loop walks the FIFO (and the
      // runnable list is empty here: `first` takes the first process woken).
      Timed* it = fifo_.begin();
      Timed* end = fifo_.end();
      for (;; ++it) {
        if (it == end) {
          fifo_.pop_to(it);
          starved(until);
          return;
        }
        if (live(*it)) break;
        release(*it);
      }
      // Copies: the stores below may alias the entry as far as the compiler knows.
      const Time t = it->t;
      const std::uintptr_t target = it->target;
      const std::uintptr_t aux = it->aux;
      if (t >= until) {  // sc_start(until): what is due at `until` itself stays pending
        fifo_.pop_to(it);
        now_ = until;
        return;
      }
      now_ = t;
      fire_live(target, aux, first);
      for (++it; it != end && it->t == t; ++it) dispatch(*it, first);
      fifo_.pop_to(it, end);
      continue;
    }
    // Drop stale entries (cancelled or overridden notifications).
    const Timed* top = top_timed();
    while (top && !live(*top)) {
      release(*top);
      pop_timed(top);
      top = top_timed();
    }
    if (!top) {
      starved(until);
      return;
    }
    Time t = top->t;
    if (t >= until) {
      now_ = until;
      return;
    }
    now_ = t;
    do {
      const Timed entry = *top;
      pop_timed(top);
      dispatch(entry, first);
      top = top_timed();
    } while (top && top->t == t);
  }
}

}  // namespace tlm
