// Unit tests of the Mobile-PBR IR-mode systolic array model alone: its outputs bit for bit
// against ir::conv_int8 / ir::run_int8 on random layers and small random U-Nets (k 1/3/5/7,
// stride 1/2, padding, partial tiles, many spatial tiles, upsample and concat views), at both
// fidelities; the accumulator overflow fault; the analytic cycle count against the stepped
// one; hand-worked counts; the power and the mode switch; bad input.
#include "models/mpbr/systolic.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <stdexcept>

#include "firmware/mpbr/ir_layer.hpp"  // ir::conv_int8 / ir::run_int8, the reference
#include "models/mpbr/ir_synth.hpp"
#include "tlm/config.hpp"

namespace {

using rtlm::Fidelity;
using rtlm::mpbr::IrRun;
using rtlm::mpbr::run_network;
using rtlm::mpbr::SplitMix64;
using rtlm::mpbr::SystolicParams;
namespace ir = rtlm::mpbr::ir;

// A one-conv network around a layer (input 3 channels: a 1x1 "stem" when cin != 3).
ir::Network single(const ir::ConvLayer& L) {
  ir::Network net;
  net.nodes.push_back({ir::Node::Kind::Input, "image", -1, -1, -1});
  net.layers.push_back(L);
  net.nodes.push_back({ir::Node::Kind::Conv, L.name, 0, -1, 0});
  net.output = 1;
  return net;
}

void expect_same(const ir::QTensor& a, const ir::QTensor& b) {
  ASSERT_EQ(a.c, b.c);
  ASSERT_EQ(a.h, b.h);
  ASSERT_EQ(a.w, b.w);
  EXPECT_EQ(a.scale, b.scale);
  ASSERT_EQ(a.data, b.data);
}

SystolicParams conflict_free() {
  SystolicParams p;
  p.input_ports = 16;  // every lane can fetch in the same cycle: no stalls
  return p;
}

TEST(MpbrSystolic, HandWorkedLayerCounts) {
  // 3 -> 6 channels, 3x3, stride 1, pad 1 on 4x5: R = 27 -> 2 reduction tiles, 1 cout tile,
  // P = 20 pixels, 1 spatial tile: 2 passes of (1 + 20 + 8 + 6 - 1) cycles + 2 requant = 70.
  SplitMix64 rng(7);
  const ir::ConvLayer L = ir::random_conv("c", 3, 6, 3, 1, 1, true, 74, rng);
  const ir::QTensor x = ir::random_tensor(3, 4, 5, rng);
  for (Fidelity f : {Fidelity::Lt, Fidelity::Cycle}) {
    const IrRun r = run_network(single(L), x, conflict_free(), f);
    ASSERT_EQ(r.layers.size(), 1u);
    const auto& s = r.layers[0];
    EXPECT_EQ(s.cycles, 70u);
    EXPECT_EQ(s.passes, 2u);
    EXPECT_EQ(s.red_tiles, 2);
    EXPECT_EQ(s.cout_tiles, 1);
    EXPECT_EQ(s.spatial_tiles, 1);
    EXPECT_EQ(s.macs, 20 * 6 * 27);
    EXPECT_NEAR(s.utilisation, 3240.0 / (96.0 * 70.0), 1e-12);
    EXPECT_EQ(s.stream_cycles, 40u);
    EXPECT_NEAR(s.tile_fill, 27.0 / 32.0, 1e-12);  // 27 of 2 x 16 lanes, all 6 columns
    // WMEM: pass 0 uses 8 rows, pass 1 uses ceil(11/2) = 6 rows.
    EXPECT_EQ(s.wmem_reads, 14u);
    EXPECT_EQ(s.wmem_writes, 8u * 2u);  // one word per row per weight tile, loaded once
    // OMEM: pass 0 writes 6 x 20 accumulators, pass 1 reads and writes them, then 6 x 5 words of
    // packed INT8 results.
    EXPECT_EQ(s.omem_writes, 120u + 120u + 30u);
    EXPECT_EQ(s.omem_reads, 120u);
    // Footprint: the whole 3x4x5 image = 60 bytes = 15 words written, 60 bytes off chip in.
    EXPECT_EQ(s.pamem_writes, 15u);
    EXPECT_EQ(s.offchip_in_bytes, 60u);
    EXPECT_EQ(s.offchip_weight_bytes, 6u * 27u + 6u * 9u);
    EXPECT_EQ(s.offchip_out_bytes, 6u * 20u);
    EXPECT_EQ(s.stall_cycles, 0u);
    expect_same(r.output, ir::conv_int8(L, x));
    // Shadow weight registers: 1 + 13 fill/drain once, 2 x 20 pixels, 2 requant = 56.
    SystolicParams ov = conflict_free();
    ov.overlap_passes = true;
    const IrRun o = run_network(single(L), x, ov, f);
    EXPECT_EQ(o.cycles, 56u);
    expect_same(o.output, r.output);
    EXPECT_EQ(o.layers[0].pamem_reads, s.pamem_reads);
  }
}

TEST(MpbrSystolic, RandomLayersBitExactAtBothFidelities) {
  SplitMix64 rng(2026);
  SystolicParams small = conflict_free();
  small.omem_bank_bytes = 4 * 7;  // 7 accumulators per column: many spatial tiles
  for (int trial = 0; trial < 24; ++trial) {
    const int k = std::array{1, 3, 5, 7}[rng.uniform(0, 3)];
    const int stride = static_cast<int>(rng.uniform(1, 2));
    const int pad = static_cast<int>(rng.uniform(0, static_cast<std::uint64_t>(k - 1)));
    const int cout = static_cast<int>(rng.uniform(1, 14));
    const int h = static_cast<int>(rng.uniform(static_cast<std::uint64_t>(k), 11));
    const int w = static_cast<int>(rng.uniform(static_cast<std::uint64_t>(k), 13));
    const bool relu = rng.uniform(0, 1) == 1;
    const ir::ConvLayer L = ir::random_conv("t" + std::to_string(trial), 3, cout, k, stride, pad, relu, 74, rng);
    const ir::QTensor x = ir::random_tensor(3, h, w, rng);
    const ir::QTensor ref = ir::conv_int8(L, x);
    SCOPED_TRACE(testing::Message() << "trial " << trial << " k " << k << " s " << stride << " pad " << pad
                                    << " cout " << cout << " " << h << "x" << w);
    SystolicParams overlap = small;
    overlap.overlap_passes = true;
    for (const SystolicParams& p : {conflict_free(), small, SystolicParams{}, overlap}) {
      const IrRun lt = run_network(single(L), x, p, Fidelity::Lt);
      const IrRun cy = run_network(single(L), x, p, Fidelity::Cycle);
      expect_same(lt.output, ref);
      expect_same(cy.output, ref);
      // Same memory traffic; the stepped count adds exactly its stall cycles.
      EXPECT_EQ(cy.layers[0].pamem_reads, lt.layers[0].pamem_reads);
      EXPECT_EQ(cy.layers[0].omem_writes, lt.layers[0].omem_writes);
      EXPECT_EQ(cy.cycles, lt.cycles + cy.stall_cycles);
      if (p.input_ports >= 16) {
        EXPECT_EQ(cy.stall_cycles, 0u);
      }
    }
  }
}

TEST(MpbrSystolic, ManyChannelsWeightsOuterAndTinyMemories) {
  // 20 -> 13 channels (cin*k*k = 180: 12 reduction tiles, 3 cout tiles) on a tiny input memory
  // and WMEM: several spatial tiles and more weight tiles than the WMEM holds.
  SplitMix64 rng(99);
  ir::Network net;
  net.nodes.push_back({ir::Node::Kind::Input, "image", -1, -1, -1});
  net.layers.push_back(ir::random_conv("stem", 3, 20, 1, 1, 0, true, 74, rng));
  net.nodes.push_back({ir::Node::Kind::Conv, "stem", 0, -1, 0});
  net.layers.push_back(ir::random_conv("wide", 20, 13, 3, 2, 1, true, 32, rng));
  net.nodes.push_back({ir::Node::Kind::Conv, "wide", 1, -1, 1});
  net.output = 2;
  const ir::QTensor x = ir::random_tensor(3, 12, 10, rng);
  SystolicParams p;
  p.input_banks = 2, p.input_bank_bytes = 256;  // 512 bytes: a few output rows per tile
  p.wmem_bytes = 16 * 8;                        // 8 weight tiles per row (the layer has 36)
  const ir::QTensor ref = ir::run_int8(net, x);
  for (Fidelity f : {Fidelity::Lt, Fidelity::Cycle}) {
    const IrRun r = run_network(net, x, p, f);
    expect_same(r.output, ref);
    const auto& s = r.layers[1];
    EXPECT_GT(s.spatial_tiles, 1);
    EXPECT_EQ(s.red_tiles, 12);
    EXPECT_EQ(s.cout_tiles, 3);
    EXPECT_EQ(s.passes, static_cast<std::uint64_t>(s.spatial_tiles) * 36u);
    // Either the weights are re-fetched per spatial tile or the input per WMEM fill.
    EXPECT_TRUE(s.offchip_weight_bytes > 13u * 180u + 13u * 9u || s.offchip_in_bytes > 20u * 12u * 10u);
  }
}

TEST(MpbrSystolic, RandomUnetsBitExact) {
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    ir::UnetSpec s;
    s.height = 16, s.width = 24, s.base = 3 + static_cast<int>(seed), s.levels = 1 + static_cast<int>(seed % 3);
    s.out_channels = 8, s.seed = seed;
    const ir::Network net = ir::make_unet(s);
    SplitMix64 rng(seed + 100);
    const ir::QTensor x = ir::random_tensor(3, s.height, s.width, rng);
    const ir::QTensor ref = ir::run_int8(net, x);
    const IrRun lt = run_network(net, x, SystolicParams{}, Fidelity::Lt);
    const IrRun cy = run_network(net, x, SystolicParams{}, Fidelity::Cycle);
    expect_same(lt.output, ref);
    expect_same(cy.output, ref);
    // Deterministic: a second run reports the same costs.
    EXPECT_EQ(rtlm::mpbr::to_json(cy), rtlm::mpbr::to_json(run_network(net, x, SystolicParams{}, Fidelity::Cycle)));
    EXPECT_EQ(lt.layers.size(), net.nodes.size() - 1);
    EXPECT_EQ(cy.cycles, lt.cycles + cy.stall_cycles);
    // The reference's MAC count, summed over the convs.
    std::int64_t macs = 0;
    for (const auto& l : lt.layers) {
      if (l.kind == "conv") {
        EXPECT_GT(l.cycles, 0u);
      } else {
        EXPECT_EQ(l.cycles, 0u);
      }
      macs += l.macs;
    }
    EXPECT_EQ(macs, lt.macs);
    EXPECT_GT(lt.utilisation, 0.0);
    EXPECT_LE(lt.utilisation, 1.0);
    // Nothing in the outputs is degenerate (the requantiser's ranges are sane).
    int nonzero = 0;
    for (auto v : ref.data) nonzero += v != 0;
    EXPECT_GT(nonzero, static_cast<int>(ref.data.size()) / 4);
  }
}

