// Transaction layer: payload, sockets, LT transport, quantum keeper, AT base protocol, DMI
// with invalidation, debug transport, router.
#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "tlm/at.hpp"
#include "tlm/peq.hpp"
#include "tlm/quantum.hpp"
#include "tlm/router.hpp"
#include "tlm/socket.hpp"

using namespace tlm;
using namespace tlm::literals;

namespace {
struct Tag : Extension {
  int id = 0;
};
struct Other : Extension {};

// A test memory: LT adds `lat`; AT serves one request at a time (END_REQ when accepted,
// BEGIN_RESP `lat` later); DMI on request; counts side effects for the debug test.
class TestMem final : public FwTransport {
 public:
  TestMem(Simulation& sim, std::size_t size, Time lat)
      : mem(size), lat_(lat), socket("mem.t", *this), sim_(sim),
        peq_(sim, "mem", [this](Payload& p, Phase ph) { on_peq(p, ph); }) {}
  void b_transport(Payload& p, Time& d) override {
    ++accesses;
    access(p);
    d += lat_;
  }
  Sync nb_transport_fw(Payload& p, Phase& ph, Time& d) override {
    if (ph == Phase::BeginReq) {
      ++accesses;
      if (busy_) {
        waiting_.push_back(&p);
        return Sync::Accepted;  // END_REQ later: back-pressure
      }
      start(p, d);
      ph = Phase::EndReq;
      return Sync::Updated;
    }
    if (ph == Phase::EndResp) {
      busy_ = false;
      if (!waiting_.empty()) {
        Payload* n = waiting_.front();
        waiting_.erase(waiting_.begin());
        Phase er = Phase::EndReq;
        Time z;
        socket.nb_transport_bw(*n, er, z);
        start(*n, z);
      }
    }
    return Sync::Completed;
  }
  bool get_direct_mem_ptr(Payload&, DmiData& d) override {
    d.ptr = mem.data();
    d.start = 0;
    d.end = mem.size() - 1;
    d.read = d.write = true;
    d.read_latency = d.write_latency = lat_;
    return true;
  }
  std::uint32_t transport_dbg(Payload& p) override {
    access(p);
    return p.length();
  }
  std::vector<std::uint8_t> mem;
  int accesses = 0;
  Time lat_;
  TargetSocket socket;

 private:
  void access(Payload& p) {
    if (p.address() + p.length() > mem.size()) {
      p.set_response(Response::AddressError);
      return;
    }
    for (std::uint32_t i = 0; i < p.length(); ++i) {
      if (!p.byte_enabled(i)) continue;
      if (p.is_read()) p.data()[i] = mem[p.address() + i];
      else mem[p.address() + i] = p.data()[i];
    }
    p.set_response(Response::Ok);
  }
  void start(Payload& p, Time d) {
    busy_ = true;
    access(p);
    peq_.notify(p, Phase::BeginResp, d + lat_);
  }
  void on_peq(Payload& p, Phase ph) {
    Time z;
    socket.nb_transport_bw(p, ph, z);
  }
  Simulation& sim_;
  bool busy_ = false;
  std::vector<Payload*> waiting_;
  PayloadEventQueue peq_;
};
}  // namespace

TEST(Payload, FieldsAndExtensions) {
  Payload p;
  std::uint8_t buf[8] = {};
  p.setup(Command::Write, 0x40, buf, 8);
  EXPECT_TRUE(p.is_write());
  EXPECT_EQ(p.response(), Response::Incomplete);
  Tag t;
  t.id = 7;
  EXPECT_EQ(p.get_extension<Tag>(), nullptr);
  p.set_extension(&t);
  EXPECT_EQ(p.get_extension<Tag>()->id, 7);
  EXPECT_EQ(p.get_extension<Other>(), nullptr);
  p.clear_extension<Tag>();
  EXPECT_EQ(p.get_extension<Tag>(), nullptr);
  std::uint8_t be[2] = {0xff, 0};
  p.set_byte_enables(be, 2);
  EXPECT_TRUE(p.byte_enabled(0));
  EXPECT_FALSE(p.byte_enabled(3));
  EXPECT_EQ(p.describe(), "write of 8 bytes at 0x40 (incomplete)");
}

