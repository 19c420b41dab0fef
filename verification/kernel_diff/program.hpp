#pragma once
// Random process networks for the differential test of tlm/ against Accellera SystemC
// (docs/kernel-diff.md). A Program is a plain description (events, signals, thread scripts,
// method bodies, quantum keepers) that two interpreters run, one on each kernel
// (run_rtlm.cpp, run_systemc.cpp); each writes the observable Trace, and compare() says
// whether the two agree after normalising only what SystemC leaves to the implementation.
// This header is C++17: the SystemC interpreter is compiled as C++17 (the Debian library's
// standard).
#include <cstdint>
#include <string>
#include <vector>

namespace kdiff {

enum class OpKind : std::uint8_t {
  WaitTime,     // thread: wait(t ns), t > 0
  WaitDelta,    // thread: wait(SC_ZERO_TIME)
  WaitEvent,    // thread: wait(e) (e may be a signal's value_changed)
  WaitAny,      // thread: wait(e1 | e2 | ...)
  WaitAll,      // thread: wait(e1 & e2 & ...)
  NotifyNow,    // e.notify()
  NotifyDelta,  // e.notify(SC_ZERO_TIME)
  NotifyAt,     // e.notify(t ns), t > 0
  Cancel,       // e.cancel()
  Write,        // s.write(v) (the signal's one writer)
  Read,         // log s.read()
  NextEvent,    // method: next_trigger(e) (e may be a signal's value_changed)
  NextTime,     // method: next_trigger(t ns), t >= 0
  QkInc,        // thread with a quantum keeper: qk.inc(t ns)
  QkSync,       // qk.sync()
  QkMaybeSync,  // if (qk.need_sync()) qk.sync()
  QkLog,        // log qk's local time, current time and need_sync()
};

struct Op {
  OpKind kind = OpKind::WaitDelta;
  int target = 0;            // the event or signal
  bool on_signal = false;    // WaitEvent / NextEvent: target is a signal
  std::uint64_t t = 0;       // ns
  int value = 0;             // Write
  std::vector<int> events;   // WaitAny / WaitAll: distinct events
};

struct Proc {
  bool method = false;
  // Methods: static sensitivity (events, and signals' value_changed), dont_initialize, and
  // the body of each activation; from activation activations.size() on, the body only logs.
  bool dont_initialize = false;
  std::vector<int> static_events;
  std::vector<int> static_signals;
  std::vector<std::vector<Op>> activations;
  // Threads: the body, run once; with a quantum keeper (global quantum Program::quantum_ns)
  // reset at the thread's start.
  std::vector<Op> script;
  bool keeper = false;
};

constexpr int kShared = -1;  // Program::event_owner: no owner

struct Program {
  std::uint64_t seed = 0;
  int events = 0;
  // event_owner[e]: the one process that may notify e immediately or cancel it, when
  // owned_events (other processes then only delta- or timed-notify the shared events);
  // kShared for none. Without owned_events every process may do anything to any event.
  bool owned_events = false;
  std::vector<int> event_owner;
  int signals = 0;
  std::vector<int> signal_writer;  // the process that writes signal i (SystemC: one writer)
  std::uint64_t quantum_ns = 10;
  std::uint64_t end_ns = 0;        // sc_start(end_ns) (SC_RUN_TO_TIME) / run(until)
  std::vector<Proc> procs;
};

// The program of a seed: 2-6 events, 0-2 signals, 1-4 threads, 0-3 methods, scripts of up
// to 14 operations. Deterministic across platforms (its own generator, no std distributions).
Program generate(std::uint64_t seed);
// A readable listing (the shape of a unit test), for reports and --dump.
std::string describe(const Program& p);
std::string describe(const Op& op);
int operation_count(const Program& p);
// The program without its i-th operation (counted as describe() lists them): the shrinker's
// step.
Program without_operation(const Program& p, int i);

// ---------------------------------------------------------------- the observable trace
struct Record {
  std::uint64_t t_ns = 0;
  std::uint64_t delta = 0;  // the kernel's delta count when the process ran
  int proc = 0;
  std::string what;
};

// Operations on an event in one evaluation phase, for the order-dependence check.
enum class Touch : std::uint8_t { Wait, Static, Now, Delta, At, Cancel };
struct TouchRecord {
  std::uint64_t t_ns = 0;
  std::uint64_t delta = 0;
  int event = 0;
  int proc = 0;
  Touch kind = Touch::Wait;
};

struct Trace {
  std::vector<Record> records;
  std::vector<TouchRecord> touches;
  std::uint64_t end_ns = 0;
  std::uint64_t end_delta = 0;
  bool deadlock = false;
  std::vector<int> waiting;  // threads not finished at the end
  std::string error;         // a kernel error (exception text), empty if none
};

std::string serialize(const Trace& t);
Trace deserialize(const std::string& text);  // throws std::runtime_error on a malformed text

struct Comparison {
  bool agree = true;
  std::string difference;     // the first difference, readable
  std::size_t records = 0;    // records compared (per kernel)
  std::size_t phases = 0;     // evaluation phases compared
  bool truncated = false;     // compared up to an order-dependent phase only
  std::uint64_t cut_t_ns = 0, cut_delta = 0;
  std::string cut_reason;
  bool outcome_compared = false;
};

// Sorts each evaluation phase's records by process (the order of processes within one phase
// is the implementation's), cuts both traces at the first phase whose outcome depends on
// that order (an immediate notification or a cancel of an event on which another process
// operates in the same phase: SystemC does not order them), and compares what is left
// record by record, then the end (time, delta count, deadlock, waiting threads) when
// nothing was cut. The end time of a deadlock is not compared: tlm/ stops at the deadlock
// and reports it, SystemC's sc_start runs its clock on to the end of the window.
Comparison compare(const Trace& rtlm, const Trace& systemc);

// The trace's records as compare() sees them before any cut: by (time, delta, process),
// stably (one process's records keep their program order).
std::vector<Record> sorted_records(const Trace& t);

}  // namespace kdiff