TEST(MpbrSystolic, ViewsAsTheOutputAndUpsampleTraffic) {
  // Output = concat(upsample(conv(x)), x): materialised through the loader's address map.
  SplitMix64 rng(5);
  ir::Network net;
  net.nodes.push_back({ir::Node::Kind::Input, "image", -1, -1, -1});
  net.layers.push_back(ir::random_conv("down", 3, 5, 3, 2, 1, true, 74, rng));
  net.nodes.push_back({ir::Node::Kind::Conv, "down", 0, -1, 0});
  net.nodes.push_back({ir::Node::Kind::Upsample2x, "up", 1, -1, -1});
  net.nodes.push_back({ir::Node::Kind::Concat, "cat", 2, 0, -1});
  net.layers.push_back(ir::random_conv("fuse", 8, 4, 3, 1, 1, true, 32, rng));
  net.nodes.push_back({ir::Node::Kind::Conv, "fuse", 3, -1, 1});
  net.nodes.push_back({ir::Node::Kind::Concat, "out", 4, 2, -1});
  net.output = 5;
  const ir::QTensor x = ir::random_tensor(3, 8, 10, rng);
  const ir::QTensor ref = ir::run_int8(net, x);
  for (Fidelity f : {Fidelity::Lt, Fidelity::Cycle}) {
    const IrRun r = run_network(net, x, SystolicParams{}, f);
    expect_same(r.output, ref);
    // "fuse" loads the 8x10 view of 5 upsampled + 3 input channels: 5*4*5 + 3*8*10 source bytes,
    // 8*8*10 bytes into the input memory.
    const auto& fuse = r.layers[3];
    EXPECT_EQ(fuse.offchip_in_bytes, 5u * 4u * 5u + 3u * 8u * 10u);
    EXPECT_EQ(fuse.pamem_writes, 8u * 8u * 10u / 4u);
    EXPECT_EQ(r.layers[1].kind, "upsample2x");
    EXPECT_EQ(r.layers[1].cycles, 0u);
  }
}