TEST(Transport, BlockingWithDelayAndByteEnables) {
  Simulation sim;
  TestMem mem(sim, 256, 10_ns);
  InitiatorSocket init("cpu.i");
  init.bind(mem.socket);
  EXPECT_THROW(init.bind(mem.socket), std::logic_error);
  sim.spawn("cpu", [&]() -> Co<void> {
    std::uint8_t w[4] = {1, 2, 3, 4}, be[4] = {0xff, 0, 0xff, 0}, r[4] = {};
    Payload p;
    p.setup(Command::Write, 16, w, 4);
    p.set_byte_enables(be, 4);
    co_await init.transport(p);
    EXPECT_EQ(sim.now(), 10_ns);
    p.setup(Command::Read, 16, r, 4);
    co_await init.transport(p);
    EXPECT_TRUE(p.ok());
    EXPECT_EQ(r[0], 1);
    EXPECT_EQ(r[1], 0);
    EXPECT_EQ(r[2], 3);
    EXPECT_EQ(sim.now(), 20_ns);
  });
  sim.run();
  EXPECT_EQ(mem.accesses, 2);
}

TEST(Transport, UnboundSocketIsAnError) {
  InitiatorSocket s("lonely");
  Payload p;
  Time d;
  EXPECT_THROW(s.b_transport(p, d), std::logic_error);
}

TEST(QuantumKeeper, SyncRule) {
  Simulation sim;
  TestMem mem(sim, 64, 10_ns);
  InitiatorSocket init("cpu.i");
  init.bind(mem.socket);
  std::vector<Time> syncs;
  sim.spawn("cpu", [&]() -> Co<void> {
    co_await wait(35_ns);  // start off a boundary: the first quantum is shortened
    QuantumKeeper qk(sim, 100_ns);
    EXPECT_EQ(qk.next_sync_point(), 100_ns);
    std::uint8_t b = 0;
    Payload p;
    for (int i = 0; i < 30; ++i) {
      p.setup(Command::Read, 0, &b, 1);
      Time d = qk.local_time();
      init.b_transport(p, d);
      qk.set_local_time(d);
      EXPECT_EQ(sim.now() + qk.local_time(), 35_ns + Time::ns(10 * static_cast<Time::rep>(i + 1)));
      if (qk.need_sync()) {
        co_await qk.sync();
        syncs.push_back(sim.now());
        EXPECT_EQ(qk.local_time(), Time::zero());
      }
    }
    co_await qk.sync();
  });
  sim.run();
  // Boundaries at multiples of 100 ns: 35+70=105 >= 100, then 205, 305.
  EXPECT_EQ(syncs, (std::vector<Time>{105_ns, 205_ns, 305_ns}));
  EXPECT_EQ(sim.now(), 335_ns);
}

// Found by the differential test against tlm_utils::tlm_quantumkeeper (docs/kernel-diff.md).
// sync() with no local offset still waits, one delta cycle (tlm_quantumkeeper::sync is
// `wait(m_local_time)`); maybe_sync() that does not sync keeps the local offset (it used to
// reset it to zero, losing the time the initiator had run ahead).
TEST(QuantumKeeper, AsTlmQuantumKeeper) {
  Simulation sim;
  std::vector<std::string> log;
  sim.spawn("cpu", [&]() -> Co<void> {
    QuantumKeeper qk(sim, 10_ns);
    co_await qk.sync();
    log.push_back("sync0 " + sim.now().str() + "/d" + std::to_string(sim.delta_count()));
    qk.inc(3_ns);
    EXPECT_FALSE(qk.need_sync());
    co_await qk.maybe_sync();
    EXPECT_EQ(qk.local_time(), 3_ns);
    EXPECT_EQ(qk.current_time(), 3_ns);
    qk.inc(7_ns);  // 10 ns: the boundary
    EXPECT_TRUE(qk.need_sync());
    co_await qk.maybe_sync();
    log.push_back("maybe " + sim.now().str() + "/d" + std::to_string(sim.delta_count()));
    EXPECT_EQ(qk.local_time(), Time::zero());
    EXPECT_EQ(qk.next_sync_point(), 20_ns);
  });
  sim.run();
  EXPECT_EQ(log, (std::vector<std::string>{"sync0 0 s/d1", "maybe 10 ns/d2"}));
}

// sync_if_ahead() (ours, used by the Cell models): sync() when ahead, no yield when not.
TEST(QuantumKeeper, SyncIfAheadDoesNotYieldWithoutAnOffset) {
  Simulation sim;
  std::vector<std::string> log;
  sim.spawn("cpu", [&]() -> Co<void> {
    QuantumKeeper qk(sim, 10_ns);
    co_await qk.sync_if_ahead();
    log.push_back(sim.now().str() + "/d" + std::to_string(sim.delta_count()));
    qk.inc(4_ns);
    co_await qk.sync_if_ahead();
    log.push_back(sim.now().str() + "/d" + std::to_string(sim.delta_count()));
    EXPECT_EQ(qk.local_time(), Time::zero());
    EXPECT_EQ(qk.next_sync_point(), 10_ns);
  });
  sim.run();
  EXPECT_EQ(log, (std::vector<std::string>{"0 s/d0", "4 ns/d1"}));
}

