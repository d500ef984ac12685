#!/usr/bin/env bash
# The tree's formatting and the static checks of what changed, run by scripts/test.sh after the
# build (clang-tidy reads the build's compile_commands.json).
#   every tracked C++ file must match .clang-format (fix with: clang-format -i FILE);
#   the .cpp files changed since $HANDEY_LINT_BASE (default: the previous commit), and those
#   not yet committed, must pass .clang-tidy's WarningsAsErrors checks.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${HANDEY_BUILD_DIR:-$root/build}"
cd "$root"

if git rev-parse --git-dir >/dev/null 2>&1; then
  mapfile -t files < <(git ls-files '*.cpp' '*.hpp')
else
  mapfile -t files < <(find app core ui tests bench -name '*.cpp' -o -name '*.hpp' 2>/dev/null)
fi
bad=()
for f in "${files[@]}"; do
  [ -f "$f" ] || continue
  clang-format --dry-run -Werror "$f" >/dev/null 2>&1 || bad+=("$f")
done
if [ ${#bad[@]} -gt 0 ]; then
  echo "lint: ${#bad[@]} file(s) differ from .clang-format (clang-format -i FILE):" >&2
  printf '  %s\n' "${bad[@]}" >&2
  exit 1
fi
echo "lint: ${#files[@]} files match .clang-format" >&2

base="${HANDEY_LINT_BASE:-HEAD~1}"
if ! git rev-parse --verify -q "$base" >/dev/null 2>&1; then
  echo "lint: no revision $base to compare with; clang-tidy skipped" >&2
  exit 0
fi
if [ ! -f "$build/compile_commands.json" ]; then
  echo "lint: $build/compile_commands.json missing; clang-tidy skipped" >&2
  exit 0
fi
mapfile -t changed < <(git diff --name-only --diff-filter=AMR "$base" -- '*.cpp' | while read -r f; do
  [ -f "$f" ] && grep -q "\"file\": \"$root/$f\"" "$build/compile_commands.json" && echo "$f"
done)
if [ ${#changed[@]} -eq 0 ]; then
  echo "lint: no compiled .cpp file changed since $base" >&2
  exit 0
fi
echo "lint: clang-tidy on ${#changed[@]} file(s) changed since $base" >&2
printf '%s\n' "${changed[@]}" |
  xargs -P "${HANDEY_JOBS:-$(nproc)}" -n 1 clang-tidy -p "$build" --quiet 2>/dev/null >"$build/clang-tidy.log" || {
    grep -E "error:" "$build/clang-tidy.log" >&2 || true
    echo "lint: clang-tidy found errors (the whole report: $build/clang-tidy.log)" >&2
    exit 1
  }
echo "lint: clang-tidy passed ($(grep -c 'warning:' "$build/clang-tidy.log" || true) warnings in $build/clang-tidy.log)" >&2
