#pragma once
// Waveform writer for kernel and model signals: Value Change Dump text (IEEE 1364 §18), FST
// (GTKWave's compressed format, fst.hpp), or both at once, viewable in GTKWave. Output is
// deterministic: the same declarations and changes always give byte-identical files (no
// wall-clock date).
#include <concepts>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "tlm/time.hpp"
#include "tlm/trace/filter.hpp"

namespace tlm::trace {

class FstFile;  // fst.hpp

// A declared VCD signal; cheap to copy. A handle whose name the filter rejected is
// "disabled": changes through it cost one comparison and write nothing.
struct VcdHandle {
  static constexpr std::uint32_t kDisabled = 0xFFFF'FFFFu;
  std::uint32_t index = kDisabled;
  bool enabled() const { return index != kDisabled; }
};

// Streams one waveform: declare signals by dotted hierarchical name, then record changes in
// non-decreasing time. The writer owns everything about *what* is recorded (declarations,
// filter, window, compression); the file formats are outputs it feeds in step, a text VCD
// and/or an FST file, which therefore hold the same signals and the same changes.
//
// Semantics worth knowing:
//  - Changes are collected per output time step and written when time moves on, so
//    several changes of a signal at one time keep only the last, and a step that ends
//    on the already-written value writes nothing (value-change compression).
//  - Window [t0, t1) of the filter: changes before t0 only update the remembered
//    value; the first in-window activity writes "#t0 $dumpvars" with the values as of t0
//    (x for bits/vectors/integers never set, 0 for reals, as in Verilog); changes at or
//    after t1 are dropped.
//  - Time ticks are femtoseconds; a coarser timescale (10 fs .. 100 s, a power of ten)
//    divides them, merging changes that fall into one output tick.
class VcdWriter {
 public:
  enum class Kind : std::uint8_t { Bit, Vector, Integer, Real };

  // The files to write; an empty path means that format is not written.
  struct Files {
    std::string vcd;  // text VCD
    std::string fst;  // FST (GTKWave's writer; see fst.hpp for what it needs and leaves)
  };

  // Throws std::runtime_error if a file cannot be created, std::invalid_argument for
  // a timescale that is not 10^k fs (k = 0..17) or if both paths are empty.
  explicit VcdWriter(const std::string& path, TraceFilter filter = {},
                     Time timescale = Time::fs(1));  // text VCD only
  explicit VcdWriter(const Files& files, TraceFilter filter = {}, Time timescale = Time::fs(1));
  VcdWriter(const VcdWriter&) = delete;
  VcdWriter& operator=(const VcdWriter&) = delete;
  // Calls close(); errors are swallowed, so a writer destroyed while an exception
  // unwinds still leaves a complete, valid file.
  ~VcdWriter();

  // Declarations: allowed until the first change() (then std::logic_error). A name is
  // dot-separated, non-empty components without blanks ("cell.eib.ring0.busy"); it may
  // not repeat, nor be both a signal and a scope ("a.b" and "a.b.c"):
  // std::invalid_argument. Filtering does not change which declarations are legal.
  VcdHandle declare_bit(std::string_view name);
  VcdHandle declare_vector(std::string_view name, unsigned width);  // 1..64 bits
  VcdHandle declare_int(std::string_view name, unsigned bits = 32);  // 32 or 64
  VcdHandle declare_real(std::string_view name);

  // Value changes at time t (non-decreasing, else std::logic_error). Bit: any non-zero
  // value is 1. Vector/integer: the value is truncated to the declared width (signed
  // values as two's complement). Real: integers are converted to double.
  template <std::integral T>
  void change(VcdHandle h, Time t, T value) {
    if constexpr (std::is_signed_v<T>)
      change_signed(h, t, static_cast<std::int64_t>(value));
    else
      change_unsigned(h, t, static_cast<std::uint64_t>(value));
  }
  // Only for real signals (std::logic_error otherwise).
  void change(VcdHandle h, Time t, double value);
  // Sets a bit/vector/integer to x (unknown); not available for reals.
  void change_x(VcdHandle h, Time t);

