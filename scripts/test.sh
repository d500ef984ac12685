#!/usr/bin/env bash
# Installs what is missing, builds, and runs every test headless: controllers and widgets on
# Qt's offscreen platform, the VTK views under Xvfb with Mesa's software OpenGL.
# Before the tests, scripts/lint.sh checks the formatting and runs clang-tidy on what changed.
# Xvfb runs with -noreset: an X server resets when its last client leaves, and a test that
# connects during that reset fails with "could not connect to display" (seen once in CI).
# Extra arguments go to ctest (e.g. -L core, -R Geometry).
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$root"
"$root/scripts/lint.sh"
exec xvfb-run -a -s "-screen 0 1280x1024x24 -noreset" \
  ctest --test-dir "$build" --output-on-failure -j "$jobs" "$@"
