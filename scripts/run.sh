#!/usr/bin/env bash
# Installs what is missing, builds, and starts the workstation on the bundled workcell.
# Extra arguments go to `handey` (e.g. another scene file).
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
if [ $# -eq 0 ]; then set -- "$root/models/scenes/figure1.scene.json"; fi
if [ -z "${DISPLAY:-}" ]; then
  echo "run.sh: no DISPLAY; starting under xvfb-run (the window is invisible)." >&2
  exec xvfb-run -a -s "-screen 0 1280x1024x24 -noreset" "$build/app/handey" "$@"
fi
exec "$build/app/handey" "$@"
