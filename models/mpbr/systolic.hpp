#pragma once
// Mobile-PBR's 8x6 PE array in IR mode (JSSC 2025, Sec. III-A, IV-B, Fig. 11, Fig. 13(a)): a
// weight-stationary INT8 systolic array. Each PE holds two INT8 weights and does two 8x8-bit
// MACs per cycle into a 32-bit partial sum; one WMEM per PE row loads that row's weights; the
// PAMEM banks are the input memory; results accumulate in, and are read out of, OMEM.
//
// Mapping (docs/mpbr-ir.md; the paper gives the dataflow, not the mapping):
//   * the reduction index j = (ci, ky, kx) of a conv runs down the rows, two per PE (row r,
//     MAC m holds j = 16 t + 2 r + m of reduction tile t); output channels run across the
//     columns (column c of cout tile u is co = 6 u + c);
//   * the inputs of one output pixel enter the left column, row r one cycle after row r-1
//     (the skew), and move right one PE per cycle; partial sums move down one PE per cycle;
//     the bottom PE of column c hands its sum to that column's OMEM accumulator bank, which
//     holds one 32-bit accumulator per pixel of the spatial tile (read-modify-write);
//   * a "pass" streams every pixel of a spatial tile through one (cout tile, reduction tile)
//     of stationary weights: wmem_latency + P + rows + cols - 1 cycles; after the last
//     reduction tile the column's requantiser writes the INT8 outputs (requant_cycles);
//   * spatial tiles are rectangles of output pixels small enough that the accumulators fit
//     an OMEM column bank and the input footprint (with its halo) fits the input memory;
//     feature maps between layers live off chip (the on-chip SRAM holds no 480x640 map) and
//     move through the 32-bit scan I/O; that traffic is counted and its time reported apart.
//   * Upsample2x and Concat are not computed: the input loader reads through them
//     (nearest-neighbour replication and channel selection in the address generator), so
//     they cost PAMEM writes of the replicated bytes in the consuming conv, not off-chip
//     bytes or array cycles.
// Fidelity: functional/lt compute the outputs in the mapping's accumulation order with the
// analytic cycle count; at/cycle step the wavefront register by register, the input lanes
// fetching words ahead through small FIFOs, arbitrated over the PAMEM banks (a lane without
// its word stalls the array a cycle). cycle = lt + stalls exactly (tested); at the defaults the
// 480x640 U-Net has no stalls (docs/mpbr-ir.md).
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "models/common/context.hpp"
#include "models/mpbr/facts.hpp"
#include "models/mpbr/ir_types.hpp"
#include "models/mpbr/power.hpp"
#include "tlm/config.hpp"

namespace rtlm::mpbr {

// The IR-mode array and the memories it uses. Published: 8x6 PEs, 2 INT8 MACs per PE,
// 32-bit accumulation, 200 MHz (the clock is power.ir_hz, `mpbr.clock.ir`). Memory shapes are
// assumed (docs/mpbr-ir.md), taken from the SRAM split of docs/mpbr-pe.md where it fits.
struct SystolicParams {
  int rows = facts::kRows, cols = facts::kCols;
  int macs_per_pe = facts::kIrMacsPerPe;
  int acc_bits = facts::kIrAccumulatorBits;
  // Input memory = the PAMEM banks (64 kB as 8 x 8 kB x 32-bit, one port each).
  int input_banks = 8;
  std::int64_t input_bank_bytes = 8 * 1024;
  int input_width_bits = 32;
  int input_ports = 1;
  bool input_merge_reads = true;  // lanes reading the same word in a cycle share one access
  int input_fifo_words = 4;       // words each input lane may fetch ahead of its MAC
  bool input_skew = true;         // channel planes start one bank apart (see channel_pitch)
  // WMEM: one per row, 2 kB, 128-bit words (one word = the row's 6 PEs x 2 weights).
  std::int64_t wmem_bytes = 2 * 1024;
  int wmem_width_bits = 128;
  int wmem_latency = 1;
  // OMEM: one accumulator bank per column (24 kB / 6 = 4 kB = 1024 x 32-bit).
  std::int64_t omem_bank_bytes = 4 * 1024;
  int requant_cycles = 2;
  // Shadow weight registers: the next reduction tile's weights load while a pass streams and
  // its pixels follow without a gap, so fill/drain is paid once per (spatial, cout) group.
  bool overlap_passes = false;
  // Power: the fraction of its RT-mode switching energy per cycle that the RT-only logic
  // (PCU datapath, OBJMEM, scheduler) burns in IR mode without clock and input gating.
  double ungated_activity = 0.3;
  double supply_v = facts::kVddNominal;
  // Mode switch: bytes scanned into PAMEM for RT (the clustered maps; default all of PAMEM).
  std::int64_t rt_reload_bytes = 64 * 1024;
  PowerParams power = PowerParams::defaults();  // the platform's (`mpbr.power.*`, `mpbr.clock.*`)
  ScanIo io{};                                  // the platform's (`mpbr.io.*`)

