#pragma once
// The discrete-event scheduler: SystemC's evaluate / update / delta-notify / timed-notify
// loop, with C++20 coroutine threads and callback methods. All state lives in a Simulation
// object, so several simulations can run in one process without interfering.
#include <algorithm>
#include <coroutine>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <memory>
#include <new>
#include <stdexcept>
#include <type_traits>
#include <string>
#include <vector>

#include "tlm/coro.hpp"
#include "tlm/time.hpp"

namespace tlm {

class Simulation;
class Process;

namespace detail {
// A growable array of trivially copyable values (waiters, runnable processes, delta
// notifications): the append is inline and growing is an out-of-line call, so the kernel's
// inlined paths keep few registers live across it.
template <class T>
class FlatList {
 public:
  FlatList() = default;
  FlatList(const FlatList&) = delete;
  FlatList& operator=(const FlatList&) = delete;
  ~FlatList() { delete[] data_; }
  bool empty() const { return n_ == 0; }
  std::size_t size() const { return n_; }
  T& operator[](std::size_t i) { return data_[i]; }
  T* begin() const { return data_; }
  T* end() const { return data_ + n_; }
  void push(const T& v) {
    if (n_ == cap_) [[unlikely]] grow();
    data_[n_++] = v;
  }
  void clear() { n_ = 0; }
  T& front() const { return data_[0]; }
  void pop_back() { --n_; }
  void truncate(T* new_end) { n_ = static_cast<std::size_t>(new_end - data_); }

 private:
  [[gnu::noinline]] void grow() {
    const std::size_t cap = cap_ ? cap_ * 2 : 8;
    T* d = new T[cap];
    std::copy(data_, data_ + n_, d);
    delete[] data_;
    data_ = d;
    cap_ = cap;
  }
  T* data_ = nullptr;
  std::size_t n_ = 0;
  std::size_t cap_ = 0;
};
}  // namespace detail

// A simulation error raised by the kernel or a model (reported with exit code 1 by rtlm).
class SimulationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// No process can run, no event is pending, and a (non-daemon) process still waits.
class DeadlockError : public SimulationError {
 public:
  using SimulationError::SimulationError;
};

// An event with SystemC notification semantics: immediate, delta (notify(0)) or timed; at
// most one pending notification, an earlier one overriding a later; cancellable.
class Event {
 public:
  Event(Simulation& sim, std::string name);
  ~Event();
  Event(const Event&) = delete;
  Event& operator=(const Event&) = delete;

  void notify();                  // immediate: waiters run in the current evaluation phase
  inline void notify(Time delay);  // delay 0 = next delta cycle
  void notify_delta() { notify(Time::zero()); }
  void cancel() {
    if (pending_ != Pending::None) cancel_pending();
  }
  bool pending() const { return pending_ != Pending::None; }
  Time pending_time() const { return pending_time_; }

  const std::string& name() const { return name_; }
  Simulation& sim() const { return *sim_; }

  // Static sensitivity of a method process (see Simulation::method).
  void add_static(Process* p) {
    if (!static_first_)
      static_first_ = p;
    else
      static_.push(p);
  }

  // `co_await event` suspends the calling thread process until the next trigger.
  struct Awaiter {
    Event& ev;
    bool await_ready() const noexcept { return false; }
    template <class P>
    void await_suspend(std::coroutine_handle<P> h) { ev.suspend(h.promise().process, h); }
    void await_resume() const noexcept {}
  };
  Awaiter operator co_await() { return Awaiter{*this}; }

 private:
  friend class Simulation;
  friend class Process;
  enum class Pending : std::uint8_t { None, Delta, Timed };
  struct Waiter {
    Process* p;
    std::uint64_t gen;
  };
  inline void suspend(Process* p, std::coroutine_handle<> h);
  void notify_pending(Time delay);  // notify(delay) while a notification is pending
  void cancel_pending();
  void trigger();

