// Tests of the TRE compression SPE program (firmware/tre/compress_kernel.hpp) on a small
// CellSystem: the stream it writes through the MFC is byte-identical to the host codec's on the
// same accumulation data, at functional, lt and at; the accumulation buffer is cleared; edge
// tiles (40x36) and holding-buffer flushes in mid-record work; faults come from the models
// (misaligned DMA, local-store overflow) and job errors are clear.
#include "firmware/tre/compress_kernel.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "firmware/tre/client.hpp"
#include "models/cell/cell_system.hpp"
#include "tlm/config.hpp"

namespace {

using rtlm::Fidelity;
using rtlm::ModelContext;
using rtlm::cell::CellSystem;
using rtlm::cell::LocalStoreOverflow;
using rtlm::cell::MfcFault;
using rtlm::cell::MfcRule;
using rtlm::cell::Ppe;
using rtlm::cell::Spe;
using rtlm::tre::AccumPixel;
using rtlm::tre::CompressError;
using rtlm::tre::CompressJob;
using rtlm::tre::CompressKernel;
using Settings = std::map<std::string, std::string>;

constexpr std::uint64_t kAccumEa = 0x10000;
constexpr std::uint64_t kStreamEa = 0x100000;
constexpr std::uint64_t kJobEa = 0x200000;

struct Machine {
  tlm::Simulation sim{"test"};
  tlm::Config cfg;
  std::unique_ptr<tlm::ParamRegistry> reg;
  tlm::StatGroup stats;
  std::unique_ptr<ModelContext> ctx;
  std::unique_ptr<CellSystem> cell;

