// The differential test's interpreter on Accellera SystemC 2.3.4: each Proc of a Program
// becomes an sc_spawn'ed thread or method (static sensitivity and dont_initialize through
// sc_spawn_options), and logs what run_rtlm.cpp logs. Compiled as C++17, the standard the
// Debian library was built with. The quantum keeper is tlm_utils::tlm_quantumkeeper with the
// global quantum, reset at the thread's start as its documentation asks.
#include <memory>
#include <string>
#include <vector>

#define SC_INCLUDE_DYNAMIC_PROCESSES  // sc_spawn, sc_spawn_options
#include <systemc>
#include <tlm_utils/tlm_quantumkeeper.h>

#include "verification/kernel_diff/run.hpp"

// libsystemc's main() calls sc_main; kernel_diff has a main of its own and never calls this.
int sc_main(int, char**) { return 0; }

namespace kdiff {
namespace {
using sc_core::sc_time;
using sc_core::SC_NS;
using sc_core::SC_ZERO_TIME;

// sc_time_stamp() in whole ns (the programs use whole ns; the default resolution is 1 ps).
std::uint64_t now_ns() { return sc_core::sc_time_stamp().value() / 1000; }

struct Interp {
  explicit Interp(const Program& p) : prog(p) {
    for (int e = 0; e < p.events; ++e) ev.push_back(std::make_unique<sc_core::sc_event>(("e" + std::to_string(e)).c_str()));
    for (int s = 0; s < p.signals; ++s)
      sig.push_back(std::make_unique<sc_core::sc_signal<int>>(("s" + std::to_string(s)).c_str(), 0));
    done.assign(p.procs.size(), false);
    activation.assign(p.procs.size(), 0);
  }
  const Program& prog;
  std::vector<std::unique_ptr<sc_core::sc_event>> ev;
  std::vector<std::unique_ptr<sc_core::sc_signal<int>>> sig;
  std::vector<bool> done;
  std::vector<std::size_t> activation;
  Trace tr;

  void log(int p, std::string what) { tr.records.push_back({now_ns(), sc_core::sc_delta_count(), p, std::move(what)}); }
  void touch(int e, int p, Touch k) { tr.touches.push_back({now_ns(), sc_core::sc_delta_count(), e, p, k}); }
  const sc_core::sc_event& event_of(const Op& op) {
    return op.on_signal ? sig[static_cast<std::size_t>(op.target)]->value_changed_event()
                        : *ev[static_cast<std::size_t>(op.target)];
  }

  bool shared(int p, const std::string& tag, const Op& op) {
    // The event of a notification or cancel (for a write or read, target is a signal).
    auto e = [&] { return ev[static_cast<std::size_t>(op.target)].get(); };
    switch (op.kind) {
      case OpKind::NotifyNow: touch(op.target, p, Touch::Now); e()->notify(); return true;
      case OpKind::NotifyDelta: touch(op.target, p, Touch::Delta); e()->notify(SC_ZERO_TIME); return true;
      case OpKind::NotifyAt:
        touch(op.target, p, Touch::At);
        e()->notify(sc_time(static_cast<double>(op.t), SC_NS));
        return true;
      case OpKind::Cancel: touch(op.target, p, Touch::Cancel); e()->cancel(); return true;
      case OpKind::Write: sig[static_cast<std::size_t>(op.target)]->write(op.value); return true;
      case OpKind::Read:
        log(p, tag + " = " + std::to_string(sig[static_cast<std::size_t>(op.target)]->read()));
        return true;
      default: return false;
    }
  }

