// Scheduler semantics: ordering, delta cycles, notification kinds, cancellation, methods,
// any/all waits, deadlock reports, independence of two simulations.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "tlm/signal.hpp"
#include "tlm/simulation.hpp"

using namespace tlm;
using namespace tlm::literals;

namespace {
using Log = std::vector<std::string>;

Co<void> waiter(Simulation& sim, Event& e, Log& log, std::string tag) {
  co_await e;
  log.push_back(tag + "@" + sim.now().str() + "/d" + std::to_string(sim.delta_count()));
}
}  // namespace

TEST(Scheduler, TimedOrderIsTimeThenSequence) {
  Simulation sim;
  Log log;
  auto proc = [&](std::string tag, Time t) -> Co<void> {
    co_await wait(t);
    log.push_back(tag);
  };
  sim.spawn("a", proc("a", 20_ns));
  sim.spawn("b", proc("b", 10_ns));
  sim.spawn("c", proc("c", 10_ns));
  sim.spawn("d", proc("d", 5_ns));
  sim.run();
  EXPECT_EQ(log, (Log{"d", "b", "c", "a"}));
  EXPECT_EQ(sim.now(), 20_ns);
}

TEST(Scheduler, ImmediateDeltaTimedNotification) {
  Simulation sim;
  Log log;
  Event imm(sim, "imm"), del(sim, "del"), tim(sim, "tim");
  sim.spawn("w1", waiter(sim, imm, log, "imm"));
  sim.spawn("w2", waiter(sim, del, log, "del"));
  sim.spawn("w3", waiter(sim, tim, log, "tim"));
  sim.spawn("n", [&]() -> Co<void> {
    co_await wait(Time::zero());  // let the waiters start (one delta)
    imm.notify();
    del.notify(Time::zero());
    tim.notify(3_ns);
    co_return;
  });
  sim.run();
  // Immediate: same delta as the notifier (delta 1); delta: next delta; timed: at 3 ns.
  EXPECT_EQ(log, (Log{"imm@0 s/d1", "del@0 s/d2", "tim@3 ns/d3"}));
}

TEST(Scheduler, EarlierNotificationOverridesLater) {
  Simulation sim;
  Log log;
  Event e(sim, "e");
  sim.spawn("w", waiter(sim, e, log, "w"));
  sim.spawn("n", [&]() -> Co<void> {
    e.notify(10_ns);
    e.notify(4_ns);   // earlier: replaces
    e.notify(7_ns);   // later: ignored
    co_return;
  });
  sim.run();
  EXPECT_EQ(log.size(), 1u);
  EXPECT_EQ(log[0].substr(0, 6), "w@4 ns");
}

TEST(Scheduler, DeltaOverridesTimedAndCancel) {
  Simulation sim;
  Log log;
  Event a(sim, "a"), b(sim, "b");
  sim.spawn("wa", waiter(sim, a, log, "a"), true);
  sim.spawn("wb", waiter(sim, b, log, "b"));
  sim.spawn("n", [&]() -> Co<void> {
    a.notify(5_ns);
    a.cancel();
    EXPECT_FALSE(a.pending());
    b.notify(5_ns);
    b.notify(Time::zero());
    co_return;
  });
  sim.run();
  EXPECT_EQ(log, (Log{"b@0 s/d1"}));
}

TEST(Scheduler, SignalEvaluateUpdateSemantics) {
  Simulation sim;
  Signal<int> s(sim, "s", 0);
  std::vector<int> seen;
  sim.spawn("writer", [&]() -> Co<void> {
    s.write(1);
    EXPECT_EQ(s.read(), 0);  // not visible before the update phase
    co_await wait(Time::zero());
    EXPECT_EQ(s.read(), 1);
    s.write(1);  // same value: no change event
    co_await wait(1_ns);
    s.write(2);
    co_return;
  });
  sim.method("reader", [&] { seen.push_back(s.read()); }, {&s.value_changed()}, true);
  sim.run();
  EXPECT_EQ(seen, (std::vector<int>{1, 2}));
}

