#!/usr/bin/env bash
# Fills the fuzz targets' seed corpora from the project's own files:
#   scripts/fuzz-corpus.sh [BUILD_DIR]      (default: $HANDEY_FUZZ_BUILD_DIR or build-fuzz)
# writes BUILD_DIR/fuzz-corpus/<target>/ afresh: the bundled scenes, tasks, part meshes and
# URDF; the plan and depth camera handey-cli writes; binary meshes, small depth PNGs and PCDs
# (ascii, binary, binary_compressed) from handey_fuzz_make_seeds; the hand-written seeds under
# tests/fuzz/corpus (an SRDF, small plans, robot-link lines, one seed per line). Needs the fuzz
# build's handey-cli and handey_fuzz_make_seeds (scripts/fuzz.sh builds them first).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$(cd "${1:-${HANDEY_FUZZ_BUILD_DIR:-$root/build-fuzz}}" && pwd)"
out="$build/fuzz-corpus"
cli="$build/app/handey-cli"
make_seeds="$build/tests/fuzz/handey_fuzz_make_seeds"
hand="$root/tests/fuzz/corpus"
for tool in "$cli" "$make_seeds"; do
  if [ ! -x "$tool" ]; then
    echo "fuzz-corpus: $tool is missing; build the fuzz build first" >&2
    exit 2
  fi
done
# The sanitized tools are only run here, not fuzzed: a leak report at their exit is not news.
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=0}"

rm -rf "$out"
for t in scene task plan mesh_stl mesh_obj mesh_ply urdf srdf pcd depth_png depth_camera \
         link_request link_reply xml_depth; do
  mkdir -p "$out/$t"
done
cd "$root"

cp models/scenes/*.scene.json models/bench/*.scene.json "$out/scene/"
cp models/tasks/*.task.json "$out/task/"
cp models/parts/*.stl "$out/mesh_stl/"
find models -name '*.urdf' -exec cp {} "$out/urdf/" \;
find models -name '*.srdf' -exec cp {} "$out/srdf/" \;
cp "$hand"/srdf/* "$out/srdf/"
cp "$hand"/plan/* "$out/plan/"

if ! "$cli" plan --scene models/scenes/figure1.scene.json --task models/tasks/figure1.task.json \
    --out "$out/plan/figure1.plan.json" >/dev/null; then
  echo "fuzz-corpus: handey-cli plan failed; the plan corpus has the hand-written seeds only" >&2
fi
scratch="$(mktemp -d)"
trap 'rm -rf "$scratch"' EXIT
"$cli" render-depth --scene models/scenes/figure1.scene.json --out "$scratch/figure1.png" \
  --camera "$out/depth_camera/figure1_640x480.json" >/dev/null
"$make_seeds" "$root/models" "$out" >/dev/null

n=0
while IFS= read -r line; do
  [ -n "$line" ] || continue
  n=$((n + 1))
  printf '%s' "$line" >"$out/link_request/line_$n.jsonl"
  printf '%s' "$line" >"$out/link_reply/line_$n.jsonl"
done <"$hand/link/samples.jsonl"
# xml_depth: its bytes are steps of a text it builds; a few runs of openings and closings.
head -c 120 /dev/zero >"$out/xml_depth/deep_120.bin"
printf '\000\003\005\004\006\007\000\000\003' >"$out/xml_depth/mixed.bin"

for d in "$out"/*/; do
  printf '%-14s %3d seeds, %7d bytes\n' "$(basename "$d")" "$(ls "$d" | wc -l)" \
    "$(cat "$d"/* | wc -c)"
done
