#include "verification/kernel_diff/program.hpp"

#include <algorithm>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <tuple>

namespace kdiff {
namespace {

// splitmix64: a fixed generator, so a seed names the same program on every platform.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : s_(seed * 0x9E3779B97F4A7C15ULL + 0x1234567ULL) {}
  std::uint64_t next() {
    std::uint64_t z = (s_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  int range(int lo, int hi) {  // inclusive
    return lo + static_cast<int>(next() % static_cast<std::uint64_t>(hi - lo + 1));
  }
  bool chance(int percent) { return range(0, 99) < percent; }
  // An index drawn with the given weights.
  int pick(const std::vector<int>& w) {
    int total = 0;
    for (int x : w) total += x;
    int r = range(0, total - 1);
    for (std::size_t i = 0; i < w.size(); ++i) {
      if (r < w[i]) return static_cast<int>(i);
      r -= w[i];
    }
    return static_cast<int>(w.size()) - 1;
  }

 private:
  std::uint64_t s_;
};

std::vector<int> distinct_events(Rng& r, int events, int n) {
  std::vector<int> all(static_cast<std::size_t>(events));
  for (int i = 0; i < events; ++i) all[static_cast<std::size_t>(i)] = i;
  for (int i = events - 1; i > 0; --i) std::swap(all[static_cast<std::size_t>(i)], all[static_cast<std::size_t>(r.range(0, i))]);
  all.resize(static_cast<std::size_t>(std::min(n, events)));
  return all;
}

// One event notification or cancel, a signal write or read: what threads and methods share.
Op shared_op(Rng& r, const Program& p, int self) {
  std::vector<int> owned;
  for (int s = 0; s < p.signals; ++s)
    if (p.signal_writer[static_cast<std::size_t>(s)] == self) owned.push_back(s);
  // Events this process may notify immediately or cancel (its own, or all in an unowned
  // program), and those it may delta- or timed-notify (its own and the shared ones).
  std::vector<int> mine, open;
  for (int e = 0; e < p.events; ++e) {
    const int o = p.event_owner[static_cast<std::size_t>(e)];
    if (o == self || o == kShared) open.push_back(e);
    if (o == self || (o == kShared && !p.owned_events)) mine.push_back(e);
  }
  auto any_of = [&](const std::vector<int>& v) { return v[static_cast<std::size_t>(r.range(0, static_cast<int>(v.size()) - 1))]; };
  //                           Now Delta At Cancel Write Read
  std::vector<int> w = {mine.empty() ? 0 : 5, open.empty() ? 0 : 12, open.empty() ? 0 : 14, mine.empty() ? 0 : 3,
                        owned.empty() ? 0 : 10, p.signals ? 4 : 0};
  Op op;
  switch (r.pick(w)) {
    case 0: op.kind = OpKind::NotifyNow; op.target = any_of(mine); return op;
    case 1: op.kind = OpKind::NotifyDelta; op.target = any_of(open); return op;
    case 2: op.kind = OpKind::NotifyAt; op.t = static_cast<std::uint64_t>(r.range(1, 6)); op.target = any_of(open); return op;
    case 3: op.kind = OpKind::Cancel; op.target = any_of(mine); return op;
    case 4:
      op.kind = OpKind::Write;
      op.target = owned[static_cast<std::size_t>(r.range(0, static_cast<int>(owned.size()) - 1))];
      op.value = r.range(0, 2);
      return op;
    default:
      op.kind = OpKind::Read;
      op.target = r.range(0, p.signals - 1);
      return op;
  }
}

Op thread_op(Rng& r, const Program& p, const Proc& pr, int self) {
  //                          Time Delta Event Any All shared  QkInc Sync Maybe Log
  std::vector<int> w = {12, 7, 11, 5, 4, 40, pr.keeper ? 8 : 0, pr.keeper ? 3 : 0,
                        pr.keeper ? 6 : 0, pr.keeper ? 4 : 0};
  Op op;
  switch (r.pick(w)) {
    case 0: op.kind = OpKind::WaitTime; op.t = static_cast<std::uint64_t>(r.range(1, 5)); break;
    case 1: op.kind = OpKind::WaitDelta; break;
    case 2:
      op.kind = OpKind::WaitEvent;
      op.on_signal = p.signals > 0 && r.chance(20);
      op.target = op.on_signal ? r.range(0, p.signals - 1) : r.range(0, p.events - 1);
      break;
    case 3:
    case 4:
      op.kind = r.chance(55) ? OpKind::WaitAny : OpKind::WaitAll;
      op.events = distinct_events(r, p.events, r.range(2, 3));
      break;
    case 5: return shared_op(r, p, self);
    case 6: op.kind = OpKind::QkInc; op.t = static_cast<std::uint64_t>(r.range(1, 6)); break;
    case 7: op.kind = OpKind::QkSync; break;
    case 8: op.kind = OpKind::QkMaybeSync; break;
    default: op.kind = OpKind::QkLog; break;
  }
  return op;
}

const char* touch_name(Touch k) {
  switch (k) {
    case Touch::Wait: return "waits on";
    case Touch::Static: return "runs statically sensitive to";
    case Touch::Now: return "notifies immediately";
    case Touch::Delta: return "delta-notifies";
    case Touch::At: return "timed-notifies";
    case Touch::Cancel: return "cancels";
  }
  return "?";
}

std::string phase_str(std::uint64_t t, std::uint64_t d) {
  return std::to_string(t) + " ns, delta " + std::to_string(d);
}

std::string record_str(const Record& r) {
  return phase_str(r.t_ns, r.delta) + ": p" + std::to_string(r.proc) + " " + r.what;
}

}  // namespace

Program generate(std::uint64_t seed) {
  Rng r(seed);
  Program p;
  p.seed = seed;
  p.events = r.range(2, 6);
  p.signals = r.range(0, 2);
  const int threads = r.range(1, 4);
  const int methods = r.range(0, 3);
  const int n = threads + methods;
  p.quantum_ns = static_cast<std::uint64_t>(std::vector<int>{4, 5, 8, 10}[static_cast<std::size_t>(r.range(0, 3))]);
  p.end_ns = static_cast<std::uint64_t>(std::vector<int>{25, 60, 1000}[static_cast<std::size_t>(r.pick({1, 1, 4}))]);
  // Processes in a shuffled order of kinds, so methods are not always created last.
  std::vector<char> kinds;
  for (int i = 0; i < threads; ++i) kinds.push_back(0);
  for (int i = 0; i < methods; ++i) kinds.push_back(1);
  for (int i = n - 1; i > 0; --i) std::swap(kinds[static_cast<std::size_t>(i)], kinds[static_cast<std::size_t>(r.range(0, i))]);
  p.procs.resize(static_cast<std::size_t>(n));
  for (int s = 0; s < p.signals; ++s) p.signal_writer.push_back(r.range(0, n - 1));
  // Most programs give some events an owner, the one process that notifies them immediately
  // or cancels them (others may delta- or timed-notify only the shared ones): fewer pairs of
  // operations whose order SystemC leaves open, so more of each trace is compared. Event 0 is
  // always shared. The rest leave every operation on every event to every process.
  p.owned_events = r.chance(85);
  for (int e = 0; e < p.events; ++e)
    p.event_owner.push_back(p.owned_events && e > 0 && r.chance(60) ? r.range(0, n - 1) : kShared);
  for (int i = 0; i < n; ++i) {
    Proc& pr = p.procs[static_cast<std::size_t>(i)];
    pr.method = kinds[static_cast<std::size_t>(i)] != 0;
    if (!pr.method) {
      pr.keeper = r.chance(25);
      // Half the threads start after a delay, so that not everything meets in the first
      // evaluation phase (where most order-dependent pairs would otherwise be).
      if (r.chance(50)) {
        Op op;
        op.kind = r.chance(30) ? OpKind::WaitDelta : OpKind::WaitTime;
        if (op.kind == OpKind::WaitTime) op.t = static_cast<std::uint64_t>(r.range(1, 8));
        pr.script.push_back(op);
      }
      const int len = r.range(2, 14);
      for (int k = 0; k < len; ++k) pr.script.push_back(thread_op(r, p, pr, i));
      continue;
    }
    pr.dont_initialize = r.chance(50);
    pr.static_events = distinct_events(r, p.events, r.range(0, 2));
    if (p.signals && r.chance(30)) pr.static_signals.push_back(r.range(0, p.signals - 1));
    const int acts = r.range(1, 6);
    for (int a = 0; a < acts; ++a) {
      std::vector<Op> body;
      const int len = r.range(0, 4);
      for (int k = 0; k < len; ++k) body.push_back(shared_op(r, p, i));
      // At most one next_trigger, anywhere in the body (also before a notification of the
      // event it names: a method's immediate notification of what it now waits for).
      const int nt = r.pick({65, 20, 15});
      if (nt) {
        Op op;
        if (nt == 1) {
          op.kind = OpKind::NextEvent;
          op.on_signal = p.signals > 0 && r.chance(15);
          op.target = op.on_signal ? r.range(0, p.signals - 1) : r.range(0, p.events - 1);
        } else {
          op.kind = OpKind::NextTime;
          op.t = static_cast<std::uint64_t>(r.range(0, 4));
        }
        body.insert(body.begin() + r.range(0, static_cast<int>(body.size())), op);
      }
      pr.activations.push_back(std::move(body));
    }
  }
  return p;
}

std::string describe(const Op& op) {
  auto ev = [](int e) { return "e" + std::to_string(e); };
  auto list = [&](const char* sep) {
    std::string s;
    for (std::size_t i = 0; i < op.events.size(); ++i) s += (i ? sep : "") + ev(op.events[i]);
    return s;
  };
  const std::string target = op.on_signal ? "s" + std::to_string(op.target) + ".value_changed" : ev(op.target);
  const std::string t = std::to_string(op.t) + " ns";
  switch (op.kind) {
    case OpKind::WaitTime: return "wait(" + t + ")";
    case OpKind::WaitDelta: return "wait(SC_ZERO_TIME)";
    case OpKind::WaitEvent: return "wait(" + target + ")";
    case OpKind::WaitAny: return "wait(" + list(" | ") + ")";
    case OpKind::WaitAll: return "wait(" + list(" & ") + ")";
    case OpKind::NotifyNow: return ev(op.target) + ".notify()";
    case OpKind::NotifyDelta: return ev(op.target) + ".notify(SC_ZERO_TIME)";
    case OpKind::NotifyAt: return ev(op.target) + ".notify(" + t + ")";
    case OpKind::Cancel: return ev(op.target) + ".cancel()";
    case OpKind::Write: return "s" + std::to_string(op.target) + ".write(" + std::to_string(op.value) + ")";
    case OpKind::Read: return "read s" + std::to_string(op.target);
    case OpKind::NextEvent: return "next_trigger(" + target + ")";
    case OpKind::NextTime: return "next_trigger(" + t + ")";
    case OpKind::QkInc: return "qk.inc(" + t + ")";
    case OpKind::QkSync: return "qk.sync()";
    case OpKind::QkMaybeSync: return "if (qk.need_sync()) qk.sync()";
    case OpKind::QkLog: return "log qk";
  }
  return "?";
}

std::string describe(const Program& p) {
  std::ostringstream os;
  os << "program " << p.seed << ": " << p.events << " events, " << p.signals << " signals, run "
     << p.end_ns << " ns, global quantum " << p.quantum_ns << " ns\n";
  for (int e = 0; e < p.events; ++e) {
    const int o = p.event_owner[static_cast<std::size_t>(e)];
    os << "  e" << e << ": sc_event, "
       << (o != kShared ? "notified and cancelled by p" + std::to_string(o) + " only"
                        : p.owned_events ? std::string("shared (delta and timed notifications)")
                                         : std::string("any operation by any process"))
       << "\n";
  }
  for (int s = 0; s < p.signals; ++s)
    os << "  s" << s << ": sc_signal<int>, written by p" << p.signal_writer[static_cast<std::size_t>(s)] << "\n";
  int n = 0;
  for (std::size_t i = 0; i < p.procs.size(); ++i) {
    const Proc& pr = p.procs[i];
    if (!pr.method) {
      os << "  p" << i << ": thread" << (pr.keeper ? " with a quantum keeper" : "") << "\n";
      for (std::size_t k = 0; k < pr.script.size(); ++k)
        os << "    [" << n++ << "] " << k << ": " << describe(pr.script[k]) << "\n";
      continue;
    }
    os << "  p" << i << ": method, sensitive to {";
    bool first = true;
    for (int e : pr.static_events) os << (first ? "" : ", ") << "e" << e, first = false;
    for (int s : pr.static_signals) os << (first ? "" : ", ") << "s" << s << ".value_changed", first = false;
    os << "}" << (pr.dont_initialize ? ", dont_initialize" : "") << "\n";
    for (std::size_t a = 0; a < pr.activations.size(); ++a) {
      os << "    activation " << a << ":" << (pr.activations[a].empty() ? " (nothing)" : "") << "\n";
      for (std::size_t k = 0; k < pr.activations[a].size(); ++k)
        os << "      [" << n++ << "] " << a << "." << k << ": " << describe(pr.activations[a][k]) << "\n";
    }
  }
  return os.str();
}

int operation_count(const Program& p) {
  int n = 0;
  for (const Proc& pr : p.procs) {
    n += static_cast<int>(pr.script.size());
    for (const auto& a : pr.activations) n += static_cast<int>(a.size());
  }
  return n;
}

Program without_operation(const Program& p, int i) {
  Program q = p;
  for (Proc& pr : q.procs) {
    if (i < static_cast<int>(pr.script.size())) {
      pr.script.erase(pr.script.begin() + i);
      return q;
    }
    i -= static_cast<int>(pr.script.size());
    for (auto& a : pr.activations) {
      if (i < static_cast<int>(a.size())) {
        a.erase(a.begin() + i);
        return q;
      }
      i -= static_cast<int>(a.size());
    }
  }
  return q;
}

// ---------------------------------------------------------------- serialisation
// One line per item: "R t d proc what", "T t d event proc kind", then "E t d deadlock
// waiting..." and optionally "X message". `what` and the message are the rest of the line
// (they hold no newline).
std::string serialize(const Trace& t) {
  std::ostringstream os;
  for (const Record& r : t.records) os << "R " << r.t_ns << ' ' << r.delta << ' ' << r.proc << ' ' << r.what << '\n';
  for (const TouchRecord& r : t.touches)
    os << "T " << r.t_ns << ' ' << r.delta << ' ' << r.event << ' ' << r.proc << ' ' << static_cast<int>(r.kind) << '\n';
  os << "E " << t.end_ns << ' ' << t.end_delta << ' ' << (t.deadlock ? 1 : 0);
  for (int w : t.waiting) os << ' ' << w;
  os << '\n';
  if (!t.error.empty()) {
    std::string e = t.error;
    std::replace(e.begin(), e.end(), '\n', ' ');
    os << "X " << e << '\n';
  }
  return os.str();
}

Trace deserialize(const std::string& text) {
  Trace t;
  std::istringstream is(text);
  std::string line;
  bool ended = false;
  while (std::getline(is, line)) {
    if (line.size() < 2) throw std::runtime_error("malformed trace line '" + line + "'");
    std::istringstream ls(line.substr(2));
    switch (line[0]) {
      case 'R': {
        Record r;
        ls >> r.t_ns >> r.delta >> r.proc;
        ls.get();
        std::getline(ls, r.what);
        t.records.push_back(std::move(r));
        break;
      }
      case 'T': {
        TouchRecord r;
        int k = 0;
        ls >> r.t_ns >> r.delta >> r.event >> r.proc >> k;
        r.kind = static_cast<Touch>(k);
        t.touches.push_back(r);
        break;
      }
      case 'E': {
        int dl = 0;
        ls >> t.end_ns >> t.end_delta >> dl;
        t.deadlock = dl != 0;
        int w = 0;
        while (ls >> w) t.waiting.push_back(w);
        ended = true;
        break;
      }
      case 'X': t.error = line.substr(2); break;
      default: throw std::runtime_error("malformed trace line '" + line + "'");
    }
    if (!ls && line[0] != 'E' && line[0] != 'X') throw std::runtime_error("malformed trace line '" + line + "'");
  }
  if (!ended) throw std::runtime_error("trace has no end line (the run did not finish)");
  return t;
}

// ---------------------------------------------------------------- comparison
namespace {
using Phase = std::pair<std::uint64_t, std::uint64_t>;

// Whether two operations of different processes on one event in one evaluation phase have an
// outcome that depends on which ran first (SystemC leaves the order of processes within a
// phase to the implementation):
// - an immediate notification and a wait begun on the event (the waiter is woken only if it
//   began waiting first), a method that runs statically sensitive to it (run again only if it
//   ran first), or a delta or timed notification (cancelled by the immediate one only if
//   made first);
// - a cancel and a delta or timed notification (cancelled only if made first).
// Two immediate notifications, a cancel and an immediate notification, and any two of wait,
// delta and timed notification commute.
bool order_dependent(Touch a, Touch b) {
  auto pending = [](Touch k) { return k == Touch::Delta || k == Touch::At; };
  if (a == Touch::Now) return b == Touch::Wait || b == Touch::Static || pending(b);
  if (a == Touch::Cancel) return pending(b);
  return false;
}

// The first phase in which two processes' operations on one event do not commute.
struct Cut {
  bool found = false;
  Phase at;
  std::string reason;
};

Cut first_order_dependent(const Trace& t) {
  std::map<std::tuple<std::uint64_t, std::uint64_t, int>, std::vector<const TouchRecord*>> by;
  for (const TouchRecord& r : t.touches) by[{r.t_ns, r.delta, r.event}].push_back(&r);
  for (const auto& [key, v] : by) {
    for (const TouchRecord* a : v) {
      for (const TouchRecord* b : v) {
        if (b->proc == a->proc || !order_dependent(a->kind, b->kind)) continue;
        Cut c;
        c.found = true;
        c.at = {std::get<0>(key), std::get<1>(key)};
        c.reason = "p" + std::to_string(a->proc) + " " + touch_name(a->kind) + " e" + std::to_string(a->event) +
                   " and p" + std::to_string(b->proc) + " " + touch_name(b->kind) + " it in the same phase";
        return c;  // the map is ordered by phase, so this is the first
      }
    }
  }
  return {};
}

// Records before `cut` (all when !has_cut), as sorted_records orders them.
std::vector<Record> normalised(const Trace& t, bool has_cut, Phase cut) {
  std::vector<Record> out = sorted_records(t);
  if (has_cut)
    out.erase(std::remove_if(out.begin(), out.end(),
                             [&](const Record& r) { return Phase{r.t_ns, r.delta} >= cut; }),
              out.end());
  return out;
}

std::string waiting_str(const Trace& t) {
  std::string s;
  for (int w : t.waiting) s += " p" + std::to_string(w);
  return s.empty() ? " none" : s;
}
}  // namespace

std::vector<Record> sorted_records(const Trace& t) {
  std::vector<Record> out = t.records;
  std::stable_sort(out.begin(), out.end(), [](const Record& a, const Record& b) {
    return std::tie(a.t_ns, a.delta, a.proc) < std::tie(b.t_ns, b.delta, b.proc);
  });
  return out;
}

Comparison compare(const Trace& a, const Trace& b) {
  Comparison c;
  if (!a.error.empty() || !b.error.empty()) {
    if (a.error.empty() != b.error.empty()) {
      c.agree = false;
      c.difference = "rtlm " + (a.error.empty() ? std::string("ran without error") : "raised: " + a.error) +
                     "; SystemC " + (b.error.empty() ? std::string("ran without error") : "raised: " + b.error);
      return c;
    }
  }
  Cut ca = first_order_dependent(a), cb = first_order_dependent(b);
  Cut cut = ca;
  if (cb.found && (!ca.found || cb.at < ca.at)) cut = cb;
  c.truncated = cut.found;
  if (cut.found) {
    c.cut_t_ns = cut.at.first;
    c.cut_delta = cut.at.second;
    c.cut_reason = cut.reason;
  }
  std::vector<Record> ra = normalised(a, cut.found, cut.at), rb = normalised(b, cut.found, cut.at);
  std::set<Phase> phases;
  const std::size_t n = std::min(ra.size(), rb.size());
  for (std::size_t i = 0; i < n; ++i) {
    const Record& x = ra[i];
    const Record& y = rb[i];
    if (x.t_ns != y.t_ns || x.delta != y.delta || x.proc != y.proc || x.what != y.what) {
      c.agree = false;
      c.difference = "record " + std::to_string(i) + ": rtlm " + record_str(x) + "; SystemC " + record_str(y);
      return c;
    }
    phases.insert({x.t_ns, x.delta});
  }
  c.records = n;
  c.phases = phases.size();
  if (ra.size() != rb.size()) {
    c.agree = false;
    const Record& extra = ra.size() > n ? ra[n] : rb[n];
    c.difference = std::string(ra.size() > n ? "rtlm" : "SystemC") + " has more records, the next being " +
                   record_str(extra);
    return c;
  }
  if (cut.found) return c;
  c.outcome_compared = true;
  if (a.error != b.error) {
    c.agree = false;
    c.difference = "errors differ: rtlm '" + a.error + "'; SystemC '" + b.error + "'";
  } else if ((a.end_ns != b.end_ns && !(a.deadlock && b.deadlock)) || a.end_delta != b.end_delta ||
             a.deadlock != b.deadlock || a.waiting != b.waiting) {
    c.agree = false;
    auto end = [](const Trace& t) {
      return phase_str(t.end_ns, t.end_delta) + (t.deadlock ? ", deadlock" : ", no deadlock") + ", waiting:" +
             waiting_str(t);
    };
    c.difference = "end: rtlm " + end(a) + "; SystemC " + end(b);
  }
  return c;
}

}  // namespace kdiff
