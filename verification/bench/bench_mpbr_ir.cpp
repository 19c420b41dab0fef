// Mobile-PBR IR mode on the modelled systolic array (docs/mpbr-ir.md): the per-layer table of a
// synthetic U-Net (random INT8 weights) shaped for the chip, at 480x640 by default: cycles,
// MACs, utilisation, SRAM reads/writes, off-chip bytes, energy; the totals beside the
// published 40 mW / 200 MHz / 500 frames/s/W; the clock-gating saving beside the paper's ~32 %;
// the IR->RT mode switch.
//   bench_mpbr_ir [--size HxW] [--base N] [--levels N] [--fidelity lt|cycle] [--check] [--quick]
//                 [--fifo N] [--no-skew] [--ports N] [--overlap] [--json FILE]   (mpbr.ir.input_fifo_words / input_skew / input_ports / overlap_passes)
// --check also runs ir::run_int8 and fails (exit 1) unless the array's output equals it bit for
// bit; --quick = --size 48x64 --check --fidelity cycle (the CTest bench_mpbr_ir.quick).
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>

#include "firmware/mpbr/ir_layer.hpp"  // ir::run_int8 (--check)
#include "models/mpbr/facts.hpp"
#include "models/mpbr/ir_synth.hpp"
#include "models/mpbr/systolic.hpp"

using namespace rtlm::mpbr;

