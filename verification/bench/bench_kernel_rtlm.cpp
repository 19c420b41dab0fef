// Kernel benchmark, RenderTLM side: `bench_kernel_rtlm WORKLOAD [COUNT]` runs one workload
// and prints one JSON line. bench_kernel_systemc.cpp runs the same workloads on SystemC;
// scripts/bench-kernel runs both and compares. Every workload goes through the ordinary
// kernel paths (Event notification and its cancellation bookkeeping, delta cycles, the timed
// queue, coroutine threads, lambda methods, sockets, QuantumKeeper): nothing here is
// a fast path. Each workload checks the work it did, so a broken kernel cannot look fast.
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <memory>
#include <string>
#include <time.h>
#include <vector>

#include "tlm/coro.hpp"
#include "tlm/payload.hpp"
#include "tlm/quantum.hpp"
#include "tlm/simulation.hpp"
#include "tlm/socket.hpp"
#include "tlm/time.hpp"

namespace {

using tlm::Co;
using tlm::Event;
using tlm::Simulation;
using tlm::Time;

struct Result {
  std::uint64_t count = 0;     // the unit of work the rate is given in
  double seconds = 0;          // CPU time of Simulation::run only
  double wall_seconds = 0;     // its wall time (includes time lost to other processes)
  std::uint64_t sim_time_ps = 0;  // simulated time at the end (a cross-check between kernels)
};

[[noreturn]] void fail(const std::string& what) {
  std::fprintf(stderr, "bench_kernel_rtlm: %s\n", what.c_str());
  std::exit(1);
}

double cpu_now() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

// Runs f; CPU and wall seconds into r. The rate uses CPU time: on a shared machine it does
// not count the time the process waited for a core.
template <class F>
void timed_run(Result& r, F&& f) {
  double c0 = cpu_now();
  auto t0 = std::chrono::steady_clock::now();
  f();
  auto t1 = std::chrono::steady_clock::now();
  r.seconds = cpu_now() - c0;
  r.wall_seconds = std::chrono::duration<double>(t1 - t0).count();
}

std::uint64_t ps_of(Time t) { return t.value() / 1000; }

// 1. Two threads handing control back and forth with delta notifications. Unit: context
// switches (thread resumptions).
Result pingpong(std::uint64_t n) {
  Simulation sim("pingpong");
  Event ping(sim, "ping"), pong(sim, "pong");
  std::uint64_t switches = 0;
  sim.spawn("a", [&]() -> Co<void> {
    for (;;) {
      if (++switches == n) sim.stop();
      pong.notify(Time::zero());
      co_await ping;
    }
  });
  sim.spawn("b", [&]() -> Co<void> {
    for (;;) {
      co_await pong;
      if (++switches == n) sim.stop();
      ping.notify(Time::zero());
    }
  });
  Result r;
  timed_run(r, [&] { sim.run(); });
  r.count = switches;
  r.sim_time_ps = ps_of(sim.now());
  if (switches != n || sim.now() != Time::zero())
    fail("pingpong: " + std::to_string(switches) + " switches at " + sim.now().str());
  return r;
}

// 2./3. A ring of 64 method processes, each statically sensitive to its own event and
// notifying the next node's event 1 ns later. `tokens` nodes run at initialisation (the
// others are dont_initialize), which puts that many tokens in flight. Unit: method
// activations (= event triggers, plus the `tokens` initial runs).
Result ring(std::uint64_t n, unsigned tokens) {
  constexpr unsigned kNodes = 64;
  Simulation sim("ring");
  std::vector<std::unique_ptr<Event>> ev;
  for (unsigned i = 0; i < kNodes; ++i) ev.push_back(std::make_unique<Event>(sim, "ev" + std::to_string(i)));
  std::uint64_t activations = 0;
  for (unsigned i = 0; i < kNodes; ++i) {
    Event* next = ev[(i + 1) % kNodes].get();
    sim.method(
        "node" + std::to_string(i),
        [&sim, &activations, next, n] {
          if (++activations == n) sim.stop();
          next->notify(Time::ns(1));
        },
        {ev[i].get()}, /*dont_initialize=*/i >= tokens);
  }
  Result r;
  timed_run(r, [&] { sim.run(); });
  r.count = activations;
  r.sim_time_ps = ps_of(sim.now());
  // Every nanosecond from 0 on, each token makes one activation.
  std::uint64_t ns = sim.now().value() / Time::ns(1).value();
  if (activations < n || activations != tokens * (ns + 1))
    fail("ring: " + std::to_string(activations) + " activations for " + std::to_string(tokens) +
         " tokens at " + sim.now().str());
  return r;
}

// A memory target: bounds check, memcpy, 10 ns per access.
class Memory final : public tlm::FwTransport {
 public:
  explicit Memory(std::size_t size) : mem_(size), socket_("mem.t", *this) {}
  tlm::TargetSocket& socket() { return socket_; }
  void b_transport(tlm::Payload& p, Time& delay) override {
    if (p.address() + p.length() > mem_.size()) {
      p.set_response(tlm::Response::AddressError);
      return;
    }
    if (p.is_write())
      std::memcpy(mem_.data() + p.address(), p.data(), p.length());
    else if (p.is_read())
      std::memcpy(p.data(), mem_.data() + p.address(), p.length());
    p.set_response(tlm::Response::Ok);
    delay += Time::ns(10);
  }

