#!/usr/bin/env bash
# test_random_disks.sh - "natural, disk and automatic-rectangle maps always
# succeed on a valid disk", on random disks the project makes itself
# (tools/make_polyomino.py: squares grown at random, most of them branchy
# with one-square-wide corridors, fingers and pockets, some lifted onto a
# curved surface). For each disk and each of the three boundaries:
#   - exit 0 and an output file;
#   - no flipped and no collapsed face (the statistics document), and for
#     the disk and the rectangle no boundary self-intersection (a convex
#     boundary). The natural boundary's crossings are printed, not
#     asserted: the free boundary of a strongly curved branchy sheet
#     overlaps itself in the plane (arms over arms, each face valid: seeds
#     7 and 8 have 38 and 40 crossings), as any conformal free-boundary map
#     may.
# Quality is printed, not asserted: the straight-sided maps of branchy
# shapes are far from conformal (README, known limitations).
set -uo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_test_init test_random_disks
TOOL="$ROOT/tools/make_polyomino.py"

# seed cells flags: 6 branchy flat, 2 branchy curved, 2 blobs curved
cases=("1 150 --branchy" "2 150 --branchy" "3 200 --branchy" "4 200 --branchy" "5 250 --branchy"
       "6 250 --branchy" "7 300 --branchy --curved" "8 300 --branchy --curved" "9 300 --curved"
       "10 400 --curved")
for c in "${cases[@]}"; do
    # shellcheck disable=SC2086
    python3 "$TOOL" $c > "$TMP/disk.obj"
    for b in natural disk rectangle; do
        rm -f "$TMP/uv.obj" "$TMP/stats.json"
        "$CLI" "$TMP/disk.obj" "$TMP/uv.obj" --boundary "$b" --charts single -q --stats "$TMP/stats.json" 2>"$TMP/err"
        rc=$?
        check "polyomino $c, $b: exit 0 with an output (got $rc: $(head -c 300 "$TMP/err"))" \
            '[[ $rc -eq 0 && -s "$TMP/uv.obj" ]]'
        [[ $rc -eq 0 ]] || continue
        cross=$([[ $b == natural ]] && echo 0 || echo 1)
        check "polyomino $c, $b: no flipped or collapsed face$([[ $cross == 1 ]] && echo ", no boundary crossing") ($(python3 -c '
import json, sys
q = json.load(open(sys.argv[1]))["quality"]
print("QC mean %.4g max %.3g, flipped %d, collapsed %d, crossings %d" % (q["qc"]["mean"], q["qc"]["max"],
      q["flipped_faces"], q["collapsed_faces"], q["boundary_self_intersections"]))' "$TMP/stats.json"))" \
            'python3 -c "import json,sys; q=json.load(open(sys.argv[1]))[\"quality\"]; sys.exit(0 if q[\"flipped_faces\"] == 0 and q[\"collapsed_faces\"] == 0 and (sys.argv[2] == \"0\" or q[\"boundary_self_intersections\"] == 0) else 1)" "$TMP/stats.json" "$cross"'
    done
done
cli_test_finish
