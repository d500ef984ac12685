#!/usr/bin/env bash
# Builds the libFuzzer targets (clang-14, ASan + UBSan), makes their seed corpora and runs each
# in turn, one process at a time:
#   scripts/fuzz.sh [-n RUNS] [-t SECONDS] [TARGET...]
# -n: executions per target (default 1000000), -t: time cap per target (default 600 s); a
# target stops at whichever comes first. TARGETs are names without the handey_fuzz_ prefix
# (default: all). Folder: $HANDEY_FUZZ_BUILD_DIR (default build-fuzz); per target
# fuzz-runs/<target>/ holds the log, the corpus it grew and any crash/leak/timeout artifact.
# Exit status 1 when any target found something.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${HANDEY_FUZZ_BUILD_DIR:-$root/build-fuzz}"
jobs="${HANDEY_JOBS:-2}"
runs=1000000
seconds=600
while getopts "n:t:h" opt; do
  case "$opt" in
    n) runs="$OPTARG" ;;
    t) seconds="$OPTARG" ;;
    *) sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'; exit 2 ;;
  esac
done
shift $((OPTIND - 1))
all=(scene task plan mesh_stl mesh_obj mesh_ply urdf srdf pcd depth_png depth_camera
     link_request link_reply xml_depth)
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=("${all[@]}")

if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 -DHANDEY_FUZZ=ON \
    -DHANDEY_BUILD_UI=OFF -DHANDEY_BUILD_TESTS=OFF -DHANDEY_BUILD_BENCHMARKS=OFF
fi
cmake --build "$build" --target handey_fuzz -j "$jobs"
"$root/scripts/fuzz-corpus.sh" "$build"

dictionary() {
  case "$1" in
    scene | task | plan | depth_camera) echo json ;;
    mesh_*) echo mesh ;;
    urdf | srdf) echo xml ;;
    pcd) echo pcd ;;
    link_*) echo link ;;
    *) echo "" ;;
  esac
}

export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1}"
# Leaks inside third-party libraries that cannot be fixed here (each explained in the file).
export LSAN_OPTIONS="${LSAN_OPTIONS:-suppressions=$root/tests/fuzz/lsan.supp:print_suppressions=0}"
summary="$build/fuzz-runs/summary.txt"
mkdir -p "$build/fuzz-runs"
printf '%-14s %12s %9s  %s\n' target executions seconds result | tee "$summary"
found=0
for t in "${targets[@]}"; do
  exe="$build/tests/fuzz/handey_fuzz_$t"
  [ -x "$exe" ] || { echo "fuzz: unknown target '$t' (${all[*]})" >&2; exit 2; }
  work="$build/fuzz-runs/$t"
  mkdir -p "$work/corpus"
  rm -f "$work"/crash-* "$work"/leak-* "$work"/timeout-* "$work"/oom-* "$work"/slow-unit-*
  args=(-runs="$runs" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048
        -print_final_stats=1 -artifact_prefix="$work/")
  dict="$(dictionary "$t")"
  [ -z "$dict" ] || args+=(-dict="$root/tests/fuzz/dict/$dict.dict")
  start=$(date +%s)
  status=0
  # assimp is not instrumented: a write of its past a heap block shows only when ASan next
  # checks the neighbouring block, which the quarantine delays past the input at fault (and
  # then the artifact is an innocent one). The mesh targets run without a quarantine.
  asan="${ASAN_OPTIONS:-}"
  case "$t" in mesh_*) asan="${asan:+$asan:}quarantine_size_mb=0" ;; esac
  ASAN_OPTIONS="$asan" "$exe" "${args[@]}" "$work/corpus" "$build/fuzz-corpus/$t" >"$work/log" \
    2>&1 || status=$?
  elapsed=$(($(date +%s) - start))
  executions="$(grep -o 'stat::number_of_executed_units: [0-9]*' "$work/log" | tail -1 |
                awk '{print $2}')"
  if [ "$status" -eq 0 ]; then
    result="ok"
  else
    found=1
    pattern='ERROR: libFuzzer: [a-z-]+|ERROR: [A-Za-z]+Sanitizer: [A-Za-z-]+'
    pattern+='|Sanitizer: CHECK failed|runtime error|==handey-fuzz== finding'
    kind="$(grep -o -m1 -E "$pattern" "$work/log" || true)"
    artifact="$(ls "$work"/crash-* "$work"/leak-* "$work"/timeout-* "$work"/oom-* 2>/dev/null |
                head -1 || true)"
    result="FOUND (${kind:-exit $status}) ${artifact:-} - see $work/log"
    # A crash ends the run before the final stats: count what the log's last status line says.
    [ -n "$executions" ] || executions="$(grep -o -E '^#[0-9]+' "$work/log" | tail -1 | tr -d '#')"
  fi
  printf '%-14s %12s %9s  %s\n' "$t" "${executions:-?}" "$elapsed" "$result" | tee -a "$summary"
done
exit "$found"
