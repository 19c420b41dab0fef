# ctest's tests_built (verification/CMakeLists.txt): every test executable of this build tree
# exists, else the tier would silently be smaller. LIST: one executable path per line.
file(STRINGS "${LIST}" exes)
set(missing "")
foreach(e IN LISTS exes)
  if(NOT EXISTS "${e}")
    get_filename_component(n "${e}" NAME)
    list(APPEND missing "${n}")
  endif()
endforeach()
list(LENGTH exes total)
list(LENGTH missing n_missing)
if(n_missing GREATER 0)
  list(JOIN missing ", " names)
  message(FATAL_ERROR "${n_missing} of ${total} test executables are not built, so their tests are not in this "
                      "run: ${names}. Build every target first (cmake --build --preset release), or run "
                      "scripts/test.")
endif()
message(STATUS "all ${total} test executables are built")
