cmake_minimum_required(VERSION 3.25)
project(RenderTLM VERSION 0.1.0 LANGUAGES CXX)

# RenderTLM: transaction-level models of the Cell BE (TRE) and Mobile-PBR.
# Layout and kernel design: docs/architecture.md.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(RTLM_WERROR "Treat compiler warnings as errors" ON)
option(RTLM_BUILD_BENCH "Build verification/bench (Google Benchmark, optional SystemC)" ON)
option(RTLM_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
# The fuzz preset: only the loaders' libFuzzer targets (verification/fuzz, clang), nothing else.
option(RTLM_FUZZ "Build only the libFuzzer targets of verification/fuzz (clang; docs/reliability.md)" OFF)
# The Python module (models/platforms/python, docs/python.md); not under the sanitizers (an
# instrumented extension does not load into an uninstrumented Python).
include(CMakeDependentOption)
cmake_dependent_option(RTLM_BUILD_PYTHON "Build the rtlm Python module (pybind11)" ON "NOT RTLM_SANITIZE" OFF)
if(RTLM_BUILD_PYTHON)
  # The module links the static libraries into a shared object, so they are position-
  # independent; without semantic interposition GCC still inlines and binds calls inside them
  # as it does for the (PIE) rtlm executable.
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-fno-semantic-interposition>)
  endif()
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(RtlmDependencies)

add_library(rtlm_warnings INTERFACE)
target_compile_options(rtlm_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Wunused
                       -Woverloaded-virtual -Wnull-dereference -Wimplicit-fallthrough)
# GCC 12 reports false -Wrestrict positives inside libstdc++'s std::string at -O3
# (GCC bug 105329); keep the warning for other compilers.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(rtlm_warnings INTERFACE -Wno-restrict)
endif()
if(RTLM_WERROR)
  target_compile_options(rtlm_warnings INTERFACE -Werror)
endif()

if(RTLM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

enable_testing()

if(RTLM_FUZZ)
  # The fuzz targets compile the loaders' own sources (verification/fuzz/CMakeLists.txt); the
  # libraries, tests, benches and the Python module are not configured, which keeps the build short.
  add_subdirectory(verification/fuzz)
  return()
endif()

add_subdirectory(tlm)
add_subdirectory(models)
add_subdirectory(firmware)
add_subdirectory(scenes)
add_subdirectory(verification)