int main(int argc, char** argv) {
  ir::UnetSpec spec;
  rtlm::Fidelity fid = rtlm::Fidelity::Lt;
  bool check = false;
  std::string json_path;
  SystolicParams p;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "bench_mpbr_ir: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--size") {
      const std::string v = next();
      if (std::sscanf(v.c_str(), "%dx%d", &spec.height, &spec.width) != 2) {
        std::fprintf(stderr, "bench_mpbr_ir: --size %s: expected HxW\n", v.c_str());
        return 2;
      }
    } else if (a == "--base") {
      spec.base = std::atoi(next().c_str());
    } else if (a == "--levels") {
      spec.levels = std::atoi(next().c_str());
    } else if (a == "--fidelity") {
      const std::string v = next();
      if (v != "lt" && v != "cycle") {
        std::fprintf(stderr, "bench_mpbr_ir: --fidelity %s (valid: lt, cycle)\n", v.c_str());
        return 2;
      }
      fid = v == "lt" ? rtlm::Fidelity::Lt : rtlm::Fidelity::Cycle;
    } else if (a == "--fifo") {
      p.input_fifo_words = std::atoi(next().c_str());
    } else if (a == "--overlap") {
      p.overlap_passes = true;
    } else if (a == "--no-skew") {
      p.input_skew = false;
    } else if (a == "--ports") {
      p.input_ports = std::atoi(next().c_str());
    } else if (a == "--json") {
      json_path = next();
    } else if (a == "--check") {
      check = true;
    } else if (a == "--quick") {
      spec.height = 48, spec.width = 64, check = true, fid = rtlm::Fidelity::Cycle;
    } else {
      std::fprintf(stderr, "bench_mpbr_ir: unknown option %s (valid: --size HxW --base N --levels N "
                           "--fidelity lt|cycle --fifo N --no-skew --ports N --overlap --json FILE --check --quick)\n", a.c_str());
      return 2;
    }
  }
  ir::Network net;
  try {
    net = ir::make_unet(spec);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_mpbr_ir: %s\n", e.what());
    return 2;
  }
  SplitMix64 rng(spec.seed + 1000);
  const ir::QTensor x = ir::random_tensor(3, spec.height, spec.width, rng);
  const auto t0 = std::chrono::steady_clock::now();
  const IrRun r = run_network(net, x, p, fid);
  const double host = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::printf("IR mode: synthetic U-Net %dx%d, base %d, levels %d, fidelity %s (random INT8 weights); input "
              "fifo %d words, skew %s, %d port(s), overlapped passes %s\n",
              spec.height, spec.width, spec.base, spec.levels, fid == rtlm::Fidelity::Lt ? "lt" : "cycle",
              p.input_fifo_words, p.input_skew ? "on" : "off", p.input_ports, p.overlap_passes ? "on" : "off");
  std::printf("%-9s %-10s %5s %5s %2s %2s %9s %10s %11s %6s %6s %5s %5s %10s %10s %10s %10s %10s %9s %8s\n", "node",
              "kind", "cin", "cout", "k", "s", "out", "MACs", "cycles", "util", "fill", "tiles", "pass", "wmem_rd",
              "pamem_rd", "pamem_wr", "omem_rw", "offchip_B", "order", "uJ");
  for (const IrLayerStats& l : r.layers) {
    const std::string out = std::to_string(l.out_h) + "x" + std::to_string(l.out_w);
    std::printf("%-9s %-10s %5d %5d %2d %2d %9s %10lld %11llu %6.3f %6.3f %5d %5llu %10llu %10llu %10llu %10llu %10llu %9s %8.2f\n",
                l.name.c_str(), l.kind.c_str(), l.cin, l.cout, l.k, l.stride, out.c_str(),
                static_cast<long long>(l.macs), static_cast<unsigned long long>(l.cycles), l.utilisation, l.tile_fill,
                l.spatial_tiles, static_cast<unsigned long long>(l.passes),
                static_cast<unsigned long long>(l.wmem_reads), static_cast<unsigned long long>(l.pamem_reads),
                static_cast<unsigned long long>(l.pamem_writes),
                static_cast<unsigned long long>(l.omem_reads + l.omem_writes),
                static_cast<unsigned long long>(l.offchip_bytes()),
                l.kind == "conv" ? l.loop_order.substr(0, l.loop_order.find('-')).c_str() : "fused",
                l.energy_j * 1e6);
  }
  const double bound = 48.0 * 2 * 200e6;
  std::printf("\ntotal: %.1f MMAC, %llu cycles (%llu stall), %.2f ms at 200 MHz -> %.1f inferences/s; "
              "utilisation %.3f\n",
              static_cast<double>(r.macs) / 1e6, static_cast<unsigned long long>(r.cycles),
              static_cast<unsigned long long>(r.stall_cycles), r.seconds * 1e3, 1.0 / r.seconds, r.utilisation);
  std::printf("bound: 48 PEs x 2 MACs x 200 MHz = 19.2 GMAC/s -> this network >= %.2f ms\n",
              static_cast<double>(r.macs) / bound * 1e3);
  std::printf("power (uncalibrated to IR workloads: energies derived from full load = 40 mW): %.2f mW, "
              "%.1f uJ per inference, %.0f inferences/s/W (paper: %.0f mW, %.0f frames/s/W)\n",
              r.power_mw, r.energy_j * 1e6, 1.0 / r.energy_j, facts::kIrPowerMw, facts::kIrFpsPerW);
  std::printf("clock/input gating: ungated %.2f mW -> saving %.1f %% at ungated_activity %.2f (paper ~%.0f %%; "
              "%.3f would give it)\n",
              r.ungated_power_mw, r.gating_saving * 100, p.ungated_activity, facts::kIrClockGatingSaving * 100,
              r.ungated_activity_for_published);
  std::printf("off-chip (feature maps + weights through the 32-bit scan I/O at %.0f MHz, reported apart): "
              "%.2f MB, %.1f ms\n",
              static_cast<double>(p.io.hz) / 1e6, static_cast<double>(r.offchip_bytes) / 1e6, r.offchip_seconds * 1e3);
  std::printf("mode switch IR->RT: %llu B maps out + %llu B into PAMEM = %llu scan words, %.2f ms (%llu IR "
              "cycles), excluded from the frame rate as in the paper\n",
              static_cast<unsigned long long>(r.mode_switch.out_bytes),
              static_cast<unsigned long long>(r.mode_switch.in_bytes),
              static_cast<unsigned long long>(r.mode_switch.scan_words), r.mode_switch.seconds * 1e3,
              static_cast<unsigned long long>(r.mode_switch.ir_cycles));
  std::printf("host time %.2f s\n", host);
  if (!json_path.empty()) {
    std::ofstream out(json_path);
    nlohmann::json j = to_json(r);
    j["network"] = {{"height", spec.height}, {"width", spec.width}, {"base", spec.base}, {"levels", spec.levels},
                    {"seed", spec.seed}, {"weights", "random (ir::make_unet)"}};
    out << j.dump(1) << "\n";
    if (!out) {
      std::fprintf(stderr, "bench_mpbr_ir: cannot write %s\n", json_path.c_str());
      return 1;
    }
  }
  if (check) {
    const ir::QTensor ref = ir::run_int8(net, x);
    const bool same = ref.data == r.output.data && ref.c == r.output.c && ref.h == r.output.h && ref.w == r.output.w;
    std::printf("check against ir::run_int8: %s\n", same ? "bit-exact" : "MISMATCH");
    if (!same) return 1;
  }
  return 0;
}
