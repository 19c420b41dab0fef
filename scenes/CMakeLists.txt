# Scene loaders, procedural generators and built-in scene data (terrain for the TRE, meshes and
# background maps for Mobile-PBR). Library rtlm_scenes; no simulation code.
file(GLOB_RECURSE RTLM_SCENE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(rtlm_scenes STATIC ${RTLM_SCENE_SOURCES})
target_include_directories(rtlm_scenes PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rtlm_scenes PUBLIC rtlm_tlm rtlm_models glm::glm OpenImageIO::OpenImageIO
                      PRIVATE TinyGLTF::TinyGLTF rtlm_warnings)
# scenes/data: assets the repository carries (the Table II meshes), the default --assets folder.
target_compile_definitions(rtlm_scenes PRIVATE RTLM_SCENES_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
