#!/usr/bin/env bash
# test_atlas_options.sh - the spec's atlas packing members reach the job:
# "rotation" (the job's statistics say it, and "none" turns no chart),
# "texel_density" (half the density a default job fitted is used as given,
# on one page), and the refusals at submission with 400 and the JSON path
# (an unknown rotation, a density that is not positive, max_pages without
# texel_density). The mesh is the generated closed tetrahedron (an atlas),
# so no ../shared is needed.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools

tetrahedron "$CM_T/tet.obj"
start_daemon "$CM_T/data" --workers 2

bad_spec() { # bad_spec SPEC PATH
    submit_obj "$CM_T/tet.obj" "$1"
    expect_eq "$1: status" "$CODE" 400
    expect_eq "$1: code" "$(body_get code)" bad_option
    expect_eq "$1: path" "$(body_get path)" "$2"
}
bad_spec '{"atlas":{"rotation":"any"}}' '$.atlas.rotation'
bad_spec '{"atlas":{"rotation":90}}' '$.atlas.rotation'
bad_spec '{"atlas":{"texel_density":0}}' '$.atlas.texel_density'
bad_spec '{"atlas":{"max_pages":2}}' '$.atlas.max_pages'
bad_spec '{"atlas":{"max_pages":0,"texel_density":5}}' '$.atlas.max_pages'

submit_obj "$CM_T/tet.obj" '{}'
D=$JOB
submit_obj "$CM_T/tet.obj" '{"atlas":{"rotation":"none"}}'
N=$JOB
expect_eq "default job" "$(wait_final "$D" 120)" succeeded
expect_eq "rotation none job" "$(wait_final "$N" 120)" succeeded
req GET "/v1/jobs/$D/stats"
cp "$CM_T/body" "$CM_T/d.json"
req GET "/v1/jobs/$N/stats"
cp "$CM_T/body" "$CM_T/n.json"
expect_eq "default: rotation free" "$(jget "$CM_T/d.json" packing.rotation)" free
expect_eq "rotation none: in the statistics" "$(jget "$CM_T/n.json" packing.rotation)" none
expect_eq "rotation none: no chart turned" "$(jget "$CM_T/n.json" packing.turned)" 0

TPU=$(jget "$CM_T/d.json" packing.texels_per_unit)
HALF=$(python3 -c "print(0.5 * float('$TPU'))")
submit_obj "$CM_T/tet.obj" "{\"atlas\":{\"texel_density\":$HALF}}"
H=$JOB
expect_eq "half density job" "$(wait_final "$H" 120)" succeeded
req GET "/v1/jobs/$H/stats"
cp "$CM_T/body" "$CM_T/h.json"
check "half density: used as given ($HALF texels per unit)" \
    python3 -c "import json,sys; p=json.load(open('$CM_T/h.json'))['packing']; sys.exit(not (abs(p['texels_per_unit'] - $HALF) <= 1e-9 * $HALF and p['pages'] == 1))"
req GET "/v1/jobs/$H/result"
cp "$CM_T/body" "$CM_T/h.obj"
atlas_check "half density" "$CM_T/tet.obj" "$CM_T/h.obj" "$CM_T/h.json"
finish