  Simulation* sim_;
  std::string name_;
  Pending pending_ = Pending::None;
  Time pending_time_;
  // The sequence number of the timed entry that carries the pending notification (0: none;
  // entries are numbered from 1). Cancelling or overriding sets it to 0, which makes every
  // queued entry of this event stale without searching for it.
  std::uint64_t live_seq_ = 0;
  std::size_t delta_slot_ = 0;  // index in the delta list while Pending::Delta
  // Stale entries in the timed queue that point here (cancelled or overridden timed
  // notifications not yet dropped): with the live one (pending_ == Timed) these are all the
  // entries a destroyed event must take out of the queue. Counted on the rare paths only.
  std::uint32_t stale_refs_ = 0;
  detail::FlatList<Waiter> waiters_;
  // Static sensitivity: the first process in the event itself (one load less on the
  // trigger path, which is the common case of one method per event), the others after it.
  Process* static_first_ = nullptr;
  detail::FlatList<Process*> static_;
};

// One process: a coroutine thread or a callback method.
class Process {
 public:
  ~Process() {
    if (destroy_inline_) destroy_inline_(inline_callable_);
  }
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;
  enum class Kind : std::uint8_t { Thread, Method };
  const std::string& name() const { return name_; }
  Kind kind() const { return kind_; }
  bool terminated() const { return terminated_; }
  Simulation& sim() const { return *sim_; }
  // A daemon (a server loop waiting for requests) may still be waiting when the simulation
  // runs out of events without that being a deadlock.
  void set_daemon(bool d) { daemon_ = d; }
  bool daemon() const { return daemon_; }
  // What the process waits on, e.g. "event 'mem.done'" or "all_of('a', 'b')".
  std::string waiting_description() const;
  // The event that last woke this process (for any_of).
  const Event* woken_by() const { return woken_by_; }

 private:
  friend class Simulation;
  friend class Event;
  friend void on_process_body_done(Process* p) noexcept;
  enum class Wait : std::uint8_t { None, One, Any, All, Static, Time };
  Process(Simulation& sim, std::string name, Kind kind);

  void begin_wait(Wait w, std::coroutine_handle<> h) {
    wait_ = w;
    resume_point_ = h;
  }

  Simulation* sim_;
  std::string name_;
  Kind kind_;
  bool terminated_ = false;
  bool daemon_ = false;
  // Wait::None while runnable (queued or running): every wake-up moves the process out of
  // its wait state before queueing it, so a process is never queued twice without a flag.
  Wait wait_ = Wait::None;
  std::uint64_t wait_gen_ = 0;
  int all_remaining_ = 0;
  const Event* waiting_one_ = nullptr;    // Wait::One: the event (for deadlock reports)
  std::vector<const Event*> waiting_on_;  // Wait::Any / Wait::All: the events
  const Event* woken_by_ = nullptr;
  std::coroutine_handle<> resume_point_;
  std::shared_ptr<void> closure_;  // a spawned lambda's captures, or a method's callable
  Co<void> body_;
  // A method's callable, type-erased to a plain function pointer taking the process: one
  // indirect call per activation, where std::function adds an emptiness check and a second
  // indirection. A small callable lives in the process itself (no pointer to load on the way
  // to it), a larger one in closure_ (callee_).
  void (*call_)(Process*) = nullptr;
  void* callee_ = nullptr;
  void (*destroy_inline_)(void*) = nullptr;
  static constexpr std::size_t kInlineCallable = 48;
  alignas(16) unsigned char inline_callable_[kInlineCallable];
  std::unique_ptr<Event> timeout_;  // timed waits and next_trigger(t)

};

// A primitive channel's update hook (evaluate/update semantics, like sc_prim_channel).
class Updatable {
 public:
  virtual ~Updatable() = default;
  virtual void update() = 0;

 protected:
  bool update_requested_ = false;
  friend class Simulation;
};

// The simulation context: time, the event queues, the processes.
class Simulation {
 public:
  explicit Simulation(std::string name = "sim");
  ~Simulation();
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  const std::string& name() const { return name_; }
  Time now() const { return now_; }
  std::uint64_t delta_count() const { return delta_count_; }
  std::uint64_t events_triggered() const { return events_triggered_; }
  std::uint64_t process_activations() const { return activations_; }