TEST(Scheduler, MethodsStaticAndDynamicSensitivity) {
  Simulation sim;
  Event tick(sim, "tick"), other(sim, "other");
  Log log;
  int calls = 0;
  sim.method("m", [&] {
    ++calls;
    log.push_back(sim.now().str());
    if (calls == 2) sim.next_trigger(3_ns);  // once: a timed dynamic trigger
  }, {&tick});
  sim.spawn("driver", [&]() -> Co<void> {
    co_await wait(1_ns);
    tick.notify();   // call 2 at 1 ns, sets next_trigger(3 ns) -> 4 ns
    co_await wait(1_ns);
    tick.notify();   // ignored: dynamic sensitivity active
    co_await wait(5_ns);
    tick.notify();   // static again at 7 ns
    other.notify();
    co_return;
  });
  sim.run();
  EXPECT_EQ(log, (Log{"0 s", "1 ns", "4 ns", "7 ns"}));
}

TEST(Scheduler, AnyOfAndAllOf) {
  Simulation sim;
  Event a(sim, "a"), b(sim, "b"), c(sim, "c");
  Log log;
  sim.spawn("any", [&]() -> Co<void> {
    const Event* e = co_await any_of(a, b);
    log.push_back("any:" + e->name() + "@" + sim.now().str());
  });
  sim.spawn("all", [&]() -> Co<void> {
    co_await all_of(a, b, c);
    log.push_back("all@" + sim.now().str());
  });
  sim.spawn("n", [&]() -> Co<void> {
    b.notify(2_ns);
    a.notify(3_ns);
    c.notify(1_ns);
    co_await wait(10_ns);
    a.notify();  // the any-waiter left: must not be woken twice
  });
  sim.run();
  EXPECT_EQ(log, (Log{"any:b@2 ns", "all@3 ns"}));
}

TEST(Scheduler, NestedCoroutinesReturnValuesAndExceptions) {
  Simulation sim;
  auto inner = [](int x) -> Co<int> {
    co_await wait(1_ns);
    co_return x * 2;
  };
  auto thrower = []() -> Co<int> {
    co_await wait(1_ns);
    throw std::runtime_error("boom");
  };
  int result = 0;
  std::string caught;
  sim.spawn("outer", [&]() -> Co<void> {
    int a = co_await inner(5);
    int b = co_await inner(a);
    result = a + b;
    try {
      co_await thrower();
    } catch (const std::exception& e) {
      caught = e.what();
    }
  });
  sim.run();
  EXPECT_EQ(result, 30);
  EXPECT_EQ(caught, "boom");
  EXPECT_EQ(sim.now(), 3_ns);
}

// A woken process is queued once however many of its events trigger before it runs (the
// wait state, not a flag, keeps it out of the runnable list), and a method's immediate
// notification of its own sensitivity does not run it again.
TEST(Scheduler, ProcessIsQueuedOncePerWakeUp) {
  Simulation sim;
  Event a(sim, "a"), b(sim, "b"), self(sim, "self");
  Log log;
  sim.method("m", [&] { log.push_back("m@" + sim.now().str()); }, {&a, &b}, /*dont_initialize=*/true);
  int self_calls = 0;
  sim.method("s", [&] {
    ++self_calls;
    self.notify();
  }, {&self}, /*dont_initialize=*/true);
  sim.spawn("p1", [&]() -> Co<void> {
    a.notify(1_ns);  // both at 1 ns: one run
    b.notify(1_ns);
    co_await wait(2_ns);
    a.notify();  // three immediate triggers in one evaluation phase: one run
    b.notify();
    a.notify();
    self.notify(Time::zero());
    co_return;
  });
  sim.spawn("p2", [&]() -> Co<void> {
    co_await wait(2_ns);  // the same evaluation phase as p1's, after it
    a.notify();
    co_return;
  });
  sim.run();
  EXPECT_EQ(log, (Log{"m@1 ns", "m@2 ns"}));
  EXPECT_EQ(self_calls, 1);
  EXPECT_EQ(sim.process_activations(), 2u + 2u + 2u + 1u);  // p1 x2, p2 x2, m x2, s x1
}

