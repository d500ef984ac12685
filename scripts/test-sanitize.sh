#!/usr/bin/env bash
# The whole test suite under AddressSanitizer and UndefinedBehaviorSanitizer: its own
# build folder (build-sanitize, or $HANDEY_SANITIZE_BUILD_DIR), optimised with debug info, no
# benchmarks. A sanitizer report fails the test it happens in. Leaks are reported for our code;
# the suppressions file leaves out what the system libraries (Mesa, fontconfig, Qt's plugins)
# keep until exit. Extra arguments go to ctest (e.g. -L core).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${HANDEY_SANITIZE_BUILD_DIR:-$root/build-sanitize}"
jobs="${HANDEY_JOBS:-$(nproc)}"
"$root/scripts/install-deps.sh"
if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DHANDEY_SANITIZE=ON -DHANDEY_BUILD_BENCHMARKS=OFF
fi
cmake --build "$build" -j "$jobs"
# intercept_strndup=0: libxkbcommon-x11 (Debian 12), which Qt's xcb platform calls as a window
# opens, copies X atom names with strndup past the end of their block; the check would stop
# every test that opens a window on that library's bug.
asan="detect_leaks=1:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=0"
asan+=":intercept_strndup=0"
export ASAN_OPTIONS="$asan"
export LSAN_OPTIONS="suppressions=$root/scripts/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
# The sanitized code runs several times slower: tests whose outcome needs a planner's time
# limit to be long enough scale it (tests/support/test_support.hpp, timeScale()).
export HANDEY_TEST_TIME_SCALE=10
# The tests that render through VTK (the screenshot test runs the workstation itself): Mesa unloads its driver before the leak check, so the
# blocks that driver keeps until exit come without a module name to suppress them by. They run
# with every ASan and UBSan check but the leak check.
rendering="SceneRendererTest|ImageRegression|HandeyAppTest\.Screenshot"
# The OMPL planner tests: OMPL 1.5's LazyPRM leaks states (see scripts/lsan.supp); libompl has no
# frame pointers, so the stack that names LazyPRM::solve is only seen with the slow unwinder,
# which these tests alone get.
ompl="^OmplPlanner\."
cd "$root"
status=0
xvfb-run -a -s "-screen 0 1280x1024x24 -noreset" \
  ctest --test-dir "$build" --output-on-failure -j "$jobs" --timeout 1800 \
  -E "$rendering|$ompl" "$@" || status=$?
ASAN_OPTIONS="$asan:fast_unwind_on_malloc=0" \
  ctest --test-dir "$build" --output-on-failure -j "$jobs" --timeout 1800 -R "$ompl" "$@" ||
  status=$?
ASAN_OPTIONS="$asan:detect_leaks=0" xvfb-run -a -s "-screen 0 1280x1024x24 -noreset" \
  ctest --test-dir "$build" --output-on-failure -j "$jobs" --timeout 1800 -R "$rendering" "$@" ||
  status=$?
exit "$status"
