// The differences the differential test found (docs/kernel-diff.md), each as the smallest
// program that shows it, run on both kernels: they must agree, and SystemC's values are
// asserted too, so the case keeps its meaning if the comparison itself were broken.
#include <gtest/gtest.h>

#include <string>

#include "verification/kernel_diff/child.hpp"
#include "verification/kernel_diff/program.hpp"

using namespace kdiff;

namespace {
Op op(OpKind k, int target = 0, std::uint64_t t = 0) {
  Op o;
  o.kind = k;
  o.target = target;
  o.t = t;
  return o;
}

Program threads(int events, std::vector<std::vector<Op>> scripts, bool keeper = false) {
  Program p;
  p.events = events;
  p.event_owner.assign(static_cast<std::size_t>(events), kShared);
  p.end_ns = 100;
  for (auto& s : scripts) {
    Proc pr;
    pr.script = std::move(s);
    pr.keeper = keeper;
    p.procs.push_back(std::move(pr));
  }
  return p;
}

// The record of process `proc` whose text starts with `what`, in SystemC's trace.
const Record* find(const Trace& t, int proc, const std::string& what) {
  for (const Record& r : t.records)
    if (r.proc == proc && r.what.rfind(what, 0) == 0) return &r;
  return nullptr;
}

Outcome check(const Program& p) {
  Outcome o = run_both(p, 20);
  EXPECT_TRUE(o.ran) << o.failure;
  EXPECT_TRUE(o.cmp.agree) << o.cmp.difference << "\n" << describe(p);
  EXPECT_TRUE(o.cmp.outcome_compared) << o.cmp.cut_reason;
  return o;
}
}  // namespace

// A delta cycle or time step that runs no process does not advance the delta count: at 3 ns
// the count is 1 (the first phase ran the thread), whatever the notification before.
TEST(KernelDiffCases, DeltaCountOnlyCountsPhasesThatRan) {
  const std::vector<std::vector<Op>> before = {
      {op(OpKind::NotifyDelta)},
      {op(OpKind::NotifyAt, 0, 2)},
      {op(OpKind::NotifyDelta), op(OpKind::Cancel)},
  };
  for (const auto& b : before) {
    std::vector<Op> s = b;
    s.push_back(op(OpKind::WaitTime, 0, 3));
    Outcome o = check(threads(1, {s}));
    const Record* r = find(o.systemc, 0, std::to_string(b.size()) + ": resumed");
    ASSERT_NE(r, nullptr);
    EXPECT_EQ(r->t_ns, 3u);
    EXPECT_EQ(r->delta, 1u);
    EXPECT_EQ(o.systemc.end_delta, 2u);
  }
}

// A method that calls next_trigger(e0) and then e0.notify() is not run again by its own
// notification, keeps waiting for e0 (its static e1 ignored), and runs when e0 is notified.
TEST(KernelDiffCases, MethodIgnoresItsOwnImmediateNotification) {
  Program p = threads(2, {{op(OpKind::WaitDelta), op(OpKind::NotifyNow, 1), op(OpKind::WaitTime, 0, 5),
                           op(OpKind::NotifyDelta, 0)}});
  Proc m;
  m.method = true;
  m.static_events = {1};
  m.activations = {{op(OpKind::NextEvent, 0), op(OpKind::NotifyNow, 0)}};
  p.procs.push_back(m);
  Outcome o = check(p);
  int runs = 0;
  for (const Record& r : o.systemc.records) runs += r.proc == 1 && r.what.rfind("run ", 0) == 0;
  EXPECT_EQ(runs, 2);  // at the start, and at 5 ns for e0; never for its own e0.notify() or e1
  const Record* second = find(o.systemc, 1, "run 1");
  ASSERT_NE(second, nullptr);
  EXPECT_EQ(second->t_ns, 5u);
}

// tlm_quantumkeeper::sync() waits its local time even when it is zero: one delta cycle.
TEST(KernelDiffCases, SyncWithNoLocalOffsetWaitsADelta) {
  Outcome o = check(threads(1, {{op(OpKind::QkSync), op(OpKind::QkLog)}}, true));
  const Record* r = find(o.systemc, 0, "0: resumed");
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(r->t_ns, 0u);
  EXPECT_EQ(r->delta, 1u);
}

// A maybe-sync that does not sync keeps the local offset.
TEST(KernelDiffCases, MaybeSyncWithoutSyncKeepsTheLocalOffset) {
  Outcome o = check(threads(1, {{op(OpKind::QkInc, 0, 3), op(OpKind::QkMaybeSync), op(OpKind::QkLog)}}, true));
  const Record* r = find(o.systemc, 0, "2: log qk: ");
  ASSERT_NE(r, nullptr);
  EXPECT_NE(r->what.find("local 3 ns, current 3 ns, need_sync 0"), std::string::npos) << r->what;
}

// run(until) is sc_start(until): what is due at `until` stays pending, and a run that runs
// out of events earlier still ends at `until`.
TEST(KernelDiffCases, BoundedRunIsScStart) {
  Program due = threads(1, {{op(OpKind::WaitTime, 0, 10), op(OpKind::WaitTime, 0, 1)}});
  due.end_ns = 10;
  Outcome o = check(due);
  EXPECT_EQ(find(o.systemc, 0, "0: resumed"), nullptr);  // due at 10 ns: not run
  EXPECT_EQ(o.systemc.end_ns, 10u);
  Program early = threads(1, {{op(OpKind::WaitTime, 0, 3)}});
  early.end_ns = 25;
  o = check(early);
  EXPECT_NE(find(o.systemc, 0, "end"), nullptr);
  EXPECT_EQ(o.systemc.end_ns, 25u);
}

// The comparison itself: traces that differ in one delta count, or in the end, do not agree;
// an order-dependent phase cuts the comparison there.
TEST(KernelDiffCases, CompareSeesDifferencesAndCutsAtOrderDependentPhases) {
  Trace a;
  a.records = {{0, 0, 0, "start"}, {3, 1, 0, "0: resumed"}};
  Trace b = a;
  EXPECT_TRUE(compare(a, b).agree);
  b.records[1].delta = 2;
  EXPECT_FALSE(compare(a, b).agree);
  b = a;
  b.end_delta = 5;
  EXPECT_FALSE(compare(a, b).agree);
  b = a;
  b.records[1].proc = 1;  // the same text from another process
  EXPECT_FALSE(compare(a, b).agree);
  b = a;
  b.records.pop_back();  // one record fewer
  EXPECT_FALSE(compare(a, b).agree);
  // Within one phase, the order of processes is the implementation's.
  a.records = {{0, 0, 0, "x"}, {0, 0, 1, "y"}};
  b.records = {{0, 0, 1, "y"}, {0, 0, 0, "x"}};
  EXPECT_TRUE(compare(a, b).agree);
  // p0 notifies e0 immediately while p1 begins waiting for it in the same phase: cut there.
  a.touches = {{0, 1, 0, 0, Touch::Now}, {0, 1, 0, 1, Touch::Wait}};
  a.records.push_back({0, 1, 0, "z"});
  b.records.push_back({0, 1, 1, "different"});
  Comparison c = compare(a, b);
  EXPECT_TRUE(c.agree) << c.difference;
  EXPECT_TRUE(c.truncated);
  EXPECT_EQ(c.cut_delta, 1u);
  // The same pair from one process is ordered by its program: no cut, and a difference.
  a.touches[1].proc = 0;
  EXPECT_FALSE(compare(a, b).agree);
}

// Our own main: libsystemc.so defines one too (it calls sc_main), and a shared library's main
// would otherwise win over gtest_main's static one and run no test at all.
int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