  std::int64_t input_bytes() const { return input_banks * input_bank_bytes; }
  int lanes() const { return rows * macs_per_pe; }  // reduction elements per tile
  std::int64_t acc_per_bank() const { return omem_bank_bytes / 4; }
  std::int64_t wmem_words() const { return wmem_bytes / (wmem_width_bits / 8); }
  // Declares `<prefix>.*` (prefix "mpbr.ir"); power and io stay the caller's to set.
  static SystolicParams declare(tlm::ParamRegistry& reg, const std::string& prefix,
                                int rows = facts::kRows, int cols = facts::kCols);
  void validate() const;  // std::invalid_argument naming the field
};

// One graph node's cost on the array.
struct IrLayerStats {
  std::string name, kind;  // kind: conv, upsample2x, concat
  int cin = 0, cout = 0, k = 0, stride = 0, in_h = 0, in_w = 0, out_h = 0, out_w = 0;
  std::int64_t macs = 0;
  std::uint64_t cycles = 0, stall_cycles = 0;
  double utilisation = 0;  // macs / (rows * cols * macs_per_pe * cycles)
  int spatial_tiles = 0, tile_h = 0, tile_w = 0, cout_tiles = 0, red_tiles = 0;
  std::uint64_t passes = 0;
  std::uint64_t stream_cycles = 0;  // sum over passes of the pixels streamed (cycles minus fill/drain, loads, stalls)
  // utilisation = tile_fill x stream_cycles / cycles; tile_fill = macs / (MAC lanes x
  // stream_cycles), the share of MAC lanes the tiles use (partial tiles leave lanes gated off).
  double tile_fill = 0;
  std::uint64_t wmem_reads = 0, wmem_writes = 0;    // 128-bit words
  std::uint64_t pamem_reads = 0, pamem_writes = 0;  // 32-bit words
  std::uint64_t omem_reads = 0, omem_writes = 0;    // 32-bit words
  std::uint64_t offchip_in_bytes = 0, offchip_weight_bytes = 0, offchip_out_bytes = 0;
  std::string loop_order;  // "spatial-outer" or "weights-outer" (the cheaper in traffic)
  Activity activity;       // for the power model (IR mode)
  double seconds = 0, energy_j = 0;
  std::uint64_t offchip_bytes() const { return offchip_in_bytes + offchip_weight_bytes + offchip_out_bytes; }
};

// IR -> RT: the four maps read out of OMEM, clustered, and scanned into PAMEM (Sec. III-B:
// "reloaded to PAMEM"; Sec. V-C: reported performance excludes it).
struct IrModeSwitch {
  std::uint64_t out_bytes = 0, in_bytes = 0;  // maps out (same bytes as the last layer's output), PAMEM in
  std::uint64_t scan_words = 0;
  double seconds = 0;
  std::uint64_t ir_cycles = 0;  // the same time in IR-clock cycles
};

struct IrRun {
  ir::QTensor output;
  std::vector<IrLayerStats> layers;  // one per graph node after the input
  Fidelity fidelity = Fidelity::Lt;
  std::int64_t macs = 0;
  std::uint64_t cycles = 0, stall_cycles = 0;
  double seconds = 0;      // cycles at the IR clock: on-array time, off-chip traffic excluded
  double utilisation = 0;  // macs / (96 * cycles)
  double energy_j = 0, power_mw = 0;  // gated (IR mode as built), over `seconds`
  double ungated_power_mw = 0;        // same work without clock/input gating
  double gating_saving = 0;           // 1 - power / ungated power (paper: ~0.32)
  double ungated_activity_for_published = 0;  // the ungated_activity that would give 0.32
  std::uint64_t offchip_bytes = 0;
  double offchip_seconds = 0;  // that traffic through the scan I/O (reported apart)
  IrModeSwitch mode_switch;
};

// Runs the network on the array: the output tensor (bit-exact to ir::run_int8) and the costs.
// Throws std::invalid_argument for a bad network/params/input, std::overflow_error when an
// OMEM accumulator wraps (the fault the reference reports), std::invalid_argument when a
// layer cannot be tiled onto the memories.
IrRun run_network(const ir::Network& net, const ir::QTensor& input, const SystolicParams& p, Fidelity fid);

// The run's costs as JSON (no tensor data): totals, "mode_switch", and "layers" (one object per
// node), for report.json and scripts.
nlohmann::json to_json(const IrRun& run);

}  // namespace rtlm::mpbr
