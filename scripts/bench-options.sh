# Sourced by every bench wrapper (scripts/bench-*, scripts/mpbr-ablations, mpbr-conventions,
# mpbr-widths): the two options they all take (docs/performance.md, "Bench results").
#   --build DIR   the build directory to build in and run from (default build/release, the
#                 release preset; another directory must be configured already)
#   --no-build    run the binaries already in the build directory
# bench_parse "$@" sets bench_dir, bench_build (1 or 0), bench_json (the --json FILE given,
# or empty), bench_load (the load average now) and bench_args (the other arguments, for the
# bench itself).
bench_parse() {
  bench_dir=build/release
  bench_build=1
  bench_json=""
  bench_args=()
  bench_load="$(cut -d' ' -f1 /proc/loadavg 2>/dev/null || echo 0)"
  while [[ $# -gt 0 ]]; do
    case "$1" in
      --no-build) bench_build=0; shift ;;
      --build) bench_dir="${2:?--build needs a directory}"; shift 2 ;;
      --build=*) bench_dir="${1#*=}"; shift ;;
      --json) bench_json="${2:-}"; bench_args+=("$1" "${2:-}"); shift; [[ $# -gt 0 ]] && shift ;;
      --json=*) bench_json="${1#*=}"; bench_args+=("--json" "$bench_json"); shift ;;
      *) bench_args+=("$1"); shift ;;
    esac
  done
}

# bench_build_targets TARGET...: builds them in bench_dir unless --no-build was given.
bench_build_targets() {
  [[ $bench_build -eq 1 ]] || return 0
  if [[ "$bench_dir" == build/release || "$bench_dir" == ./build/release ]]; then
    cmake --preset release >/dev/null
  fi
  cmake --build "$bench_dir" -j "$(nproc)" --target "$@"
}

# bench_need FILE: exit 1 unless the binary is there (with --no-build, or a build that failed).
bench_need() {
  [[ -x "$1" ]] || { echo "${0##*/}: $1 is missing (build it, or drop --no-build / fix --build)" >&2; exit 1; }
}