  // A thread process running `body`. Started in the next evaluation phase.
  Process& spawn(std::string name, Co<void> body, bool daemon = false);
  // A thread process running a coroutine lambda. The closure is kept alive with the process:
  // a capturing lambda called in place (`[&]() -> Co<void> {...}()`) would leave its frame
  // pointing into a destroyed closure, so pass the lambda itself.
  template <class F>
    requires std::is_invocable_r_v<Co<void>, F&>
  Process& spawn(std::string name, F&& fn, bool daemon = false) {
    auto holder = std::make_shared<std::decay_t<F>>(std::forward<F>(fn));
    Process& p = spawn(std::move(name), (*holder)(), daemon);
    p.closure_ = std::move(holder);
    return p;
  }
  // A method process run on each trigger of its static sensitivity (and once at start
  // unless dont_initialize). Inside, next_trigger() replaces the sensitivity for one call.
  template <class F>
    requires std::is_invocable_v<F&>
  Process& method(std::string name, F&& fn, std::initializer_list<Event*> sensitivity = {},
                  bool dont_initialize = false) {
    using Fn = std::decay_t<F>;
    Process& p = add_method(std::move(name), sensitivity, dont_initialize);
    if constexpr (sizeof(Fn) <= Process::kInlineCallable && alignof(Fn) <= 16) {
      ::new (static_cast<void*>(p.inline_callable_)) Fn(std::forward<F>(fn));
      p.destroy_inline_ = [](void* f) { static_cast<Fn*>(f)->~Fn(); };
      p.call_ = [](Process* q) { (*std::launder(reinterpret_cast<Fn*>(q->inline_callable_)))(); };
    } else {
      auto holder = std::make_shared<Fn>(std::forward<F>(fn));
      p.callee_ = holder.get();
      p.call_ = [](Process* q) { (*static_cast<Fn*>(q->callee_))(); };
      p.closure_ = std::move(holder);
    }
    return p;
  }
  void next_trigger(Event& e);
  void next_trigger(Time delay);

  // Runs until no event is pending, or until stop(), or up to `until` as sc_start does with
  // SystemC's default SC_RUN_TO_TIME: everything due before `until` runs, what is due at
  // `until` itself stays pending for the next run(), and the run ends with now() == until.
  // Throws DeadlockError when events run out while a non-daemon thread still waits (now() is
  // then the time of the last activity; SystemC just returns), and rethrows a process's
  // exception prefixed with the process name.
  void run(Time until = Time::max());
  // Ends the simulation after the current delta cycle.
  void stop() { rare_ |= kRareStop; }
  bool stopped() const { return rare_ & kRareStop; }
  // True when the last run() ended because an interrupt (SIGINT) was requested.
  bool interrupted() const { return interrupted_; }
  // True while the interrupt poll is called between time steps (the state holds until
  // next_event_time()), false while it is called between delta cycles of one time.
  bool polling_between_time_steps() const { return polling_between_steps_; }
  static constexpr std::uint64_t kDeltaPollInterval = 1024;
  // The time of the earliest pending timed notification that will fire, Time::max() when
  // none. Between time steps (in the poll hook) the simulated state holds from now() until
  // then, which is what a sampler at fixed simulated intervals needs. Drops stale entries
  // (cancelled or overridden notifications) at the front of the queue, as the next time step
  // would; behaviour and results are unchanged.
  Time next_event_time();
  // Polled between time steps, and every kDeltaPollInterval delta cycles within one time
  // (a functional-level run whose time never advances still sees a stop request); e.g.
  // tlm::interrupt_requested (tlm/interrupt.hpp). True ends run() with interrupted().
  void set_interrupt_poll(std::function<bool()> poll) {
    interrupt_poll_ = std::move(poll);
    if (interrupt_poll_)
      rare_ |= kRarePoll;
    else
      rare_ &= static_cast<std::uint8_t>(~kRarePoll);
  }

  void request_update(Updatable& u);
  Process* current_process() const { return current_; }
  const std::vector<std::unique_ptr<Process>>& processes() const { return procs_; }

