#!/usr/bin/env bash
# test_atlas_scene.sh - a whole glTF scene as a job: the spec's
# "gltf": {"group", "texcoord"} and "atlas": {"orient"} reach the run.
#
# The scene is tests/clients/make_test_gltf.py's (three triangle primitives
# in two meshes, mesh 0 instanced twice, one primitive with an old
# TEXCOORD_0, a LINES primitive), made from the generated sample disk, so
# no ../shared is needed. Checked:
# - the default spec maps every triangle primitive into one atlas: the job
#   succeeds, its GLB is the CLI's bytes for the same file (one library
#   behind both), the whole scene's UVs (every primitive together, read
#   back by bench/glb_uv_to_obj.py and judged by tests/cli/uvcheck.py) have
#   no flip, overlap or mirror, lie inside [0,1]^2 with gaps and border of
#   at least 2 texels; the statistics (file and status document) list the
#   three primitives, one untouched primitive, one instanced mesh;
# - "group": "mesh" packs a square per mesh (2 groups, the CLI's bytes);
# - "texcoord": 1 on the textured primitive alone ("mesh": 1, "primitive":
#   1) writes TEXCOORD_1 (the CLI's bytes); on the whole scene it is
#   refused at submission with 422 naming the primitive without a set;
# - "orient": "up" keeps charts upright (packing.upright >= 1, 0 by
#   default) and its result is the CLI's --orient up bytes;
# - refusals at submission: "group" with "mesh" (400, $.gltf.group), a
#   texcoord out of range (400, $.gltf.texcoord), "group" on an OBJ upload
#   (422 bad_option).
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools
[[ -x "${CM_MAKE_SAMPLE:-}" ]] || fail "CM_MAKE_SAMPLE (${CM_MAKE_SAMPLE:-unset}) is needed"
[[ -x "${CM_CLI:-}" ]] || fail "CM_CLI (${CM_CLI:-unset}) is needed"
SRC="${CM_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}"

"$CM_MAKE_SAMPLE" "$CM_T/sample.obj" >/dev/null 2>&1
python3 "$SRC/tests/clients/make_test_gltf.py" "$CM_T/sample.obj" "$CM_T/scene.glb" >/dev/null ||
    fail "make_test_gltf.py failed"
start_daemon "$CM_T/data" --workers 2

# job SPEC: upload the scene with SPEC (multipart), expect 202; JOB = id.
job() {
    req POST /v1/jobs -F "mesh=@$CM_T/scene.glb" -F "spec=$1"
    expect_eq "$1: accepted" "$CODE" 202
    JOB=$(body_get id)
}
# fetch ID NAME: the job's GLB result and statistics as $CM_T/NAME.glb/.json.
fetch() {
    expect_eq "$2: job" "$(wait_final "$1" 180)" succeeded
    req GET "/v1/jobs/$1/result?format=glb"
    expect_eq "$2: result" "$CODE" 200
    cp "$CM_T/body" "$CM_T/$2.glb"
    req GET "/v1/jobs/$1/stats"
    expect_eq "$2: stats" "$CODE" 200
    cp "$CM_T/body" "$CM_T/$2.json"
}
# same_as_cli NAME CLI-ARGS...: the daemon's GLB is the CLI's bytes.
same_as_cli() {
    local name="$1"
    shift
    "$CM_CLI" "$CM_T/scene.glb" "$CM_T/$name-cli.glb" -q "$@" 2>"$CM_T/$name-cli.err"
    check "$name: the daemon's GLB is the CLI's ($*) bytes" cmp -s "$CM_T/$name.glb" "$CM_T/$name-cli.glb"
}
# scene_clean NAME [MESH]: the whole scene's (or one mesh's) UVs judged.
scene_clean() {
    local sel=() obj="$CM_T/$1${2:+-m$2}.obj"
    [[ -n "${2:-}" ]] && sel=(--mesh "$2")
    python3 "$SRC/bench/glb_uv_to_obj.py" "$CM_T/$1.glb" "$obj" --all-primitives "${sel[@]}" ||
        { fail "$1: glb_uv_to_obj.py failed"; return; }
    local r
    r=$(python3 "$SRC/tests/cli/uvcheck.py" "$obj" --json --resolution 1024)
    note "$1${2:+ mesh $2}: $r"
    check "$1${2:+ mesh $2}: no flip, overlap or mirror, inside, gaps and border >= 2 texels" \
        python3 -c "import json,sys; r=json.loads(sys.argv[1]); sys.exit(not (r['flipped'] == 0 and r['overlaps'] == 0 and r['mirrored'] == 0 and r['inside'] and r['gap_texels'] >= 2 and r['border_texels'] >= 2))" "$r"
}

