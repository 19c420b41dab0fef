#pragma once
// A Mobile-PBR PE's RT control state (JSSC 2025, Sec. IV-A, Fig. 13(b)):
//   - the RT controller (RTC): the PE task ID and which evaluator runs -- the BBOX intersection
//     evaluator (BBIE), the triangle intersection evaluator (TIE) or the object shader (OS) --
//     with the legal order of a ray task (Sec. III-A, Fig. 8(b)): BBOX first; triangles only if
//     a target BBOX (TBBOX) was hit; shading after the triangles, or straight after the BBOX
//     stage when only empty BBOXes (EBBOX, light transport only) were hit; a miss ends the task;
//   - the RT intersection hashmap decoder (RIHD): per BBOX of the object in OBJMEM its
//     intersection flag (BBIF), its AABB ID and its triangle mesh group address (TMGA: where
//     in OBJMEM the triangles inside it start, and how many);
//   - the shading registers, which accumulate the PCU's ambient, diffuse and specular results
//     per colour channel (Sec. IV-A: "The PCU results are stored in local shading registers
//     for lighting effect accumulation").
// The evaluators' arithmetic (slab test, ray-triangle test, lighting) is firmware on the PCU
// (the PE ray-tracing kernel); these classes hold and check the state it goes through, and
// charge their own cycles. Misuse by firmware (an illegal stage order, an AABB ID out of
// range) is std::logic_error / std::out_of_range naming it; a bad RIHD program is
// tlm::ConfigError naming the entry.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "models/mpbr/objmem.hpp"
#include "models/mpbr/pcu.hpp"
#include "models/mpbr/workload.hpp"
#include "tlm/config.hpp"

namespace rtlm::mpbr {

// ---- RIHD ---------------------------------------------------------------------------------
enum class BboxKind : std::uint8_t {
  Target,  // TBBOX: holds triangles to test and shade
  Empty,   // EBBOX: records light transport / shadow only, no triangles (Sec. III-A)
};

// What the firmware programs per BBOX (AABB ID = index of the BBOX in OBJMEM).
struct RihdEntry {
  BboxKind kind = BboxKind::Target;
  std::uint32_t first_triangle = 0;  // index into OBJMEM's triangles
  std::uint32_t triangles = 0;       // 0 for an EBBOX
};

// The decoder's output for one AABB ID.
struct RihdDecode {
  bool bbif = false;
  std::uint32_t aabb_id = 0;
  BboxKind kind = BboxKind::Target;
  std::uint64_t tmga = 0;  // OBJMEM byte address of the group's first triangle
  std::uint32_t triangles = 0;
  std::uint32_t cycles = 0;
};

struct RihdParams {
  int decode_cycles = 1;  // assumed: one register read
  static RihdParams declare(tlm::ParamRegistry& reg, const std::string& prefix);  // "mpbr.pe"
};

class Rihd {
 public:
  explicit Rihd(const RihdParams& p = {}) : p_(p) {}
  // One entry per BBOX in `mem`, in AABB ID order; each TBBOX's triangle range inside the
  // triangles loaded, an EBBOX with none. tlm::ConfigError naming the entry otherwise (the
  // previous program stays). Clears every BBIF.
  void program(const ObjMem& mem, const std::vector<RihdEntry>& entries);
  std::size_t size() const { return entries_.size(); }
  // The BBOX evaluator's verdict for the current ray.
  void set_bbif(std::uint32_t aabb_id, bool hit);
  void clear_flags();  // a new ray
  RihdDecode decode(std::uint32_t aabb_id) const;
  // The BBOXes hit, in AABB ID order, by kind.
  std::vector<std::uint32_t> hits(BboxKind kind) const;

 private:
  void check(std::uint32_t id) const;
  RihdParams p_;
  std::vector<RihdEntry> entries_;
  std::vector<std::uint64_t> tmga_;
  std::vector<bool> bbif_;
};

// ---- Shading registers --------------------------------------------------------------------
enum class Light : std::uint8_t { Ambient, Diffuse, Specular };
const char* to_string(Light l);

struct Rgb {
  std::array<std::int64_t, 3> c{};  // raw fixed point in the PCU's format
  bool operator==(const Rgb&) const = default;
};

class ShadingRegisters {
 public:
  ShadingRegisters() { clear(); }
  void clear();  // a new ray task
  // reg[l] += rgb on the PCU (three adds, at its width and overflow rule); returns the cycles.
  std::uint32_t accumulate(Light l, const Rgb& rgb, Pcu& pcu);
  const Rgb& get(Light l) const { return regs_[static_cast<std::size_t>(l)]; }
  // ambient + diffuse + specular per channel on the PCU (six adds): the pixel's colour.
  Rgb total(Pcu& pcu, std::uint32_t* cycles = nullptr);
  // Some accumulation saturated (or wrapped) since clear(): kSaturated, as the PCU flags it.
  std::uint8_t flags() const { return flags_; }

 private:
  std::array<Rgb, 3> regs_{};
  std::uint8_t flags_ = 0;
};

// ---- RT controller ------------------------------------------------------------------------
class RtController {
 public:
  // Idle -> BBOX evaluation of `task` (logic_error if a task is running).
  void start(std::uint64_t task);
  // BBOX -> triangle evaluation: needs a TBBOX hit in `rihd`.
  void to_triangles(const Rihd& rihd);
  // BBOX (only EBBOXes hit) or triangles -> shading.
  void to_shade(const Rihd& rihd);
  // Shading done, or BBOX stage with no hit at all (the rest is skipped) -> idle.
  void finish(const Rihd& rihd);
  // Cycles the evaluator now running spent (charged by the firmware from the PCU results).
  void charge(std::uint32_t cycles);

  bool busy() const { return stage_ != Stage::None; }
  Stage stage() const { return stage_; }  // None = idle
  std::uint64_t task() const { return task_; }
  std::uint64_t tasks_done() const { return done_; }
  // Cycles per stage (BBOX, triangle, shade) over every task so far: the shares the
  // scheduling model's synthetic tasks assume (mpbr.workload.bbox_share / triangle_share).
  std::uint64_t cycles(Stage s) const { return cycles_[static_cast<std::size_t>(s)]; }

 private:
  [[noreturn]] void illegal(const char* what) const;
  Stage stage_ = Stage::None;
  std::uint64_t task_ = 0;
  std::uint64_t done_ = 0;
  std::array<std::uint64_t, 4> cycles_{};
};

}  // namespace rtlm::mpbr
