#pragma once
// One Cell BE system assembled from configuration: 1 or 2 chips (2-way SMP over the BIF),
// each with a PPE, 1-8 SPEs (local store, MFC) and its XDR memory, joined by the EIB. The
// parameters are `cell.*`; firmware reaches the parts through spe()/ppe()/memory().
//
// Effective-address map (our choice; the real one is set by the OS and does not change timing):
//   chip c's XDR memory     [c * memory_bytes, (c + 1) * memory_bytes)
//   chip c SPE s local store 0x4000'0000'0000 + (8c + s) * 1 MiB, 256 KB each
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "models/cell/address_map.hpp"
#include "models/cell/cell_interconnect.hpp"
#include "models/cell/mfc.hpp"
#include "models/cell/ppe.hpp"
#include "models/cell/spe.hpp"
#include "models/cell/spu_costs.hpp"
#include "models/common/context.hpp"

namespace rtlm::cell {

// The levels of the two halves of a Cell system: the cores (SPEs with their MFCs, PPEs) and the
// interconnect behind them (EIB, XDR/MIC, BIF). An at MFC drives an lt interconnect (each
// 128-byte piece is one lt_delay: the at queues, ordering and outstanding window, with the
// bus's booking formulas instead of its arbiter); an lt MFC never uses an at interconnect's
// arbiter, so interconnect above cores is rejected.
struct CellLevels {
  Fidelity cores = Fidelity::At;
  Fidelity interconnect = Fidelity::At;
  CellLevels() = default;
  CellLevels(Fidelity both) : cores(both), interconnect(both) {}  // NOLINT: one level for all
  CellLevels(Fidelity c, Fidelity i) : cores(c), interconnect(i) {}
};

class CellSystem {
 public:
  static constexpr std::uint64_t kLsBase = 0x4000'0000'0000ULL;
  static constexpr std::uint64_t kLsStride = 1ULL << 20;

  // Declares every `cell.*` parameter and builds the system at `levels` (one Fidelity: the same
  // for all). `memory_default` is cell.memory's default (a platform that knows what it stores
  // sizes it).
  CellSystem(ModelContext& ctx, CellLevels levels, std::uint64_t memory_default = 64ULL << 20);
  // Declares cell.memory (bytes per chip) as the constructor does and returns it: a platform
  // estimates the host memory it will allocate before it builds the system.
  static std::uint64_t declare_memory(tlm::ParamRegistry& reg, std::uint64_t memory_default = 64ULL << 20);
  ~CellSystem();

  int chips() const { return chips_; }
  int spes_per_chip() const { return spes_per_chip_; }
  std::uint64_t core_hz() const { return clock_->hz(); }
  const tlm::Clock& clock() const { return *clock_; }
  Fidelity fidelity() const { return fidelity_; }  // the cores' level
  Fidelity interconnect_fidelity() const { return ic_fidelity_; }
  Spe& spe(int chip, int index);
  Ppe& ppe(int chip);
  CellInterconnect& interconnect() { return *ic_; }
  const AddressMap& address_map() const { return map_; }
  // Chip c's main memory: host bytes and its effective address.
  std::span<std::uint8_t> memory(int chip);
  // Every chip's memory as one block: EA e is all_memory()[e].
  std::span<std::uint8_t> all_memory();
  std::uint64_t memory_ea(int chip) const { return static_cast<std::uint64_t>(chip) * memory_bytes_; }
  std::uint64_t memory_bytes() const { return memory_bytes_; }
  std::uint64_t ls_ea(int chip, int spe) const {
    return kLsBase + static_cast<std::uint64_t>(chip * 8 + spe) * kLsStride;
  }

 private:
  ModelContext& ctx_;
  Fidelity fidelity_;
  Fidelity ic_fidelity_;
  int chips_ = 1;
  int spes_per_chip_ = 8;
  std::uint64_t memory_bytes_ = 0;
  std::unique_ptr<tlm::Clock> clock_;
  std::vector<std::uint8_t> mem_;
  AddressMap map_;
  SpuCostTable costs_;
  std::unique_ptr<CellInterconnect> ic_;
  std::vector<std::unique_ptr<Spe>> spes_;
  std::vector<std::unique_ptr<Ppe>> ppes_;
};

}  // namespace rtlm::cell
