#!/usr/bin/env bash
# test_tangents_reference.sh - core/io/tangents.c against the MikkTSpace
# reference (npm mikktspace 1.1.1: mikktspace.c's Rust port, mikktspace
# crate 0.2.0, compiled to WebAssembly), corner by corner.
#
# Why: glTF engines and bakers compute TANGENT with that reference; tangents
# that differ from it decode normal maps in the wrong frame. tangents_dump
# (tests/unit/io/tangents_dump.c, built only for this test, next to the CLI)
# writes each mesh's corners unindexed, tests/clients/mikktspace_ref.mjs
# hands them to the reference, and tangents_dump compares: angle < 1e-3 rad
# and the same w at every corner, corners where the reference returns the
# zero vector exactly those tangents.c repaired to unit length, indexed ==
# unindexed input, and cm_tangents_split's vertices carrying each corner's
# tangent. Meshes: a UV sphere (split seam, pole rows, degenerate pole
# triangles), a sheet with mirrored UVs sharing the mirror line's vertices,
# a v seam, zero-UV-area triangles, degenerate triangles and a collinear
# sliver, random triangle soups over small attribute pools (welded
# duplicates, degenerate and zero-area triangles, non-manifold edges, both
# orientations), and when ../shared/data/meshes exists six of its models
# with UVs by planar projection (front and back mirrored, zero-area
# silhouettes; cow-nonmanifold has non-manifold edges).
#
# The one known difference: the reference's edge sort leaves its last run
# unsorted (tangents_refpairs.py models it and prints the ends of the edges
# it pairs otherwise), so a corner at such a point may differ and is
# counted as explained; random33 has one such edge (3 corners at its ends)
# and is checked to fail without the explanation. Measured when written:
# sphere, mirror and random1-8 0 differing, random33 3 explained, the six
# shared models 0 of 96570 corners; max angle 1.7e-7 rad (float rounding);
# every corner where the reference returns a zero vector is one tangents.c
# repaired. Allowed unexplained differences: 0 everywhere.
#
# Needs node and the npm package (tests/clients/setup.sh installs them with
# npm ci): exit 77 (skipped) without them, a failure under CI=true.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_test_init tangents_reference
CM_TEST_NAME=tangents_reference
fail() { echo "$TEST_NAME: FAIL $*"; exit 1; }

DUMP="$(dirname "$CLI")/tangents_dump"
[[ -x "$DUMP" ]] || fail "$DUMP is not built (CMakeLists.txt builds it beside circlemap)"

source "$ROOT/tests/clients/setup.sh"
CM_T="$TMP" clients_setup
[[ -f "$CLIENTS_DIR/node_modules/mikktspace/package.json" ]] ||
    clients_unavailable "the npm package mikktspace is not installed in $CLIENTS_DIR"

# run_case LABEL CASE: write, reference, model of its pairing, compare
run_case() {
    local label="$1" case="$2"
    check "$label: corners written" "'$DUMP' write '$case' '$TMP/$label.in'"
    check "$label: reference ran" "$NODE '$CLIENTS_DIR/mikktspace_ref.mjs' '$TMP/$label.in' '$TMP/$label.ref'"
    check "$label: reference pairing modelled" \
        "python3 '$ROOT/tests/cli/tangents_refpairs.py' '$TMP/$label.in' >'$TMP/$label.pts'"
    check "$label: agrees with the reference" \
        "'$DUMP' compare '$case' '$TMP/$label.ref' --allow 0 --explain '$TMP/$label.pts'"
}

run_case sphere sphere
run_case mirror mirror
for seed in 1 2 3 4 5 6 7 8 33; do run_case "random$seed" "random$seed"; done
check "random33: its 3 explained corners do differ without the explanation" \
    "{ '$DUMP' compare random33 '$TMP/random33.ref' --allow 0 >'$TMP/r33.txt'; test \$? -eq 1; } &&
     grep -q 'differing 3 ' '$TMP/r33.txt'"

# the reference must not agree with everything: a perturbed answer is caught
check "negative control: a changed reference corner fails" \
    "cp '$TMP/sphere.ref' '$TMP/bad.ref' &&
     printf '\\x00\\x00\\x80\\x3f\\x00\\x00\\x00\\x00\\x00\\x00\\x00\\x00' |
         dd of='$TMP/bad.ref' bs=1 seek=\$((8 + 16 * 100)) conv=notrunc status=none &&
     { '$DUMP' compare sphere '$TMP/bad.ref' >/dev/null; test \$? -eq 1; }"

SHARED="${CM_SHARED_MESHES:-$ROOT/../shared/data/meshes}"
if [[ -d "$SHARED" ]]; then
    for m in spot bunny-lowres cow-nonmanifold horse_quad halftunnel 3holes; do
        if [[ -f "$SHARED/$m.obj" ]]; then run_case "$m" "$SHARED/$m.obj"; else check "$m.obj is in $SHARED" false; fi
    done
else
    echo "$TEST_NAME: $SHARED not found: the shared models are not compared"
fi
cli_test_finish
