# Kernel benchmark: see scripts/bench-kernel and docs/performance.md.
# bench_kernel_rtlm runs the workloads on our kernel; bench_kernel_systemc (only when SystemC
# was found, RTLM_HAVE_SYSTEMC) runs the same workloads on Accellera SystemC 2.3.4.
add_executable(bench_kernel_rtlm ${CMAKE_CURRENT_SOURCE_DIR}/bench_kernel_rtlm.cpp)
target_link_libraries(bench_kernel_rtlm PRIVATE rtlm_tlm rtlm_warnings)

# A few-millisecond run of every workload: the benchmark's own consistency checks (event
# counts against simulated time, data read back) guard it against rot.
foreach(w pingpong ring1 ring64 tlm tlm_quantum)
  add_test(NAME bench_kernel_rtlm.${w} COMMAND bench_kernel_rtlm ${w} 10000)
  set_tests_properties(bench_kernel_rtlm.${w} PROPERTIES LABELS unit TIMEOUT 60)
endforeach()

if(RTLM_HAVE_SYSTEMC)
  # The Debian library is built as C++17 and its headers name the standard in a link-time
  # API check, so this one file is compiled as C++17. Its headers come from the system
  # include directory, so their warnings do not count against our -Werror.
  add_executable(bench_kernel_systemc ${CMAKE_CURRENT_SOURCE_DIR}/bench_kernel_systemc.cpp)
  set_target_properties(bench_kernel_systemc PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON
                                                        CXX_EXTENSIONS OFF)
  target_link_libraries(bench_kernel_systemc PRIVATE PkgConfig::SYSTEMC rtlm_warnings)
  foreach(w pingpong ring1 ring64 tlm tlm_quantum)
    add_test(NAME bench_kernel_systemc.${w} COMMAND bench_kernel_systemc ${w} 10000)
    set_tests_properties(bench_kernel_systemc.${w} PROPERTIES LABELS unit TIMEOUT 60
                         ENVIRONMENT SYSTEMC_DISABLE_COPYRIGHT_MESSAGE=1)
  endforeach()
endif()

# Cell DMA microbenchmarks (scripts/bench-cell). The quick run with --check is the Cell part
# of the timing tier: it fails when a result leaves a published bound, drifts from its expected
# value, or lt strays from at beyond its stated bound (docs/cell.md).
add_executable(bench_cell ${CMAKE_CURRENT_SOURCE_DIR}/bench_cell.cpp)
target_link_libraries(bench_cell PRIVATE rtlm_models rtlm_warnings)
add_test(NAME bench_cell.quick_check COMMAND bench_cell --quick --check)
set_tests_properties(bench_cell.quick_check PROPERTIES LABELS timing TIMEOUT 900)

# Mobile-PBR scheduling microbenchmarks (scripts/bench-mpbr, docs/mpbr-scheduling.md). The
# quick run fails when the event-skipping RTTC and the cycle-stepped one disagree on any event.
add_executable(bench_mpbr ${CMAKE_CURRENT_SOURCE_DIR}/bench_mpbr.cpp)
target_link_libraries(bench_mpbr PRIVATE rtlm_models rtlm_warnings)
add_test(NAME bench_mpbr.quick COMMAND bench_mpbr --quick)
set_tests_properties(bench_mpbr.quick PROPERTIES LABELS timing TIMEOUT 300)

# Procedural terrain generation time (docs/tre-scenes.md); the quick run is a smoke test.
add_executable(bench_terrain ${CMAKE_CURRENT_SOURCE_DIR}/bench_terrain.cpp)
target_link_libraries(bench_terrain PRIVATE rtlm_scenes rtlm_warnings)
add_test(NAME bench_terrain.quick COMMAND bench_terrain 256 256 2)
set_tests_properties(bench_terrain.quick PROPERTIES LABELS unit TIMEOUT 60)

# Mobile-PBR IR mode: the per-layer table of a synthetic U-Net on the systolic array model
# (docs/mpbr-ir.md). The quick run steps the array cycle by cycle on 48x64 and fails unless the
# output equals ir::run_int8 bit for bit.
add_executable(bench_mpbr_ir ${CMAKE_CURRENT_SOURCE_DIR}/bench_mpbr_ir.cpp)
target_link_libraries(bench_mpbr_ir PRIVATE rtlm_firmware rtlm_warnings)  # models + ir::run_int8
add_test(NAME bench_mpbr_ir.quick COMMAND bench_mpbr_ir --quick)
set_tests_properties(bench_mpbr_ir.quick PROPERTIES LABELS timing TIMEOUT 300)
