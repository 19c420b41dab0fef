include(GoogleTest)

# rtlm_test(<name> LABEL <unit|golden|timing|slow> SOURCES ... [LIBS ...] [PROPERTIES ...])
# PROPERTIES are extra CTest properties for every test in the file (e.g. FIXTURES_REQUIRED).
function(rtlm_test name)
  cmake_parse_arguments(T "" "LABEL" "SOURCES;LIBS;PROPERTIES" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gmock GTest::gtest_main
                        rtlm_warnings)
  target_compile_definitions(${name} PRIVATE
    RTLM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" RTLM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} PROPERTIES LABELS ${T_LABEL} ${T_PROPERTIES} DISCOVERY_TIMEOUT 60)
  set_property(GLOBAL APPEND PROPERTY RTLM_TEST_TARGETS ${name})
endfunction()

# Test data made by scripts (CTest fixtures; tests name them in FIXTURES_REQUIRED).
set(RTLM_PYTHON "${PROJECT_SOURCE_DIR}/.venv/bin/python" CACHE FILEPATH
    "Python with numpy and matplotlib for test data (scripts/setup creates .venv)")
if(NOT EXISTS "${RTLM_PYTHON}")
  message(STATUS "${RTLM_PYTHON} not found: run scripts/setup, or the tests needing the "
                 "jacksboro_dem fixture fail")
endif()
# jacksboro_dem: matplotlib's sample DEM as a 16-bit PNG + JSON sidecar in ${PROJECT_BINARY_DIR}/data.
add_test(NAME data_jacksboro_dem
         COMMAND ${RTLM_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/jacksboro_dem.py ${PROJECT_BINARY_DIR}/data)
set_tests_properties(data_jacksboro_dem PROPERTIES FIXTURES_SETUP jacksboro_dem LABELS unit)

# scripts/speed_accuracy.py on a tiny case (two example scenes, one repeat; ~15 s).
add_test(NAME speed_accuracy_tiny
         COMMAND ${RTLM_PYTHON} ${PROJECT_SOURCE_DIR}/verification/unit/test_speed_accuracy.py
                 ${PROJECT_BINARY_DIR}/rtlm ${PROJECT_BINARY_DIR}/test-out/speed_accuracy)
set_tests_properties(speed_accuracy_tiny PROPERTIES LABELS unit TIMEOUT 120)

add_subdirectory(unit)
add_subdirectory(golden)
add_subdirectory(timing)
add_subdirectory(slow)
add_subdirectory(kernel_diff)  # tlm/ against Accellera SystemC (docs/kernel-diff.md)
add_subdirectory(scripts)  # Python tests of scripts/sweep.py (docs/sweeps.md)
if(TARGET _rtlm)
  add_subdirectory(python)  # the rtlm Python package, label python (docs/python.md)
endif()
add_subdirectory(calibration)
if(RTLM_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# tests_built: a test executable that was not built registers no tests (gtest_discover_tests
# runs at build time), so `ctest -L unit` after `cmake --build ... --target rtlm` would quietly
# run a smaller tier. This test, in every tier, fails naming the executables that are missing.
get_property(rtlm_test_targets GLOBAL PROPERTY RTLM_TEST_TARGETS)
set(rtlm_test_files "")
foreach(t IN LISTS rtlm_test_targets)
  string(APPEND rtlm_test_files "$<TARGET_FILE:${t}>\n")
endforeach()
file(GENERATE OUTPUT ${PROJECT_BINARY_DIR}/test-executables.txt CONTENT "${rtlm_test_files}")
add_test(NAME tests_built
         COMMAND ${CMAKE_COMMAND} -DLIST=${PROJECT_BINARY_DIR}/test-executables.txt
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_tests_built.cmake)
set_tests_properties(tests_built PROPERTIES LABELS "unit;golden;timing;slow;python")
