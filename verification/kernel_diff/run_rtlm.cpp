// The differential test's interpreter on tlm/: each Proc of a Program becomes a coroutine
// thread or a callback method of one tlm::Simulation, and logs what run_systemc.cpp logs.
#include "verification/kernel_diff/run.hpp"

#include <memory>
#include <optional>

#include "tlm/quantum.hpp"
#include "tlm/signal.hpp"
#include "tlm/simulation.hpp"

namespace kdiff {
namespace {
using tlm::Time;

std::uint64_t ns(Time t) { return t.value() / Time::ns(1).value(); }

struct Interp {
  explicit Interp(const Program& p) : prog(p) {
    for (int e = 0; e < p.events; ++e) ev.push_back(std::make_unique<tlm::Event>(sim, "e" + std::to_string(e)));
    for (int s = 0; s < p.signals; ++s)
      sig.push_back(std::make_unique<tlm::Signal<int>>(sim, "s" + std::to_string(s), 0));
    done.assign(p.procs.size(), false);
    activation.assign(p.procs.size(), 0);
  }
  const Program& prog;
  tlm::Simulation sim{"kernel_diff"};
  std::vector<std::unique_ptr<tlm::Event>> ev;
  std::vector<std::unique_ptr<tlm::Signal<int>>> sig;
  std::vector<bool> done;
  std::vector<std::size_t> activation;
  Trace tr;

  void log(int p, std::string what) { tr.records.push_back({ns(sim.now()), sim.delta_count(), p, std::move(what)}); }
  void touch(int e, int p, Touch k) { tr.touches.push_back({ns(sim.now()), sim.delta_count(), e, p, k}); }
  tlm::Event& event_of(const Op& op) { return op.on_signal ? sig[static_cast<std::size_t>(op.target)]->value_changed() : *ev[static_cast<std::size_t>(op.target)]; }

  // The operations threads and methods share; false for the others.
  bool shared(int p, const std::string& tag, const Op& op) {
    // The event of a notification or cancel (for a write or read, target is a signal).
    auto e = [&] { return ev[static_cast<std::size_t>(op.target)].get(); };
    switch (op.kind) {
      case OpKind::NotifyNow: touch(op.target, p, Touch::Now); e()->notify(); return true;
      case OpKind::NotifyDelta: touch(op.target, p, Touch::Delta); e()->notify(Time::zero()); return true;
      case OpKind::NotifyAt: touch(op.target, p, Touch::At); e()->notify(Time::ns(op.t)); return true;
      case OpKind::Cancel: touch(op.target, p, Touch::Cancel); e()->cancel(); return true;
      case OpKind::Write: sig[static_cast<std::size_t>(op.target)]->write(op.value); return true;
      case OpKind::Read:
        log(p, tag + " = " + std::to_string(sig[static_cast<std::size_t>(op.target)]->read()));
        return true;
      default: return false;
    }
  }
};

tlm::Co<void> thread_body(Interp& in, int p) {
  const Proc& pr = in.prog.procs[static_cast<std::size_t>(p)];
  std::optional<tlm::QuantumKeeper> qk;
  if (pr.keeper) qk.emplace(in.sim, Time::ns(in.prog.quantum_ns));
  in.log(p, "start");
  for (std::size_t i = 0; i < pr.script.size(); ++i) {
    const Op& op = pr.script[i];
    const std::string tag = std::to_string(i) + ": " + describe(op);
    in.log(p, tag);
    if (in.shared(p, tag, op)) continue;
    switch (op.kind) {
      case OpKind::WaitTime: co_await tlm::wait(Time::ns(op.t)); break;
      case OpKind::WaitDelta: co_await tlm::wait(Time::zero()); break;
      case OpKind::WaitEvent:
        if (!op.on_signal) in.touch(op.target, p, Touch::Wait);
        co_await in.event_of(op);
        break;
      case OpKind::WaitAny:
      case OpKind::WaitAll: {
        std::vector<tlm::Event*> v;
        for (int e : op.events) {
          in.touch(e, p, Touch::Wait);
          v.push_back(in.ev[static_cast<std::size_t>(e)].get());
        }
        if (op.kind == OpKind::WaitAny)
          co_await tlm::any_of(v);
        else
          co_await tlm::all_of(v);
        break;
      }
      case OpKind::QkInc: qk->inc(Time::ns(op.t)); continue;
      case OpKind::QkSync: co_await qk->sync(); break;
      case OpKind::QkMaybeSync: co_await qk->maybe_sync(); break;
      case OpKind::QkLog:
        in.log(p, tag + ": local " + std::to_string(ns(qk->local_time())) + " ns, current " +
                      std::to_string(ns(qk->current_time())) + " ns, need_sync " + (qk->need_sync() ? "1" : "0"));
        continue;
      default: continue;
    }
    in.log(p, std::to_string(i) + ": resumed");
  }
  in.log(p, "end");
  in.done[static_cast<std::size_t>(p)] = true;
}

void method_body(Interp& in, int p) {
  const Proc& pr = in.prog.procs[static_cast<std::size_t>(p)];
  const std::size_t k = in.activation[static_cast<std::size_t>(p)]++;
  in.log(p, "run " + std::to_string(k));
  for (int e : pr.static_events) in.touch(e, p, Touch::Static);
  if (k >= pr.activations.size()) return;
  for (std::size_t i = 0; i < pr.activations[k].size(); ++i) {
    const Op& op = pr.activations[k][i];
    const std::string tag = std::to_string(k) + "." + std::to_string(i) + ": " + describe(op);
    in.log(p, tag);
    if (in.shared(p, tag, op)) continue;
    if (op.kind == OpKind::NextEvent) {
      if (!op.on_signal) in.touch(op.target, p, Touch::Wait);
      in.sim.next_trigger(in.event_of(op));
    } else if (op.kind == OpKind::NextTime) {
      in.sim.next_trigger(Time::ns(op.t));
    }
  }
}
}  // namespace

Trace run_on_rtlm(const Program& prog) {
  Interp in(prog);
  for (std::size_t i = 0; i < prog.procs.size(); ++i) {
    const Proc& pr = prog.procs[i];
    const int p = static_cast<int>(i);
    const std::string name = "p" + std::to_string(i);
    if (!pr.method) {
      in.sim.spawn(name, [&in, p]() -> tlm::Co<void> { return thread_body(in, p); });
      continue;
    }
    tlm::Process& proc = in.sim.method(name, [&in, p] { method_body(in, p); }, {}, pr.dont_initialize);
    for (int e : pr.static_events) in.ev[static_cast<std::size_t>(e)]->add_static(&proc);
    for (int s : pr.static_signals) in.sig[static_cast<std::size_t>(s)]->value_changed().add_static(&proc);
  }
  try {
    in.sim.run(Time::ns(prog.end_ns));
  } catch (const tlm::DeadlockError&) {
    in.tr.deadlock = true;
  } catch (const std::exception& e) {
    in.tr.error = e.what();
  }
  in.tr.end_ns = ns(in.sim.now());
  in.tr.end_delta = in.sim.delta_count();
  for (std::size_t i = 0; i < prog.procs.size(); ++i)
    if (!prog.procs[i].method && !in.done[i]) in.tr.waiting.push_back(static_cast<int>(i));
  return in.tr;
}

}  // namespace kdiff