  // Writes the pending time step and hands the text VCD to the OS. The next change at
  // the same time then starts a new block under the same time stamp. An FST file is
  // readable only once closed (fst.hpp), so flushing does not apply to it.
  void flush();
  // Also flush the VCD to the OS after every written time step (slower; useful to watch a
  // long run live or to survive a kill -9 with all but the last step on disk).
  void set_flush_each_step(bool on) { flush_each_step_ = on; }

  // Writes the pending step, the final time stamp (the latest time seen or `end`,
  // whichever is later, clipped to the window end) and closes the files. Idempotent;
  // changes after close throw std::logic_error.
  void close();
  void close(Time end);

  const TraceFilter& filter() const { return filter_; }
  std::size_t declared_count() const { return names_.size(); }
  std::size_t enabled_count() const { return signals_.size(); }
  bool writes_vcd() const { return text_.has_value(); }
  bool writes_fst() const { return fst_ != nullptr; }

 private:
  // Hot per-signal state, kept apart from names so a change touches one small record.
  struct Signal {
    std::uint64_t value = 0;    // current value (a real's bit pattern)
    std::uint64_t written = 0;  // value last written to the file
    std::uint64_t mask = 1;     // width mask for vectors/integers
    std::uint8_t width = 1;
    Kind kind = Kind::Bit;
    bool known = false;          // value is not x
    bool written_known = false;  // written value is not x
    bool dirty = false;          // on the pending step's list
    std::uint8_t id_len = 0;
    char id[6] = {};             // base-94 printable identifier code
    std::uint32_t fst = 0;       // the FST file's handle (0 without one)
  };
  // Cold per-signal data, only needed for the header.
  struct Decl {
    std::string name;
    Kind kind;
    unsigned width;
  };
  enum class Phase { Before, Inside, After };

  VcdHandle declare(std::string_view name, Kind kind, unsigned width);
  void change_unsigned(VcdHandle h, Time t, std::uint64_t v);
  void change_signed(VcdHandle h, Time t, std::int64_t v);
  void store(Phase ph, std::uint32_t index, std::uint64_t v, bool known);
  Phase advance(Time t);
  void start();
  void first_inside();
  void flush_step();
  void write_header();
  void write_dump(std::uint64_t tick);
  void write_value(const Signal& s) {
    if (text_) write_text(s);
    if (fst_) write_fst(s);
  }
  void write_text(const Signal& s);
  void write_fst(const Signal& s);
  void write_stamp(std::uint64_t tick);
  std::uint64_t tick_of(Time t) const { return scale_ == 1 ? t.value() : t.value() / scale_; }
  [[noreturn]] void backwards(Time t) const;

  // Before the outputs: a bad timescale must throw before a file is created.
  TraceFilter filter_;
  std::uint64_t scale_ = 1;  // femtoseconds per output tick
  std::string timescale_text_;
  int timescale_exponent_ = -15;  // the tick is 10^this seconds
  std::string name_;              // the first output's path, for messages
  std::optional<FileSink> text_;  // the text VCD
  std::unique_ptr<FstFile> fst_;

  std::vector<Signal> signals_;      // enabled signals, indexed by VcdHandle::index
  std::vector<Decl> decls_;          // parallel to signals_
  std::set<std::string, std::less<>> names_;  // every declared name, enabled or not
  std::vector<std::uint32_t> dirty_;  // signals changed in the pending step

  std::uint64_t now_ = 0;        // latest change time (fs)
  std::uint64_t step_tick_ = 0;  // output tick of the pending step
  std::uint64_t last_stamp_ = 0;
  bool have_stamp_ = false;      // some "#tick" has been written
  bool step_pending_ = false;
  bool started_ = false;         // first change seen: declarations closed, header out
  bool dumped_ = false;          // $dumpvars written
  bool dump_in_step_ = false;    // the pending step is the t0 step: it becomes $dumpvars
  bool closed_ = false;
  bool flush_each_step_ = false;
};

}  // namespace tlm::trace