  Machine(Fidelity f, int spes = 1, const Settings& set = {}) {
    cfg.set("cell.chips", 1);
    cfg.set("cell.spes", spes);
    cfg.set("cell.memory", std::int64_t{4} << 20);
    for (const auto& [k, v] : set) cfg.set_override(k + "=" + v);
    reg = std::make_unique<tlm::ParamRegistry>(cfg);
    ctx = std::make_unique<ModelContext>(ModelContext{sim, *reg, stats, nullptr, nullptr, {}});
    cell = std::make_unique<CellSystem>(*ctx, f);
  }
  ~Machine() { cell.reset(); }
  std::uint8_t* mem(std::uint64_t ea) { return cell->memory(0).data() + ea; }
};

// A "rendered" accumulation buffer: sums of 1..4 samples of smooth colours, some pixels empty.
std::vector<AccumPixel> rendered(int w, int h, int seed = 0) {
  std::vector<AccumPixel> a(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  for (int x = 0; x < w; ++x)
    for (int y = 0; y < h; ++y) {
      const float n = static_cast<float>(1 + (x * 7 + y * 3 + seed) % 4);
      const float r = 0.5f + 0.4f * std::sin(0.15f * static_cast<float>(x + seed));
      const float g = 0.3f + 0.5f * static_cast<float>(y) / static_cast<float>(h);
      const float b = 0.6f + 0.3f * std::cos(0.1f * static_cast<float>(x + y));
      AccumPixel p{r * n, g * n, b * n, n};
      if ((x * 31 + y * 17 + seed) % 53 == 0) p = AccumPixel{};  // no sample reached it
      a[static_cast<std::size_t>(x) * static_cast<std::size_t>(h) + static_cast<std::size_t>(y)] =
          p;
    }
  return a;
}

void put_job(Machine& m, std::uint64_t job_ea, const CompressJob& j) {
  std::memcpy(m.mem(job_ea), &j, sizeof j);
}

CompressJob make_job(int w, int h, std::uint32_t frame, std::uint32_t quality = 75,
                     std::uint32_t capacity = 1 << 20) {
  CompressJob j;
  j.accum_ea = kAccumEa;
  j.stream_ea = kStreamEa;
  j.width = static_cast<std::uint32_t>(w);
  j.height = static_cast<std::uint32_t>(h);
  j.stream_capacity = capacity;
  j.quality = quality;
  j.frame = frame;
  return j;
}

// The PPE side: one "compress frame" command per job, then exit; collects the byte counts.
void drive(Machine& m, Spe& spe, const std::vector<std::uint64_t>& jobs,
           std::vector<std::uint32_t>* bytes, std::function<void(std::size_t)> between = {}) {
  Ppe& ppe = m.cell->ppe(0);
  ppe.spawn("delivery", 1, [&ppe, &spe, jobs, bytes, between]() -> tlm::Co<void> {
    for (std::size_t i = 0; i < jobs.size(); ++i) {
      if (between) between(i);
      co_await ppe.write_in_mbox(spe, rtlm::tre::kCompressFrame);
      co_await ppe.write_in_mbox(spe, static_cast<std::uint32_t>(jobs[i]));
      bytes->push_back(co_await ppe.read_out_mbox(spe));
    }
    co_await ppe.write_in_mbox(spe, rtlm::tre::kCompressExit);
  });
}

struct KernelRun {
  std::vector<std::uint8_t> stream;
  std::vector<std::uint8_t> expected;
  bool accum_cleared = false;
  tlm::Time end;
  rtlm::tre::CompressFrameStats st;
  std::string ls_report;
};

KernelRun compress_once(Fidelity f, int w, int h, CompressKernel::Params kp = {},
                        std::uint32_t quality = 75) {
  Machine m(f);
  const auto acc = rendered(w, h);
  std::memcpy(m.mem(kAccumEa), acc.data(), acc.size() * sizeof(AccumPixel));
  put_job(m, kJobEa, make_job(w, h, 5, quality));
  Spe& spe = m.cell->spe(0, 0);
  CompressKernel k(spe, kp, &m.stats);
  k.start();
  std::vector<std::uint32_t> bytes;
  drive(m, spe, {kJobEa}, &bytes);
  m.sim.run();
  KernelRun r;
  EXPECT_EQ(bytes.size(), 1u);
  if (bytes.empty()) return r;
  r.stream.assign(m.mem(kStreamEa), m.mem(kStreamEa) + bytes[0]);
  r.expected = rtlm::tre::encode_frame(
      acc, w, h, 5, rtlm::tre::CodecParams{static_cast<int>(quality), kp.chroma});
  r.accum_cleared = true;
  for (std::size_t i = 0; i < acc.size() * sizeof(AccumPixel); ++i)
    if (m.mem(kAccumEa)[i] != 0) {
      r.accum_cleared = false;
      break;
    }
  r.end = m.sim.now();
  r.st = k.frames().at(0);
  r.ls_report = spe.ls_report();
  const auto* cyc =
      dynamic_cast<const tlm::Counter*>(m.stats.find(spe.name() + ".compress.cycles"));
  EXPECT_NE(cyc, nullptr);
  if (cyc) {
    EXPECT_EQ(cyc->value(), r.st.compute_cycles);
  }
  return r;
}

TEST(TreCompressKernel, StreamIsByteIdenticalToTheHostCodecAndTheBufferIsCleared) {
  for (Fidelity f : {Fidelity::Functional, Fidelity::Lt, Fidelity::At}) {
    SCOPED_TRACE(rtlm::to_string(f));
    const KernelRun r = compress_once(f, 40, 36);
    ASSERT_FALSE(r.stream.empty());
    EXPECT_EQ(r.stream, r.expected);
    EXPECT_TRUE(r.accum_cleared);
    EXPECT_EQ(r.st.tiles, 9u);  // 3 x 3, the right and bottom ones partial (8 and 4 pixels)
    EXPECT_EQ(r.st.bytes_in, 40u * 36 * 16);
    EXPECT_EQ(r.st.bytes_out, r.stream.size());
    EXPECT_EQ(r.st.dma_put_bytes, (r.stream.size() + 15) / 16 * 16);
    EXPECT_GT(r.st.compute_cycles, 0u);
    EXPECT_GT(r.st.ops.total().sp_float, 0u);
    if (f == Fidelity::Functional) {
      EXPECT_EQ(r.end, tlm::Time());
    } else {
      EXPECT_GT(r.end, tlm::Time());
      std::printf(
          "[measured] 40x36 frame at %s: %.2f us simulated, %llu SPU cycles, %zu stream bytes "
          "(%.1f:1)\n",
          rtlm::to_string(f), r.end.to_seconds() * 1e6,
          static_cast<unsigned long long>(r.st.compute_cycles), r.stream.size(),
          40.0 * 36 * 16 / static_cast<double>(r.stream.size()));
    }
    // The decoded stream is the host decoder's image of the same data.
    EXPECT_EQ(rtlm::tre::decode_stream(r.stream).rgb, rtlm::tre::decode_stream(r.expected).rgb);
  }
}

TEST(TreCompressKernel, SmallHoldingBuffersFlushInMidRecordAndStayIdentical) {
  CompressKernel::Params p;
  p.hold_bytes = 128;  // every record spans several buffers
  for (Fidelity f : {Fidelity::Functional, Fidelity::At}) {
    const KernelRun r = compress_once(f, 40, 36, p, 90);
    EXPECT_EQ(r.stream, r.expected) << rtlm::to_string(f);
    EXPECT_TRUE(r.accum_cleared);
  }
  p.chroma = rtlm::tre::Chroma::Full444;
  const KernelRun r = compress_once(Fidelity::At, 40, 36, p, 100);
  EXPECT_EQ(r.stream, r.expected);
}

TEST(TreCompressKernel, TheLocalStoreLayoutIsReportedByKind) {
  const KernelRun r = compress_once(Fidelity::Functional, 16, 16);
  for (const char* part : {"compress.text", "compress.stack", "compress.tile0", "compress.tile1",
                           "compress.zero", "compress.hold0", "compress.hold1", "compress.list0"})
    EXPECT_NE(r.ls_report.find(part), std::string::npos) << part << "\n" << r.ls_report;
  std::printf("%s\n", r.ls_report.c_str());
}

TEST(TreCompressKernel, SeveralFramesGoToTheClientAsNumberedPngs) {
  Machine m(Fidelity::At);
  Spe& spe = m.cell->spe(0, 0);
  CompressKernel k(spe);
  k.start();
  std::vector<std::vector<AccumPixel>> frames = {rendered(40, 36, 0), rendered(40, 36, 11)};
  // Job descriptors for both frames up front; the "renderer" fills the buffer before each.
  put_job(m, kJobEa, make_job(40, 36, 0));
  put_job(m, kJobEa + 128, make_job(40, 36, 1));
  std::vector<std::uint32_t> bytes;
  std::vector<bool> cleared_before;
  drive(m, spe, {kJobEa, kJobEa + 128}, &bytes, [&](std::size_t i) {
    bool zero = true;
    for (std::size_t b = 0; b < 40 * 36 * 16; ++b) zero &= m.mem(kAccumEa)[b] == 0;
    cleared_before.push_back(zero);
    std::memcpy(m.mem(kAccumEa), frames[i].data(), frames[i].size() * sizeof(AccumPixel));
  });
  const auto dir = std::filesystem::path(RTLM_BINARY_DIR) / "test_tre_compress_kernel";
  std::filesystem::remove_all(dir);
  rtlm::tre::Client client(dir);
  // The client takes each stream out of simulated memory as the frame completes (here: at the
  // end, one stream area per frame would be the PPE's job; both frames reuse kStreamEa, so keep
  // a copy of frame 0 when frame 1's command is sent).
  m.sim.run();
  ASSERT_EQ(bytes.size(), 2u);
  EXPECT_TRUE(cleared_before[1]);  // frame 0's compression cleared the buffer
  const auto d1 =
      client.receive_from_memory(m.cell->memory(0), m.cell->memory_ea(0), kStreamEa, bytes[1]);
  EXPECT_EQ(d1.header.frame, 1u);
  const auto expect1 = rtlm::tre::encode_frame(frames[1], 40, 36, 1, rtlm::tre::CodecParams{});
  EXPECT_EQ(std::vector<std::uint8_t>(m.mem(kStreamEa), m.mem(kStreamEa) + bytes[1]), expect1);
  EXPECT_TRUE(std::filesystem::exists(dir / "frame_0001.png"));
  ASSERT_EQ(k.frames().size(), 2u);
  EXPECT_LT(k.frames()[0].end, k.frames()[1].start);
  EXPECT_GT(k.frames()[1].end, k.frames()[1].start);
}

TEST(TreCompressKernel, TwoSpesCompressTwoFramesAtOnce) {
  Machine m(Fidelity::At, 2);
  const auto a0 = rendered(48, 32, 0), a1 = rendered(48, 32, 5);
  const std::uint64_t acc1 = kAccumEa + 0x80000, str1 = kStreamEa + 0x80000;
  std::memcpy(m.mem(kAccumEa), a0.data(), a0.size() * sizeof(AccumPixel));
  std::memcpy(m.mem(acc1), a1.data(), a1.size() * sizeof(AccumPixel));
  put_job(m, kJobEa, make_job(48, 32, 0));
  CompressJob j1 = make_job(48, 32, 1);
  j1.accum_ea = acc1;
  j1.stream_ea = str1;
  put_job(m, kJobEa + 128, j1);
  CompressKernel k0(m.cell->spe(0, 0)), k1(m.cell->spe(0, 1));
  k0.start();
  k1.start();
  std::vector<std::uint32_t> b0, b1;
  drive(m, m.cell->spe(0, 0), {kJobEa}, &b0);
  m.cell->ppe(0).spawn("delivery1", 0, [&]() -> tlm::Co<void> {
    Ppe& ppe = m.cell->ppe(0);
    co_await ppe.write_in_mbox(m.cell->spe(0, 1), rtlm::tre::kCompressFrame);
    co_await ppe.write_in_mbox(m.cell->spe(0, 1), static_cast<std::uint32_t>(kJobEa + 128));
    b1.push_back(co_await ppe.read_out_mbox(m.cell->spe(0, 1)));
    co_await ppe.write_in_mbox(m.cell->spe(0, 1), rtlm::tre::kCompressExit);
  });
  m.sim.run();
  ASSERT_EQ(b0.size(), 1u);
  ASSERT_EQ(b1.size(), 1u);
  EXPECT_EQ(std::vector<std::uint8_t>(m.mem(kStreamEa), m.mem(kStreamEa) + b0[0]),
            rtlm::tre::encode_frame(a0, 48, 32, 0, {}));
  EXPECT_EQ(std::vector<std::uint8_t>(m.mem(str1), m.mem(str1) + b1[0]),
            rtlm::tre::encode_frame(a1, 48, 32, 1, {}));
}

// ------------------------------------------------------------------ faults and errors

// Runs one job that must fail; returns the exception.
template <class E>
E expect_failure(Fidelity f, const CompressJob& j, CompressKernel::Params kp = {},
                 std::uint64_t job_ea = kJobEa) {
  Machine m(f);
  const auto acc = rendered(40, 36);
  std::memcpy(m.mem(kAccumEa), acc.data(), acc.size() * sizeof(AccumPixel));
  put_job(m, kJobEa, j);
  Spe& spe = m.cell->spe(0, 0);
  CompressKernel k(spe, kp);
  k.start();
  std::vector<std::uint32_t> bytes;
  drive(m, spe, {job_ea}, &bytes);
  try {
    m.sim.run();
  } catch (const E& e) {
    EXPECT_TRUE(bytes.empty());
    return e;
  }
  ADD_FAILURE() << "no exception";
  return E(typename E::Info{});
}

TEST(TreCompressKernel, AMisalignedAccumulationBufferRaisesTheMfcFault) {
  for (Fidelity f : {Fidelity::Functional, Fidelity::At}) {
    CompressJob j = make_job(40, 36, 0);
    j.accum_ea = kAccumEa + 8;
    const MfcFault e = expect_failure<MfcFault>(f, j);
    EXPECT_EQ(e.rule(), MfcRule::QuadwordAlignment) << e.what();
    EXPECT_EQ(e.info().command, "GETL") << e.what();
    j = make_job(40, 36, 0);
    j.stream_ea = kStreamEa + 4;
    const MfcFault s = expect_failure<MfcFault>(f, j);
    EXPECT_EQ(s.info().command, "PUT") << s.what();
  }
}

TEST(TreCompressKernel, TooSmallAStreamCapacityIsAClearError) {
  Machine m(Fidelity::Functional);
  const auto acc = rendered(40, 36);
  std::memcpy(m.mem(kAccumEa), acc.data(), acc.size() * sizeof(AccumPixel));
  put_job(m, kJobEa, make_job(40, 36, 3, 75, 256));
  Spe& spe = m.cell->spe(0, 0);
  CompressKernel k(spe);
  k.start();
  std::vector<std::uint32_t> bytes;
  drive(m, spe, {kJobEa}, &bytes);
  try {
    m.sim.run();
    FAIL() << "no error";
  } catch (const CompressError& e) {
    const std::string msg = e.what();
    for (const char* part : {"frame 3", "stream_capacity = 256", spe.name().c_str()})
      EXPECT_NE(msg.find(part), std::string::npos) << part << " in " << msg;
  }
  // Nothing was written past the capacity.
  for (std::size_t i = 256; i < 4096; ++i) ASSERT_EQ(m.mem(kStreamEa)[i], 0) << i;
}

TEST(TreCompressKernel, BadJobsAndCommandsAreClearErrors) {
  auto message = [](const CompressJob& j, std::uint64_t job_ea = kJobEa) {
    Machine m(Fidelity::Functional);
    put_job(m, kJobEa, j);
    Spe& spe = m.cell->spe(0, 0);
    CompressKernel k(spe);
    k.start();
    std::vector<std::uint32_t> bytes;
    drive(m, spe, {job_ea}, &bytes);
    try {
      m.sim.run();
    } catch (const CompressError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CompressJob j = make_job(40, 36, 0, 0);
  EXPECT_NE(message(j).find("quality 0 out of range (valid 1..100)"), std::string::npos)
      << message(j);
  j = make_job(0, 36, 0);
  EXPECT_NE(message(j).find("image size 0x36"), std::string::npos) << message(j);
  j = make_job(40, 36, 0, 75, 1000);
  EXPECT_NE(message(j).find("not a multiple of 16"), std::string::npos) << message(j);
  EXPECT_NE(message(make_job(40, 36, 0), kJobEa + 16).find("not 128-byte aligned"),
            std::string::npos);
  // An unknown mailbox word.
  Machine m(Fidelity::Functional);
  Spe& spe = m.cell->spe(0, 0);
  CompressKernel k(spe);
  k.start();
  m.cell->ppe(0).spawn("bad", 0,
                       [&]() -> tlm::Co<void> { co_await m.cell->ppe(0).write_in_mbox(spe, 7); });
  EXPECT_THROW(m.sim.run(), CompressError);
  EXPECT_THROW(
      CompressKernel(spe, CompressKernel::Params{100, 16384, 4096, rtlm::tre::Chroma::Sub420}),
      std::invalid_argument);
}

TEST(TreCompressKernel, AHugeHoldingBufferOverflowsTheLocalStore) {
  CompressKernel::Params p;
  p.hold_bytes = 128 * 1024;  // two of them are the whole local store
  const LocalStoreOverflow e =
      expect_failure<LocalStoreOverflow>(Fidelity::Functional, make_job(40, 36, 0), p);
  EXPECT_EQ(e.info().request, "compress.hold1") << e.what();
  EXPECT_EQ(e.info().bytes, 128u * 1024);
}

TEST(TreCompressKernel, ParametersAreDeclared) {
  tlm::Config cfg;
  cfg.set("tre.compress.hold_bytes", 4096);
  cfg.set("tre.compress.chroma", "444");
  tlm::ParamRegistry reg(cfg);
  const auto p = CompressKernel::declare(reg);
  EXPECT_EQ(p.hold_bytes, 4096u);
  EXPECT_EQ(p.chroma, rtlm::tre::Chroma::Full444);
  tlm::Config bad;
  bad.set("tre.compress.hold_bytes", 1000);
  tlm::ParamRegistry reg2(bad);
  EXPECT_THROW(CompressKernel::declare(reg2), std::invalid_argument);
}

}  // namespace

namespace {

TEST(TreCompressKernel, DoubleBufferingHidesTheTileDmaBehindCompute) {
  // One tile's DMA list alone (16 x 256 B getl, waited for), measured on the same machine.
  tlm::Time one_tile;
  {
    Machine m(Fidelity::At);
    Spe& spe = m.cell->spe(0, 0);
    spe.start("probe", [&]() -> tlm::Co<void> {
      const std::uint32_t buf = spe.alloc("tile", 4096, rtlm::cell::LsKind::Buffer, 128);
      const std::uint32_t list = spe.alloc("list", 128, rtlm::cell::LsKind::Buffer, 16);
      auto* l = spe.ls_ptr<rtlm::cell::MfcListElement>(list, 16);
      for (int x = 0; x < 16; ++x)
        l[x] = rtlm::cell::MfcListElement::make(
            256, static_cast<std::uint32_t>(kAccumEa + static_cast<std::uint64_t>(x) * 36 * 16));
      const tlm::Time t0 = spe.local_time();
      co_await spe.mfc().getl(buf, kAccumEa, list, 128, 0);
      co_await spe.mfc().wait_tags(1, true);
      one_tile = spe.local_time() - t0;
    });
    m.sim.run();
  }
  const KernelRun r = compress_once(Fidelity::At, 64, 64);  // 16 full tiles
  const double busy = r.st.compute_cycles / 3.2e9;
  const double frame = (r.st.end - r.st.start).to_seconds();
  const double exposed = frame - busy;
  std::printf(
      "[measured] 64x64 at: frame %.2f us, compute %.2f us, exposed %.2f us; one tile's getl %.3f "
      "us\n",
      frame * 1e6, busy * 1e6, exposed * 1e6, one_tile.to_seconds() * 1e6);
  EXPECT_GT(exposed, 0.0);
  // Serial fetches would expose 16 tile fetches; double buffering leaves the first fetch, the
  // descriptor and the last flush (a few round trips).
  EXPECT_LT(exposed, 5 * one_tile.to_seconds());
}

}  // namespace

namespace {

TEST(TreCompressKernel, RunsAreDeterministicAndLtAgreesWithAt) {
  const KernelRun a = compress_once(Fidelity::At, 48, 40);
  const KernelRun b = compress_once(Fidelity::At, 48, 40);
  EXPECT_EQ(a.stream, b.stream);
  EXPECT_EQ(a.end, b.end);
  EXPECT_EQ(a.st.compute_cycles, b.st.compute_cycles);
  const KernelRun l = compress_once(Fidelity::Lt, 48, 40);
  EXPECT_EQ(l.st.compute_cycles, a.st.compute_cycles);
  EXPECT_NEAR(l.end.to_seconds(), a.end.to_seconds(), 0.02 * a.end.to_seconds());
}

}  // namespace

namespace {

TEST(TreCompressKernel, A720pFrameMatchesTheHostCodec) {
  // The paper's benchmark output size, 1280x720: 80 x 45 = 3600 full tiles. (At `at` this
  // takes 0.55 s in release and 7 s under the sanitizers; the smaller frames cover `at`.)
  const int w = 1280, h = 720;
  const std::uint64_t accum = 16 << 20, stream = 1 << 20, job_ea = 8 << 20;
  const auto acc = rendered(w, h, 3);
  const auto t0 = std::chrono::steady_clock::now();
  const auto expected = rtlm::tre::encode_frame(acc, w, h, 0, {});
  const double host_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  for (Fidelity f : {Fidelity::Functional, Fidelity::Lt}) {
    Machine m(f, 1, {{"cell.memory", std::to_string(32 << 20)}});
    std::memcpy(m.mem(accum), acc.data(), acc.size() * sizeof(AccumPixel));
    CompressJob j = make_job(w, h, 0, 75, 4 << 20);
    j.accum_ea = accum;
    j.stream_ea = stream;
    put_job(m, job_ea, j);
    Spe& spe = m.cell->spe(0, 0);
    CompressKernel k(spe);
    k.start();
    std::vector<std::uint32_t> bytes;
    drive(m, spe, {job_ea}, &bytes);
    const auto t1 = std::chrono::steady_clock::now();
    m.sim.run();
    const double sim_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count();
    ASSERT_EQ(bytes.size(), 1u);
    EXPECT_EQ(std::vector<std::uint8_t>(m.mem(stream), m.mem(stream) + bytes[0]), expected);
    const auto& st = k.frames().at(0);
    EXPECT_EQ(st.tiles, 3600u);
    std::printf(
        "[measured] 1280x720 at %s: host %.1f ms (host codec alone %.1f ms); %llu SPU cycles "
        "(%.0f per tile), %.3f ms simulated; %u stream bytes\n",
        rtlm::to_string(f), sim_ms, host_ms, static_cast<unsigned long long>(st.compute_cycles),
        static_cast<double>(st.compute_cycles) / 3600.0, (st.end - st.start).to_seconds() * 1e3,
        bytes[0]);
  }
}

}  // namespace
