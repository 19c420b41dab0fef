// Unit bench of the MFC DMA engine (models/cell/mfc.hpp) alone: a local store, one memory
// region in the EA map, and a fake interconnect with a fixed latency and a serialising port.
// Every legal size/alignment moves exactly its bytes; every illegal one raises MfcFault naming
// the rule and moves nothing; lists gather and scatter; fence/barrier ordering is observed in the
// bus-transfer timing; tag waits, queue-full stalls, list stalls, the proxy queue; the three
// fidelity levels move identical bytes; two identical runs give identical stats and traces.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "models/cell/mfc.hpp"
#include "models/cell/spe.hpp"
#include "tlm/config.hpp"
#include "tlm/stats.hpp"

namespace {

using namespace tlm::literals;
using rtlm::Fidelity;
using rtlm::cell::AddressMap;
using rtlm::cell::BusTransfer;
using rtlm::cell::EaRegion;
using rtlm::cell::Endpoint;
using rtlm::cell::Interconnect;
using rtlm::cell::LocalStore;
using rtlm::cell::Mfc;
using rtlm::cell::MfcFault;
using rtlm::cell::MfcListElement;
using rtlm::cell::MfcOpcode;
using rtlm::cell::MfcRule;
using rtlm::cell::Ramp;
using tlm::Co;
using tlm::Time;

__extension__ typedef unsigned __int128 u128;

constexpr std::uint64_t kMemBase = 0x2'0000'0000ULL;  // EA high word 2: exercises EAH
constexpr std::uint32_t kMemSize = 256 * 1024;
constexpr std::uint64_t kMmioBase = 0x3'0000'0000ULL;

// Fixed latency after a port that moves `bandwidth` bytes/s one transfer at a time. Records
// every transfer with its start and end.
class FakeInterconnect final : public Interconnect {
 public:
  struct Rec {
    BusTransfer t;
    Time start, end;
  };
  FakeInterconnect(tlm::Simulation& sim, Time latency, std::uint64_t bandwidth)
      : sim_(sim), latency_(latency), bandwidth_(bandwidth) {}

  Time xfer(std::uint32_t bytes) const {
    return Time::ticks(static_cast<Time::rep>((static_cast<u128>(bytes) * Time::kTicksPerSecond +
                                               bandwidth_ - 1) / bandwidth_));
  }
  Co<void> transfer(const BusTransfer& t) override {
    const Time start = sim_.now();
    ++inflight;
    max_inflight = std::max(max_inflight, inflight);
    const Time begin = std::max(start, port_free_);
    port_free_ = begin + xfer(t.bytes);
    const Time end = port_free_ + latency_;
    co_await tlm::wait(end - start);
    --inflight;
    log.push_back({t, start, end});
  }
  Time lt_delay(const BusTransfer& t, Time now) override {
    const Time begin = std::max(now, port_free_);
    port_free_ = begin + xfer(t.bytes);
    lt_log.push_back({t, now, port_free_ + latency_});
    return port_free_ + latency_ - now;
  }

  std::vector<Rec> log, lt_log;
  int inflight = 0, max_inflight = 0;