  // Time awaiters (thread processes only).
  struct TimeAwaiter {
    Time t;
    bool await_ready() const noexcept { return false; }
    template <class P>
    void await_suspend(std::coroutine_handle<P> h) {
      Process* p = h.promise().process;
      p->sim().wait_time(p, t, h);
    }
    void await_resume() const noexcept {}
  };

 private:
  friend class Event;
  friend class Process;
  friend struct MultiAwaiterAccess;
  friend void on_process_body_done(Process* p) noexcept;
  // A timed notification of an event, or the end of a thread's timed wait: a thread waiting
  // for time sits in the queue itself, with no timeout event to trigger.
  // 32 bytes: `target` is an Event*, or a Process* with the low bit set. `aux` is, for an
  // event, its first statically sensitive process when queued (or 0): the time step reaches
  // the process to wake from the entry instead of through the event, one dependent load less
  // from one event to the next. Static sensitivity is only ever added, so a non-null copy is
  // still the event's first one when the entry fires. For a thread, `aux` is its wait
  // generation when queued.
  struct Timed {
    Time t;
    std::uint64_t seq;
    std::uintptr_t target;
    std::uintptr_t aux;
    bool is_process() const { return target & 1; }
    Event* event() const { return reinterpret_cast<Event*>(target); }
    Process* process() const { return reinterpret_cast<Process*>(target - 1); }
  };
  // The sorted FIFO of timed entries: an array consumed from the front, refilled at the back.
  class TimedFifo {
   public:
    TimedFifo() = default;
    TimedFifo(const TimedFifo&) = delete;
    TimedFifo& operator=(const TimedFifo&) = delete;
    ~TimedFifo() { delete[] buf_; }
    bool empty() const { return head_ == tail_; }
    Timed* begin() const { return head_; }
    Timed* end() const { return tail_; }
    const Timed& back() const { return tail_[-1]; }
    bool full() const { return tail_ == cap_; }
    // The slot for a new last entry, to be filled in place.
    Timed* push() {
      if (full()) [[unlikely]] grow();
      return tail_++;
    }
    Timed* push_unchecked() { return tail_++; }
    // Consumes every entry before `it` (the storage is reused once the FIFO runs empty);
    // `end` is end() (passed in: the caller holds it in a register).
    void pop_to(Timed* it, Timed* end) {
      if (it == end) {
        // Two 8-byte stores, not one 16-byte store of both (which GCC would otherwise make):
        // the next notification loads tail_ on its own, and that load would not be
        // forwarded from the upper half of a 16-byte store (see push_timed).
        head_ = buf_;
        __atomic_store_n(&tail_, buf_, __ATOMIC_RELAXED);
      } else
        head_ = it;
    }
    void pop_to(Timed* it) { pop_to(it, tail_); }
    void erase_from(Timed* it) { tail_ = it; pop_to(head_); }

   private:
    void grow();
    Timed* buf_ = nullptr;
    Timed* head_ = nullptr;
    Timed* tail_ = nullptr;
    Timed* cap_ = nullptr;
  };
  struct Later {
    bool operator()(const Timed& a, const Timed& b) const {
      return a.t != b.t ? a.t > b.t : a.seq > b.seq;
    }
  };

