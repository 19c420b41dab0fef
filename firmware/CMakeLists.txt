# Firmware that runs on the models: tre/ (PPE frame prep, SPE ray and compression kernels,
# client, G5 baseline) and mpbr/ (PE ray-tracing kernel, BBOX partitioner, IR kernel).
file(GLOB RTLM_FIRMWARE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tre/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/mpbr/*.cpp)
add_library(rtlm_firmware STATIC ${RTLM_FIRMWARE_SOURCES})
target_include_directories(rtlm_firmware PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rtlm_firmware PUBLIC rtlm_models rtlm_scenes PRIVATE rtlm_warnings)

# mpbr_ir_dataset: synthetic indoor scenes as .npy for training the IR network (docs/mpbr-ir-net.md).
add_executable(mpbr_ir_dataset ${CMAKE_CURRENT_SOURCE_DIR}/mpbr/tools/mpbr_ir_dataset.cpp)
target_link_libraries(mpbr_ir_dataset PRIVATE rtlm_scenes CLI11::CLI11 rtlm_warnings)
set_target_properties(mpbr_ir_dataset PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
# mpbr_ir_accuracy: INT8 vs FP32 vs exact maps of the IR network on held-out scenes.
add_executable(mpbr_ir_accuracy ${CMAKE_CURRENT_SOURCE_DIR}/mpbr/tools/mpbr_ir_accuracy.cpp)
target_link_libraries(mpbr_ir_accuracy PRIVATE rtlm_firmware CLI11::CLI11 rtlm_warnings)
set_target_properties(mpbr_ir_accuracy PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