# ---- refusals at submission ---------------------------------------------
bad() { # bad SPEC STATUS CODE [PATH]
    req POST /v1/jobs -F "mesh=@$CM_T/scene.glb" -F "spec=$1"
    expect_eq "$1: status" "$CODE" "$2"
    expect_eq "$1: code" "$(body_get code)" "$3"
    [[ -n "${4:-}" ]] && expect_eq "$1: path" "$(body_get path)" "$4"
}
bad '{"gltf":{"group":"mesh","mesh":0}}' 400 bad_option '$.gltf.group'
bad '{"gltf":{"texcoord":40}}' 400 bad_option '$.gltf.texcoord'
bad '{"atlas":{"orient":"sideways"}}' 400 bad_option '$.atlas.orient'
bad '{"gltf":{"texcoord":1}}' 422 bad_option
CM_CHECKS=$((CM_CHECKS + 1))
grep -q "mesh 0 primitive 0 has 0 TEXCOORD sets" "$CM_T/body" ||
    fail "the texcoord refusal does not name mesh 0 primitive 0: $(cat "$CM_T/body")"
submit_obj "$CM_T/sample.obj" '{"gltf":{"group":"material"}}'
expect_eq "group on an OBJ: status" "$CODE" 422
expect_eq "group on an OBJ: code" "$(body_get code)" bad_option

# ---- the default: the whole scene in one atlas ------------------------
job '{}'
D=$JOB
job '{"gltf":{"group":"mesh"}}'
G=$JOB
job '{"gltf":{"mesh":1,"primitive":1,"texcoord":1}}'
T=$JOB
job '{"atlas":{"orient":"up"}}'
U=$JOB

fetch "$D" default
same_as_cli default
scene_clean default
expect_eq "default: statistics list 3 primitives" \
    "$(python3 -c "import json; print(len(json.load(open('$CM_T/default.json'))['gltf']['primitives']))")" 3
expect_eq "default: one untouched primitive" "$(jget "$CM_T/default.json" gltf.untouched_primitives)" 1
expect_eq "default: one instanced mesh" "$(jget "$CM_T/default.json" gltf.instanced_meshes)" 1
req GET "/v1/jobs/$D"
expect_eq "default: the status document has the scene too" "$(body_get stats.gltf.instanced_meshes)" 1

fetch "$G" group
same_as_cli group --group mesh
expect_eq "group mesh: 2 groups" "$(jget "$CM_T/group.json" packing.groups)" 2
scene_clean group 0
scene_clean group 1

fetch "$T" texcoord
same_as_cli texcoord --mesh 1 --primitive 1 --texcoord 1
check "texcoord 1: the primitive has a TEXCOORD_1 and keeps its TEXCOORD_0" \
    python3 - "$CM_T/texcoord.glb" <<'EOF'
import json, struct, sys
b = open(sys.argv[1], "rb").read()
d = json.loads(b[20:20 + struct.unpack("<I", b[12:16])[0]])
a = d["meshes"][1]["primitives"][1]["attributes"]
sys.exit(not ("TEXCOORD_0" in a and "TEXCOORD_1" in a and "TEXCOORD_2" not in a))
EOF

fetch "$U" up
same_as_cli up --orient up
expect_eq "default: no chart counted upright" "$(jget "$CM_T/default.json" packing.upright)" 0
check "orient up: charts kept upright ($(jget "$CM_T/up.json" packing.upright))" \
    test "$(jget "$CM_T/up.json" packing.upright)" -ge 1
scene_clean up
finish