  // The caller has just moved p out of its wait state (to Wait::None), which is what keeps
  // it from being queued a second time.
  void make_runnable(Process* p) { runnable_.push(p); }
  // The same in a phase that starts an evaluation (delta cycle, time step): the first process
  // queued stays in a register (`first`, which evaluate() runs before the list) and only the
  // others go to the list. The phase starts with the list empty or its head moved to `first`
  // (take_first_runnable), so the order is the order of queueing.
  void make_runnable(Process* p, Process*& first) {
    if (!first) [[likely]]
      first = p;
    else
      runnable_.push(p);
  }
  Process* take_first_runnable();
  inline void wait_time(Process* p, Time t, std::coroutine_handle<> h);
  Event& make_timeout(Process* p);
  void wait_multi(Process* p, const Event* const* evs, std::size_t n, bool all,
                  std::coroutine_handle<> h);
  void schedule_timed(Event& e, Time at) {
    e.pending_ = Event::Pending::Timed;
    e.pending_time_ = at;
    // The number is read once: the stores to the event may alias seq_ as far as the
    // compiler knows, which would load it again.
    const std::uint64_t seq = seq_;
    e.live_seq_ = seq;
    // Most notifications are for a time at or after every one already queued: those go to
    // the sorted FIFO in O(1); the others into the heap.
    push_timed(at, seq, reinterpret_cast<std::uintptr_t>(&e), reinterpret_cast<std::uintptr_t>(e.static_first_));
  }
  // The usual case inline (a free FIFO slot, not earlier than the last entry); a tail call
  // for the rest, so the inline part keeps no registers live across a call.
  // `seq` is seq_, read by the caller.
  void push_timed(Time t, std::uint64_t seq, std::uintptr_t target, std::uintptr_t aux) {
    seq_ = seq + 1;
    if (!fifo_.full() && fifo_last_ <= t) [[likely]] {
      fifo_last_ = t;
      Timed* s = fifo_.push_unchecked();
      // Four 8-byte stores. Two are relaxed atomic stores (a plain mov on every target we
      // build for) so that GCC's vectoriser cannot pair the fields into 16-byte stores: the
      // time step reads them back as 8-byte loads, and a load from the upper half of a
      // 16-byte store is not forwarded on the machines we measured (ring1 ran 20 % slower).
      s->t = t;
      __atomic_store_n(&s->seq, seq, __ATOMIC_RELAXED);
      s->target = target;
      __atomic_store_n(&s->aux, aux, __ATOMIC_RELAXED);
      return;
    }
    push_timed_slow({t, seq, target, aux});
  }
  [[gnu::noinline]] void push_timed_slow(const Timed& e);
  void heap_push(const Timed& t);
  void schedule_delta(Event& e) {
    e.pending_ = Event::Pending::Delta;
    e.delta_slot_ = delta_.size();
    delta_.push(&e);
  }
  void unschedule(Event& e);
  // The earliest timed entry (live or stale), nullptr when none; pop_timed removes it.
  const Timed* top_timed() const {
    bool f = !fifo_.empty();
    if (timed_.empty()) return f ? fifo_.begin() : nullptr;
    if (!f || Later{}(*fifo_.begin(), timed_.front())) return &timed_.front();
    return fifo_.begin();
  }
  void pop_timed(const Timed* top);
  bool live(const Timed& e) const;  // not cancelled, overridden or otherwise woken
  void release(const Timed& e);
  void dispatch(const Timed& e, Process*& first);  // release, and fire when live
  // `first` is set to the first process these queue when it is still null.
  void fire_live(std::uintptr_t target, std::uintptr_t aux, Process*& first);  // release and fire
  // Wakes e's waiters and static processes (`stat`: e's first static process, or null).
  // kInRegister: queue the first woken process in `first` (a phase that starts an
  // evaluation) rather than in the list (an immediate notification inside one).
  template <bool kInRegister>
  void trigger(Event& e, Process* stat, Process*& first);
  void drop_timed_entries(const Event* e);
  std::size_t timed_entries_of(const Event* e) const;  // for invariant checks
  Process& add_method(std::string name, std::initializer_list<Event*> sensitivity, bool dont_initialize);
  void run_process(Process* p);
  void evaluate(Process* first);  // runs first, then the runnable list
  void run_updates();
  void check_deadlock();
  void starved(Time until);

