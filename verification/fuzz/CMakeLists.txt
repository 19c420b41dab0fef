# libFuzzer targets for the loaders of user files (docs/reliability.md, "Fuzzing"). Configured
# only by the fuzz preset (RTLM_FUZZ=ON, clang 14): the top-level CMakeLists.txt returns after
# this folder, so neither the libraries nor the tests, benches or the Python module are built.
#
# rtlm_fuzz_loaders compiles just the loaders' sources (not the rtlm_tlm / rtlm_scenes
# libraries, which would pull in the kernel, the models and their coroutines) with coverage
# instrumentation and ASan + UBSan; tinygltf's implementation is compiled here too (Debian's
# libtinygltf.so is not instrumented), so ASan sees into it. OpenImageIO stays Debian's
# uninstrumented library: its own faults are not what these targets look for.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "RTLM_FUZZ needs clang (libFuzzer): cmake --preset fuzz (clang++-14; "
                      "scripts/setup installs clang-14 and libclang-rt-14-dev)")
endif()

# RtlmDependencies defines GTKWave's FST writer for the tracing code; nothing here uses it.
if(TARGET rtlm_fst)
  set_target_properties(rtlm_fst PROPERTIES EXCLUDE_FROM_ALL ON)
endif()

set(RTLM_FUZZ_SAN -fsanitize=address,undefined -fno-sanitize-recover=undefined
                  -fno-omit-frame-pointer)
# -O1 and line tables only (after the build type's -O2 -g, so they win): the instrumented
# nlohmann/tinygltf code compiles faster, and stack traces keep file:line.
add_compile_options(-O1 -gline-tables-only)
set(src ${PROJECT_SOURCE_DIR})
add_library(rtlm_fuzz_loaders STATIC
  ${src}/tlm/config.cpp ${src}/tlm/input_file.cpp ${src}/tlm/time.cpp
  ${src}/scenes/image.cpp ${src}/scenes/image_io.cpp ${src}/scenes/image_check.cpp
  ${src}/scenes/camera_path.cpp
  ${src}/scenes/terrain/heightmap.cpp ${src}/scenes/terrain/fractal.cpp
  ${src}/scenes/terrain/texel.cpp ${src}/scenes/mpbr/mesh.cpp)
# Small kernel-free helpers the loaders call, where present: checkpoints for a stop request
# (Ctrl-C during a scene build) and the write-then-rename of output files.
foreach(f tlm/interrupt.cpp tlm/output_file.cpp)
  if(EXISTS ${src}/${f})
    target_sources(rtlm_fuzz_loaders PRIVATE ${src}/${f})
  endif()
