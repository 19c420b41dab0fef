#include "tlm/trace/fst.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include <fstapi.h>

#include "tlm/output_file.hpp"

namespace tlm::trace {

namespace {

// Fixed header text instead of GTKWave's asctime() and "fstWriter": identical runs give
// identical files (the VCD writer's $date says the same).
constexpr char kDate[] = "RenderTLM simulation (fixed text: no wall-clock date)";
constexpr char kVersion[] = "RenderTLM tlm::trace::VcdWriter (GTKWave fstapi)";

}  // namespace

FstFile::FstFile(const std::string& path, int timescale_exponent) : name_(path) {
  if (timescale_exponent < -15 || timescale_exponent > 2)
    throw std::invalid_argument("FST timescale 1e" + std::to_string(timescale_exponent) +
                                " s is outside 1 fs .. 100 s");
  errno = 0;
  // Written as PATH.tmp and renamed by close(): PATH only ever holds a whole file.
  ctx_ = fstWriterCreate(partial_name(path).c_str(), /*use_compressed_hier=*/1);
  if (ctx_ == nullptr)
    throw std::runtime_error("cannot open trace file '" + path +
                             "': " + (errno != 0 ? std::strerror(errno) : "FST writer failed"));
  fstWriterSetDate(ctx_, kDate);
  fstWriterSetVersion(ctx_, kVersion);
  fstWriterSetTimescale(ctx_, timescale_exponent);
  // zlib for the value-change blocks (the writer's default, set here to say so), not the LZ4
  // that Verilator's tracer and vcd2fst pick: on a tre-benchmark `at` trace it gives half the
  // bytes of LZ4 for about 30 % more encoding time (docs/performance.md, "Trace formats").
  fstWriterSetPackType(ctx_, FST_WR_PT_ZLIB);
}

FstFile::~FstFile() {
  try {
    close();
  } catch (...) {
    // As VcdWriter: a destructor may run during unwinding; close() explicitly to see errors.
  }
}

void FstFile::scope(const std::string& name) {
  fstWriterSetScope(ctx_, FST_ST_VCD_MODULE, name.c_str(), nullptr);
}

void FstFile::upscope() { fstWriterSetUpscope(ctx_); }

std::uint32_t FstFile::var(Var type, unsigned width, const std::string& name) {
  fstVarType vt = FST_VT_VCD_WIRE;
  switch (type) {
    case Var::Wire: vt = FST_VT_VCD_WIRE; break;
    case Var::Integer: vt = FST_VT_VCD_INTEGER; break;
    case Var::Real: vt = FST_VT_VCD_REAL; break;
  }
  return fstWriterCreateVar(ctx_, vt, FST_VD_IMPLICIT, width, name.c_str(), 0);
}

void FstFile::time(std::uint64_t tick) { fstWriterEmitTimeChange(ctx_, tick); }

void FstFile::bits(std::uint32_t handle, unsigned width, std::uint64_t value) {
  char text[64];
  for (unsigned i = 0; i < width; ++i)
    text[i] = static_cast<char>('0' + ((value >> (width - 1 - i)) & 1));
  fstWriterEmitValueChange(ctx_, handle, text);
}

void FstFile::unknown(std::uint32_t handle, unsigned width) {
  char text[64];
  std::memset(text, 'x', width);
  fstWriterEmitValueChange(ctx_, handle, text);
}

void FstFile::real(std::uint32_t handle, double value) {
  fstWriterEmitValueChange(ctx_, handle, &value);
}

void FstFile::close() {
  if (ctx_ == nullptr) return;
  void* ctx = ctx_;
  ctx_ = nullptr;  // first: a throw below must not make the destructor close twice
  const bool seek_failed = fstWriterGetFseekFailed(ctx) != 0;
  fstWriterClose(ctx);
  if (seek_failed) {
    std::remove(partial_name(name_).c_str());
    throw std::runtime_error("write error (failed seek) on trace file '" + name_ + "'");
  }
  publish(partial_name(name_), name_);
}

}  // namespace tlm::trace
