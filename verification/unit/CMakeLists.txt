# Unit tier: the kernel and each model alone. One executable per test file.
file(GLOB RTLM_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${RTLM_UNIT_TESTS})
  get_filename_component(n ${src} NAME_WE)
  rtlm_test(${n} LABEL unit SOURCES ${src} LIBS rtlm_tlm rtlm_platforms)
endforeach()
