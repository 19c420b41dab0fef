# Python tests of scripts/sweep.py and scripts/plot_sweep.py, run against the rtlm binary this
# build makes (docs/sweeps.md). Each group is one CTest test: run (a 2-worker LocalCluster
# sweep: rows, metrics, CSV, rerun skips), kill (a sweep killed midway keeps its finished rows),
# cluster (`dask scheduler` and two `dask worker` processes on loopback, one killed mid-sweep:
# every point lands exactly once), errors (sweep-file errors, generators, seeded random
# samples), plot (charts from a database).
foreach(group run kill cluster errors plot)
  add_test(NAME sweep_${group}
           COMMAND ${RTLM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_sweep.py
                   --rtlm $<TARGET_FILE:rtlm> --scratch ${PROJECT_BINARY_DIR}/test-scratch/sweep_${group}
                   ${group})
  set_tests_properties(sweep_${group} PROPERTIES LABELS unit TIMEOUT 300)
endforeach()
# ~30 s on a loaded 2-core machine; the bound is for a hung scheduler or worker (the test kills
# every process it started, also when it fails)
set_tests_properties(sweep_cluster PROPERTIES TIMEOUT 120)
# The bench results' JSON schema (verification/bench/benchlib.py, docs/performance.md): the
# committed results in docs/data are valid, write/load/stamp round trips, validation messages.
add_test(NAME bench_schema
         COMMAND ${RTLM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_benchlib.py
                 --scratch ${PROJECT_BINARY_DIR}/test-scratch/bench_schema)
set_tests_properties(bench_schema PROPERTIES LABELS unit TIMEOUT 60)
# Property-based tests of the sweep-file parser with hypothesis (issue 16's fuzzing,
# docs/reliability.md): any file or structure gives points or a SweepError, in bounded memory;
# about 10 s.
add_test(NAME sweep_fuzz
         COMMAND ${RTLM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_sweep_fuzz.py
                 --scratch ${PROJECT_BINARY_DIR}/test-scratch/sweep_fuzz)
set_tests_properties(sweep_fuzz PROPERTIES LABELS unit TIMEOUT 300)