 private:
  tlm::Simulation& sim_;
  Time latency_;
  std::uint64_t bandwidth_;
  Time port_free_;
};

// One MFC with its local store, memory and fake bus.
struct Bench {
  explicit Bench(Fidelity f, std::map<std::string, nlohmann::json> overrides = {}, Time latency = 100_ns,
                 std::uint64_t bandwidth = 25'600'000'000ULL, bool traces = false, std::string trace_stem = {})
      : ic(sim, latency, bandwidth), mem(kMemSize) {
    for (auto& [k, v] : overrides) cfg.set(k, v, "test");
    if (traces) {
      vcd = std::make_unique<tlm::trace::VcdWriter>(trace_stem + ".vcd");
      perfetto = std::make_unique<tlm::trace::PerfettoWriter>(trace_stem + ".json");
    }
    ctx = std::make_unique<rtlm::ModelContext>(rtlm::ModelContext{sim, params, stats, vcd.get(), perfetto.get(), {}});
    std::mt19937 rng(7);
    for (auto& b : mem) b = static_cast<std::uint8_t>(rng());
    for (std::uint32_t i = 0; i < ls.size(); ++i) ls.data()[i] = static_cast<std::uint8_t>(rng());
    map.add(EaRegion{"xdr0", kMemBase, kMemSize, mem.data(), Endpoint{0, Ramp::MIC}, false});
    map.add(EaRegion{"spe1.mmio", kMmioBase, 0x1000, nullptr, Endpoint{0, Ramp::SPE1}, true});
    mfc = std::make_unique<Mfc>(*ctx, "spe0.mfc", Mfc::declare(params, "cell.mfc"), f, clock, ls.span(), ic, map,
                                Endpoint{0, Ramp::SPE0}, "spe0");
  }
  ~Bench() {
    mfc.reset();  // models before the simulation
    if (vcd) vcd->close(sim.now());
    if (perfetto) perfetto->close();
  }
  template <class F>
  void run(F&& body) {
    sim.spawn("fw", std::forward<F>(body));
    sim.run();
  }
  std::uint8_t* at(std::uint64_t ea) { return mem.data() + (ea - kMemBase); }
  std::uint64_t counter(const std::string& path) const {
    const auto* s = dynamic_cast<const tlm::Counter*>(stats.find("spe0.mfc." + path));
    return s ? s->value() : ~0ULL;
  }

  tlm::Simulation sim;
  tlm::Config cfg;
  tlm::ParamRegistry params{cfg};
  tlm::StatGroup stats;
  std::unique_ptr<tlm::trace::VcdWriter> vcd;
  std::unique_ptr<tlm::trace::PerfettoWriter> perfetto;
  std::unique_ptr<rtlm::ModelContext> ctx;
  tlm::Clock clock{3'200'000'000ULL, "core"};
  FakeInterconnect ic;
  std::vector<std::uint8_t> mem;
  LocalStore ls{"spe0"};
  AddressMap map;
  std::unique_ptr<Mfc> mfc;
};

const Fidelity kLevels[] = {Fidelity::Functional, Fidelity::Lt, Fidelity::At};

std::string out_path(const std::string& suffix) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::filesystem::path dir = std::filesystem::path(RTLM_BINARY_DIR) / "test_output" / "cell_mfc";
  std::filesystem::create_directories(dir);
  return (dir / (std::string(info->test_suite_name()) + "." + info->name() + suffix)).string();
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Case {
  std::uint32_t lsa;
  std::uint64_t ea;
  std::uint32_t size;
};

// Every legal size (1, 2, 4, 8 and a spread of multiples of 16 up to 16384) at every legal
// alignment class: small sizes at each naturally aligned offset in a quadword, larger ones at
// offsets 0, 16, 48, 112, 192 relative to a 128-byte line and three LS offsets.
std::vector<Case> legal_cases() {
  std::vector<Case> v;
  for (std::uint32_t s : {1u, 2u, 4u, 8u})
    for (std::uint32_t off = 0; off < 16; off += s) {
      v.push_back({0x0100u + off, kMemBase + 0x3000 + off, s});
      v.push_back({0x2A70u + off, kMemBase + 0x10F80 + off, s});
    }
  for (std::uint32_t s : {16u, 32u, 48u, 64u, 80u, 112u, 128u, 144u, 240u, 256u, 272u, 1024u, 1040u, 4096u, 8192u,
                          16368u, 16384u})
    for (std::uint64_t eoff : {0u, 16u, 48u, 112u, 192u})
      for (std::uint32_t loff : {0u, 16u, 80u}) v.push_back({0x8000u + loff, kMemBase + 0x20000 + eoff, s});
  return v;
}

// ------------------------------------------------------------------ legal transfers

TEST(MfcDma, EveryLegalSizeAndAlignmentMovesExactlyItsBytes) {
  for (Fidelity f : kLevels) {
    SCOPED_TRACE(rtlm::to_string(f));
    Bench b(f);
    std::vector<std::uint8_t> want_mem = b.mem, want_ls(b.ls.data(), b.ls.data() + b.ls.size());
    std::mt19937 rng(11);
    int checked = 0;
    b.run([&]() -> Co<void> {
      for (const Case& c : legal_cases()) {
        for (bool get : {true, false}) {
          // Fresh source bytes so the copy is visible.
          for (std::uint32_t i = 0; i < c.size; ++i) {
            const auto v = static_cast<std::uint8_t>(rng());
            if (get) b.at(c.ea)[i] = want_mem[c.ea - kMemBase + i] = v;
            else b.ls.data()[c.lsa + i] = want_ls[c.lsa + i] = v;
          }
          if (get) std::memcpy(want_ls.data() + c.lsa, want_mem.data() + (c.ea - kMemBase), c.size);
          else std::memcpy(want_mem.data() + (c.ea - kMemBase), want_ls.data() + c.lsa, c.size);
          if (get) co_await b.mfc->get(c.lsa, c.ea, c.size, 5);
          else co_await b.mfc->put(c.lsa, c.ea, c.size, 5);
          co_await b.mfc->wait_tags(1u << 5, true);
          const bool mem_ok = b.mem == want_mem;
          const bool ls_ok = std::memcmp(b.ls.data(), want_ls.data(), want_ls.size()) == 0;
          EXPECT_TRUE(mem_ok && ls_ok) << (get ? "get" : "put") << " lsa=0x" << std::hex << c.lsa << " ea=0x" << c.ea
                                       << std::dec << " size=" << c.size;
          ++checked;
        }
      }
    });
    EXPECT_EQ(checked, static_cast<int>(2 * legal_cases().size()));
    EXPECT_EQ(b.counter("commands.get") + b.counter("commands.put"), 2 * legal_cases().size());
    EXPECT_EQ(b.mfc->tag_status(), 0xFFFF'FFFFu);
  }
}

// ------------------------------------------------------------------ illegal transfers

struct Bad {
  MfcOpcode op;
  std::uint32_t lsa;
  std::uint64_t ea;
  std::uint32_t size;
  std::uint32_t tag;
  MfcRule rule;
};

TEST(MfcDma, EveryIllegalCommandRaisesTheFaultAndMovesNothing) {
  const std::vector<Bad> cases = {
      {MfcOpcode::Get, 0x100, kMemBase + 0x100, 3, 0, MfcRule::Size},
      {MfcOpcode::Put, 0x100, kMemBase + 0x100, 5, 0, MfcRule::Size},
      {MfcOpcode::Get, 0x100, kMemBase + 0x100, 12, 0, MfcRule::Size},
      {MfcOpcode::Get, 0x100, kMemBase + 0x100, 24, 0, MfcRule::Size},
      {MfcOpcode::Put, 0x100, kMemBase + 0x100, 16400, 0, MfcRule::Size},
      {MfcOpcode::Get, 0x100, kMemBase + 0x100, 32768, 0, MfcRule::Size},
      {MfcOpcode::Get, 0x101, kMemBase + 0x101, 2, 0, MfcRule::NaturalAlignment},
      {MfcOpcode::Put, 0x102, kMemBase + 0x102, 4, 0, MfcRule::NaturalAlignment},
      {MfcOpcode::GetF, 0x104, kMemBase + 0x104, 8, 0, MfcRule::NaturalAlignment},
      {MfcOpcode::Get, 0x104, kMemBase + 0x108, 4, 0, MfcRule::LowBitsMismatch},
      {MfcOpcode::PutB, 0x101, kMemBase + 0x100, 1, 0, MfcRule::LowBitsMismatch},
      {MfcOpcode::Get, 0x108, kMemBase + 0x108, 32, 0, MfcRule::QuadwordAlignment},
      {MfcOpcode::Put, 0x100, kMemBase + 0x108, 16, 0, MfcRule::QuadwordAlignment},
      {MfcOpcode::Get, 0x104, kMemBase + 0x100, 128, 0, MfcRule::QuadwordAlignment},
      {MfcOpcode::Get, 0x3FFF0, kMemBase + 0x100, 32, 0, MfcRule::LsRange},
      {MfcOpcode::Put, 0x40000, kMemBase + 0x100, 16, 0, MfcRule::LsRange},
      {MfcOpcode::Get, 0x100, 0x9'0000'0000ULL, 16, 0, MfcRule::EaUnmapped},
      {MfcOpcode::Put, 0x100, kMemBase + kMemSize - 16, 32, 0, MfcRule::EaUnmapped},
      {MfcOpcode::Put, 0x100, kMmioBase, 4, 0, MfcRule::EaNotMemory},
      {MfcOpcode::Get, 0x100, kMemBase + 0x100, 16, 32, MfcRule::TagRange},
      {MfcOpcode::Sync, 0, 0, 0, 40, MfcRule::TagRange},
  };
  for (Fidelity f : kLevels) {
    SCOPED_TRACE(rtlm::to_string(f));
    Bench b(f);
    const std::vector<std::uint8_t> mem0 = b.mem, ls0(b.ls.data(), b.ls.data() + b.ls.size());
    int raised = 0;
    b.run([&]() -> Co<void> {
      for (const Bad& c : cases) {
        bool thrown = false;
        try {
          co_await b.mfc->command(c.op, c.lsa, c.ea, c.size, c.tag);
        } catch (const MfcFault& e) {
          thrown = true;
          EXPECT_EQ(e.rule(), c.rule) << e.what();
          const std::string msg = e.what();
          EXPECT_NE(msg.find("spe0.mfc"), std::string::npos) << msg;
          EXPECT_NE(msg.find(rtlm::cell::to_string(c.op)), std::string::npos) << msg;
          EXPECT_NE(msg.find(std::string("'") + rtlm::cell::to_string(c.rule) + "'"), std::string::npos) << msg;
          EXPECT_NE(msg.find(rtlm::cell::describe(c.rule)), std::string::npos) << msg;
          EXPECT_NE(msg.find(fmt::format("lsa=0x{:05x}", c.lsa)), std::string::npos) << msg;
          EXPECT_NE(msg.find(fmt::format("ea=0x{:x}", c.ea)), std::string::npos) << msg;
          EXPECT_NE(msg.find(fmt::format("size={}", c.size)), std::string::npos) << msg;
          EXPECT_EQ(e.info().lsa, c.lsa);
          EXPECT_EQ(e.info().ea, c.ea);
          EXPECT_EQ(e.info().size, c.size);
        }
        EXPECT_TRUE(thrown) << rtlm::cell::to_string(c.op) << " size " << c.size << " should break "
                            << rtlm::cell::to_string(c.rule);
        raised += thrown;
        EXPECT_EQ(b.mfc->queue_depth(rtlm::cell::MfcQueue::Spu), 0u);
      }
      co_await b.mfc->wait_tags(0xFFFF'FFFFu, true);
    });
    EXPECT_EQ(raised, static_cast<int>(cases.size()));
    EXPECT_TRUE(b.mem == mem0);
    EXPECT_EQ(std::memcmp(b.ls.data(), ls0.data(), ls0.size()), 0);
    EXPECT_EQ(b.counter("commands.get") + b.counter("commands.put") + b.counter("commands.ordering"), 0u);
    EXPECT_EQ(b.counter("bytes.get") + b.counter("bytes.put"), 0u);
    EXPECT_TRUE(b.ic.log.empty() && b.ic.lt_log.empty());
  }
}

TEST(MfcDma, AnIllegalCommandStopsTheRunWhenTheFirmwareDoesNotCatchIt) {
  Bench b(Fidelity::At);
  b.sim.spawn("fw", [&]() -> Co<void> { co_await b.mfc->get(0x100, kMemBase + 0x104, 16, 1); });
  try {
    b.sim.run();
    ADD_FAILURE() << "no fault";
  } catch (const MfcFault& e) {
    EXPECT_EQ(e.rule(), MfcRule::QuadwordAlignment);
  }
}

// ------------------------------------------------------------------ lists

// Writes `els` as a list at `list_lsa`.
void write_list(LocalStore& ls, std::uint32_t list_lsa, const std::vector<MfcListElement>& els) {
  std::memcpy(ls.data() + list_lsa, els.data(), els.size() * sizeof(MfcListElement));
}

// The LS address of each element: (previous + max(previous size, 16)) & ~15, plus EA low bits.
std::vector<std::uint32_t> element_lsas(std::uint32_t lsa, const std::vector<MfcListElement>& els) {
  std::vector<std::uint32_t> out;
  std::uint32_t base = lsa & ~15u;
  for (const auto& e : els) {
    out.push_back(base | (e.eal & 15u));
    if (e.size()) base = (base + std::max<std::uint32_t>(e.size(), 16)) & ~15u;
  }
  return out;
}

TEST(MfcList, GatherAndScatterManyElementsOfEverySize) {
  const std::uint32_t sizes[] = {16, 4, 128, 8, 48, 1, 4096, 2, 256, 16384, 32, 0, 1024, 112};
  for (Fidelity f : kLevels) {
    SCOPED_TRACE(rtlm::to_string(f));
    Bench b(f);
    // 300 elements scattered over the first 128 KB of memory, gathered into LS at 0x4000.
    std::vector<MfcListElement> els;
    std::uint64_t cursor = 0x40;
    std::uint32_t ls_need = 0;
    for (int i = 0; ls_need < 0x30000 && i < 300; ++i) {
      const std::uint32_t s = sizes[static_cast<std::size_t>(i) % std::size(sizes)];
      const std::uint32_t align = s == 0 ? 16 : std::min<std::uint32_t>(s, 16);
      cursor = (cursor + 48 + align - 1) / align * align;
      if (s < 16 && s != 0) cursor += s * (static_cast<std::uint64_t>(i) % (16 / s));
      if (cursor + s > 0x20000) break;
      els.push_back(MfcListElement::make(s, static_cast<std::uint32_t>(kMemBase + cursor)));
      cursor += s;
      ls_need += std::max<std::uint32_t>(s, 16);
    }
    ASSERT_GE(els.size(), 20u);
    const std::uint32_t list_lsa = 0x100, data_lsa = 0x4000;
    write_list(b.ls, list_lsa, els);
    const auto lsas = element_lsas(data_lsa, els);
    const std::uint32_t list_bytes = static_cast<std::uint32_t>(els.size() * 8);
    // Scatter targets: the same layout shifted to the upper 128 KB.
    std::vector<MfcListElement> out = els;
    for (auto& e : out) e.eal += 0x20000;
    write_list(b.ls, 0x2000, out);
    const std::vector<std::uint8_t> mem0 = b.mem;
    b.run([&]() -> Co<void> {
      co_await b.mfc->getl(data_lsa, kMemBase, list_lsa, list_bytes, 9);
      co_await b.mfc->wait_tags(1u << 9, true);
      for (std::size_t i = 0; i < els.size(); ++i)
        EXPECT_EQ(std::memcmp(b.ls.data() + lsas[i], mem0.data() + (els[i].eal - static_cast<std::uint32_t>(kMemBase)),
                              els[i].size()),
                  0)
            << "element " << i;
      co_await b.mfc->putl(data_lsa, kMemBase, 0x2000, list_bytes, 9);
      co_await b.mfc->wait_tags(1u << 9, true);
    });
    // Each scattered element equals its gathered source; nothing else in the upper half moved.
    std::vector<std::uint8_t> want = mem0;
    for (std::size_t i = 0; i < els.size(); ++i)
      std::memcpy(want.data() + (out[i].eal - static_cast<std::uint32_t>(kMemBase)),
                  mem0.data() + (els[i].eal - static_cast<std::uint32_t>(kMemBase)), els[i].size());
    EXPECT_TRUE(b.mem == want);
    EXPECT_EQ(b.counter("list_elements"), 2 * els.size());
    EXPECT_EQ(b.counter("commands.getl"), 1u);
    EXPECT_EQ(b.counter("commands.putl"), 1u);
  }
}

TEST(MfcList, TheLongestListOf2048ElementsRuns) {
  for (Fidelity f : kLevels) {
    SCOPED_TRACE(rtlm::to_string(f));
    Bench b(f);
    std::vector<MfcListElement> els;
    for (std::uint32_t i = 0; i < Mfc::kMaxListElements; ++i)
      els.push_back(MfcListElement::make(16, static_cast<std::uint32_t>(kMemBase) + 0x20000 + 0x30 * i % 0x18000 / 16 * 16));
    write_list(b.ls, 0x0, els);
    b.run([&]() -> Co<void> {
      co_await b.mfc->getl(0x8000, kMemBase, 0x0, 2048 * 8, 0);
      co_await b.mfc->wait_tags(1, true);
    });
    for (std::uint32_t i = 0; i < els.size(); ++i)
      ASSERT_EQ(std::memcmp(b.ls.data() + 0x8000 + 16 * i, b.at(kMemBase + (els[i].eal - static_cast<std::uint32_t>(kMemBase))), 16), 0)
          << i;
    EXPECT_EQ(b.counter("list_elements"), 2048u);
  }
}

TEST(MfcList, ListRulesAreCheckedForTheListAndEveryElementBeforeAnythingMoves) {
  struct ListCase {
    std::uint32_t list_lsa, list_bytes;
    std::vector<MfcListElement> els;
    MfcRule rule;
    int element;
  };
  const auto e16 = [](std::uint32_t off, std::uint32_t size = 16) {
    return MfcListElement::make(size, static_cast<std::uint32_t>(kMemBase) + off);
  };
  const std::vector<ListCase> cases = {
      {0x100, 0, {}, MfcRule::ListSize, -1},
      {0x100, 12, {e16(0), e16(16)}, MfcRule::ListSize, -1},
      {0x100, 2049 * 8, {}, MfcRule::ListSize, -1},
      {0x104, 16, {e16(0), e16(16)}, MfcRule::ListAlignment, -1},
      {0x3FFF8, 16, {}, MfcRule::LsRange, -1},
      {0x100, 32, {e16(0), e16(0x100), e16(0x200, 16400), e16(0x300)}, MfcRule::ListElementSize, 2},
      {0x100, 24, {e16(0), e16(0x108, 32), e16(0x200)}, MfcRule::QuadwordAlignment, 1},
      {0x100, 16, {e16(0), e16(0x200, 24)}, MfcRule::Size, 1},
      {0x100, 16, {e16(0), MfcListElement::make(16, 0xFFFF'FFF0u)}, MfcRule::EaUnmapped, 1},
  };
  for (Fidelity f : kLevels) {
    SCOPED_TRACE(rtlm::to_string(f));
    Bench b(f);
    for (const auto& c : cases)
      if (!c.els.empty()) write_list(b.ls, 0x100 + 0x400 * static_cast<std::uint32_t>(&c - cases.data()), c.els);
    const std::vector<std::uint8_t> mem0 = b.mem, ls0(b.ls.data(), b.ls.data() + b.ls.size());
    b.run([&]() -> Co<void> {
      for (std::size_t i = 0; i < cases.size(); ++i) {
        const auto& c = cases[i];
        const std::uint32_t list_lsa = c.els.empty() || c.rule == MfcRule::ListAlignment
                                           ? c.list_lsa
                                           : 0x100 + 0x400 * static_cast<std::uint32_t>(i);
        bool thrown = false;
        try {
          co_await b.mfc->getl(0x10000, kMemBase, list_lsa, c.list_bytes, 3);
        } catch (const MfcFault& e) {
          thrown = true;
          EXPECT_EQ(e.rule(), c.rule) << e.what();
          EXPECT_EQ(e.info().list_element, c.element) << e.what();
          if (c.element >= 0) {
            EXPECT_NE(std::string(e.what()).find(fmt::format("list element {} of", c.element)), std::string::npos)
                << e.what();
          }
        }
        EXPECT_TRUE(thrown) << "case " << i;
      }
      // Lists are SPU-only.
      bool thrown = false;
      try {
        b.mfc->try_proxy(MfcOpcode::GetL, 0x10000, kMemBase | 0x100, 16, 0);
      } catch (const MfcFault& e) {
        thrown = true;
        EXPECT_EQ(e.rule(), MfcRule::ListOnProxy);
        EXPECT_NE(std::string(e.what()).find("GETL (proxy)"), std::string::npos) << e.what();
      }
      EXPECT_TRUE(thrown);
    });
    EXPECT_TRUE(b.mem == mem0);
    EXPECT_EQ(std::memcmp(b.ls.data(), ls0.data(), ls0.size()), 0);
    EXPECT_EQ(b.counter("commands.getl"), 0u);
  }
}

TEST(MfcList, StallAndNotifyPausesTheListUntilAcknowledged) {
  for (Fidelity f : kLevels) {
    SCOPED_TRACE(rtlm::to_string(f));
    Bench b(f);
    const std::vector<MfcListElement> els = {
        MfcListElement::make(128, static_cast<std::uint32_t>(kMemBase) + 0x1000),
        MfcListElement::make(128, static_cast<std::uint32_t>(kMemBase) + 0x2000, true),
        MfcListElement::make(128, static_cast<std::uint32_t>(kMemBase) + 0x3000),
        MfcListElement::make(128, static_cast<std::uint32_t>(kMemBase) + 0x4000)};
    write_list(b.ls, 0x100, els);
    bool fenced_done_early = false;
    b.run([&]() -> Co<void> {
      co_await b.mfc->getl(0x1000, kMemBase, 0x100, 32, 4);
      // A fenced command of the same group waits for the whole list.
      co_await b.mfc->getf(0x8000, kMemBase + 0x5000, 16, 4);
      const std::uint32_t stalled = co_await b.mfc->wait_list_stall();
      EXPECT_EQ(stalled, 1u << 4);
      EXPECT_EQ(b.mfc->list_stall_status(), 0u);  // reading clears it
      EXPECT_EQ(std::memcmp(b.ls.data() + 0x1000, b.at(kMemBase + 0x1000), 128), 0);
      EXPECT_EQ(std::memcmp(b.ls.data() + 0x1080, b.at(kMemBase + 0x2000), 128), 0);
      EXPECT_NE(std::memcmp(b.ls.data() + 0x1100, b.at(kMemBase + 0x3000), 128), 0);
      EXPECT_NE(std::memcmp(b.ls.data() + 0x8000, b.at(kMemBase + 0x5000), 16), 0);
      EXPECT_EQ(b.mfc->tag_status() & (1u << 4), 0u);
      fenced_done_early = std::memcmp(b.ls.data() + 0x8000, b.at(kMemBase + 0x5000), 16) == 0;
      b.mfc->ack_list_stall(4);
      co_await b.mfc->wait_tags(1u << 4, true);
      EXPECT_EQ(std::memcmp(b.ls.data() + 0x1100, b.at(kMemBase + 0x3000), 128), 0);
      EXPECT_EQ(std::memcmp(b.ls.data() + 0x1180, b.at(kMemBase + 0x4000), 128), 0);
      EXPECT_EQ(std::memcmp(b.ls.data() + 0x8000, b.at(kMemBase + 0x5000), 16), 0);
    });
    EXPECT_FALSE(fenced_done_early);
    EXPECT_EQ(b.counter("list_stalls"), 1u);
  }
}

// ------------------------------------------------------------------ bus transfers

TEST(MfcAt, CommandsSplitIntoAlignedTransfersOfAtMost128BytesWithinTheOutstandingLimit) {
  Bench b(Fidelity::At, {{"cell.mfc.max_outstanding", 4}}, 200_ns, 100'000'000'000ULL);
  b.run([&]() -> Co<void> {
    co_await b.mfc->get(0x0, kMemBase + 0x40, 16384, 0);
    co_await b.mfc->put(0x8000, kMemBase + 0x10000, 8, 1);
    co_await b.mfc->wait_tags(3, true);
  });
  ASSERT_EQ(b.ic.log.size(), 130u);  // 64 + 127 * 128 + 64, then one 8-byte put
  std::vector<FakeInterconnect::Rec> get;
  for (const auto& r : b.ic.log)
    if (r.t.bytes != 8) get.push_back(r);
  std::sort(get.begin(), get.end(), [](const auto& x, const auto& y) { return x.t.ea < y.t.ea; });
  std::uint64_t ea = kMemBase + 0x40, total = 0;
  for (const auto& r : get) {
    EXPECT_EQ(r.t.ea, ea);
    EXPECT_LE(r.t.bytes, 128u);
    EXPECT_EQ(r.t.ea / 128, (r.t.ea + r.t.bytes - 1) / 128) << "crosses a 128-byte line";
    EXPECT_TRUE(r.t.src == (Endpoint{0, Ramp::MIC}));
    EXPECT_TRUE(r.t.dst == (Endpoint{0, Ramp::SPE0}));
    EXPECT_NE(r.t.trace_id, 0u);
    ea += r.t.bytes;
    total += r.t.bytes;
  }
  EXPECT_EQ(total, 16384u);
  EXPECT_EQ(get.front().t.bytes, 64u);
  EXPECT_EQ(get.back().t.bytes, 64u);
  EXPECT_EQ(b.ic.max_inflight, 4);
  EXPECT_EQ(b.counter("bus_transfers"), 130u);
  // Trace ids are unique per transfer.
  std::vector<std::uint64_t> ids;
  for (const auto& r : b.ic.log) ids.push_back(r.t.trace_id);
  std::sort(ids.begin(), ids.end());
  EXPECT_EQ(std::adjacent_find(ids.begin(), ids.end()), ids.end());
}

TEST(MfcLt, OneLtDelayPerCommandAndTheSameTransferCount) {
  Bench b(Fidelity::Lt, {}, 200_ns, 25'600'000'000ULL);
  Time done_small;
  b.run([&]() -> Co<void> {
    co_await b.mfc->get(0x0, kMemBase + 0x40, 16384, 0);
    co_await b.mfc->wait_tags(1, true);
    const Time t0 = b.sim.now();
    co_await b.mfc->get(0x8000, kMemBase + 0x8000, 1024, 1);
    co_await b.mfc->wait_tags(2, true);
    done_small = b.sim.now() - t0;
  });
  ASSERT_EQ(b.ic.lt_log.size(), 2u);
  EXPECT_EQ(b.ic.lt_log[0].t.bytes, 16384u);
  EXPECT_EQ(b.counter("bus_transfers"), 129u + 8u);
  // Eight pieces fit the outstanding window: issue (10 cycles) + setup (16 cycles) + the delay
  // (1024 B at 25.6 GB/s + 200 ns).
  EXPECT_EQ(done_small, b.clock.cycles(10) + b.clock.cycles(16) + b.ic.xfer(1024) + 200_ns);
}

TEST(MfcLt, TheOutstandingWindowKeepsLtWithinTenPercentOfAt) {
  // 16 KB gets, one and four in flight, latency-bound by the 16-transfer window.
  for (int inflight : {1, 4}) {
    std::vector<Time> ends;
    for (Fidelity f : {Fidelity::Lt, Fidelity::At}) {
      Bench b(f, {}, 200_ns, 25'600'000'000ULL);
      b.run([&]() -> Co<void> {
        for (std::uint32_t i = 0; i < 12; ++i) {
          if (i >= static_cast<std::uint32_t>(inflight)) co_await b.mfc->wait_tags(1u << (i - inflight), true);
          co_await b.mfc->get(0x4000 * (i % 8), kMemBase + 0x4000 * (i % 16), 16384, i);
        }
        co_await b.mfc->wait_tags(0xFFFF'FFFFu, true);
        ends.push_back(b.sim.now());
      });
    }
    const double lt = static_cast<double>(ends[0].value()), at = static_cast<double>(ends[1].value());
    EXPECT_NEAR(lt / at, 1.0, 0.10) << "in flight " << inflight << ": lt " << ends[0].str() << " at "
                                    << ends[1].str();
  }
}

TEST(MfcLt, AnIdleLatencyHintKeepsOthersQueueingOutOfTheWindow) {
  // The port is busy with other traffic for 10.24 us when the MFC starts eight 16 KB gets.
  // Their pieces hold window slots for the unloaded latency (20 ns + one piece's 5 ns): the
  // queueing is the interconnect's delay already. With the hint the gets follow the backlog
  // at the port's 25.6 GB/s. Without it the MFC estimates that latency from the first delay,
  // which the queueing inflates to microseconds, and its window then throttles it.
  std::vector<Time> ends;
  for (bool hint : {true, false}) {
    Bench b(Fidelity::Lt, {}, 20_ns, 25'600'000'000ULL);
    if (hint)
      b.mfc->set_idle_latency([&b](const BusTransfer& t, Time) { return b.ic.xfer(t.bytes) + 20_ns; });
    BusTransfer other{Endpoint{0, Ramp::MIC}, Endpoint{0, Ramp::SPE1}, 16384, kMemBase, 0};
    for (int k = 0; k < 16; ++k) b.ic.lt_delay(other, Time::zero());  // 16 x 640 ns of backlog
    b.run([&]() -> Co<void> {
      for (std::uint32_t i = 0; i < 8; ++i) co_await b.mfc->get(0x4000 * (i % 8), kMemBase + 0x4000 * i, 16384, i);
      co_await b.mfc->wait_tags(0xFF, true);
      ends.push_back(b.sim.now());
    });
  }
  const Time piece16k = Time::ticks(16384ULL * Time::kTicksPerSecond / 25'600'000'000ULL);  // 640 ns
  const Time expect = piece16k * 24 + 20_ns;
  EXPECT_NEAR(ends[0].to_ns(), expect.to_ns(), 0.01 * expect.to_ns()) << ends[0].str();
  EXPECT_GT(ends[1].to_ns(), 2 * ends[0].to_ns()) << ends[1].str();
}

// ------------------------------------------------------------------ ordering

// Start and end of the (single) bus transfer of the command at `ea`.
const FakeInterconnect::Rec& rec(const Bench& b, std::uint64_t ea) {
  for (const auto& r : b.ic.log)
    if (r.t.ea == ea) return r;
  throw std::runtime_error(fmt::format("no transfer at 0x{:x}", ea));
}
// First start and last end of all transfers of the command covering [ea, ea + bytes).
std::pair<Time, Time> span_of(const Bench& b, std::uint64_t ea, std::uint64_t bytes) {
  Time s = Time::max(), e;
  for (const auto& r : b.ic.log)
    if (r.t.ea >= ea && r.t.ea < ea + bytes) {
      s = std::min(s, r.start);
      e = std::max(e, r.end);
    }
  return {s, e};
}

TEST(MfcOrdering, FenceWaitsForEarlierCommandsOfItsTagGroupOnly) {
  Bench b(Fidelity::At, {}, 1000_ns, 1'000'000'000'000ULL);
  const std::uint64_t A = kMemBase + 0x1000, B = kMemBase + 0x2000, C = kMemBase + 0x3000, D = kMemBase + 0x4000,
                      E = kMemBase + 0x5000;
  b.run([&]() -> Co<void> {
    co_await b.mfc->get(0x1000, A, 128, 1);
    co_await b.mfc->get(0x2000, B, 128, 1);   // plain: overlaps A
    co_await b.mfc->getf(0x3000, C, 128, 1);  // fence: after A and B
    co_await b.mfc->get(0x4000, D, 128, 1);   // plain after a fence: may overtake it
    co_await b.mfc->getf(0x5000, E, 128, 2);  // fence in another group: not held back
    co_await b.mfc->wait_tags(6, true);
  });
  EXPECT_LT(rec(b, B).start, rec(b, A).end);
  EXPECT_GE(rec(b, C).start, std::max(rec(b, A).end, rec(b, B).end));
  EXPECT_LT(rec(b, D).start, rec(b, A).end);
  EXPECT_LT(rec(b, E).start, rec(b, A).end);
}

TEST(MfcOrdering, BarrierFormHoldsBackItselfAndLaterCommandsOfItsGroup) {
  Bench b(Fidelity::At, {}, 1000_ns, 1'000'000'000'000ULL);
  const std::uint64_t A = kMemBase + 0x1000, B = kMemBase + 0x2000, C = kMemBase + 0x3000, D = kMemBase + 0x4000;
  b.run([&]() -> Co<void> {
    co_await b.mfc->get(0x1000, A, 1024, 1);
    co_await b.mfc->getb(0x2000, B, 128, 1);  // barrier: after A
    co_await b.mfc->get(0x3000, C, 128, 1);   // after A too, but not after B
    co_await b.mfc->get(0x4000, D, 128, 3);   // another group: free
    co_await b.mfc->wait_tags(0xA, true);
  });
  const auto a = span_of(b, A, 1024);
  EXPECT_GE(rec(b, B).start, a.second);
  EXPECT_GE(rec(b, C).start, a.second);
  EXPECT_LT(rec(b, C).start, rec(b, B).end);
  EXPECT_LT(rec(b, D).start, a.second);
}

TEST(MfcOrdering, BarrierAndSyncCommandsOrderTheWholeQueue) {
  for (MfcOpcode op : {MfcOpcode::Barrier, MfcOpcode::Sync, MfcOpcode::Eieio}) {
    SCOPED_TRACE(rtlm::cell::to_string(op));
    Bench b(Fidelity::At, {}, 1000_ns, 1'000'000'000'000ULL);
    const std::uint64_t A = kMemBase + 0x1000, C = kMemBase + 0x3000;
    b.run([&]() -> Co<void> {
      co_await b.mfc->get(0x1000, A, 128, 1);
      co_await b.mfc->command(op, 0, 0, 0, 7);
      co_await b.mfc->get(0x3000, C, 128, 2);  // another group, still after A
      co_await b.mfc->wait_tags(0xFF, true);
    });
    EXPECT_GE(rec(b, C).start, rec(b, A).end);
    EXPECT_EQ(b.counter("commands.ordering"), 1u);
  }
}

TEST(MfcOrdering, LtComputesTheSameOrderingFromCompletionTimes) {
  // Completion of the second command: plain (overlapped with the first) vs fenced (after it).
  auto second_done = [](MfcOpcode second) {
    Bench b(Fidelity::Lt, {}, 1000_ns, 1'000'000'000'000ULL);
    Time t;
    b.run([&]() -> Co<void> {
      co_await b.mfc->get(0x1000, kMemBase + 0x1000, 128, 1);
      co_await b.mfc->command(second, 0x2000, kMemBase + 0x2000, 128, 1);
      co_await b.mfc->wait_tags(2, true);
      t = b.sim.now();
    });
    return t;
  };
  const Time plain = second_done(MfcOpcode::Get), fenced = second_done(MfcOpcode::GetF),
             barrier = second_done(MfcOpcode::GetB);
  EXPECT_LT(plain, 1200_ns);
  EXPECT_GE(fenced, 2000_ns);
  EXPECT_EQ(barrier, fenced);
}

// ------------------------------------------------------------------ tag waits

TEST(MfcTags, WaitAnyReturnsOnTheFirstGroupAndWaitAllOnTheLast) {
  for (Fidelity f : {Fidelity::Lt, Fidelity::At}) {
    SCOPED_TRACE(rtlm::to_string(f));
    Bench b(f, {}, 100_ns, 1'000'000'000ULL);  // 1 GB/s: 16 KB takes 16 us
    Time t_any, t_all, t_empty0, t_empty1;
    std::uint32_t any = 0, all = 0, empty = 0, none = 1;
    b.run([&]() -> Co<void> {
      co_await b.mfc->get(0x1000, kMemBase + 0x1000, 128, 1);
      co_await b.mfc->get(0x4000, kMemBase + 0x4000, 16384, 2);
      EXPECT_EQ(b.mfc->tag_status() & 6u, 0u);
      any = co_await b.mfc->wait_tags(6, false);
      t_any = b.sim.now();
      all = co_await b.mfc->wait_tags(6, true);
      t_all = b.sim.now();
      t_empty0 = b.sim.now();
      empty = co_await b.mfc->wait_tags(1u << 20, true);  // an unused group is complete
      none = co_await b.mfc->wait_tags(0, false);
      t_empty1 = b.sim.now();
    });
    EXPECT_EQ(any, 2u);
    EXPECT_EQ(all, 6u);
    EXPECT_EQ(empty, 1u << 20);
    EXPECT_EQ(none, 0u);
    EXPECT_LT(t_any, 1_us);
    EXPECT_GT(t_all, 16_us);
    EXPECT_EQ(t_empty0, t_empty1);
    EXPECT_EQ(b.counter("tag_waits.count"), 4u);
    EXPECT_EQ(b.counter("tag_waits.blocked"), 2u);
  }
}

// ------------------------------------------------------------------ queue full

TEST(MfcQueue, TheSeventeenthCommandWaitsForAFreeEntry) {
  for (Fidelity f : {Fidelity::Lt, Fidelity::At}) {
    SCOPED_TRACE(rtlm::to_string(f));
    Bench b(f, {}, 10_us, 1'000'000'000'000ULL);
    std::vector<Time> issued;
    std::uint32_t space_after_16 = 99;
    b.run([&]() -> Co<void> {
      for (std::uint32_t i = 0; i < 17; ++i) {
        co_await b.mfc->get(0x1000 + 0x100 * i, kMemBase + 0x1000 + 0x100 * i, 128, i % 4);
        issued.push_back(b.sim.now());
        if (i == 15) space_after_16 = b.mfc->queue_space();
      }
      co_await b.mfc->wait_tags(0xF, true);
    });
    ASSERT_EQ(issued.size(), 17u);
    EXPECT_EQ(space_after_16, 0u);
    const Time issue = b.clock.cycles(10);
    for (std::size_t i = 0; i < 16; ++i) EXPECT_EQ(issued[i], issue * (i + 1)) << i;
    EXPECT_GE(issued[16], 10_us);  // the first command's completion freed an entry
    EXPECT_EQ(b.counter("queue_full.stalls"), 1u);
  }
}

TEST(MfcQueue, TheProxyQueueHoldsEightCommands) {
  for (Fidelity f : {Fidelity::Lt, Fidelity::At}) {
    SCOPED_TRACE(rtlm::to_string(f));
    Bench b(f, {}, 10_us, 1'000'000'000'000ULL);
    int accepted = 0;
    bool ninth = true;
    std::uint32_t status = 0;
    b.run([&]() -> Co<void> {
      for (std::uint32_t i = 0; i < 8; ++i)
        accepted += b.mfc->try_proxy(MfcOpcode::Put, 0x100 * i, kMemBase + 0x100 * i, 64, 3);
      ninth = b.mfc->try_proxy(MfcOpcode::Put, 0x900, kMemBase + 0x900, 64, 3);
      EXPECT_EQ(b.mfc->proxy_tag_status() & 8u, 0u);
      EXPECT_EQ(b.mfc->tag_status(), 0xFFFF'FFFFu);  // SPU-side groups unaffected
      status = co_await b.mfc->wait_proxy_tags(8, true);
    });
    EXPECT_EQ(accepted, 8);
    EXPECT_FALSE(ninth);
    EXPECT_EQ(status, 8u);
    EXPECT_EQ(b.counter("proxy_full"), 1u);
    EXPECT_EQ(b.counter("commands.proxy"), 8u);
    for (std::uint32_t i = 0; i < 8; ++i) EXPECT_EQ(std::memcmp(b.at(kMemBase + 0x100 * i), b.ls.data() + 0x100 * i, 64), 0);
  }
}

// ------------------------------------------------------------------ levels agree

// A random program of legal commands (plain, fenced, barriered, lists, sync) in groups of 8
// touching disjoint LS and EA slices, each group closed by a tag wait, so the result is defined
// whatever the timing.
void random_program(Bench& b, unsigned seed) {
  b.run([&b, seed]() -> Co<void> {
    std::mt19937 rng(seed);
    const MfcOpcode gets[] = {MfcOpcode::Get, MfcOpcode::GetF, MfcOpcode::GetB};
    const MfcOpcode puts[] = {MfcOpcode::Put, MfcOpcode::PutF, MfcOpcode::PutB};
    for (int group = 0; group < 30; ++group) {
      for (std::uint32_t k = 0; k < 8; ++k) {
        const std::uint32_t ls_slice = 0x4000 * k, list_lsa = 0x20000 + 0x800 * k;
        const std::uint64_t ea_slice = kMemBase + 0x4000 * ((k + static_cast<std::uint32_t>(group)) % 16);
        const std::uint32_t tag = rng() % 32;
        const unsigned kind = rng() % 10;
        if (kind < 6) {
          const std::uint32_t size = (rng() % 2) ? 16 * (1 + rng() % 256) : (1u << (rng() % 4));
          const std::uint32_t off = size < 16 ? (rng() % (16 / size)) * size : 16 * (rng() % 64);
          // (Two statements: GCC 12 -O2 -fsanitize warns on the array-ternary in a coroutine.)
          const bool is_get = rng() % 2 != 0;
          const std::size_t form = rng() % 3;
          const MfcOpcode op = is_get ? gets[form] : puts[form];
          co_await b.mfc->command(op, ls_slice + off, ea_slice + off, size, tag);
        } else if (kind < 9) {
          std::vector<MfcListElement> els;
          std::uint32_t eoff = 0;
          for (int e = 0; e < 1 + static_cast<int>(rng() % 12); ++e) {
            const std::uint32_t size = 16 * (1 + rng() % 16);
            els.push_back(MfcListElement::make(size, static_cast<std::uint32_t>(ea_slice + eoff)));
            eoff += size + 16 * (rng() % 4);
          }
          std::memcpy(b.ls.data() + list_lsa, els.data(), els.size() * 8);
          const MfcOpcode op = rng() % 2 ? MfcOpcode::GetL : MfcOpcode::PutLF;
          co_await b.mfc->command(op, ls_slice, kMemBase | list_lsa, static_cast<std::uint32_t>(els.size() * 8), tag);
        } else {
          co_await b.mfc->sync(tag);
        }
      }
      co_await b.mfc->wait_tags(0xFFFF'FFFFu, true);
    }
  });
}

TEST(MfcLevels, FunctionalLtAndAtMoveIdenticalBytes) {
  std::vector<std::vector<std::uint8_t>> mems, lss;
  std::vector<std::uint64_t> bytes;
  for (Fidelity f : kLevels) {
    Bench b(f);
    random_program(b, 1234);
    mems.push_back(b.mem);
    lss.emplace_back(b.ls.data(), b.ls.data() + 0x20000);  // data slices (lists live above)
    bytes.push_back(b.counter("bytes.get") + b.counter("bytes.put"));
  }
  EXPECT_TRUE(mems[0] == mems[1]);
  EXPECT_TRUE(mems[0] == mems[2]);
  EXPECT_TRUE(lss[0] == lss[1]);
  EXPECT_TRUE(lss[0] == lss[2]);
  EXPECT_EQ(bytes[0], bytes[1]);
  EXPECT_EQ(bytes[0], bytes[2]);
  EXPECT_GT(bytes[0], 100'000u);
}

// ------------------------------------------------------------------ determinism and traces

TEST(MfcDeterminism, TwoIdenticalRunsGiveIdenticalStatsAndTraces) {
  std::vector<std::string> stats, vcds, traces;
  for (int run = 0; run < 2; ++run) {
    const std::string stem = out_path(fmt::format(".run{}", run));
    {
      Bench b(Fidelity::At, {}, 150_ns, 25'600'000'000ULL, true, stem);
      random_program(b, 99);
      stats.push_back(b.stats.to_json().dump(1));
    }
    vcds.push_back(slurp(stem + ".vcd"));
    traces.push_back(slurp(stem + ".json"));
  }
  EXPECT_EQ(stats[0], stats[1]);
  EXPECT_EQ(vcds[0], vcds[1]);
  EXPECT_EQ(traces[0], traces[1]);
  EXPECT_NE(vcds[0].find("tag_status"), std::string::npos);
  EXPECT_NE(vcds[0].find("spu_queue"), std::string::npos);
  // The Perfetto trace parses, has command slices on DMA lanes and flows with transfer ids.
  const auto j = nlohmann::json::parse(traces[0]);
  int slices = 0, flows = 0;
  bool lane = false;
  for (const auto& e : j["traceEvents"]) {
    if (e["ph"] == "X" && (e["name"] == "GET" || e["name"] == "PUTLF" || e["name"] == "GETL")) ++slices;
    if (e["ph"] == "s") ++flows;
    if (e["ph"] == "M" && e.contains("args") && e["args"].contains("name") &&
        e["args"]["name"].get<std::string>().rfind("spe0.dma", 0) == 0)
      lane = true;
  }
  EXPECT_GT(slices, 50);
  EXPECT_GT(flows, 500);
  EXPECT_TRUE(lane);
}

TEST(MfcRegisters, CommandsIssuedThroughTheParameterRegisters) {
  for (Fidelity f : kLevels) {
    SCOPED_TRACE(rtlm::to_string(f));
    Bench b(f);
    std::uint32_t status = 0;
    b.run([&]() -> Co<void> {
      // MFC_LSA, MFC_EAH, MFC_EAL, MFC_Size, MFC_TagID, then MFC_Cmd.
      b.mfc->spu_params = {0x2000, static_cast<std::uint32_t>(kMemBase >> 32), 0x700, 256, 6};
      co_await b.mfc->write_cmd(MfcOpcode::Get);
      b.mfc->proxy_params = {0x3000, static_cast<std::uint32_t>(kMemBase >> 32), 0x900, 64, 6};
      EXPECT_TRUE(b.mfc->try_proxy_cmd(MfcOpcode::Put));
      status = co_await b.mfc->wait_tags(1u << 6, true);
      EXPECT_EQ(b.mfc->tag_mask, 1u << 6);  // MFC_WrTagMask holds the last mask
      co_await b.mfc->wait_proxy_tags(1u << 6, true);
    });
    EXPECT_EQ(status, 1u << 6);
    EXPECT_EQ(std::memcmp(b.ls.data() + 0x2000, b.at(kMemBase + 0x700), 256), 0);
    EXPECT_EQ(std::memcmp(b.at(kMemBase + 0x900), b.ls.data() + 0x3000, 64), 0);
    EXPECT_EQ(b.counter("commands.get"), 1u);
    EXPECT_EQ(b.counter("commands.put"), 1u);
    EXPECT_EQ(b.counter("commands.proxy"), 1u);
  }
}

TEST(MfcParams, ParametersAreDeclaredWithSourcesAndOverridable) {
  Bench b(Fidelity::At, {{"cell.mfc.spu_queue_depth", 4}, {"cell.mfc.issue_cycles", 0}}, 10_us);
  for (const char* p : {"cell.mfc.spu_queue_depth", "cell.mfc.proxy_queue_depth", "cell.mfc.max_outstanding",
                        "cell.mfc.issue_cycles", "cell.mfc.setup_cycles", "cell.mfc.transfer_interval_cycles"}) {
    const auto* info = b.params.find(p);
    ASSERT_NE(info, nullptr) << p;
    EXPECT_FALSE(info->description.empty());
    EXPECT_FALSE(info->unit.empty()) << p;
  }
  EXPECT_NE(b.params.find("cell.mfc.issue_cycles")->description.find("4 ns"), std::string::npos);
  std::vector<Time> issued;
  b.run([&]() -> Co<void> {
    for (std::uint32_t i = 0; i < 5; ++i) {
      co_await b.mfc->get(0x100 * i, kMemBase + 0x100 * i, 16, 0);
      issued.push_back(b.sim.now());
    }
    co_await b.mfc->wait_tags(1, true);
  });
  EXPECT_EQ(issued[3], Time::zero());
  EXPECT_GE(issued[4], 10_us);  // the fifth waits: depth 4
}

}  // namespace
