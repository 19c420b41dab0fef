# Python tests of scripts/sweep.py and scripts/plot_sweep.py, run against the rtlm binary this
# build makes (docs/sweeps.md). Each group is one CTest test: run (a 2-worker LocalCluster
# sweep: rows, metrics, CSV, rerun skips), kill (a sweep killed midway keeps its finished rows),
# errors (sweep-file errors, generators, seeded random samples), plot (charts from a database).
foreach(group run kill errors plot)
  add_test(NAME sweep_${group}
           COMMAND ${RTLM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_sweep.py
                   --rtlm $<TARGET_FILE:rtlm> --scratch ${PROJECT_BINARY_DIR}/test-scratch/sweep_${group}
                   ${group})
  set_tests_properties(sweep_${group} PROPERTIES LABELS unit TIMEOUT 300)
endforeach()
