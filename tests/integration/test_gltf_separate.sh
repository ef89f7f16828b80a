#!/usr/bin/env bash
# test_gltf_separate.sh - a .gltf exported "separate" (JSON + .bin) as a
# multipart upload: -F mesh=@scene.gltf -F file=@scene.bin. The buffer is
# resolved only against the "file" parts (percent-decoded URI, "./"
# ignored, a sub-folder through the part's filename), the result is a GLB
# unless the spec asks for gltf (then one document with data: URIs), and
# its UVs equal those of the same mesh sent as one .glb. Refused: a buffer
# no part satisfies (422 naming the URI), file parts with a GLB or OBJ, a
# file part without a filename, two parts of one name (400). --max-upload
# counts all parts together (413). The same with the rich test document of
# tests/clients (several primitives, a texture) and, when ../shared is
# there, camelhead-assimp.glb converted to .gltf + .bin.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools
CONV="$CM_SOURCE_DIR/tools/glb_to_gltf.py"
sample "$CM_T/s12.obj" 12
obj_to_gltf "$CM_T/s12.obj" "$CM_T/s12.glb"
mkdir -p "$CM_T/sep" "$CM_T/sub"
check "glb_to_gltf.py" python3 "$CONV" "$CM_T/s12.glb" "$CM_T/sep/s12.gltf" --bin "my mesh.bin"
grep -q '"my%20mesh.bin"' "$CM_T/sep/s12.gltf" || fail "the converter did not percent-encode the buffer URI"
start_daemon "$CM_T/data" --workers 2 --max-upload 400K

# uvs FILE: the TEXCOORD_0 values of the first primitive, one line
uvs() {
    python3 - "$CM_SOURCE_DIR/tests/cli" "$1" <<'PY'
import sys
sys.path.insert(0, sys.argv[1])
import gltfcheck
doc, bufs, probs = gltfcheck.load(sys.argv[2])
prim = doc["meshes"][0]["primitives"][0]
print(probs, gltfcheck.read_accessor(doc, bufs, prim["attributes"]["TEXCOORD_0"])[:2000])
PY
}

# run_job DESCRIPTION OUT ARGS...: submit, wait, fetch the result into OUT
run_job() {
    local what="$1" out="$2"
    shift 2
    req POST /v1/jobs "$@"
    expect_eq "$what: accepted" "$CODE" 202
    local id
    id=$(body_get id)
    expect_eq "$what: succeeded" "$(wait_final "$id")" succeeded
    req GET "/v1/jobs/$id/result"
    expect_eq "$what: result" "$CODE" 200
    cp "$CM_T/body" "$out"
    RESULT_TYPE=$(header Content-Type)
}

run_job "one .glb" "$CM_T/r_glb.glb" -F "mesh=@$CM_T/s12.glb"
run_job ".gltf + .bin" "$CM_T/r_sep.glb" -F "mesh=@$CM_T/sep/s12.gltf" -F "file=@$CM_T/sep/my mesh.bin"
expect_eq "separate files in: a GLB out" "$RESULT_TYPE" model/gltf-binary
expect_eq "the same UVs as the .glb form" "$(uvs "$CM_T/r_sep.glb")" "$(uvs "$CM_T/r_glb.glb")"
run_job ".gltf + .bin, output gltf" "$CM_T/r_sep.gltf" -F "mesh=@$CM_T/sep/s12.gltf" \
    -F "file=@$CM_T/sep/my mesh.bin" -F 'spec={"output":"gltf"}'
expect_eq "output gltf: a .gltf document" "$RESULT_TYPE" model/gltf+json
python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); sys.exit(0 if all(b["uri"].startswith("data:") for b in d["buffers"]) else 1)' \
    "$CM_T/r_sep.gltf" || fail "output gltf: a buffer is not a data: URI"
expect_eq "output gltf: the same UVs" "$(uvs "$CM_T/r_sep.gltf")" "$(uvs "$CM_T/r_glb.glb")"
# a sub-folder: the URI sub/a.bin, satisfied by a part whose filename says so
python3 - "$CM_T/sep/s12.gltf" "$CM_T/sub/s12.gltf" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
d["buffers"][0]["uri"] = "./sub/a.bin"
json.dump(d, open(sys.argv[2], "w"))
PY
run_job "a buffer in a sub-folder" "$CM_T/r_sub.glb" -F "mesh=@$CM_T/sub/s12.gltf" \
    -F "file=@$CM_T/sep/my mesh.bin;filename=sub/a.bin" -F "file=@$CM_T/s12.obj;filename=unused.txt"
