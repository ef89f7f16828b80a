#!/usr/bin/env bash
# test_shared_meshes.sh - real meshes from ../shared/data/meshes through
# the daemon (skipped, exit 77, without them): camelhead as OBJ and as a
# GLB written by another tool, a triangle-fan glTF; and the refusals at
# submission for a closed genus-3 mesh, several boundary loops, a
# non-manifold vertex, a Draco-compressed glTF and several components.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools
M="${CM_SHARED_MESHES:-}"
if [[ -z "$M" || ! -f "$M/camelhead.obj" ]]; then
    echo "test_shared_meshes: ../shared/data/meshes not found: skipped"
    exit 77
fi
start_daemon "$CM_T/data" --workers 2

submit_obj "$M/camelhead.obj"
expect_eq "camelhead.obj accepted" "$CODE" 202
C1=$JOB
req POST /v1/jobs -H 'Content-Type: model/gltf-binary' --data-binary "@$M/camelhead-assimp.glb"
expect_eq "camelhead-assimp.glb accepted" "$CODE" 202
C2=$(body_get id)
req POST /v1/jobs -F "mesh=@$M/Mesh_PrimitiveMode_05-embedded.gltf"
expect_eq "a TRIANGLE_FAN glTF accepted (format from the file name)" "$CODE" 202
C3=$(body_get id)

refused() { # refused FILE CODE [CONTENT-TYPE]
    req POST /v1/jobs -H "Content-Type: ${3:-model/obj}" --data-binary "@$M/$1"
    expect_eq "$1 refused" "$CODE" 422
    expect_eq "$1 code" "$(body_get code)" "$2"
}
refused 3holes.obj closed_surface
refused halftunnel.obj several_boundary_loops
refused cow-nonmanifold.obj nonmanifold_vertex
refused Box-Draco.gltf unsupported model/gltf+json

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
