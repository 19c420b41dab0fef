# Finds every dependency with find_package (pkg-config for SystemC) and stops with a
# message naming the Debian package that provides a missing one. scripts/setup installs
# them all.

macro(rtlm_require pkg debian)
  find_package(${pkg} ${ARGN} QUIET)
  if(NOT ${pkg}_FOUND)
    message(FATAL_ERROR
      "RenderTLM needs ${pkg} (Debian package '${debian}'), which CMake could not find. "
      "Run scripts/setup, or: apt-get install ${debian}")
  endif()
endmacro()

rtlm_require(fmt libfmt-dev)
rtlm_require(nlohmann_json nlohmann-json3-dev)
rtlm_require(CLI11 libcli11-dev)
rtlm_require(GTest libgtest-dev CONFIG)
if(RTLM_BUILD_BENCH)
  rtlm_require(benchmark libbenchmark-dev)
endif()
find_package(Threads REQUIRED)

# Accellera SystemC 2.3.4: optional, only the speed anchor of the kernel benchmark.
find_package(PkgConfig QUIET)
set(RTLM_HAVE_SYSTEMC OFF)
if(PkgConfig_FOUND)
  pkg_check_modules(SYSTEMC QUIET IMPORTED_TARGET systemc)
  if(SYSTEMC_FOUND)
    set(RTLM_HAVE_SYSTEMC ON)
  endif()
endif()
if(NOT RTLM_HAVE_SYSTEMC)
  message(STATUS "SystemC (Debian 'libsystemc-dev') not found: the kernel benchmark runs without its SystemC side")
endif()

# Rendering libraries (the platforms' scenes, firmware and golden references).
rtlm_require(glm libglm-dev)
rtlm_require(embree libembree-dev 3)
rtlm_require(OpenImageIO libopenimageio-dev CONFIG)
# Debian 12's exported OpenImageIO target names /usr/include/opencv4, which exists only with
# libopencv-core-dev; OpenImageIO's headers do not need it, so drop it rather than install OpenCV.
if(TARGET OpenImageIO::OpenImageIO)
  get_target_property(_oiio_inc OpenImageIO::OpenImageIO INTERFACE_INCLUDE_DIRECTORIES)
  if(_oiio_inc)
    list(FILTER _oiio_inc EXCLUDE REGEX "opencv4")
    set_target_properties(OpenImageIO::OpenImageIO PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_oiio_inc}")
  endif()
endif()
rtlm_require(TinyGLTF libtinygltf-dev)

# GTKWave's FST writer, built from the verilator package's sources (rtlm_fst).
include(RtlmFst)
