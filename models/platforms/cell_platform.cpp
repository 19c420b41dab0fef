#include "models/platforms/cell_platform.hpp"

#include <fmt/format.h>

#include <optional>

#include "models/cell/cell_system.hpp"

namespace rtlm {

namespace {

using cell::CellSystem;
using cell::LsKind;
using cell::Spe;

class CellPlatform final : public Platform {
 public:
  CellPlatform(ModelContext& ctx, const PlatformInfo& info, const FidelityRequest& fidelity) : ctx_(ctx) {
    auto& reg = ctx.params;
    pattern_ = reg.get_enum("cell.traffic.pattern", "memory", {"memory", "ring", "far-memory"},
                            "DMA traffic per frame: every SPE streams gets from its chip's memory, puts to a "
                            "ring-neighbour SPE's local store, or (2 chips) gets from the other chip's memory");
    bytes_ = static_cast<std::uint64_t>(reg.get_int("cell.traffic.bytes", 1 << 20, 16384, std::int64_t{1} << 32,
                                                    "bytes", "bytes each SPE moves per frame"));
    size_ = static_cast<std::uint32_t>(reg.get_int("cell.traffic.size", 16384, 16, 16384, "bytes",
                                                   "DMA command size (a multiple of 16)"));
    depth_ = static_cast<int>(reg.get_int("cell.traffic.depth", 4, 1, 16, "commands",
                                          "commands in flight per SPE (one tag group each)"));
    const int spes = static_cast<int>(reg.get_int("cell.spes", 8, 1, 8, "SPEs per chip",
                                                  "SPEs in use on each chip (CBE: 8 per chip)"));
    const int chips = static_cast<int>(reg.get_int("cell.chips", 1, 1, 2, "chips",
                                                   "Cell chips; 2 = the 2-way SMP over the BIF (TRE paper's dual-Cell blade)"));
    cell::CellLevels levels;
    if (fidelity.tolerance) {
      // The class: the DMA pattern, and whether more than one SPE moves data (one SPE: no
      // ring or memory contention).
      const int active = spes * (pattern_ == "far-memory" ? 1 : chips);
      const std::string cls = fmt::format("cell/{}/{}", pattern_, active == 1 ? "single" : "multi");
      auto_ = choose(FidelityBounds::builtin(), cls, *fidelity.tolerance, {{"cores", "at"}, {"interconnect", "at"}});
      levels = {auto_->level("cores"), auto_->level("interconnect")};
      fid_ = levels.cores;
    } else {
      // auto: one SPE has nothing to contend with, so lt is within its tested bound of at.
      fid_ = require_level(info, fidelity.level, spes == 1 ? Fidelity::Lt : Fidelity::At);
      levels = fid_;
    }
    if (size_ % 16 != 0)
      throw tlm::ConfigError(fmt::format("cell.traffic.size = {} is not a multiple of 16 (MFC size rule)", size_));
    cell_ = std::make_unique<CellSystem>(ctx, levels);
    if (pattern_ == "far-memory" && cell_->chips() < 2)
      throw tlm::ConfigError("cell.traffic.pattern = far-memory needs cell.chips = 2");
    if (pattern_ == "ring" && cell_->spes_per_chip() % 2 != 0)
      throw tlm::ConfigError("cell.traffic.pattern = ring pairs SPEs: cell.spes must be even");
    for (int c = 0; c < cell_->chips(); ++c)
      for (int s = 0; s < cell_->spes_per_chip(); ++s)
        buffers_.push_back(cell_->spe(c, s).alloc("traffic", size_ * static_cast<std::uint32_t>(depth_),
                                                  LsKind::Buffer, 128));
  }

  Fidelity fidelity() const override { return fid_; }
  nlohmann::json fidelity_auto() const override {
    return auto_ ? auto_->to_json(FidelityBounds::builtin()) : nlohmann::json(nullptr);
  }