TEST(Transport, ApproximatelyTimedBackPressure) {
  Simulation sim;
  TestMem mem(sim, 64, 10_ns);
  AtInitiator a(sim, "a"), b(sim, "b");
  Router bus(sim, "bus");
  a.socket().bind(bus.add_input());
  b.socket().bind(bus.add_input());
  bus.add_output(0x1000, 64).bind(mem.socket);
  std::vector<Time> done;
  auto user = [&](AtInitiator& at, std::uint64_t addr) -> Co<void> {
    std::uint8_t v = 9;
    Payload p;
    p.setup(Command::Write, addr, &v, 1);
    co_await at.transport(p);
    EXPECT_TRUE(p.ok());
    EXPECT_EQ(p.address(), addr);  // the initiator sees its own address again
    done.push_back(sim.now());
  };
  sim.spawn("ua", user(a, 0x1000));
  sim.spawn("ub", user(b, 0x1001));
  sim.run();
  // One request at a time: the second waits for the first's END_RESP.
  EXPECT_EQ(done, (std::vector<Time>{10_ns, 20_ns}));
  EXPECT_EQ(mem.mem[0], 9);
  EXPECT_EQ(mem.mem[1], 9);
  EXPECT_EQ(a.outstanding(), 0u);
}

TEST(Transport, DmiAndInvalidationThroughRouter) {
  Simulation sim;
  TestMem mem(sim, 256, 10_ns);
  Router bus(sim, "bus", 1_ns);
  InitiatorSocket init("cpu.i");
  init.bind(bus.add_input());
  bus.add_output(0x4000, 256, "ram").bind(mem.socket);
  Payload p;
  std::uint8_t b = 0;
  p.setup(Command::Read, 0x4010, &b, 1);
  DmiData d;
  ASSERT_TRUE(init.get_direct_mem_ptr(p, d));
  EXPECT_EQ(d.start, 0x4000u);
  EXPECT_EQ(d.end, 0x40ffu);
  EXPECT_EQ(d.read_latency, 11_ns);
  const DmiData* r = init.dmi().find(0x4080, 4, Command::Write);
  ASSERT_NE(r, nullptr);
  r->ptr[0x80] = 42;
  EXPECT_EQ(mem.mem[0x80], 42);
  // The target withdraws part of its region: the router translates, the cache drops it.
  mem.socket.invalidate_direct_mem_ptr(0x10, 0x20);
  EXPECT_EQ(init.dmi().find(0x4080, 4, Command::Read), nullptr);
  EXPECT_EQ(init.dmi().invalidations(), 1u);
}

TEST(Transport, DebugTransportHasNoTimingOrSideEffects) {
  Simulation sim;
  TestMem mem(sim, 64, 10_ns);
  Router bus(sim, "bus", 1_ns);
  InitiatorSocket init("dbg");
  init.bind(bus.add_input());
  bus.add_output(0, 64).bind(mem.socket);
  mem.mem[5] = 77;
  std::uint8_t v = 0;
  Payload p;
  p.setup(Command::Read, 5, &v, 1);
  EXPECT_EQ(init.transport_dbg(p), 1u);
  EXPECT_EQ(v, 77);
  EXPECT_EQ(mem.accesses, 0);
  EXPECT_EQ(bus.forwarded(0), 0u);
  EXPECT_EQ(sim.now(), Time::zero());
}

TEST(Router, DecodeErrorsAndOverlap) {
  Simulation sim;
  TestMem mem(sim, 64, 10_ns);
  Router bus(sim, "bus");
  InitiatorSocket init("cpu");
  init.bind(bus.add_input());
  bus.add_output(0x100, 64).bind(mem.socket);
  EXPECT_THROW(bus.add_output(0x120, 16), std::invalid_argument);
  Payload p;
  std::uint8_t v;
  p.setup(Command::Read, 0x13f, &v, 2);  // crosses the end of the range
  Time d;
  init.b_transport(p, d);
  EXPECT_EQ(p.response(), Response::AddressError);
  EXPECT_EQ(bus.decode_errors(), 1u);
}