TEST(MpbrSystolic, AccumulatorOverflowIsTheFault) {
  // 32 channels of ones, 1x1: psum +2032 in reduction tile 0, -2032 in tile 1.
  ir::ConvLayer L;
  L.name = "ovf";
  L.cin = 32, L.cout = 1, L.k = 1, L.stride = 1, L.pad = 0, L.relu = false;
  for (int j = 0; j < 32; ++j) L.weights.push_back(j < 16 ? 127 : -127);
  L.mult = {1}, L.shift = {31};
  ir::Network net;
  net.nodes.push_back({ir::Node::Kind::Input, "image", -1, -1, -1});
  ir::ConvLayer ones;
  ones.name = "ones";
  ones.cin = 3, ones.cout = 32, ones.k = 1, ones.pad = 0, ones.relu = false;
  ones.weights.assign(96, 0);
  ones.bias.assign(32, 1);
  ones.mult.assign(32, 1);
  ones.shift.assign(32, 1);  // (1 * 1 + 1) >> 1 = 1
  net.layers = {ones, L};
  net.nodes.push_back({ir::Node::Kind::Conv, "ones", 0, -1, 0});
  net.nodes.push_back({ir::Node::Kind::Conv, "ovf", 1, -1, 1});
  net.output = 2;
  const ir::QTensor x{3, 2, 2, 1.0f, std::vector<std::int8_t>(12, 0)};
  const std::int32_t imax = std::numeric_limits<std::int32_t>::max();
  // Transient wrap in tile 0 that tile 1 undoes: the final sum fits, no fault, same result.
  net.layers[1].bias = {imax - 1000};
  const ir::QTensor ok = ir::run_int8(net, x);
  for (Fidelity f : {Fidelity::Lt, Fidelity::Cycle}) expect_same(run_network(net, x, SystolicParams{}, f).output, ok);
  // Final sum beyond 32 bits: both the reference and the array report it.
  for (int j = 16; j < 32; ++j) net.layers[1].weights[static_cast<std::size_t>(j)] = 1;
  EXPECT_THROW(ir::run_int8(net, x), std::overflow_error);
  for (Fidelity f : {Fidelity::Lt, Fidelity::Cycle}) {
    try {
      run_network(net, x, SystolicParams{}, f);
      ADD_FAILURE() << "no overflow reported";
    } catch (const std::overflow_error& e) {
      EXPECT_NE(std::string(e.what()).find("'ovf'"), std::string::npos) << e.what();
    }
  }
}

