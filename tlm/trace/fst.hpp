#pragma once
// FST (GTKWave's Fast Signal Trace) output for VcdWriter: a small C++ face on GTKWave's own
// writer, fstapi.c, compiled from the copy Debian's verilator package installs
// (cmake/RtlmFst.cmake). VcdWriter decides what is written and when (declarations, filter,
// window, value-change compression); this class only encodes it. docs/architecture.md
// ("Tracing") says why the format is written by GTKWave's code rather than ours.
#include <cstdint>
#include <string>

namespace tlm::trace {

// One FST file being written. Not copyable; closes from its destructor.
//
// What GTKWave's writer does that a caller should know:
//  - The file is complete only after close(): the hierarchy, signal geometry and the header's
//    counts are written last, so a process killed with SIGKILL leaves an unreadable file (and
//    `path.hier` beside it). Exceptions and Ctrl-C end through close() like the VCD does.
//  - Value changes are kept in memory and compressed a block at a time: up to 128 MiB of
//    encoded changes per block (FST_BREAK_SIZE), so memory is bounded, but by that, not 64 KiB.
//  - Besides `path` it creates `path.hier` (removed at close) and four anonymous tmpfile()s.
//  - Output is deterministic: the header's date and writer version, which GTKWave fills with
//    the wall-clock time and its own name, are overwritten with fixed text.
//  - Its zlib level 9 (time tables, geometry) is capped at 6 by the build (fst_zlib_level.c).
class FstFile {
 public:
  enum class Var : std::uint8_t { Wire, Integer, Real };

  // Creates `path` for a timescale of 10^exponent seconds (-15 = 1 fs .. 2 = 100 s); throws
  // std::runtime_error naming the file if it cannot be created.
  FstFile(const std::string& path, int timescale_exponent);
  FstFile(const FstFile&) = delete;
  FstFile& operator=(const FstFile&) = delete;
  ~FstFile();  // close(), errors swallowed

  // Declarations, before the first time(): a scope tree walked depth-first.
  void scope(const std::string& name);
  void upscope();
  // A variable in the current scope; the returned handle (>= 1) names it in the value calls.
  // `name` is what viewers show ("busy", "depth [5:0]"); `width` 1..64 bits (reals: 64).
  std::uint32_t var(Var type, unsigned width, const std::string& name);

  // Time stamps strictly increase; values apply to the latest stamp (the first stamp's values
  // are the initial ones, VCD's $dumpvars).
  void time(std::uint64_t tick);
  // The low `width` bits of `value`, most significant first.
  void bits(std::uint32_t handle, unsigned width, std::uint64_t value);
  void unknown(std::uint32_t handle, unsigned width);  // all x
  void real(std::uint32_t handle, double value);

  // Writes the hierarchy, geometry and header and closes the file; idempotent. Throws
  // std::runtime_error if GTKWave's writer reported a failed seek (its only error report:
  // it does not check its writes, so a full disk leaves a truncated file unreported).
  void close();
  const std::string& name() const { return name_; }

 private:
  void* ctx_ = nullptr;  // fstWriterContext*
  std::string name_;
};

}  // namespace tlm::trace
