# Shared by scripts/run.sh and scripts/test.sh: install what is missing, configure once,
# build (Release). Re-running re-uses the existing build folder.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${HANDEY_BUILD_DIR:-$root/build}"
jobs="${HANDEY_JOBS:-$(nproc)}"

"$root/scripts/install-deps.sh"

if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release
fi
cmake --build "$build" -j "$jobs"