expect_eq "sub-folder: the same UVs" "$(uvs "$CM_T/r_sub.glb")" "$(uvs "$CM_T/r_glb.glb")"

# refusals
req POST /v1/jobs -F "mesh=@$CM_T/sep/s12.gltf"
expect_eq "no file part: the external buffer is refused" "$CODE" 422
grep -q 'my%20mesh.bin\|my mesh.bin' "$CM_T/body" || fail "the 422 does not name the URI: $(cat "$CM_T/body")"
req POST /v1/jobs -F "mesh=@$CM_T/sep/s12.gltf" -F "file=@$CM_T/sep/my mesh.bin;filename=other.bin"
expect_eq "a file part of another name" "$CODE" 422
expect_eq "its code" "$(body_get code)" unsupported
grep -q 'my%20mesh.bin' "$CM_T/body" || fail "the 422 does not name the missing URI: $(cat "$CM_T/body")"
req POST /v1/jobs -F "mesh=@$CM_T/s12.glb" -F "file=@$CM_T/sep/my mesh.bin"
expect_eq "file parts with a GLB" "$CODE" 400
req POST /v1/jobs -F "mesh=@$CM_T/s12.obj" -F "file=@$CM_T/sep/my mesh.bin"
expect_eq "file parts with an OBJ" "$CODE" 400
req POST /v1/jobs -F "mesh=@$CM_T/sep/s12.gltf" -F "file=<$CM_T/sep/my mesh.bin"
expect_eq "a file part without a filename" "$CODE" 400
req POST /v1/jobs -F "mesh=@$CM_T/sep/s12.gltf" -F "file=@$CM_T/sep/my mesh.bin" -F "file=@$CM_T/sep/my mesh.bin"
expect_eq "two file parts of one name" "$CODE" 400
head -c 420000 /dev/zero > "$CM_T/pad.bin"
req POST /v1/jobs -F "mesh=@$CM_T/sep/s12.gltf" -F "file=@$CM_T/sep/my mesh.bin" -F "file=@$CM_T/pad.bin"
expect_eq "--max-upload counts every part" "$CODE" 413

# the rich document: several primitives, a texture whose image URI stays
CLIENTS="$CM_SOURCE_DIR/tests/clients"
check "make_test_gltf.py" python3 "$CLIENTS/make_test_gltf.py" "$CM_T/s12.obj" "$CM_T/rich.glb"
check "rich: glb_to_gltf.py" python3 "$CONV" "$CM_T/rich.glb" "$CM_T/sep/rich.gltf"
SPEC='{"gltf":{"mesh":1,"primitive":1}}'
run_job "rich .glb" "$CM_T/rr_glb.glb" -F "mesh=@$CM_T/rich.glb" -F "spec=$SPEC"
run_job "rich .gltf + .bin" "$CM_T/rr_sep.glb" -F "mesh=@$CM_T/sep/rich.gltf" -F "file=@$CM_T/sep/rich.bin" -F "spec=$SPEC"
expect_eq "rich: the same result bytes as the .glb form" "$(cmp -s "$CM_T/rr_sep.glb" "$CM_T/rr_glb.glb" && echo same || echo differ)" same

M="${CM_SHARED_MESHES:-}"
if [[ -n "$M" && -f "$M/camelhead-assimp.glb" ]]; then
    stop_daemon TERM
    start_daemon "$CM_T/data2" --workers 2
    check "camelhead: glb_to_gltf.py" python3 "$CONV" "$M/camelhead-assimp.glb" "$CM_T/sep/camelhead.gltf"
    run_job "camelhead .glb" "$CM_T/c_glb.glb" -F "mesh=@$M/camelhead-assimp.glb"
    run_job "camelhead .gltf + .bin" "$CM_T/c_sep.glb" -F "mesh=@$CM_T/sep/camelhead.gltf" -F "file=@$CM_T/sep/camelhead.bin"
    expect_eq "camelhead: the same result bytes as the .glb form" "$(cmp -s "$CM_T/c_sep.glb" "$CM_T/c_glb.glb" && echo same || echo differ)" same
else
    note "../shared/data/meshes not found: camelhead-assimp.glb not converted (the project's own documents only)"
fi
stop_daemon TERM
expect_eq "exit status" "$DAEMON_RC" 0
finish
