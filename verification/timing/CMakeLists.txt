# Timing tier: report fields checked against checked-in references with `rtlm compare` (see
# cases.json, tolerances.json, docs/compare.md).
rtlm_test(test_timing_refs LABEL timing SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_timing_refs.cpp)
target_include_directories(test_timing_refs PRIVATE ${PROJECT_SOURCE_DIR})  # verification/support
add_dependencies(test_timing_refs rtlm)
