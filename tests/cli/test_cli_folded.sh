#!/usr/bin/env bash
# test_cli_folded.sh - a map that still folds after repair is an error, not
# a silent bad result.
#
# bunny-bottomcut with --boundary disk is crowded below double precision:
# its conformal disk map keeps flipped and collapsed faces after the
# repair. With --crowding refuse (the conformal map or nothing) it is
# refused; by default it is spread into a valid map. Checks, with the real
# binary $CM_CLI:
#   - exit 5 (solver failure), a message naming "folds", the counts and
#     --keep-folded, and no output file written;
#   - with --keep-folded: exit 0, the output written, and the statistics
#     count the flipped faces (> 0), so the defect is visible;
#   - by default: exit 0, a warning naming the spread, zero flipped and
#     collapsed faces, repair.spread a number;
#   - the natural boundary on the same mesh: exit 0, zero flipped faces.
# Needs ../shared/data/meshes (exit 77, skipped, without it).
set -uo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_test_init test_cli_folded bunny-bottomcut.obj

"$CLI" "$MESH" "$TMP/disk.obj" --boundary disk --crowding refuse -q 2>"$TMP/err"
rc=$?
check "folded disk map exits 5 (got $rc)" '[[ $rc -eq 5 ]]'
check "the message says it folds" 'grep -q "folds" "$TMP/err"'
check "the message counts the flipped and collapsed faces" 'grep -Eq "[0-9]+ flipped faces and [0-9]+ faces smaller than the rounding error" "$TMP/err"'
check "the message names --keep-folded" 'grep -q -- "--keep-folded" "$TMP/err"'
check "no output written" '[[ ! -e "$TMP/disk.obj" ]]'

"$CLI" "$MESH" "$TMP/kept.obj" --boundary disk --crowding refuse -q --keep-folded --stats "$TMP/kept.json" 2>"$TMP/err2"
rc=$?
check "--keep-folded exits 0 (got $rc)" '[[ $rc -eq 0 ]]'
check "--keep-folded writes the map" '[[ -s "$TMP/kept.obj" ]]'
check "the statistics count the flipped and collapsed faces" \
    'python3 -c "import json,sys; q=json.load(open(sys.argv[1]))[\"quality\"]; sys.exit(0 if q[\"flipped_faces\"] + q[\"collapsed_faces\"] > 0 else 1)" "$TMP/kept.json"'

"$CLI" "$MESH" "$TMP/spread.obj" --boundary disk -q --stats "$TMP/spread.json" 2>"$TMP/err3"
rc=$?
check "default crowding exits 0 (got $rc)" '[[ $rc -eq 0 ]]'
check "the warning names the spread" 'grep -q "boundary was spread" "$TMP/err3"'
check "spread: no flipped or collapsed face, repair.spread a number" \
    'python3 -c "import json,sys; d=json.load(open(sys.argv[1])); q=d[\"quality\"]; sys.exit(0 if q[\"flipped_faces\"] + q[\"collapsed_faces\"] == 0 and isinstance(d[\"repair\"][\"spread\"], float) else 1)" "$TMP/spread.json"'

"$CLI" "$MESH" "$TMP/nat.obj" -q --stats "$TMP/nat.json"
rc=$?
check "natural boundary exits 0 (got $rc)" '[[ $rc -eq 0 ]]'
check "natural boundary: zero flipped faces" \
    'python3 -c "import json,sys; d=json.load(open(sys.argv[1])); sys.exit(0 if d[\"quality\"][\"flipped_faces\"] == 0 else 1)" "$TMP/nat.json"'

cli_test_finish