 private:
  std::vector<std::uint8_t> mem_;
  tlm::TargetSocket socket_;
};

constexpr std::size_t kMemBytes = 64 * 1024;
constexpr std::uint32_t kWordBytes = 8;

// Transaction i: even i writes word w = i/2 at address (w * 8) mod size; odd i reads it back
// and checks it.
struct Traffic {
  std::uint64_t wdata = 0, rdata = 0;
  void setup(tlm::Payload& p, std::uint64_t i) {
    std::uint64_t w = i / 2;
    std::uint64_t addr = (w * kWordBytes) % kMemBytes;
    if (i % 2 == 0) {
      wdata = w * 0x9e3779b97f4a7c15ULL;
      p.setup(tlm::Command::Write, addr, reinterpret_cast<std::uint8_t*>(&wdata), kWordBytes);
    } else {
      rdata = 0;
      p.setup(tlm::Command::Read, addr, reinterpret_cast<std::uint8_t*>(&rdata), kWordBytes);
    }
  }
  void check(const tlm::Payload& p, std::uint64_t i) const {
    if (!p.ok()) fail("tlm: transaction " + std::to_string(i) + " failed");
    if (i % 2 == 1 && rdata != wdata) fail("tlm: read back the wrong data at transaction " + std::to_string(i));
  }
};

// 4. Blocking transport through sockets, waiting the annotated delay after every call.
// Unit: transactions.
Result tlm_lt(std::uint64_t n) {
  Simulation sim("tlm");
  Memory mem(kMemBytes);
  tlm::InitiatorSocket init("cpu.i");
  init.bind(mem.socket());
  std::uint64_t done = 0;
  sim.spawn("cpu", [&]() -> Co<void> {
    tlm::Payload p;
    Traffic tr;
    for (std::uint64_t i = 0; i < n; ++i) {
      tr.setup(p, i);
      Time delay = Time::zero();
      init.b_transport(p, delay);
      tr.check(p, i);
      co_await tlm::wait(delay);
      ++done;
    }
  });
  Result r;
  timed_run(r, [&] { sim.run(); });
  r.count = done;
  r.sim_time_ps = ps_of(sim.now());
  if (done != n || sim.now() != Time::ns(10) * n) fail("tlm: " + std::to_string(done) + " at " + sim.now().str());
  return r;
}

// 5. The same traffic, temporally decoupled with a 1 us quantum. Unit: transactions.
Result tlm_quantum(std::uint64_t n) {
  Simulation sim("tlm_quantum");
  Memory mem(kMemBytes);
  tlm::InitiatorSocket init("cpu.i");
  init.bind(mem.socket());
  tlm::QuantumKeeper qk(sim, Time::us(1));
  std::uint64_t done = 0;
  sim.spawn("cpu", [&]() -> Co<void> {
    tlm::Payload p;
    Traffic tr;
    for (std::uint64_t i = 0; i < n; ++i) {
      tr.setup(p, i);
      Time delay = qk.local_time();
      init.b_transport(p, delay);
      tr.check(p, i);
      qk.set_local_time(delay);
      if (qk.need_sync()) co_await qk.sync();
      ++done;
    }
    co_await qk.sync();
  });
  Result r;
  timed_run(r, [&] { sim.run(); });
  r.count = done;
  r.sim_time_ps = ps_of(sim.now());
  if (done != n || sim.now() != Time::ns(10) * n || qk.syncs() < n / 100)
    fail("tlm_quantum: " + std::to_string(done) + " at " + sim.now().str() + ", " + std::to_string(qk.syncs()) +
         " syncs");
  return r;
}

struct Workload {
  const char* name;
  std::uint64_t default_count;
  Result (*run)(std::uint64_t);
};

// Default counts = scripts/bench-kernel's (SystemC needs about 1 s for each here).
const Workload kWorkloads[] = {
    {"pingpong", 16'000'000, pingpong},
    {"ring1", 16'000'000, [](std::uint64_t n) { return ring(n, 1); }},
    {"ring64", 32'000'000, [](std::uint64_t n) { return ring(n, 64); }},
    {"tlm", 10'000'000, tlm_lt},
    {"tlm_quantum", 100'000'000, tlm_quantum},
};

void usage(std::FILE* to) {
  std::fprintf(to, "usage: bench_kernel_rtlm WORKLOAD [COUNT]\nworkloads (default count):\n");
  for (const auto& w : kWorkloads)
    std::fprintf(to, "  %-12s %llu\n", w.name, static_cast<unsigned long long>(w.default_count));
  std::fprintf(to, "prints {\"kernel\",\"workload\",\"count\",\"seconds\" (CPU),\"per_s\",\"wall_seconds\",\"sim_time_ps\"}\nas one JSON line\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || argc > 3 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    usage(argc < 2 || argc > 3 ? stderr : stdout);
    return argc < 2 || argc > 3 ? 2 : 0;
  }
  const Workload* w = nullptr;
  for (const auto& c : kWorkloads)
    if (std::strcmp(c.name, argv[1]) == 0) w = &c;
  if (!w) {
    std::fprintf(stderr, "bench_kernel_rtlm: unknown workload '%s'\n", argv[1]);
    usage(stderr);
    return 2;
  }
  std::uint64_t n = w->default_count;
  if (argc == 3) {
    char* end = nullptr;
    n = std::strtoull(argv[2], &end, 10);
    if (!end || *end || n == 0) {
      std::fprintf(stderr, "bench_kernel_rtlm: COUNT must be a positive integer, got '%s'\n", argv[2]);
      return 2;
    }
  }
  try {
    Result r = w->run(n);
    std::printf("{\"kernel\":\"rtlm\",\"workload\":\"%s\",\"count\":%llu,\"seconds\":%.6f,\"per_s\":%.1f,"
                "\"wall_seconds\":%.6f,\"sim_time_ps\":%llu}\n",
                w->name, static_cast<unsigned long long>(r.count), r.seconds,
                r.seconds > 0 ? static_cast<double>(r.count) / r.seconds : 0.0, r.wall_seconds,
                static_cast<unsigned long long>(r.sim_time_ps));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_kernel_rtlm: %s: %s\n", w->name, e.what());
    return 1;
  }
  return 0;
}