TEST(MpbrSystolic, ConflictsOnlyAddCyclesAndFifosAbsorbThem) {
  // Single-port banks: the stepped model stalls on bank conflicts; the analytic count is its
  // lower bound (cycle = lt + stalls). A 1x1 conv over 8 channels of 2 x 32 pixels with unskewed
  // planes puts every channel in the same bank (64 bytes = 16 words = 2 x 8 banks): one-word
  // lane buffers stall, the default 4-word FIFOs with bank-skewed planes do not.
  SplitMix64 rng(11);
  ir::Network net;
  net.nodes.push_back({ir::Node::Kind::Input, "image", -1, -1, -1});
  net.layers.push_back(ir::random_conv("a", 3, 8, 3, 1, 1, true, 74, rng));
  net.nodes.push_back({ir::Node::Kind::Conv, "a", 0, -1, 0});
  net.layers.push_back(ir::random_conv("b", 8, 12, 3, 1, 1, true, 32, rng));
  net.nodes.push_back({ir::Node::Kind::Conv, "b", 1, -1, 1});
  net.layers.push_back(ir::random_conv("c", 12, 8, 1, 1, 0, true, 32, rng));
  net.nodes.push_back({ir::Node::Kind::Conv, "c", 2, -1, 2});
  net.output = 3;
  const ir::QTensor x = ir::random_tensor(3, 16, 32, rng);
  SystolicParams tight;
  tight.omem_bank_bytes = 4 * 64;  // 64-pixel tiles: 2 rows of 32
  const IrRun lt = run_network(net, x, tight, Fidelity::Lt);
  std::uint64_t prev = std::numeric_limits<std::uint64_t>::max();
  for (bool skew : {false, true})
    for (int depth : {1, 2, 4}) {
      SystolicParams p = tight;
      p.input_skew = skew, p.input_fifo_words = depth;
      const IrRun cy = run_network(net, x, p, Fidelity::Cycle);
      SCOPED_TRACE(testing::Message() << "skew " << skew << " depth " << depth);
      expect_same(cy.output, lt.output);
      EXPECT_EQ(cy.cycles, run_network(net, x, p, Fidelity::Lt).cycles + cy.stall_cycles);
      if (!skew) {
        EXPECT_LE(cy.stall_cycles, prev);  // deeper FIFOs never stall more here
        prev = cy.stall_cycles;
      }
      if (!skew && depth == 1) {
        EXPECT_GT(cy.layers[2].stall_cycles, cy.layers[2].cycles / 4);  // the 1x1 layer: heavy conflicts
      }
      if (skew && depth == 4) {
        EXPECT_EQ(cy.stall_cycles, 0u);
      }
    }
  SystolicParams wide = tight;
  wide.input_ports = 16;
  EXPECT_EQ(run_network(net, x, wide, Fidelity::Cycle).cycles, lt.cycles);
}

