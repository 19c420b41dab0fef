# ctest's fuzz_<target>_run (CMakeLists.txt): fuzzes EXE for TIME seconds from a working corpus
# WORK/corpus seeded with a copy of SEEDS (the committed seed corpus is never written), crash
# and timeout reproducers in WORK/. Prints libFuzzer's final statistics; fails naming the
# reproducer when the fuzzer found a fault.
file(MAKE_DIRECTORY "${WORK}/corpus")
file(GLOB seeds "${SEEDS}/*")
file(COPY ${seeds} DESTINATION "${WORK}/corpus")
file(GLOB old "${WORK}/crash-*" "${WORK}/timeout-*" "${WORK}/oom-*" "${WORK}/leak-*")
if(old)
  file(REMOVE ${old})
endif()
execute_process(COMMAND "${EXE}" ${FLAGS} -max_total_time=${TIME} -print_final_stats=1
                        "-artifact_prefix=${WORK}/" "${WORK}/corpus"
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
file(WRITE "${WORK}/fuzz.log" "${out}")
string(REGEX MATCHALL "[^\n]*(DONE|stat::number_of_executed_units|stat::average_exec_per_sec|stat::peak_rss_mb)[^\n]*" stats "${out}")
list(JOIN stats "\n" stats)
message("${stats}")
file(GLOB found "${WORK}/crash-*" "${WORK}/timeout-*" "${WORK}/oom-*" "${WORK}/leak-*")
if(NOT rc EQUAL 0 OR found)
  string(LENGTH "${out}" n)
  if(n GREATER 6000)
    math(EXPR start "${n} - 6000")
    string(SUBSTRING "${out}" ${start} 6000 out)
  endif()
  message("${out}")
  message(FATAL_ERROR "fuzzer exit code ${rc}; reproducer(s): ${found} (replay: ${EXE} FILE; "
                      "once fixed, add it to verification/fuzz/regressions/)")
endif()
