# The differential test of tlm/ against Accellera SystemC 2.3.4 (docs/kernel-diff.md):
# kernel_diff generates random process networks from seeds and compares the two kernels'
# traces. The unit tier runs 400 seeds; scripts/kernel-diff runs more.
if(NOT RTLM_HAVE_SYSTEMC)
  # A missing SystemC must not make the test pass silently.
  add_test(NAME kernel_diff.systemc
           COMMAND ${CMAKE_COMMAND} -E echo "kernel_diff needs Accellera SystemC (Debian libsystemc-dev; scripts/setup installs it)")
  set_tests_properties(kernel_diff.systemc PROPERTIES LABELS unit WILL_FAIL ON)
  return()
endif()

add_library(rtlm_kernel_diff_program STATIC ${CMAKE_CURRENT_SOURCE_DIR}/program.cpp)
target_include_directories(rtlm_kernel_diff_program PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rtlm_kernel_diff_program PRIVATE rtlm_warnings)

# The SystemC interpreter is C++17 (the standard the Debian library was built with and that
# its headers check at link time).
add_library(rtlm_kernel_diff_systemc STATIC ${CMAKE_CURRENT_SOURCE_DIR}/run_systemc.cpp)
set_target_properties(rtlm_kernel_diff_systemc PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON
                                                          CXX_EXTENSIONS OFF)
target_link_libraries(rtlm_kernel_diff_systemc PUBLIC rtlm_kernel_diff_program PkgConfig::SYSTEMC
                      PRIVATE rtlm_warnings)

# Both interpreters and the fork-per-program runner.
add_library(rtlm_kernel_diff STATIC ${CMAKE_CURRENT_SOURCE_DIR}/run_rtlm.cpp ${CMAKE_CURRENT_SOURCE_DIR}/child.cpp)
target_link_libraries(rtlm_kernel_diff PUBLIC rtlm_kernel_diff_systemc rtlm_kernel_diff_program rtlm_tlm
                      PRIVATE rtlm_warnings)

add_executable(kernel_diff ${CMAKE_CURRENT_SOURCE_DIR}/kernel_diff.cpp)
target_link_libraries(kernel_diff PRIVATE rtlm_kernel_diff CLI11::CLI11 rtlm_warnings)

# The differences found so far, as minimal programs on both kernels.
rtlm_test(test_kernel_diff_cases LABEL unit SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_kernel_diff_cases.cpp
          LIBS rtlm_kernel_diff PROPERTIES ENVIRONMENT SYSTEMC_DISABLE_COPYRIGHT_MESSAGE=1)

add_test(NAME kernel_diff.seeds_1_400 COMMAND kernel_diff --seeds 1:400 --quiet)
set_tests_properties(kernel_diff.seeds_1_400 PROPERTIES LABELS unit TIMEOUT 300)
add_test(NAME kernel_diff.seeds_401_4000 COMMAND kernel_diff --seeds 401:4000 --quiet)
set_tests_properties(kernel_diff.seeds_401_4000 PROPERTIES LABELS slow TIMEOUT 900)
