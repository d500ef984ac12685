#!/usr/bin/env bash
# Installs what is missing, builds, and runs every test headless: controllers and widgets on
# Qt's offscreen platform, the VTK views under Xvfb with Mesa's software OpenGL.
# Before the tests, scripts/lint.sh checks the formatting and runs clang-tidy on what changed.
# Extra arguments go to ctest (e.g. -L core, -R Geometry).
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$root"
"$root/scripts/lint.sh"
exec xvfb-run -a -s "-screen 0 1280x1024x24" \
  ctest --test-dir "$build" --output-on-failure -j "$jobs" "$@"
