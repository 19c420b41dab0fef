# Golden references: Embree 3 intersections (the TRE height field as Embree's grid geometry,
# Mobile-PBR's triangles) and plain reference renderers. Library rtlm_golden (every .cpp that is
# not a test) is what `rtlm verify` calls; test_*.cpp are the golden tier.
file(GLOB RTLM_GOLDEN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER RTLM_GOLDEN_SOURCES EXCLUDE REGEX ".*/test_[^/]*\\.cpp$")
add_library(rtlm_golden STATIC ${RTLM_GOLDEN_SOURCES})
target_include_directories(rtlm_golden PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rtlm_golden PUBLIC rtlm_firmware rtlm_scenes embree PRIVATE rtlm_warnings)

file(GLOB RTLM_GOLDEN_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${RTLM_GOLDEN_TESTS})
  get_filename_component(n ${src} NAME_WE)
  set(props "")
  if(n STREQUAL "test_tre_verify_cli")
    set(props FIXTURES_REQUIRED jacksboro_dem)
  endif()
  rtlm_test(${n} LABEL golden SOURCES ${src} LIBS rtlm_platforms PROPERTIES ${props})
endforeach()