  void thread_body(int p) {
    const Proc& pr = prog.procs[static_cast<std::size_t>(p)];
    tlm_utils::tlm_quantumkeeper qk;
    qk.reset();
    log(p, "start");
    for (std::size_t i = 0; i < pr.script.size(); ++i) {
      const Op& op = pr.script[i];
      const std::string tag = std::to_string(i) + ": " + describe(op);
      log(p, tag);
      if (shared(p, tag, op)) continue;
      switch (op.kind) {
        case OpKind::WaitTime: sc_core::wait(sc_time(static_cast<double>(op.t), SC_NS)); break;
        case OpKind::WaitDelta: sc_core::wait(SC_ZERO_TIME); break;
        case OpKind::WaitEvent:
          if (!op.on_signal) touch(op.target, p, Touch::Wait);
          sc_core::wait(event_of(op));
          break;
        case OpKind::WaitAny: {
          sc_core::sc_event_or_list l;
          for (int e : op.events) {
            touch(e, p, Touch::Wait);
            l |= *ev[static_cast<std::size_t>(e)];
          }
          sc_core::wait(l);
          break;
        }
        case OpKind::WaitAll: {
          sc_core::sc_event_and_list l;
          for (int e : op.events) {
            touch(e, p, Touch::Wait);
            l &= *ev[static_cast<std::size_t>(e)];
          }
          sc_core::wait(l);
          break;
        }
        case OpKind::QkInc: qk.inc(sc_time(static_cast<double>(op.t), SC_NS)); continue;
        case OpKind::QkSync: qk.sync(); break;
        case OpKind::QkMaybeSync:
          if (qk.need_sync()) qk.sync();
          break;
        case OpKind::QkLog:
          log(p, tag + ": local " + std::to_string(qk.get_local_time().value() / 1000) + " ns, current " +
                     std::to_string(qk.get_current_time().value() / 1000) + " ns, need_sync " +
                     (qk.need_sync() ? "1" : "0"));
          continue;
        default: continue;
      }
      log(p, std::to_string(i) + ": resumed");
    }
    log(p, "end");
    done[static_cast<std::size_t>(p)] = true;
  }

  void method_body(int p) {
    const Proc& pr = prog.procs[static_cast<std::size_t>(p)];
    const std::size_t k = activation[static_cast<std::size_t>(p)]++;
    log(p, "run " + std::to_string(k));
    for (int e : pr.static_events) touch(e, p, Touch::Static);
    if (k >= pr.activations.size()) return;
    for (std::size_t i = 0; i < pr.activations[k].size(); ++i) {
      const Op& op = pr.activations[k][i];
      const std::string tag = std::to_string(k) + "." + std::to_string(i) + ": " + describe(op);
      log(p, tag);
      if (shared(p, tag, op)) continue;
      if (op.kind == OpKind::NextEvent) {
        if (!op.on_signal) touch(op.target, p, Touch::Wait);
        sc_core::next_trigger(event_of(op));
      } else if (op.kind == OpKind::NextTime) {
        sc_core::next_trigger(sc_time(static_cast<double>(op.t), SC_NS));
      }
    }
  }
};
}  // namespace

Trace run_on_systemc(const Program& prog) {
  sc_core::sc_report_handler::set_actions(sc_core::SC_INFO, sc_core::SC_DO_NOTHING);
  sc_core::sc_report_handler::set_actions(sc_core::SC_WARNING, sc_core::SC_DO_NOTHING);
  tlm_utils::tlm_quantumkeeper::set_global_quantum(sc_time(static_cast<double>(prog.quantum_ns), SC_NS));
  Interp in(prog);
  for (std::size_t i = 0; i < prog.procs.size(); ++i) {
    const Proc& pr = prog.procs[i];
    const int p = static_cast<int>(i);
    const std::string name = "p" + std::to_string(i);
    sc_core::sc_spawn_options o;
    if (pr.method) {
      o.spawn_method();
      if (pr.dont_initialize) o.dont_initialize();
      for (int e : pr.static_events) o.set_sensitivity(in.ev[static_cast<std::size_t>(e)].get());
      for (int s : pr.static_signals) o.set_sensitivity(&in.sig[static_cast<std::size_t>(s)]->value_changed_event());
      sc_core::sc_spawn([&in, p] { in.method_body(p); }, name.c_str(), &o);
    } else {
      sc_core::sc_spawn([&in, p] { in.thread_body(p); }, name.c_str(), &o);
    }
  }
  try {
    sc_core::sc_start(sc_time(static_cast<double>(prog.end_ns), SC_NS));  // SC_RUN_TO_TIME
  } catch (const std::exception& e) {
    in.tr.error = e.what();
  }
  in.tr.end_ns = now_ns();
  in.tr.end_delta = sc_core::sc_delta_count();
  for (std::size_t i = 0; i < prog.procs.size(); ++i)
    if (!prog.procs[i].method && !in.done[i]) in.tr.waiting.push_back(static_cast<int>(i));
  in.tr.deadlock = !sc_core::sc_pending_activity() && !in.tr.waiting.empty();
  return in.tr;
}

}  // namespace kdiff
