include(GoogleTest)

# rtlm_test(<name> LABEL <unit|golden|timing|slow> SOURCES ... [LIBS ...])
function(rtlm_test name)
  cmake_parse_arguments(T "" "LABEL" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gmock GTest::gtest_main
                        rtlm_warnings)
  target_compile_definitions(${name} PRIVATE
    RTLM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" RTLM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} PROPERTIES LABELS ${T_LABEL} DISCOVERY_TIMEOUT 60)
endfunction()

add_subdirectory(unit)
add_subdirectory(golden)
add_subdirectory(timing)
add_subdirectory(slow)
if(RTLM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
