# Tests of the rtlm Python package (docs/python.md), label `python`: the package's sources with
# this build's _rtlm (RTLM_MODULE), against this build's rtlm command. Each group is one CTest
# test (verification/python/test_python_api.py says what each checks); the notebook test runs
# docs/notebooks/tre-spe-sweep.ipynb with nbclient.
set(_py_env "PYTHONPATH=${PROJECT_SOURCE_DIR}/models/platforms/python"
            "RTLM_MODULE=$<TARGET_FILE:_rtlm>")
foreach(group scenes-example scenes-cell scenes-tre scenes-mpbr scenes-mpbr-meshes api errors
        threads stop installed)
  add_test(NAME python_${group}
           COMMAND ${RTLM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_python_api.py
                   --rtlm $<TARGET_FILE:rtlm> --scratch ${PROJECT_BINARY_DIR}/test-scratch/python_${group}
                   ${group})
  set_tests_properties(python_${group} PROPERTIES LABELS python TIMEOUT 300 ENVIRONMENT "${_py_env}")
endforeach()
add_test(NAME python_notebook
         COMMAND ${RTLM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/run_notebook.py
                 ${PROJECT_SOURCE_DIR}/docs/notebooks/tre-spe-sweep.ipynb
                 ${PROJECT_BINARY_DIR}/test-scratch/python_notebook)
set_tests_properties(python_notebook PROPERTIES LABELS python TIMEOUT 300 ENVIRONMENT "${_py_env}")
# scripts/sweep.py --in-process: the same rows as with rtlm subprocesses.
add_test(NAME python_sweep_in_process
         COMMAND ${RTLM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_sweep_in_process.py
                 --rtlm $<TARGET_FILE:rtlm> --scratch ${PROJECT_BINARY_DIR}/test-scratch/python_sweep)
set_tests_properties(python_sweep_in_process PROPERTIES LABELS python TIMEOUT 300 ENVIRONMENT "${_py_env}")
