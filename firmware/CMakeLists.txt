# Firmware that runs on the models: tre/ (PPE frame prep, SPE ray and compression kernels,
# client, G5 baseline) and mpbr/ (PE ray-tracing kernel, BBOX partitioner, IR kernel).
file(GLOB RTLM_FIRMWARE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tre/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/mpbr/*.cpp)
add_library(rtlm_firmware STATIC ${RTLM_FIRMWARE_SOURCES})
target_include_directories(rtlm_firmware PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rtlm_firmware PUBLIC rtlm_models rtlm_scenes PRIVATE rtlm_warnings)
