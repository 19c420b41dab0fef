# The discrete-event kernel and transaction layer. No model code lives here.
file(GLOB RTLM_TLM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/trace/*.cpp)
add_library(rtlm_tlm STATIC ${RTLM_TLM_SOURCES})
target_include_directories(rtlm_tlm PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rtlm_tlm PUBLIC fmt::fmt nlohmann_json::nlohmann_json Threads::Threads
                      PRIVATE rtlm_warnings rtlm_fst)
