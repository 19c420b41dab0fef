#pragma once
// Chrome trace-event JSON writer (opens in ui.perfetto.dev and chrome://tracing):
//   {"traceEvents":[ ... ],"displayTimeUnit":"ns"}
// streamed to disk through a bounded buffer, one event per line. Times are written in
// microseconds as exact decimal text of the integer femtoseconds (1234567 fs ->
// 0.001234567), never through floating point, so output is deterministic.
#include <concepts>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include <nlohmann/json.hpp>

#include "tlm/time.hpp"
#include "tlm/trace/filter.hpp"

namespace tlm::trace {

// Pre-serialised event arguments: the text of one JSON object ("{\"bytes\":128}"),
// copied verbatim; the fast alternative to building an nlohmann::json per event.
struct RawJson {
  std::string_view text;
};

// Streams one trace-event file. Each track (model instance) is a thread of process 1
// ("rtlm"), tid = track index + 1; tid 0 carries counters not tied to a track.
//
// Filtering: an event of track T named E passes the name filter if T matches (an entry
// naming a track enables the whole track) or "T.E" matches. Free counters use "G.E"
// for group G. Window: a complete event is written if [begin, end) overlaps the
// window (it is not clipped); instants, counters and flow points if their time is in it.
// Metadata for a track is written with its first event, so filtered-out tracks leave
// no trace.
class PerfettoWriter {
 public:
  // Throws std::runtime_error if the file cannot be created.
  explicit PerfettoWriter(const std::string& path, TraceFilter filter = {},
                          std::string process_name = "rtlm");
  PerfettoWriter(const PerfettoWriter&) = delete;
  PerfettoWriter& operator=(const PerfettoWriter&) = delete;
  // Calls close(), errors swallowed: an exception in the run still leaves valid JSON.
  ~PerfettoWriter();

  // Registers a track; the same name again returns the same index. Allowed any time.
  int track(std::string name);
  const std::string& track_name(int track) const;
  std::size_t track_count() const { return tracks_.size(); }
  // Events written so far (slices, instants, counters, flows; not track metadata): 0 at the
  // end of a run means the filter and window matched nothing.
  std::uint64_t events_written() const { return events_written_; }

  // "X": a slice [begin, end) on a track (std::invalid_argument if end < begin). args
  // must be a JSON object (std::invalid_argument otherwise); raw text is not checked.
  void complete(int track, std::string_view name, Time begin, Time end);
  void complete(int track, std::string_view name, Time begin, Time end,
                const nlohmann::json& args);
  void complete(int track, std::string_view name, Time begin, Time end, RawJson args);

  // "i": a thread-scoped instant.
  void instant(int track, std::string_view name, Time t);
  void instant(int track, std::string_view name, Time t, const nlohmann::json& args);

  // "C": a counter sample, named "T.E" (or "G.E") with the value in args.value.
  // Non-finite doubles are written as null (JSON has no NaN).
  void counter(int track, std::string_view name, Time t, double value);
  void counter(std::string_view group, std::string_view name, Time t, double value);
  template <std::integral T>
  void counter(int track, std::string_view name, Time t, T value) {
    Track& tr = get(track);
    counter_sample(&tr, tr.name, name, t, Number::of(value));
  }
  template <std::integral T>
  void counter(std::string_view group, std::string_view name, Time t, T value) {
    check_open();
    counter_sample(nullptr, group, name, t, Number::of(value));
  }

  // "s" / "f": the two ends of a flow arrow (e.g. a request and its response), each on
  // its own track; the id pairs them. Each end attaches to the slice enclosing its time
  // on its track (the end with "bp":"e").
  void flow_begin(int track, std::string_view name, Time t, std::uint64_t id);
  void flow_end(int track, std::string_view name, Time t, std::uint64_t id);

  // Hands buffered events to the OS (the file is not valid JSON until close()).
  void flush() { if (!closed_) sink_.flush(); }
  // Writes the closing "]}" and closes the file; idempotent. Events after close throw
  // std::logic_error.
  void close();

  const TraceFilter& filter() const { return filter_; }

 private:
  // Per-track state, decided once at registration so events cost no string matching
  // unless the filter singles out individual events of the track.
  struct Track {
    std::string name;
    std::string tid;       // decimal text, preformatted
    bool all = false;      // the track name matches: every event passes
    bool some = false;     // some "name.<event>" may match
    bool announced = false;
  };
  // A counter value: a double, or an integer of either signedness kept exact.
  struct Number {
    double real = 0;
    std::uint64_t magnitude = 0;
    bool is_int = false;
    bool negative = false;
    template <std::integral T>
    static Number of(T v) {
      Number n;
      n.is_int = true;
      if constexpr (std::is_signed_v<T>) {
        // -(v + 1) + 1 stays in range even for the most negative value.
        if (v < 0) {
          n.negative = true;
          n.magnitude = static_cast<std::uint64_t>(-(static_cast<std::int64_t>(v) + 1)) + 1;
          return n;
        }
      }
      n.magnitude = static_cast<std::uint64_t>(v);
      return n;
    }
  };

  Track& get(int track);
  bool pass(Track& t, std::string_view event);
  bool pass_free(std::string_view group, std::string_view event);
  void begin_event(char ph, const Track* t, std::string_view name, Time ts);
  void end_event();
  void announce(Track& t);
  bool want_complete(Track& t, std::string_view name, Time begin, Time end);
  void write_complete(Track& t, std::string_view name, Time begin, Time end,
                      std::string_view args);
  // tr == nullptr: a free counter of `group` on tid 0.
  void counter_sample(Track* tr, std::string_view group, std::string_view name, Time t,
                      Number v);
  void write_string(std::string_view s);  // quoted and escaped
  void write_us(Time t);                  // exact microseconds
  void check_open() const;

  FileSink sink_;
  TraceFilter filter_;
  std::string process_name_;
  std::vector<Track> tracks_;
  std::map<std::string, int, std::less<>> track_index_;  // registration only
  std::string scratch_;  // reused for "track.event" when the filter needs it
  bool first_event_ = true;
  bool closed_ = false;
  std::uint64_t events_written_ = 0;
};

}  // namespace tlm::trace
