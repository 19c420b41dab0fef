#include "models/cell/cell_system.hpp"

#include <fmt/format.h>

namespace rtlm::cell {

std::uint64_t CellSystem::declare_memory(tlm::ParamRegistry& reg, std::uint64_t memory_default) {
  return static_cast<std::uint64_t>(
      reg.get_int("cell.memory", static_cast<std::int64_t>(memory_default), 1 << 20, std::int64_t{1} << 32, "bytes",
                  "XDR memory modelled per chip (host RAM is allocated for it; the blade had 512 MB per chip)"));
}

CellSystem::CellSystem(ModelContext& ctx, CellLevels levels, std::uint64_t memory_default)
    : ctx_(ctx), fidelity_(levels.cores), ic_fidelity_(levels.interconnect) {
  const Fidelity fidelity = levels.cores;
  if (ctx.params.get_enum("cell.interconnect.fidelity", "same", {"same", "lt"},
                          "EIB, XDR and BIF level: same = as the run (or as --fidelity auto chose); lt = the bus "
                          "booking formulas under at cores (docs/speed-accuracy.md measures the error)") == "lt") {
    if (levels.cores == Fidelity::Functional)
      throw tlm::ConfigError("cell.interconnect.fidelity = lt needs timed cores (the run is functional)");
    levels.interconnect = Fidelity::Lt;
    ic_fidelity_ = Fidelity::Lt;
  }
  // Either one level for all, or at cores over an lt interconnect (cell_system.hpp).
  const bool at_cores = levels.cores == Fidelity::At || levels.cores == Fidelity::Cycle;
  if (levels.interconnect != levels.cores && !(at_cores && levels.interconnect == Fidelity::Lt))
    throw tlm::ConfigError(fmt::format("cell: interconnect at {} under cores at {}: the levels must be equal, or at "
                                       "cores over an lt interconnect",
                                       to_string(levels.interconnect), to_string(levels.cores)));
  auto& reg = ctx.params;
  const auto hz = static_cast<std::uint64_t>(
      reg.get_int("cell.clock", 3'200'000'000, 1'000'000'000, 6'000'000'000, "Hz",
                  "core clock of PPE, SPEs and EIB (EIB at half); Kistler et al. 2006 and the TRE paper: 3.2 GHz, "
                  "the TRE paper also runs 2.4 GHz"));
  chips_ = static_cast<int>(reg.get_int("cell.chips", 1, 1, 2, "chips",
                                        "Cell chips; 2 = the 2-way SMP over the BIF (TRE paper's dual-Cell blade)"));
  spes_per_chip_ = static_cast<int>(
      reg.get_int("cell.spes", 8, 1, 8, "SPEs per chip", "SPEs in use on each chip (CBE: 8 per chip)"));
  memory_bytes_ = declare_memory(reg, memory_default);
  clock_ = std::make_unique<tlm::Clock>(hz, "cell.clock");
  costs_ = SpuCostTable::declare(reg, "cell.spu.cost");
  const Spe::Params sp = Spe::declare(reg, "cell.spe");
  const Mfc::Params mp = Mfc::declare(reg, "cell.mfc");
  const Ppe::Params pp = Ppe::declare(reg, "cell.ppe");

  CellInterconnectConfig ic;
  ic.core_hz = hz;
  ic.chips = chips_;
  ic.fidelity = levels.interconnect;
  ic_ = std::make_unique<CellInterconnect>(ctx, "cell", ic);

  // One host block for all chips, so data laid across the chips' memories (EA-contiguous) is
  // host-contiguous too.
  mem_.assign(static_cast<std::size_t>(chips_) * memory_bytes_, 0);
  for (int c = 0; c < chips_; ++c)
    map_.add({fmt::format("chip{}.xdr", c), memory_ea(c), memory_bytes_, mem_.data() + memory_ea(c),
              Endpoint{c, Ramp::MIC}, false});
  for (int c = 0; c < chips_; ++c) {
    for (int s = 0; s < spes_per_chip_; ++s) {
      const std::string name = fmt::format("cell.chip{}.spe{}", c, s);
      spes_.push_back(std::make_unique<Spe>(ctx, name, s, sp, mp, costs_, fidelity, *clock_, *ic_, map_,
                                            Endpoint{c, spe_ramp(s)}));
      // lt: the MFC's outstanding window holds a slot per piece for the unloaded latency,
      // which the interconnect computes exactly (mfc.hpp, set_idle_latency).
      CellInterconnect* ic_ptr = ic_.get();
      spes_.back()->mfc().set_idle_latency(
          [ic_ptr](const BusTransfer& t, tlm::Time at) { return ic_ptr->idle_latency(t, at); });
      LocalStore& ls = spes_.back()->ls();
      map_.add({name + ".ls", ls_ea(c, s), ls.size(), ls.data(), Endpoint{c, spe_ramp(s)}, false});
    }
    ppes_.push_back(std::make_unique<Ppe>(ctx, fmt::format("cell.chip{}.ppe", c), pp, fidelity, *clock_));
  }
}

CellSystem::~CellSystem() = default;

Spe& CellSystem::spe(int chip, int index) {
  if (chip < 0 || chip >= chips_ || index < 0 || index >= spes_per_chip_)
    throw std::out_of_range(fmt::format("no SPE {} on chip {} ({} chips x {} SPEs)", index, chip, chips_,
                                        spes_per_chip_));
  return *spes_[static_cast<std::size_t>(chip * spes_per_chip_ + index)];
}

Ppe& CellSystem::ppe(int chip) { return *ppes_.at(static_cast<std::size_t>(chip)); }

std::span<std::uint8_t> CellSystem::memory(int chip) {
  if (chip < 0 || chip >= chips_) throw std::out_of_range(fmt::format("no chip {} ({} chips)", chip, chips_));
  return {mem_.data() + memory_ea(chip), memory_bytes_};
}

std::span<std::uint8_t> CellSystem::all_memory() { return {mem_.data(), mem_.size()}; }

}  // namespace rtlm::cell