// After a method's exception, the methods that were queued behind it but not run wait on
// their static sensitivity again, so a later run still wakes them.
TEST(Scheduler, QueuedMethodsWaitAgainAfterAnException) {
  Simulation sim;
  Event e(sim, "e");
  bool fail = true;
  int second = 0;
  sim.method("first", [&] { if (fail) throw SimulationError("boom"); }, {&e}, /*dont_initialize=*/true);
  sim.method("second", [&] { ++second; }, {&e}, /*dont_initialize=*/true);
  e.notify(1_ns);
  EXPECT_THROW(sim.run(), SimulationError);
  EXPECT_EQ(second, 0);
  fail = false;
  e.notify(1_ns);
  sim.run();
  EXPECT_EQ(second, 1);
  EXPECT_EQ(sim.now(), 2_ns);
}

TEST(Scheduler, UncaughtProcessExceptionReachesRun) {
  Simulation sim;
  sim.spawn("bad", []() -> Co<void> {
    co_await wait(2_ns);
    throw SimulationError("local store overflow");
  });
  EXPECT_THROW(sim.run(), SimulationError);
}

TEST(Scheduler, DeadlockReportNamesWaiters) {
  Simulation sim;
  Event never(sim, "mfc.tag_done"), x(sim, "x"), y(sim, "y");
  sim.spawn("spe0", [&]() -> Co<void> { co_await never; });
  sim.spawn("ppe", [&]() -> Co<void> {
    co_await wait(5_ns);
    co_await all_of(x, y);
  });
  sim.spawn("server", [&]() -> Co<void> { co_await x; }, /*daemon=*/true);
  try {
    sim.run();
    FAIL() << "expected a deadlock";
  } catch (const DeadlockError& e) {
    std::string m = e.what();
    EXPECT_NE(m.find("deadlock at 5 ns"), std::string::npos) << m;
    EXPECT_NE(m.find("'spe0' waits on event 'mfc.tag_done'"), std::string::npos) << m;
    EXPECT_NE(m.find("'ppe' waits on all_of('x', 'y') with 2 of 2 still to trigger"), std::string::npos) << m;
    EXPECT_EQ(m.find("server"), std::string::npos) << m;
  }
}

TEST(Scheduler, RunUntilAndStop) {
  Simulation sim;
  int ticks = 0;
  sim.spawn("clk", [&]() -> Co<void> {
    for (;;) {
      co_await wait(10_ns);
      ++ticks;
    }
  });
  sim.run(55_ns);
  EXPECT_EQ(ticks, 5);
  EXPECT_EQ(sim.now(), 55_ns);
  // As sc_start(100 ns): the tick due at 100 ns itself stays pending for the next run.
  sim.run(100_ns);
  EXPECT_EQ(ticks, 9);
  EXPECT_EQ(sim.now(), 100_ns);
  sim.spawn("stopper", [&]() -> Co<void> {
    co_await wait(25_ns);
    sim.stop();
  });
  sim.run();
  EXPECT_EQ(sim.now(), 125_ns);
}

TEST(Scheduler, EventDestroyedWhilePending) {
  Simulation sim;
  auto e = std::make_unique<Event>(sim, "tmp");
  e->notify(5_ns);
  e.reset();
  Log log;
  sim.spawn("p", [&]() -> Co<void> {
    co_await wait(10_ns);
    log.push_back("ok");
  });
  sim.run();
  EXPECT_EQ(log, Log{"ok"});
}

// A timed entry carries a copy of its event's first static process, taken when it was
// queued. Static sensitivity added after the notification must still be woken by it.
TEST(Scheduler, StaticSensitivityAddedAfterTheNotificationIsWoken) {
  Simulation sim;
  Event bare(sim, "bare"), one(sim, "one");
  Log log;
  sim.method("m1", [&] { log.push_back("m1@" + sim.now().str()); }, {&one}, /*dont_initialize=*/true);
  bare.notify(5_ns);  // no static process yet
  one.notify(6_ns);   // m1 only, so far
  sim.spawn("late", [&]() -> Co<void> {
    co_await wait(1_ns);
    sim.method("m2", [&] { log.push_back("m2@" + sim.now().str()); }, {&bare}, true);
    sim.method("m3", [&] { log.push_back("m3@" + sim.now().str()); }, {&one}, true);
  });
  sim.run();
  EXPECT_EQ(log, (Log{"m2@5 ns", "m1@6 ns", "m3@6 ns"}));
}

