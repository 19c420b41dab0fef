#include "models/mpbr/rt_controller.hpp"

#include <stdexcept>

#include <fmt/format.h>

namespace rtlm::mpbr {

RihdParams RihdParams::declare(tlm::ParamRegistry& reg, const std::string& prefix) {
  RihdParams p;
  p.decode_cycles = static_cast<int>(
      reg.get_int(prefix + ".rihd.decode_cycles", p.decode_cycles, 0, 64, "cycles",
                  "cycles of one RIHD lookup (BBIF, AABB ID, TMGA) (assumed: one register "
                  "read; the paper gives none)"));
  return p;
}

void Rihd::program(const ObjMem& mem, const std::vector<RihdEntry>& entries) {
  if (entries.size() != mem.bboxes())
    throw tlm::ConfigError(fmt::format("RIHD: {} entries for the {} BBOXes in OBJMEM (one per AABB ID)",
                                       entries.size(), mem.bboxes()));
  std::vector<std::uint64_t> tmga(entries.size());
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const RihdEntry& e = entries[i];
    if (e.kind == BboxKind::Empty && e.triangles != 0)
      throw tlm::ConfigError(fmt::format("RIHD entry {}: an empty BBOX (EBBOX) with {} triangles", i, e.triangles));
    if (std::uint64_t{e.first_triangle} + e.triangles > mem.triangles())
      throw tlm::ConfigError(fmt::format("RIHD entry {}: triangles {}..{} beyond the {} in OBJMEM", i,
                                         e.first_triangle, std::uint64_t{e.first_triangle} + e.triangles,
                                         mem.triangles()));
    tmga[i] = e.triangles == 0 ? 0 : mem.triangle_addr(e.first_triangle);
  }
  entries_ = entries;
  tmga_ = std::move(tmga);
  bbif_.assign(entries_.size(), false);
}

void Rihd::check(std::uint32_t id) const {
  if (id >= entries_.size())
    throw std::out_of_range(fmt::format("RIHD: AABB ID {} with {} BBOXes programmed", id, entries_.size()));
}

void Rihd::set_bbif(std::uint32_t aabb_id, bool hit) {
  check(aabb_id);
  bbif_[aabb_id] = hit;
}

void Rihd::clear_flags() {
  bbif_.assign(entries_.size(), false);
}

RihdDecode Rihd::decode(std::uint32_t aabb_id) const {
  check(aabb_id);
  const RihdEntry& e = entries_[aabb_id];
  return {bbif_[aabb_id], aabb_id, e.kind, tmga_[aabb_id], e.triangles,
          static_cast<std::uint32_t>(p_.decode_cycles)};
}

std::vector<std::uint32_t> Rihd::hits(BboxKind kind) const {
  std::vector<std::uint32_t> out;
  for (std::uint32_t i = 0; i < entries_.size(); ++i)
    if (bbif_[i] && entries_[i].kind == kind) out.push_back(i);
  return out;
}

const char* to_string(Light l) {
  switch (l) {
    case Light::Ambient:
      return "ambient";
    case Light::Diffuse:
      return "diffuse";
    case Light::Specular:
      return "specular";
  }
  return "?";
}

void ShadingRegisters::clear() {
  regs_ = {};
  flags_ = 0;
}

std::uint32_t ShadingRegisters::accumulate(Light l, const Rgb& rgb, Pcu& pcu) {
  Rgb& r = regs_[static_cast<std::size_t>(l)];
  std::uint32_t cycles = 0;
  for (std::size_t ch = 0; ch < 3; ++ch) {
    const PcuResult s = pcu.add(r.c[ch], rgb.c[ch]);
    r.c[ch] = s.value;
    cycles += s.cycles;
    flags_ |= s.flags & kSaturated;
  }
  return cycles;
}

Rgb ShadingRegisters::total(Pcu& pcu, std::uint32_t* cycles) {
  Rgb out;
  std::uint32_t n = 0;
  for (std::size_t ch = 0; ch < 3; ++ch) {
    const PcuResult a = pcu.add(regs_[0].c[ch], regs_[1].c[ch]);
    const PcuResult b = pcu.add(a.value, regs_[2].c[ch]);
    out.c[ch] = b.value;
    n += a.cycles + b.cycles;
    flags_ |= (a.flags | b.flags) & kSaturated;
  }
  if (cycles != nullptr) *cycles = n;
  return out;
}

void RtController::illegal(const char* what) const {
  throw std::logic_error(fmt::format("RT controller: {} while {} (task {})", what,
                                     stage_ == Stage::None ? "idle" : to_string(stage_), task_));
}

void RtController::start(std::uint64_t task) {
  if (stage_ != Stage::None) illegal("start of a new task");
  task_ = task;
  stage_ = Stage::Bbox;
}

void RtController::to_triangles(const Rihd& rihd) {
  if (stage_ != Stage::Bbox) illegal("triangle evaluation");
  if (rihd.hits(BboxKind::Target).empty()) illegal("triangle evaluation without a TBBOX hit");
  stage_ = Stage::Triangle;
}

void RtController::to_shade(const Rihd& rihd) {
  if (stage_ == Stage::Bbox) {
    if (!rihd.hits(BboxKind::Target).empty()) illegal("shading before the hit TBBOXes' triangles");
    if (rihd.hits(BboxKind::Empty).empty()) illegal("shading with no BBOX hit");
  } else if (stage_ != Stage::Triangle) {
    illegal("shading");
  }
  stage_ = Stage::Shade;
}

void RtController::finish(const Rihd& rihd) {
  if (stage_ == Stage::Bbox) {
    if (!rihd.hits(BboxKind::Target).empty() || !rihd.hits(BboxKind::Empty).empty())
      illegal("finishing a task whose BBOXes were hit");
  } else if (stage_ != Stage::Shade) {
    illegal("finishing");
  }
  stage_ = Stage::None;
  ++done_;
}

void RtController::charge(std::uint32_t cycles) {
  if (stage_ == Stage::None) illegal("charging cycles");
  cycles_[static_cast<std::size_t>(stage_)] += cycles;
}

}  // namespace rtlm::mpbr
