// The PE's RT control state (models/mpbr/rt_controller.hpp): the RIHD decodes AABB IDs to
// their flag, kind and triangle group address in OBJMEM and rejects bad programs; the shading
// registers accumulate on the PCU at its width (checked against a saturating reference); the
// RT controller enforces the BBOX -> triangle -> shade order of a ray task.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "models/mpbr/rt_controller.hpp"

namespace rtlm::mpbr {
namespace {

ObjectData object(std::size_t bboxes, std::size_t triangles) {
  ObjectData o;
  o.materials.resize(1);
  o.bboxes.resize(bboxes);
  o.triangles.resize(triangles);
  for (std::size_t i = 0; i < triangles; ++i) o.triangles[i].v[0][0] = static_cast<std::int64_t>(i);
  return o;
}

TEST(MpbrRihd, DecodesFlagsKindsAndTriangleGroupAddresses) {
  ObjMem mem(ObjMemParams{}, "pe0.objmem");
  mem.load(object(3, 10));
  Rihd rihd(RihdParams{2});
  rihd.program(mem, {{BboxKind::Target, 0, 4}, {BboxKind::Empty, 0, 0}, {BboxKind::Target, 4, 6}});
  ASSERT_EQ(rihd.size(), 3u);
  const RihdDecode d2 = rihd.decode(2);
  EXPECT_FALSE(d2.bbif);
  EXPECT_EQ(d2.aabb_id, 2u);
  EXPECT_EQ(d2.kind, BboxKind::Target);
  EXPECT_EQ(d2.tmga, mem.triangle_addr(4));
  EXPECT_EQ(d2.triangles, 6u);
  EXPECT_EQ(d2.cycles, 2u);
  // 64-bit coordinates: 1 material of 12 B, 3 BBOXes of 48 B, then triangles of 72 B.
  EXPECT_EQ(rihd.decode(0).tmga, 12u + 3 * 48u);
  EXPECT_EQ(d2.tmga, 12u + 3 * 48u + 4 * 72u);
  EXPECT_EQ(rihd.decode(1).kind, BboxKind::Empty);
  rihd.set_bbif(2, true);
  rihd.set_bbif(1, true);
  rihd.set_bbif(0, true);
  rihd.set_bbif(0, false);
  EXPECT_TRUE(rihd.decode(2).bbif);
  EXPECT_EQ(rihd.hits(BboxKind::Target), (std::vector<std::uint32_t>{2}));
  EXPECT_EQ(rihd.hits(BboxKind::Empty), (std::vector<std::uint32_t>{1}));
  rihd.clear_flags();
  EXPECT_TRUE(rihd.hits(BboxKind::Target).empty());
  EXPECT_THROW(rihd.decode(3), std::out_of_range);
  EXPECT_THROW(rihd.set_bbif(7, true), std::out_of_range);
}

TEST(MpbrRihd, BadProgramsNameTheEntryAndKeepThePrevious) {
  ObjMem mem(ObjMemParams{}, "pe0.objmem");
  mem.load(object(2, 5));
  Rihd rihd;
  rihd.program(mem, {{BboxKind::Target, 0, 5}, {BboxKind::Empty, 0, 0}});
  auto expect_error = [&](const std::vector<RihdEntry>& e, const std::string& text) {
    try {
      rihd.program(mem, e);
      ADD_FAILURE() << "accepted: " << text;
    } catch (const tlm::ConfigError& err) {
      EXPECT_NE(std::string(err.what()).find(text), std::string::npos) << err.what();
    }
  };
  expect_error({{BboxKind::Target, 0, 5}}, "1 entries for the 2 BBOXes");
  expect_error({{BboxKind::Target, 0, 2}, {BboxKind::Empty, 2, 1}}, "entry 1: an empty BBOX (EBBOX) with 1 triangles");
  expect_error({{BboxKind::Target, 3, 3}, {BboxKind::Empty, 0, 0}}, "entry 0: triangles 3..6 beyond the 5 in OBJMEM");
  EXPECT_EQ(rihd.decode(0).triangles, 5u);  // the previous program stands
  EXPECT_EQ(rihd.decode(1).kind, BboxKind::Empty);
}

// The saturating sum the PCU computes, for the non-negative values used here: each add
// fitted to the width on its own.
bool overflows(std::int64_t a, std::int64_t b, const FixedFormat& f) { return b > f.max_raw() - a; }
std::int64_t sat_add(std::int64_t a, std::int64_t b, const FixedFormat& f) {
  return overflows(a, b, f) ? f.max_raw() : a + b;
}

TEST(MpbrShadingRegisters, AccumulateOnThePcuAtEachWidth) {
  for (int width : {16, 32, 48, 64}) {
    PcuParams pp;
    pp.format.width = width;
    pp.format.frac = width / 2;
    Pcu pcu(pp);
    const FixedFormat& f = pcu.format();
    SplitMix64 rng(static_cast<std::uint64_t>(width));
    ShadingRegisters regs;
    std::array<std::array<std::int64_t, 3>, 3> want{};
    bool saturated = false;
    for (int k = 0; k < 200; ++k) {
      const auto l = static_cast<Light>(rng.uniform(0, 2));
      Rgb x;
      // Mostly small contributions, sometimes near the maximum so that sums saturate.
      for (auto& c : x.c) {
        const std::int64_t span = rng.uniform(0, 9) == 0 ? f.max_raw() : f.max_raw() / 512;
        c = static_cast<std::int64_t>(rng.uniform(0, static_cast<std::uint64_t>(span)));
      }
      const std::uint32_t cycles = regs.accumulate(l, x, pcu);
      EXPECT_EQ(cycles, 3 * pcu.add_cost());
      for (std::size_t ch = 0; ch < 3; ++ch) {
        auto& w = want[static_cast<std::size_t>(l)][ch];
        if (overflows(w, x.c[ch], f)) saturated = true;
        w = sat_add(w, x.c[ch], f);
      }
      for (int li = 0; li < 3; ++li)
        ASSERT_EQ(regs.get(static_cast<Light>(li)).c, want[static_cast<std::size_t>(li)])
            << "width " << width << " step " << k;
    }
    EXPECT_EQ(saturated, (regs.flags() & kSaturated) != 0) << "width " << width;
    std::uint32_t cycles = 0;
    const Rgb t = regs.total(pcu, &cycles);
    EXPECT_EQ(cycles, 6 * pcu.add_cost());
    for (std::size_t ch = 0; ch < 3; ++ch)
      EXPECT_EQ(t.c[ch], sat_add(sat_add(want[0][ch], want[1][ch], f), want[2][ch], f));
    regs.clear();
    EXPECT_EQ(regs.get(Light::Diffuse), Rgb{});
    EXPECT_EQ(regs.flags(), 0);
  }
}

TEST(MpbrRtController, StagesInTheOrderOfARayTask) {
  ObjMem mem(ObjMemParams{}, "pe0.objmem");
  mem.load(object(2, 4));
  Rihd rihd;
  rihd.program(mem, {{BboxKind::Target, 0, 4}, {BboxKind::Empty, 0, 0}});
  RtController rtc;
  EXPECT_FALSE(rtc.busy());
  // A TBBOX hit: BBOX -> triangles -> shade.
  rtc.start(7);
  EXPECT_EQ(rtc.stage(), Stage::Bbox);
  EXPECT_EQ(rtc.task(), 7u);
  rtc.charge(30);
  EXPECT_THROW(rtc.start(8), std::logic_error);
  EXPECT_THROW(rtc.to_triangles(rihd), std::logic_error);  // nothing hit yet
  rihd.set_bbif(0, true);
  EXPECT_THROW(rtc.to_shade(rihd), std::logic_error);  // the TBBOX's triangles come first
  EXPECT_THROW(rtc.finish(rihd), std::logic_error);
  rtc.to_triangles(rihd);
  rtc.charge(100);
  rtc.to_shade(rihd);
  rtc.charge(50);
  rtc.finish(rihd);
  EXPECT_FALSE(rtc.busy());
  // Only an EBBOX hit: BBOX -> shade (light transport, no triangles).
  rihd.clear_flags();
  rtc.start(8);
  rihd.set_bbif(1, true);
  EXPECT_THROW(rtc.to_triangles(rihd), std::logic_error);
  rtc.to_shade(rihd);
  rtc.charge(20);
  rtc.finish(rihd);
  // A miss: the rest of the task is skipped.
  rihd.clear_flags();
  rtc.start(9);
  rtc.charge(30);
  EXPECT_THROW(rtc.to_shade(rihd), std::logic_error);
  rtc.finish(rihd);
  EXPECT_EQ(rtc.tasks_done(), 3u);
  EXPECT_EQ(rtc.cycles(Stage::Bbox), 60u);
  EXPECT_EQ(rtc.cycles(Stage::Triangle), 100u);
  EXPECT_EQ(rtc.cycles(Stage::Shade), 70u);
  EXPECT_THROW(rtc.charge(1), std::logic_error);  // idle
  try {
    rtc.finish(rihd);
    FAIL();
  } catch (const std::logic_error& e) {
    EXPECT_NE(std::string(e.what()).find("finishing while idle"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace rtlm::mpbr
