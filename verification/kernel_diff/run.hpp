#pragma once
// The two interpreters of the differential test (C++17, like program.hpp).
#include "verification/kernel_diff/program.hpp"

namespace kdiff {

// Runs the program on tlm/ in this process.
Trace run_on_rtlm(const Program& prog);

// Runs the program on Accellera SystemC. SystemC's simulation context is global and cannot
// be elaborated twice, so call this once per process (kernel_diff forks a child per program).
Trace run_on_systemc(const Program& prog);

}  // namespace kdiff
