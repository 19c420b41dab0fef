# The rtlm Python module (_rtlm, pybind11; docs/python.md). Built by the normal build (the
# python-labelled CTest tests load it from ${PROJECT_BINARY_DIR}/python/rtlm) and by
# scikit-build-core for `pip install -e .` (pyproject.toml), which builds only this target.
#
# The interpreter: scikit-build-core's when it drives the build, else the project's .venv
# (scripts/setup), else the first python3 on PATH; Debian's pybind11 (pybind11-dev).
if(NOT SKBUILD AND NOT DEFINED Python_EXECUTABLE AND EXISTS "${PROJECT_SOURCE_DIR}/.venv/bin/python")
  set(Python_EXECUTABLE "${PROJECT_SOURCE_DIR}/.venv/bin/python")
endif()
find_package(Python 3.9 COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 CONFIG QUIET)
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  set(_why "Python development files (Debian 'python3-dev') or pybind11 (Debian 'pybind11-dev') not found")
  if(SKBUILD)
    message(FATAL_ERROR "${_why}: run scripts/setup")
  endif()
  message(STATUS "${_why}: the rtlm Python module and its tests are not built (RTLM_BUILD_PYTHON=OFF hides this)")
  return()
endif()

# No LTO (pybind11's default in Release): the libraries it links are not LTO objects, so it
# would only re-optimise this one file, serially, with a linker warning.
set(CMAKE_INTERPROCEDURAL_OPTIMIZATION OFF)
pybind11_add_module(_rtlm MODULE ${CMAKE_CURRENT_SOURCE_DIR}/rtlm_module.cpp)
target_link_libraries(_rtlm PRIVATE rtlm_platforms rtlm_warnings)
# The static libraries (built position-independent, see the top-level CMakeLists.txt) stay
# private to the module: none of their symbols (fmt, the models) clash with another extension.
target_link_options(_rtlm PRIVATE -Wl,--exclude-libs,ALL)
if(SKBUILD)
  install(TARGETS _rtlm LIBRARY DESTINATION rtlm COMPONENT python)
else()
  set_target_properties(_rtlm PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python/rtlm)
endif()