// Destroying an event takes its queued entries (the live one and any stale ones left by
// overrides and cancels) out of the queue, also after some of them were consumed. Sanitizer
// and debug builds also check the kernel's count of stale entries against the queue.
TEST(Scheduler, EventDestroyedWithStaleEntriesLeavesNoDanglingEntry) {
  Simulation sim;
  auto a = std::make_unique<Event>(sim, "a");
  auto b = std::make_unique<Event>(sim, "b");
  auto c = std::make_unique<Event>(sim, "c");
  Log log;
  sim.method("on_a", [&] { log.push_back("a@" + sim.now().str()); }, {a.get()}, true);
  sim.method("on_b", [&] { log.push_back("b@" + sim.now().str()); }, {b.get()}, true);
  a->notify(10_ns);
  a->notify(4_ns);  // overrides: the 10 ns entry is stale
  b->notify(30_ns);
  b->notify(2_ns);  // stale at 30 ns, live at 2 ns
  c->notify(8_ns);
  c->cancel();      // stale at 8 ns
  c->notify(9_ns);  // live again
  sim.spawn("killer", [&]() -> Co<void> {
    co_await wait(5_ns);  // a fired at 4, b at 2; their stale entries are still queued
    a.reset();
    c.reset();  // a live and a stale entry
    co_await wait(20_ns);
    b->notify(1_ns);  // b's stale 30 ns entry is still queued: it must stay stale
    co_await wait(10_ns);
    b.reset();  // after its stale entry was consumed
    log.push_back("end@" + sim.now().str());
  });
  sim.run();
  EXPECT_EQ(log, (Log{"b@2 ns", "a@4 ns", "b@26 ns", "end@35 ns"}));
  EXPECT_EQ(sim.now(), 35_ns);
}

// Processes the update phase makes runnable (an immediate notification from update()) run
// before those of the delta notifications that follow it, in one evaluation phase.
TEST(Scheduler, UpdatePhaseWakeUpsRunBeforeTheDeltaCycleOnes) {
  struct Kick : Updatable {
    Event& e;
    explicit Kick(Event& ev) : e(ev) {}
    void update() override { e.notify(); }
  };
  Simulation sim;
  Event u1(sim, "u1"), u2(sim, "u2"), d(sim, "d");
  Kick k1(u1), k2(u2);
  Log log;
  for (Event* e : {&u1, &u2, &d})
    sim.method("on_" + e->name(), [&, e] { log.push_back(e->name() + "/d" + std::to_string(sim.delta_count())); },
               {e}, true);
  sim.spawn("p", [&]() -> Co<void> {
    d.notify(Time::zero());
    sim.request_update(k1);
    sim.request_update(k2);
    co_return;
  });
  sim.run();
  EXPECT_EQ(log, (Log{"u1/d1", "u2/d1", "d/d1"}));
}

namespace {
// A fixed workload whose full event log is the observable behaviour.
Log ring_workload(int seed) {
  Simulation sim("ring" + std::to_string(seed));
  Log log;
  std::vector<std::unique_ptr<Event>> ev;
  for (int i = 0; i < 8; ++i) ev.push_back(std::make_unique<Event>(sim, "e" + std::to_string(i)));
  for (int i = 0; i < 8; ++i) {
    sim.spawn("p" + std::to_string(i), [&, i]() -> Co<void> {
      for (int k = 0; k < 20; ++k) {
        co_await *ev[static_cast<std::size_t>(i)];
        log.push_back(std::to_string(i) + "@" + sim.now().str() + "/" + std::to_string(sim.delta_count()));
        ev[static_cast<std::size_t>((i + 1 + seed) % 8)]->notify(Time::ns(static_cast<Time::rep>((i * 7 + k) % 3)));
      }
    }, true);
  }
  sim.spawn("kick", [&]() -> Co<void> {
    co_await wait(1_ns);
    ev[0]->notify();
    ev[4]->notify(Time::zero());
  });
  sim.run(Time::us(1));
  return log;
}
}  // namespace

// A bounded run that runs out of events ends at its bound (sc_start(until), SC_RUN_TO_TIME);
// an unbounded one at the last event.
TEST(SchedulerAsSystemC, BoundedRunEndsAtItsBound) {
  Simulation sim;
  sim.spawn("t", [&]() -> Co<void> { co_await wait(10_ns); });
  sim.run(30_ns);
  EXPECT_EQ(sim.now(), 30_ns);
  Simulation unbounded;
  unbounded.spawn("t", [&]() -> Co<void> { co_await wait(10_ns); });
  unbounded.run();
  EXPECT_EQ(unbounded.now(), 10_ns);
}