TEST(MpbrSystolic, PowerGatingAndModeSwitch) {
  ir::UnetSpec s;
  s.height = 32, s.width = 32, s.levels = 2;
  const ir::Network net = ir::make_unet(s);
  SplitMix64 rng(3);
  const ir::QTensor x = ir::random_tensor(3, 32, 32, rng);
  SystolicParams p;
  const IrRun r = run_network(net, x, p, Fidelity::Lt);
  // Below the 40 mW full-load power (utilisation < 1), above leakage.
  EXPECT_GT(r.power_mw, p.power.leakage_mw);
  EXPECT_LT(r.power_mw, 40.0);
  double e = 0;
  for (const auto& l : r.layers) e += l.energy_j;
  EXPECT_NEAR(e, r.energy_j, 1e-15);
  EXPECT_GT(r.ungated_power_mw, r.power_mw);
  EXPECT_NEAR(r.gating_saving, 1.0 - r.power_mw / r.ungated_power_mw, 1e-12);
  // At the activity that matches the published saving the model gives 32 %.
  SystolicParams q = p;
  q.ungated_activity = r.ungated_activity_for_published;
  EXPECT_NEAR(run_network(net, x, q, Fidelity::Lt).gating_saving, 0.32, 1e-6);
  // Mode switch: 8 maps of 32x32 out, 64 kB in, through 32-bit words at 50 MHz.
  EXPECT_EQ(r.mode_switch.out_bytes, 8u * 32u * 32u);
  EXPECT_EQ(r.mode_switch.in_bytes, 65536u);
  EXPECT_EQ(r.mode_switch.scan_words, 8u * 32u * 32u / 4u + 65536u / 4u);
  EXPECT_NEAR(r.mode_switch.seconds, static_cast<double>(r.mode_switch.scan_words) / 50e6, 1e-9);
  EXPECT_EQ(r.mode_switch.ir_cycles, static_cast<std::uint64_t>(r.mode_switch.seconds * 200e6 + 0.5));
  EXPECT_NEAR(r.seconds, static_cast<double>(r.cycles) / 200e6, 1e-15);
  const nlohmann::json j = rtlm::mpbr::to_json(r);
  EXPECT_EQ(j["layers"].size(), r.layers.size());
  EXPECT_EQ(j["cycles"].get<std::uint64_t>(), r.cycles);
  EXPECT_EQ(j["mode_switch"]["scan_words"].get<std::uint64_t>(), r.mode_switch.scan_words);
  EXPECT_EQ(j["fidelity"], "lt");
}