  tlm::Co<void> frame(int) override {
    std::vector<std::unique_ptr<tlm::Event>> done;
    std::vector<tlm::Event*> evs;
    for (int c = 0; c < (pattern_ == "far-memory" ? 1 : cell_->chips()); ++c)
      for (int s = 0; s < cell_->spes_per_chip(); ++s) {
        done.push_back(std::make_unique<tlm::Event>(ctx_.sim, fmt::format("cell.chip{}.spe{}.frame_done", c, s)));
        evs.push_back(done.back().get());
        Spe& spe = cell_->spe(c, s);
        tlm::Event& ev = *done.back();
        spe.start("traffic", [this, &spe, &ev, c, s]() -> tlm::Co<void> {
          co_await stream(spe, c, s);
          ev.notify(tlm::Time::zero());
        });
      }
    co_await tlm::all_of(evs);
  }

  nlohmann::json summary() const override {
    std::uint64_t bytes = bytes_ * static_cast<std::uint64_t>(cell_->spes_per_chip()) *
                          static_cast<std::uint64_t>(pattern_ == "far-memory" ? 1 : cell_->chips());
    return {{"pattern", pattern_},
            {"chips", cell_->chips()},
            {"spes_per_chip", cell_->spes_per_chip()},
            {"clock_hz", cell_->core_hz()},
            {"levels", {{"cores", to_string(cell_->fidelity())}, {"interconnect", to_string(cell_->interconnect_fidelity())}}},
            {"bytes_per_frame", bytes}};
  }

 private:
  tlm::Co<void> stream(Spe& spe, int chip, int s) {
    static constexpr int kPair[8] = {2, 3, 0, 1, 6, 7, 4, 5};  // ring neighbours (docs/cell.md)
    const std::uint32_t buf = buffers_[static_cast<std::size_t>(chip * cell_->spes_per_chip() + s)];
    const std::uint32_t all = depth_ == 32 ? 0xffffffffu : (1u << depth_) - 1;
    const std::uint64_t region = cell_->memory_bytes() / 8;
    std::uint64_t moved = 0, off = 0;
    while (moved < bytes_) {
      for (int t = 0; t < depth_ && moved < bytes_; ++t) {
        const std::uint32_t lsa = buf + static_cast<std::uint32_t>(t) * size_;
        const auto tag = static_cast<std::uint32_t>(t);
        if (pattern_ == "ring") {
          co_await spe.mfc().put(lsa, cell_->ls_ea(chip, kPair[s]) + buf + static_cast<std::uint32_t>(t) * size_,
                                 size_, tag);
        } else {
          const int home = pattern_ == "far-memory" ? 1 : chip;
          co_await spe.mfc().get(lsa, cell_->memory_ea(home) + static_cast<std::uint64_t>(s) * region + off, size_,
                                 tag);
          off = (off + size_) % (region - size_ + 1);
        }
        moved += size_;
      }
      co_await spe.mfc().wait_tags(all, true);
    }
    co_await spe.sync();
  }

  ModelContext& ctx_;
  Fidelity fid_ = Fidelity::At;
  std::optional<AutoChoice> auto_;
  std::string pattern_;
  std::uint64_t bytes_ = 0;
  std::uint32_t size_ = 0;
  int depth_ = 0;
  std::unique_ptr<CellSystem> cell_;
  std::vector<std::uint32_t> buffers_;
};

}  // namespace

PlatformInfo cell_platform_info() {
  PlatformInfo info;
  info.name = "cell";
  info.description = "Cell BE: PPE, 1-8 SPEs per chip, EIB, XDR, 2-way SMP over the BIF (DMA traffic for now)";
  info.levels = {Fidelity::Functional, Fidelity::Lt, Fidelity::At};
  info.build = [levels = info.levels](ModelContext& ctx, const FidelityRequest& fidelity) {
    const PlatformInfo self{"cell", "", levels, {}};
    return std::unique_ptr<Platform>(new CellPlatform(ctx, self, fidelity));
  };
  return info;
}

}  // namespace rtlm