TEST(Scheduler, DeterministicAcrossRuns) {
  Log a = ring_workload(1), b = ring_workload(1);
  EXPECT_GT(a.size(), 20u);
  EXPECT_EQ(a, b);
}

TEST(Scheduler, TwoSimulationsDoNotInterfere) {
  Log alone = ring_workload(2);
  // Interleave two simulations in one thread: each must behave as if alone.
  Simulation s1("one"), s2("two");
  int n1 = 0, n2 = 0;
  s1.spawn("p", [&]() -> Co<void> {
    for (int i = 0; i < 100; ++i) {
      co_await wait(3_ns);
      ++n1;
    }
  });
  s2.spawn("p", [&]() -> Co<void> {
    for (int i = 0; i < 50; ++i) {
      co_await wait(7_ns);
      ++n2;
    }
  });
  s1.run(150_ns);
  s2.run(200_ns);
  s1.run();
  s2.run();
  EXPECT_EQ(n1, 100);
  EXPECT_EQ(n2, 50);
  EXPECT_EQ(s1.now(), 300_ns);
  EXPECT_EQ(s2.now(), 350_ns);
  EXPECT_EQ(ring_workload(2), alone);
}

TEST(Scheduler, WaitCyclesAlignsToClockEdges) {
  Simulation sim;
  Clock clk(2'400'000'000, "core");
  std::vector<std::uint64_t> cycles;
  sim.spawn("p", [&]() -> Co<void> {
    co_await wait(Time::fs(100));  // off-edge
    co_await wait_cycles(sim, clk, 3);
    cycles.push_back(clk.cycle_at(sim.now()));
    EXPECT_EQ(sim.now(), clk.cycle_start(4));
  });
  sim.run();
  EXPECT_EQ(cycles, std::vector<std::uint64_t>{4});
}

namespace {
tlm::Co<int> finishes_at_once(int i) { co_return i + 1; }
}  // namespace

// A long loop of co_awaits that never suspend (a functional-level firmware loop) runs in
// constant stack: each completed child returns into the awaiting frame instead of nesting.
TEST(Coroutines, MillionsOfSynchronousAwaitsDoNotGrowTheStack) {
  tlm::Simulation sim("deep");
  long sum = 0;
  sim.spawn("loop", [&]() -> tlm::Co<void> {
    for (int i = 0; i < 3'000'000; ++i) sum += co_await finishes_at_once(i % 7);
    co_await tlm::wait(tlm::Time::ns(1));  // and a real suspension still works afterwards
    sum += co_await finishes_at_once(0);
  });
  sim.run();
  long want = 0;
  for (int i = 0; i < 3'000'000; ++i) want += i % 7 + 1;
  EXPECT_EQ(sum, want + 1);
  EXPECT_EQ(sim.now(), tlm::Time::ns(1));
}

// ------------------------------------------------------------------------------------------
// Found by the differential test against Accellera SystemC 2.3.4 (verification/kernel_diff,
// docs/kernel-diff.md); the expected values are SystemC's.

// The delta count counts evaluation phases that ran a process (sc_simcontext::crunch): a
// delta cycle or a time step in which nobody runs leaves it alone. One thread, nothing else
// waiting; it reads the count after wait(3 ns).
TEST(SchedulerAsSystemC, DeltaCountSkipsPhasesThatRunNoProcess) {
  struct Case {
    const char* what;
    void (*before)(Event&);
  };
  const Case cases[] = {
      {"nothing", [](Event&) {}},
      {"e.notify(SC_ZERO_TIME), waking nobody", [](Event& e) { e.notify(Time::zero()); }},
      {"e.notify(2 ns), waking nobody", [](Event& e) { e.notify(2_ns); }},
      {"e.notify(SC_ZERO_TIME); e.cancel()", [](Event& e) {
         e.notify(Time::zero());
         e.cancel();
       }},
      {"e.notify(2 ns); e.cancel()", [](Event& e) {
         e.notify(2_ns);
         e.cancel();
       }},
  };
  for (const Case& c : cases) {
    Simulation sim;
    Event e(sim, "e");
    std::uint64_t at_start = 99, at_3ns = 99;
    sim.spawn("t", [&]() -> Co<void> {
      at_start = sim.delta_count();
      c.before(e);
      co_await wait(3_ns);
      at_3ns = sim.delta_count();
    });
    sim.run();
    EXPECT_EQ(at_start, 0u) << c.what;
    EXPECT_EQ(at_3ns, 1u) << c.what;
    EXPECT_EQ(sim.delta_count(), 2u) << c.what;  // two phases ran the thread
    EXPECT_EQ(sim.now(), 3_ns) << c.what;
  }
}

// Counting per phase that ran something: a chain of delta waits counts one per wait, a
// time step whose only entry is a stale (cancelled) one counts nothing.
TEST(SchedulerAsSystemC, DeltaCountFollowsPhasesThatRan) {
  Simulation sim;
  Event e(sim, "e");
  Log log;
  sim.spawn("t", [&]() -> Co<void> {
    for (int i = 0; i < 3; ++i) co_await wait(Time::zero());
    log.push_back("d" + std::to_string(sim.delta_count()));
    e.notify(1_ns);
    e.cancel();
    co_await wait(2_ns);
    log.push_back(sim.now().str() + "/d" + std::to_string(sim.delta_count()));
  });
  sim.run();
  EXPECT_EQ(log, (Log{"d3", "2 ns/d4"}));
  EXPECT_EQ(sim.delta_count(), 5u);
}

// A method is not triggered by its own immediate notification of the event it waits for
// (IEEE 1666-2011, sc_method_process::trigger_dynamic): it keeps waiting for that event, and
// a trigger of its static sensitivity meanwhile is ignored. Before the fix it ran again in
// the same delta, went back to its static sensitivity while still queued, and a static
// trigger queued it a second time: three runs at 0 ns.
TEST(SchedulerAsSystemC, MethodIgnoresItsOwnImmediateNotification) {
  for (bool thread_waits_a_delta : {false, true}) {
    Simulation sim;
    Event e0(sim, "e0"), e1(sim, "e1");
    Log log;
    sim.method("p0", [&] {
      log.push_back("p0@" + sim.now().str() + "/d" + std::to_string(sim.delta_count()));
      sim.next_trigger(e0);
      e0.notify();
    }, {&e1});
    sim.spawn("t", [&]() -> Co<void> {
      if (thread_waits_a_delta) co_await wait(Time::zero());
      e1.notify();            // p0 waits for e0, not for its static sensitivity
      co_await wait(5_ns);
      e0.notify(Time::zero());  // p0 runs again, and again waits for e0
      co_await wait(5_ns);
      e0.notify();
    });
    sim.run();
    EXPECT_EQ(log, (Log{"p0@0 s/d0", "p0@5 ns/d" + std::string(thread_waits_a_delta ? "3" : "2"),
                        "p0@10 ns/d" + std::string(thread_waits_a_delta ? "4" : "3")}))
        << (thread_waits_a_delta ? "thread after one delta" : "thread in the first phase");
  }
}

// A method's immediate notification of the event it waits for still wakes the other
// processes waiting for it.
TEST(SchedulerAsSystemC, OwnImmediateNotificationStillWakesOthers) {
  Simulation sim;
  Event e(sim, "e"), go(sim, "go");
  Log log;
  sim.spawn("w", [&]() -> Co<void> {
    co_await e;
    log.push_back("w@" + sim.now().str() + "/d" + std::to_string(sim.delta_count()));
  });
  sim.method("m", [&] {
    log.push_back("m@" + sim.now().str() + "/d" + std::to_string(sim.delta_count()));
    sim.next_trigger(e);
    e.notify();  // wakes w (waiting since the start), not m
  }, {&go}, true);
  sim.spawn("kick", [&]() -> Co<void> {
    co_await wait(1_ns);
    go.notify(Time::zero());
    co_await wait(1_ns);
    e.notify(Time::zero());  // m waits for e: it runs again
  });
  sim.run();
  EXPECT_EQ(log, (Log{"m@1 ns/d2", "w@1 ns/d2", "m@2 ns/d4"}));
}
