#!/usr/bin/env bash
# test_shared_meshes.sh - real meshes from ../shared/data/meshes through
# the daemon (skipped, exit 77, without them): camelhead as OBJ and as a
# GLB written by another tool, a triangle-fan glTF; the refusals at
# submission, with "charts": "single", of a closed genus-3 mesh, several
# boundary loops and a non-manifold vertex, and of a Draco-compressed glTF
# (unreadable whatever the spec); and the same three meshes with the
# default spec, which become atlases of charts: the input's v and f counts,
# tests/cli/uvcheck.py's exact check (0 flipped faces, 0 overlapping UV
# triangles, the chart bounds, seam ratio <= 30), "atlas"."charts" >= 1 in
# the statistics, an SVG preview. camelhead is a disk, but its natural map
# misses the default chart bounds (QC mean 1.07 > 1.05), so by default it
# is an atlas too (today one chart with slits: more vt than v), checked the
# same way; with "charts": "single" it is the one-chart map, one vt per
# vertex, as before charts existed.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools
M="${CM_SHARED_MESHES:-}"
if [[ -z "$M" || ! -f "$M/camelhead.obj" ]]; then
    echo "test_shared_meshes: ../shared/data/meshes not found: skipped"
    exit 77
fi
start_daemon "$CM_T/data" --workers 2

submit_obj "$M/camelhead.obj" '{"charts":"single"}'
expect_eq "camelhead.obj accepted" "$CODE" 202
C1=$JOB
req POST /v1/jobs -H 'Content-Type: model/gltf-binary' --data-binary "@$M/camelhead-assimp.glb"
expect_eq "camelhead-assimp.glb accepted" "$CODE" 202
C2=$(body_get id)
req POST /v1/jobs -F "mesh=@$M/Mesh_PrimitiveMode_05-embedded.gltf"
expect_eq "a TRIANGLE_FAN glTF accepted (format from the file name)" "$CODE" 202
C3=$(body_get id)

refused() { # refused FILE CODE [CONTENT-TYPE [SPEC]]
    local -a q=()
    [[ -n "${4:-}" ]] && q=(--url-query "spec=$4")
    req POST /v1/jobs -H "Content-Type: ${3:-model/obj}" --data-binary "@$M/$1" "${q[@]}"
    expect_eq "$1 refused" "$CODE" 422
    expect_eq "$1 code" "$(body_get code)" "$2"
}
ONE='{"charts":"single"}'
refused 3holes.obj closed_surface model/obj "$ONE"
refused halftunnel.obj several_boundary_loops model/obj "$ONE"
refused cow-nonmanifold.obj nonmanifold_vertex model/obj "$ONE"
refused Box-Draco.gltf unsupported model/gltf+json
refused Box-Draco.gltf unsupported model/gltf+json "$ONE"

# the same meshes by default: atlases of charts
ATLASES=()
for f in 3holes.obj halftunnel.obj cow-nonmanifold.obj camelhead.obj; do
    submit_obj "$M/$f"
    expect_eq "$f accepted by default" "$CODE" 202
    ATLASES+=("$JOB|$f")
done

for row in "${ATLASES[@]}"; do
    IFS='|' read -r j f <<<"$row"
    expect_eq "$f: job $j" "$(wait_final "$j" 600)" succeeded
    req GET "/v1/jobs/$j/result"
    expect_eq "$f: an OBJ result" "$(header Content-Type)" model/obj
    cp "$CM_T/body" "$CM_T/$f"
    req GET "/v1/jobs/$j/stats"
    cp "$CM_T/body" "$CM_T/$f.json"
    atlas_check "$f" "$M/$f" "$CM_T/$f" "$CM_T/$f.json"
    expect_eq "$f: no overlapping pair (the daemon's own count)" "$(jget "$CM_T/$f.json" quality.overlapping_pairs)" 0
    req GET "/v1/jobs/$j/preview.svg"
    check "$f: the preview is an SVG" is_svg "$CM_T/body"
done
for j in "$C1" "$C2" "$C3"; do
    expect_eq "job $j" "$(wait_final "$j" 600)" succeeded
    req GET "/v1/jobs/$j/stats"
    expect_eq "job $j: no flipped face" "$(body_get quality.flipped_faces)" 0
done
req GET "/v1/jobs/$C1/result"
expect_eq "camelhead: one vt per vertex" "$(vt_count "$CM_T/body")" "$(vertex_count "$M/camelhead.obj")"
req GET "/v1/jobs/$C2/result"
cp "$CM_T/body" "$CM_T/c2.glb"
expect_eq "camelhead GLB result keeps its format" "$(header Content-Type)" model/gltf-binary
read -r n tex bin <<<"$(gltf_info "$CM_T/c2.glb")"
expect_eq "the GLB result has TEXCOORD_0" "$tex" 1
stop_daemon TERM
expect_eq "exit status" "$DAEMON_RC" 0
finish
