# Calibration (docs/calibration.md): the fitted-defaults layer every run loads, and
# `rtlm calibrate` (Ceres).
find_package(Ceres 2.1 REQUIRED)

# The fitted file is built into rtlm; editing it re-runs CMake's configure step.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/fitted.json RTLM_FITTED_JSON)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fitted.json)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/fitted_text.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/fitted_text.cpp @ONLY)
target_sources(rtlm_platforms PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/fitted_defaults.cpp
               ${CMAKE_CURRENT_BINARY_DIR}/fitted_text.cpp)

add_library(rtlm_calibration STATIC ${CMAKE_CURRENT_SOURCE_DIR}/calibrate.cpp)
target_include_directories(rtlm_calibration PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(rtlm_calibration PRIVATE RTLM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(rtlm_calibration PUBLIC CLI11::CLI11 PRIVATE Ceres::ceres nlohmann_json::nlohmann_json fmt::fmt
                      rtlm_warnings)
target_link_libraries(rtlm PRIVATE rtlm_calibration)

# Self-consistency: targets made by full runs at known parameters are recovered (seconds).
add_test(NAME calibrate_self_check
         COMMAND $<TARGET_FILE:rtlm> calibrate --self-check --starts 4 --out ${CMAKE_CURRENT_BINARY_DIR}/self_check)
set_tests_properties(calibrate_self_check PROPERTIES LABELS golden TIMEOUT 300)

rtlm_test(test_calibration_layer LABEL unit SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_calibration_layer.cpp
          LIBS rtlm_platforms)
