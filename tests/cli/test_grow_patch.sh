#!/usr/bin/env bash
# test_grow_patch.sh - tools/grow_patch.py, the benchmark's 1M-patch cutter,
# on camelhead (22.7K faces, cut to about 10K):
#   - it writes at least the asked number of faces and fewer than the input;
#   - the patch is a disk the CLI accepts (its topology checks refuse several
#     boundary loops, non-manifold vertices and several components) and maps
#     with natural boundary without flips;
#   - the same input gives the same bytes; a bad seed is refused (exit != 0).
# Needs ../shared/data/meshes (exit 77, skipped, without it).
set -uo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_test_init test_grow_patch camelhead.obj
TOOL="$ROOT/tools/grow_patch.py"

python3 "$TOOL" "$MESH" "$TMP/a.obj" 10000 >"$TMP/out" 2>"$TMP/err"
rc=$?
check "grow_patch exits 0 (got $rc)" '[[ $rc -eq 0 ]]'
nf=$(grep -c '^f ' "$TMP/a.obj")
check "at least 10000 faces and fewer than camelhead's 22704 (got $nf)" '[[ $nf -ge 10000 && $nf -lt 22704 ]]'
check "it prints its vertex and face counts" 'grep -Eq "^[0-9]+ $nf\$" "$TMP/out"'
python3 "$TOOL" "$MESH" "$TMP/b.obj" 10000 >/dev/null 2>&1
check "the same bytes on a second run" 'cmp -s "$TMP/a.obj" "$TMP/b.obj"'
"$CLI" "$TMP/a.obj" "$TMP/uv.obj" --stats "$TMP/stats.json" -q 2>"$TMP/err2"
rc=$?
check "the CLI maps the patch, a disk (exit $rc)" '[[ $rc -eq 0 ]]'
check "no flipped faces" 'python3 -c "import json,sys; d=json.load(open(sys.argv[1])); sys.exit(0 if d[\"quality\"][\"flipped_faces\"] == 0 else 1)" "$TMP/stats.json"'
python3 "$TOOL" "$MESH" "$TMP/c.obj" 100 99999999 >/dev/null 2>"$TMP/err3"
rc=$?
check "a seed beyond the faces is refused (exit $rc)" '[[ $rc -ne 0 ]] && grep -q "out of range" "$TMP/err3"'
cli_test_finish
