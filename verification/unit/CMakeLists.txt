# Unit tier: the kernel and each model alone. One executable per test file.
file(GLOB RTLM_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${RTLM_UNIT_TESTS})
  get_filename_component(n ${src} NAME_WE)
  set(props "")
  if(n STREQUAL "test_tre_jacksboro")
    set(props FIXTURES_REQUIRED jacksboro_dem)
  endif()
  rtlm_test(${n} LABEL unit SOURCES ${src} LIBS rtlm_tlm rtlm_platforms PROPERTIES ${props})
endforeach()

# Layering guard: rtlm_models links whole, with no firmware/scenes/platforms (models_alone.cpp).
add_executable(models_alone ${CMAKE_CURRENT_SOURCE_DIR}/models_alone.cpp)
target_link_libraries(models_alone PRIVATE "$<LINK_LIBRARY:WHOLE_ARCHIVE,rtlm_models>" rtlm_warnings)
add_test(NAME models_alone COMMAND models_alone)
set_tests_properties(models_alone PROPERTIES LABELS unit)