endforeach()
target_include_directories(rtlm_fuzz_loaders PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(rtlm_fuzz_loaders PUBLIC -fsanitize=fuzzer-no-link ${RTLM_FUZZ_SAN})
target_link_options(rtlm_fuzz_loaders PUBLIC ${RTLM_FUZZ_SAN})
target_compile_definitions(rtlm_fuzz_loaders PRIVATE
  RTLM_SCENES_DATA_DIR="${PROJECT_SOURCE_DIR}/scenes/data")
target_link_libraries(rtlm_fuzz_loaders PUBLIC fmt::fmt nlohmann_json::nlohmann_json glm::glm
                      OpenImageIO::OpenImageIO rtlm_fuzz_tinygltf PRIVATE rtlm_warnings)

# tinygltf's implementation (its header, Debian's libtinygltf-dev), without stb: the loader
# installs its own image callback and never decodes images. Third-party code: no -Werror.
add_library(rtlm_fuzz_tinygltf STATIC tinygltf_impl.cpp)
get_target_property(_tg_inc TinyGLTF::TinyGLTF INTERFACE_INCLUDE_DIRECTORIES)
if(_tg_inc)
  target_include_directories(rtlm_fuzz_tinygltf SYSTEM PUBLIC ${_tg_inc})
endif()
target_compile_options(rtlm_fuzz_tinygltf PRIVATE -fsanitize=fuzzer-no-link ${RTLM_FUZZ_SAN})
target_link_libraries(rtlm_fuzz_tinygltf PUBLIC nlohmann_json::nlohmann_json)
# Also where mesh.cpp includes the header: TinyGLTF's inline constructor then names no stb loader.
target_compile_definitions(rtlm_fuzz_tinygltf PUBLIC TINYGLTF_NO_STB_IMAGE TINYGLTF_NO_STB_IMAGE_WRITE)

# Every target: fuzz_<name>.cpp, a seed corpus in corpus/<name>/, regression inputs (crashes
# found and fixed) in regressions/<name>/.
set(RTLM_FUZZ_TARGETS obj gltf image heightmap config keyframes)
set(RTLM_FUZZ_TIME 15 CACHE STRING "Seconds each fuzz_<target>_run CTest test fuzzes (CI)")
set(RTLM_FUZZ_FLAGS -rss_limit_mb=2048 -malloc_limit_mb=1024 -timeout=10 -max_len=65536)
foreach(t IN LISTS RTLM_FUZZ_TARGETS)
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_link_libraries(fuzz_${t} PRIVATE rtlm_fuzz_loaders rtlm_warnings)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  set_property(GLOBAL APPEND PROPERTY RTLM_FUZZ_TARGET_FILES "$<TARGET_FILE:fuzz_${t}>")
  set(dict "")
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/dict/${t}.dict)
    set(dict -dict=${CMAKE_CURRENT_SOURCE_DIR}/dict/${t}.dict)
  endif()
  # Replays every seed and every regression input once (a crash fixed stays fixed).
  set(inputs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
    list(APPEND inputs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
  endif()
  add_test(NAME fuzz_${t}_replay COMMAND fuzz_${t} ${RTLM_FUZZ_FLAGS} -runs=0 ${inputs})
  # Fuzzes for RTLM_FUZZ_TIME seconds from a copy of the seed corpus (the committed one never
  # grows), artifacts (crash-*, timeout-*, oom-*) in fuzz-out/<name>/.
  set(work ${PROJECT_BINARY_DIR}/fuzz-out/${t})
  add_test(NAME fuzz_${t}_run
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:fuzz_${t}> -DSEEDS=${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t}
                   -DWORK=${work} -DTIME=${RTLM_FUZZ_TIME} "-DFLAGS=${RTLM_FUZZ_FLAGS};${dict}"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.cmake)
  math(EXPR limit "${RTLM_FUZZ_TIME} * 3 + 60")
  # No leak detection for the two targets that open images: OpenImageIO 2.4's PNG reader
  # (Debian 12, not instrumented) formats an error string in its libpng read callback and then
  # longjmps out through libpng, leaking it for every truncated PNG; and checking for leaks
  # after each input makes these targets about 50 times slower. Memory stays bounded by
  # -rss_limit_mb.
  set(leaks 1)
  if(t STREQUAL "image" OR t STREQUAL "heightmap")
    set(leaks 0)
  endif()
  set(env "ASAN_OPTIONS=detect_leaks=${leaks}" "UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")
  set_tests_properties(fuzz_${t}_replay PROPERTIES LABELS fuzz TIMEOUT 120 ENVIRONMENT "${env}")
  set_tests_properties(fuzz_${t}_run PROPERTIES LABELS fuzz TIMEOUT ${limit} ENVIRONMENT "${env}")
endforeach()

# tests_built, as in every tier (verification/CMakeLists.txt): fails naming a fuzz target
# that was not built.
get_property(files GLOBAL PROPERTY RTLM_FUZZ_TARGET_FILES)
list(JOIN files "\n" files)
file(GENERATE OUTPUT ${PROJECT_BINARY_DIR}/test-executables.txt CONTENT "${files}\n")
add_test(NAME tests_built
         COMMAND ${CMAKE_COMMAND} -DLIST=${PROJECT_BINARY_DIR}/test-executables.txt
                 -P ${PROJECT_SOURCE_DIR}/verification/check_tests_built.cmake)
set_tests_properties(tests_built PROPERTIES LABELS fuzz)