TEST(MpbrSystolic, BadInputAndParameters) {
  SplitMix64 rng(1);
  const ir::ConvLayer L = ir::random_conv("c", 3, 4, 3, 1, 1, true, 74, rng);
  const ir::QTensor x = ir::random_tensor(3, 5, 5, rng);
  ir::QTensor bad = x;
  bad.c = 4;
  EXPECT_THROW(run_network(single(L), bad, SystolicParams{}, Fidelity::Lt), std::invalid_argument);
  SystolicParams p;
  p.wmem_width_bits = 64;  // cannot hold a row's 12 weights
  EXPECT_THROW(run_network(single(L), x, p, Fidelity::Lt), std::invalid_argument);
  SystolicParams tiny;
  tiny.input_banks = 1, tiny.input_bank_bytes = 64;  // 27 bytes per pixel fit; 100 channels do not
  EXPECT_NO_THROW(run_network(single(L), x, tiny, Fidelity::Lt));
  ir::Network wide = single(ir::random_conv("stem", 3, 100, 1, 1, 0, true, 74, rng));
  wide.layers.push_back(ir::random_conv("big", 100, 2, 3, 1, 1, true, 32, rng));
  wide.nodes.push_back({ir::Node::Kind::Conv, "big", 1, -1, 1});
  wide.output = 2;
  try {
    run_network(wide, x, tiny, Fidelity::Lt);
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'big'"), std::string::npos) << e.what();
  }
  // Declared parameters: a registry with an out-of-range value is a config error.
  tlm::Config cfg;
  cfg.set("mpbr.ir.input_banks", 0);
  tlm::ParamRegistry reg(cfg);
  EXPECT_THROW(SystolicParams::declare(reg, "mpbr.ir"), tlm::ConfigError);
  tlm::ParamRegistry reg2;
  const SystolicParams d = SystolicParams::declare(reg2, "mpbr.ir");
  EXPECT_EQ(d.input_bytes(), 64 * 1024);
  EXPECT_TRUE(reg2.contains("mpbr.ir.omem_bank_bytes"));
  tlm::Config cfg3;
  cfg3.set("mpbr.ir.input_fifo_words", 2);
  cfg3.set("mpbr.ir.input_skew", false);
  tlm::ParamRegistry reg3(cfg3);
  const SystolicParams u = SystolicParams::declare(reg3, "mpbr.ir");
  EXPECT_EQ(u.input_fifo_words, 2);
  EXPECT_FALSE(u.input_skew);
}

}  // namespace
