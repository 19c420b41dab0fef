# GTKWave's FST writer (fstapi.c with its LZ4 and FastLZ compressors) as the static library
# rtlm_fst, compiled from the copy Debian's verilator package installs; the sources are not
# copied into this repository (docs/architecture.md, "Tracing"). Needs zlib.

set(RTLM_FST_DIR "/usr/share/verilator/include/gtkwave" CACHE PATH
    "Folder holding GTKWave's fstapi.c, fstapi.h, lz4.c and fastlz.c (Debian package 'verilator')")
foreach(f fstapi.c fstapi.h fst_config.h lz4.c lz4.h fastlz.c fastlz.h)
  if(NOT EXISTS "${RTLM_FST_DIR}/${f}")
    message(FATAL_ERROR
      "RenderTLM's FST traces need GTKWave's FST writer sources, but ${RTLM_FST_DIR}/${f} is "
      "missing. They come with the Debian package 'verilator'. Run scripts/setup, or: "
      "apt-get install verilator (or set RTLM_FST_DIR to a folder holding them)")
  endif()
endforeach()
find_package(ZLIB QUIET)
if(NOT ZLIB_FOUND)
  message(FATAL_ERROR
    "RenderTLM needs ZLIB for FST traces (Debian package 'zlib1g-dev'), which CMake could not "
    "find. Run scripts/setup, or: apt-get install zlib1g-dev")
endif()

enable_language(C)
add_library(rtlm_fst STATIC ${RTLM_FST_DIR}/fstapi.c ${RTLM_FST_DIR}/lz4.c
            ${RTLM_FST_DIR}/fastlz.c ${PROJECT_SOURCE_DIR}/tlm/trace/fst_zlib_level.c)
# fst_config.h instead of an autoconf config.h (as Verilator builds it); single-threaded
# (no HAVE_LIBPTHREAD): the parallel writer would make block boundaries timing-dependent.
# compress2 -> rtlm_fst_compress2: caps the writer's zlib level 9 at 6, which made FST writing
# about 4x faster for 4 % more bytes (tlm/trace/fst_zlib_level.c says why and what it measured).
target_compile_definitions(rtlm_fst PRIVATE FST_CONFIG_INCLUDE="fst_config.h"
                           compress2=rtlm_fst_compress2)
# SYSTEM: our warning flags (-Werror) do not apply to GTKWave's header.
target_include_directories(rtlm_fst SYSTEM PUBLIC ${RTLM_FST_DIR})
target_link_libraries(rtlm_fst PRIVATE ZLIB::ZLIB)
# PIC: linkable into the Python module as well as into executables.
set_target_properties(rtlm_fst PROPERTIES C_STANDARD 99 POSITION_INDEPENDENT_CODE ON)
# Third-party code, not ours to warn about; it does misaligned loads on x86 by design
# (FST_DO_MISALIGNED_OPS), which UBSan would stop at.
target_compile_options(rtlm_fst PRIVATE -w)
if(RTLM_SANITIZE)
  target_compile_options(rtlm_fst PRIVATE -fno-sanitize=alignment)
endif()
