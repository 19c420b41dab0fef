#pragma once
// Running one Program on both kernels, each in a forked child process: SystemC's simulation
// context is global and cannot be elaborated twice in a process, and a kernel that crashes or
// hangs on a program is then reported instead of taking the caller down.
#include <functional>
#include <optional>
#include <string>

#include "verification/kernel_diff/program.hpp"

namespace kdiff {

struct ChildResult {
  std::optional<Trace> trace;
  std::string failure;  // why there is no trace
};

// Runs fn in a forked child that writes the serialised trace to a pipe; a child that does not
// finish within timeout_s seconds is killed.
ChildResult in_child(const std::function<Trace()>& fn, int timeout_s);

struct Outcome {
  bool ran = false;  // both kernels produced a trace
  Comparison cmp;
  std::string failure;
  Trace rtlm, systemc;
};

// The program on tlm/ and on SystemC, and their comparison.
Outcome run_both(const Program& prog, int timeout_s);

}  // namespace kdiff
