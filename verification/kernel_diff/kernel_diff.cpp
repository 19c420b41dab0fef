// kernel_diff: random process networks run on tlm/ and on Accellera SystemC 2.3.4, their
// observable traces compared (docs/kernel-diff.md).
//   kernel_diff --seeds 1:400          every seed of the range; exit 1 on any difference
//   kernel_diff --seed 17 --dump       one program: its listing and both normalised traces
//   kernel_diff --seeds 1:5000 --shrink   a differing program is cut down to the operations
//                                         the difference needs before it is printed
// Each program runs on each kernel in a child process (fork): SystemC's simulation context is
// global and cannot be elaborated twice, and a kernel that crashes or hangs on a program is
// then reported as a difference instead of taking the test down.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>

#include "verification/kernel_diff/child.hpp"
#include "verification/kernel_diff/program.hpp"
#include "verification/kernel_diff/run.hpp"

namespace {
using namespace kdiff;

// Greedy one-operation-at-a-time reduction that keeps the programs differing.
Program shrink(Program prog, int timeout_s) {
  for (int i = 0; i < operation_count(prog);) {
    Program q = without_operation(prog, i);
    if (!run_both(q, timeout_s).cmp.agree)
      prog = std::move(q);
    else
      ++i;
  }
  return prog;
}

void print_trace(const char* who, const Trace& t) {
  std::printf("%s trace (records as compared: by time, delta, process):\n", who);
  for (const Record& r : sorted_records(t))
    std::printf("  %6llu ns d%-4llu p%d %s\n", static_cast<unsigned long long>(r.t_ns),
                static_cast<unsigned long long>(r.delta), r.proc, r.what.c_str());
  std::printf("  end %llu ns, delta %llu, %s, waiting:", static_cast<unsigned long long>(t.end_ns),
              static_cast<unsigned long long>(t.end_delta), t.deadlock ? "deadlock" : "no deadlock");
  for (int w : t.waiting) std::printf(" p%d", w);
  std::printf("%s\n", t.error.empty() ? "" : (" error: " + t.error).c_str());
}

bool parse_range(const std::string& s, std::uint64_t& lo, std::uint64_t& hi) {
  const auto colon = s.find(':');
  if (colon == std::string::npos) return false;
  try {
    std::size_t a = 0, b = 0;
    lo = std::stoull(s.substr(0, colon), &a);
    hi = std::stoull(s.substr(colon + 1), &b);
    return a == colon && b == s.size() - colon - 1 && lo <= hi && s[0] != '-' && s[colon + 1] != '-';
  } catch (const std::exception&) {
    return false;
  }
}
}  // namespace

int main(int argc, char** argv) {
  setenv("SYSTEMC_DISABLE_COPYRIGHT_MESSAGE", "1", 1);
  CLI::App app{"Runs random process networks on tlm/ and on Accellera SystemC 2.3.4 and compares their traces "
               "(docs/kernel-diff.md). Exit 0: all agree; 1: a difference (or a kernel crashed or hung); 2: usage."};
  std::string seeds = "1:400";
  std::uint64_t one = 0;
  bool dump = false, do_shrink = false, quiet = false;
  int timeout_s = 20;
  app.add_option("--seeds", seeds, "seed range FIRST:LAST (inclusive)")->default_val("1:400");
  auto* seed_opt = app.add_option("--seed", one, "run one seed only");
  app.add_flag("--dump", dump, "print each program and both normalised traces");
  app.add_flag("--shrink", do_shrink, "reduce a differing program to the operations the difference needs");
  app.add_flag("--quiet", quiet, "print only differences and the summary");
  app.add_option("--timeout", timeout_s, "seconds per program and kernel before it counts as hung")
      ->check(CLI::Range(1, 3600));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  std::uint64_t lo = 0, hi = 0;
  if (*seed_opt) {
    lo = hi = one;
  } else if (!parse_range(seeds, lo, hi)) {
    std::fprintf(stderr, "kernel_diff: --seeds '%s': expected FIRST:LAST with 0 <= FIRST <= LAST\n", seeds.c_str());
    return 2;
  }

  std::uint64_t programs = 0, differ = 0, truncated = 0, outcome = 0, deadlocks = 0;
  std::size_t records = 0, phases = 0, records_total = 0;
  for (std::uint64_t s = lo;; ++s) {
    const Program prog = generate(s);
    Outcome o = run_both(prog, timeout_s);
    ++programs;
    if (o.ran) {
      records += o.cmp.records;
      records_total += o.systemc.records.size();
      phases += o.cmp.phases;
      if (o.cmp.truncated) ++truncated;
      if (o.cmp.outcome_compared) ++outcome;
      if (o.systemc.deadlock) ++deadlocks;
    }
    if (dump) {
      std::printf("%s", describe(prog).c_str());
      if (o.ran) {
        print_trace("rtlm", o.rtlm);
        print_trace("SystemC", o.systemc);
      }
      if (o.cmp.truncated)
        std::printf("compared up to %llu ns, delta %llu: %s\n", static_cast<unsigned long long>(o.cmp.cut_t_ns),
                    static_cast<unsigned long long>(o.cmp.cut_delta), o.cmp.cut_reason.c_str());
    }
    if (!o.cmp.agree) {
      ++differ;
      std::printf("seed %llu: DIFFERENCE: %s\n", static_cast<unsigned long long>(s), o.cmp.difference.c_str());
      if (do_shrink) {
        const Program small = shrink(prog, timeout_s);
        const Outcome so = run_both(small, timeout_s);
        std::printf("shrunk to %d of %d operations: %s\n%s", operation_count(small), operation_count(prog),
                    so.cmp.difference.c_str(), describe(small).c_str());
      } else if (!dump) {
        std::printf("%s", describe(prog).c_str());
      }
    } else if (!quiet && !dump && hi - lo < 20) {
      std::printf("seed %llu: agree (%zu records)\n", static_cast<unsigned long long>(s), o.cmp.records);
    }
    if (s == hi) break;
  }
  std::printf(
      "kernel_diff: %llu programs (seeds %llu:%llu), %llu differ; %zu of %zu records compared in %zu evaluation "
      "phases; %llu programs cut at an order-dependent phase, %llu compared to the end (end time, delta count, "
      "deadlock, waiting threads), %llu of them deadlocked\n",
      static_cast<unsigned long long>(programs), static_cast<unsigned long long>(lo),
      static_cast<unsigned long long>(hi), static_cast<unsigned long long>(differ), records, records_total, phases,
      static_cast<unsigned long long>(truncated), static_cast<unsigned long long>(outcome),
      static_cast<unsigned long long>(deadlocks));
  return differ ? 1 : 0;
}
