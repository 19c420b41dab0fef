# Hardware models (rtlm_models: common/, cell/, g5/, mpbr/) and the platforms that assemble them
# with firmware and scenes (rtlm_platforms, the rtlm executable).
file(GLOB RTLM_MODEL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/common/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/cell/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/g5/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/mpbr/*.cpp)
add_library(rtlm_models STATIC ${RTLM_MODEL_SOURCES})
target_include_directories(rtlm_models PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rtlm_models PUBLIC rtlm_tlm PRIVATE rtlm_warnings)

file(GLOB RTLM_PLATFORM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/platforms/*.cpp)
list(FILTER RTLM_PLATFORM_SOURCES EXCLUDE REGEX ".*/main\\.cpp$")
add_library(rtlm_platforms STATIC ${RTLM_PLATFORM_SOURCES})
target_include_directories(rtlm_platforms PUBLIC ${PROJECT_SOURCE_DIR})
# The IR network trained in this repository (firmware/mpbr/ir_weights/, docs/mpbr-ir-net.md):
# what `mpbr.mode = ir-rt` loads when mpbr.ir.weights is not set.
target_compile_definitions(rtlm_platforms PRIVATE
  RTLM_IR_NET_DEFAULT="${PROJECT_SOURCE_DIR}/firmware/mpbr/ir_weights/ir_net.json")
target_link_libraries(rtlm_platforms PUBLIC rtlm_models rtlm_firmware rtlm_scenes rtlm_golden
                      PRIVATE rtlm_warnings)

add_executable(rtlm ${CMAKE_CURRENT_SOURCE_DIR}/platforms/main.cpp)
target_link_libraries(rtlm PRIVATE rtlm_platforms CLI11::CLI11 rtlm_warnings)
set_target_properties(rtlm PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
target_compile_definitions(rtlm PRIVATE RTLM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")  # rtlm sweep