  // The scheduler loop's state first, in two cache lines.
  Time now_;
  std::uint64_t seq_ = 1;  // the next timed entry's number (0 marks "no live entry")
  // Timed notifications, ordered by (time, seq) across two containers: a sorted FIFO that
  // takes every notification not earlier than its last entry, and a binary heap for the rest.
  TimedFifo fifo_;            // sorted on (time, seq)
  // The time of the last entry appended to the FIFO (not below any entry in it; it may be
  // above them all after entries were erased, which only sends more entries to the heap).
  Time fifo_last_;
  detail::FlatList<Process*> runnable_;
  detail::FlatList<Event*> delta_;
  Process* current_ = nullptr;
  detail::FlatList<Timed> timed_;  // binary heap on (time, seq)
  detail::FlatList<Updatable*> updates_;
  std::uint64_t events_triggered_ = 0;
  std::uint64_t activations_ = 0;
  std::uint64_t delta_count_ = 0;
  // What the loop has to look at between phases besides the delta list, one bit each, so
  // that a loop with none of them tests one byte: a stop request, a requested update, an
  // interrupt poll installed.
  enum : std::uint8_t { kRareStop = 1, kRareUpdates = 2, kRarePoll = 4 };
  std::uint8_t rare_ = 0;
  bool interrupted_ = false;
  bool polling_between_steps_ = true;
  std::uint64_t deltas_unpolled_ = 0;
  bool tearing_down_ = false;
  std::function<bool()> interrupt_poll_;
  std::string name_;
  std::vector<std::unique_ptr<Process>> procs_;
};

inline void Event::notify(Time delay) {
  if (pending_ != Pending::None) return notify_pending(delay);
  if (delay == Time::zero())
    sim_->schedule_delta(*this);
  else
    sim_->schedule_timed(*this, sim_->now_ + delay);
}

inline void Event::suspend(Process* p, std::coroutine_handle<> h) {
  p->begin_wait(Process::Wait::One, h);
  waiters_.push({p, p->wait_gen_});
  p->waiting_one_ = this;
}

inline void Simulation::wait_time(Process* p, Time t, std::coroutine_handle<> h) {
  if (t != Time::zero()) {
    p->begin_wait(Process::Wait::Time, h);
    push_timed(now_ + t, seq_, reinterpret_cast<std::uintptr_t>(p) | 1, static_cast<std::uintptr_t>(p->wait_gen_));
    return;
  }
  Event& e = p->timeout_ ? *p->timeout_ : make_timeout(p);
  e.suspend(p, h);
  e.cancel();
  if (t == Time::zero())
    schedule_delta(e);
  else
    schedule_timed(e, now_ + t);
}

// `co_await wait(10_ns)`: suspend the calling thread for a delay (0 = one delta cycle).
inline Simulation::TimeAwaiter wait(Time t) { return {t}; }
// `co_await wait(clock, n)`: until n cycles after the next edge of `clock`.
Simulation::TimeAwaiter wait_cycles(Simulation& sim, const Clock& clock, std::uint64_t n);

struct MultiAwaiterAccess {
  static void wait(Process* p, const Event* const* evs, std::size_t n, bool all,
                   std::coroutine_handle<> h) {
    p->sim().wait_multi(p, evs, n, all, h);
  }
};

// `co_await any_of(a, b)` resumes on the first trigger of any event and returns it;
// `co_await all_of(a, b)` once every event has triggered (each at least once).
template <bool All>
struct MultiAwaiter {
  std::vector<const Event*> evs;
  Process* p = nullptr;
  bool await_ready() const noexcept { return evs.empty(); }
  template <class P>
  void await_suspend(std::coroutine_handle<P> h) {
    p = h.promise().process;
    MultiAwaiterAccess::wait(p, evs.data(), evs.size(), All, h);
  }
  const Event* await_resume() const noexcept { return p ? p->woken_by() : nullptr; }
};
template <class... E>
  requires(std::is_same_v<E, Event> && ...)
MultiAwaiter<false> any_of(E&... evs) {
  return {std::vector<const Event*>{&evs...}};
}
inline MultiAwaiter<false> any_of(const std::vector<Event*>& evs) {
  return {std::vector<const Event*>(evs.begin(), evs.end())};
}
template <class... E>
  requires(std::is_same_v<E, Event> && ...)
MultiAwaiter<true> all_of(E&... evs) {
  return {std::vector<const Event*>{&evs...}};
}
inline MultiAwaiter<true> all_of(const std::vector<Event*>& evs) {
  return {std::vector<const Event*>(evs.begin(), evs.end())};
}

}  // namespace tlm
