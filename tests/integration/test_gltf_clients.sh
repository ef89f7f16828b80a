#!/usr/bin/env bash
# test_gltf_clients.sh - third-party clients on the daemon's glTF results
# and on its OpenAPI document.
#
# The issue asks that every glTF result pass the Khronos glTF validator
# with no errors, that a second real client load it and find the UVs, and
# that the OpenAPI document be linted with a real OpenAPI linter. The
# clients are npm packages pinned in tests/clients/package-lock.json
# (installed by tests/clients/setup.sh; skipped without node/npm or the
# registry, except under CI=true, where that is a failure).
#
# glTF inputs: the project's own, always (the sample disk as .glb and .gltf;
# tests/clients/make_test_gltf.py's document with a node tree, three meshes,
# a textured material, an existing TEXCOORD_0, extras and an animation,
# mapped on a primitive named by the spec, as .gltf and as a raw .glb
# upload, and exported "separate" as .gltf + .bin multipart file parts), and
# every .gltf/.glb of ../shared/data/meshes when it is there:
# those MANIFEST.md classes as not disks must be refused with 422 under
# "charts": "single" (Box-Draco, unreadable, whatever the spec), every
# other one must succeed. Each result is fetched as glb and as gltf
# (?format=), then:
#   - tests/clients/validate_gltf.mjs: zero errors (warnings are reported);
#   - tests/clients/load_three.mjs: three.js's GLTFLoader reads it, the
#     mapped primitive has one finite uv per vertex with as many flipped
#     triangles as the job's statistics say, and the rest of the input
#     (nodes, transforms, attributes, materials, textures, extras,
#     animations) is unchanged.
# The closed models (a tetrahedron made here, always; BoxTextured and
# AnimatedMorphSphere when ../shared is there) are also sent with the
# default spec, which makes them atlases of charts: their results, as glb
# and gltf, must pass the validator with no error too, and
# gltf_atlas_check (lib.sh): TEXCOORD_0 on every vertex in [0,1]^2, each
# vertex's POSITION that of the input vertex the statistics'
# gltf_vertex_origin names, every UV triangle counter-clockwise; their OBJ
# passes uvcheck.py --require-bounds, their preview is an SVG. (three.js's
# check runs on them with --atlas: the mapped primitives must have complete
# uvs inside [0,1]^2, every triangle counter-clockwise, and keep every
# attribute, but their vertices are not compared in order: an atlas splits
# them along its seams by design.)
# Negative controls show each client check can fail: a corrupted result
# must have validator errors, an input without UVs must fail the loader
# check, an OpenAPI document with a dangling $ref must fail the lint.
# Then `redocly lint` (tests/clients/redocly.yaml) on api/openapi.json and
# on what the daemon serves at /v1/openapi.json, which must be the same
# bytes.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
need_tools
source "$(dirname "${BASH_SOURCE[0]}")/../clients/setup.sh"
clients_setup
[[ -x "${CM_MAKE_SAMPLE:-}" ]] || fail "CM_MAKE_SAMPLE (${CM_MAKE_SAMPLE:-unset}) is needed"
SRC="${CM_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}"

IN="$CM_T/in" OUT="$CM_T/out"
mkdir -p "$IN" "$OUT"
start_daemon "$CM_T/data" --workers 2

# ---- submissions ----------------------------------------------------------
# Each accepted job is a row of JOBS: "id|input file|mesh|primitive|normalized".
JOBS=()

# submit NAME FILE SPEC [MESH PRIMITIVE [NORMALIZED]]: upload (multipart,
# format from the file name) and expect 202.
submit() {
    local name="$1" file="$2" spec="$3"
    local -a parts=(-F "mesh=@$file")
    [[ -n "$spec" ]] && parts+=(-F "spec=$spec")
    req POST /v1/jobs "${parts[@]}"
    expect_eq "$name accepted" "$CODE" 202
    JOBS+=("$(body_get id)|$file|${4:-}|${5:-}|${6:-}")
}

sample "$IN/sample.obj" 8
obj_to_gltf "$IN/sample.obj" "$IN/sample.glb"
obj_to_gltf "$IN/sample.obj" "$IN/sample.gltf"
submit sample.glb "$IN/sample.glb" ""
submit sample.gltf "$IN/sample.gltf" ""

check "make_test_gltf.py (.gltf)" python3 "$CLIENTS_DIR/make_test_gltf.py" "$IN/sample.obj" "$IN/rich.gltf"
check "make_test_gltf.py (.glb)" python3 "$CLIENTS_DIR/make_test_gltf.py" "$IN/sample.obj" "$IN/rich.glb"
# several triangle primitives, one chart asked for and no primitive chosen:
# 422 naming each of them (by default the whole scene is one atlas:
# test_atlas_scene.sh)
req POST /v1/jobs -F "mesh=@$IN/rich.gltf" -F 'spec={"charts":"single"}'
expect_eq "several primitives, none chosen, one chart" "$CODE" 422
expect_eq "its code" "$(body_get code)" bad_option
for p in "mesh 0 primitive 0" "mesh 1 primitive 0" "mesh 1 primitive 1"; do
    CM_CHECKS=$((CM_CHECKS + 1))
    grep -q "$p" "$CM_T/body" || fail "the 422 does not list \"$p\": $(cat "$CM_T/body")"
done
CM_CHECKS=$((CM_CHECKS + 1))
grep -q "mesh 1 primitive 2" "$CM_T/body" && fail "the 422 lists the LINES primitive as a choice"
# the same document with the default spec: the whole scene in one atlas
# (checked below by the validator and three.js; test_atlas_scene.sh checks
# its packing)
req POST /v1/jobs -F "mesh=@$IN/rich.glb"
expect_eq "rich.glb, the whole scene, accepted" "$CODE" 202
SCENE_JOB=$(body_get id)
# one chart asked for: the writer that keeps the primitive's vertices
submit "rich.gltf mesh 1 primitive 1" "$IN/rich.gltf" '{"gltf":{"mesh":1,"primitive":1},"charts":"single"}' 1 1
# the default: one chart or an atlas, as the library judges the natural map
# (checked below by what the statistics say it is)
submit "rich.gltf mesh 1 primitive 1 (default)" "$IN/rich.gltf" '{"gltf":{"mesh":1,"primitive":1}}' 1 1
submit "rich.gltf mesh 0 (instanced twice)" "$IN/rich.gltf" '{"gltf":{"mesh":0}}' 0 0
# a raw GLB body with the spec in the query, a rectangle, normalized
req POST /v1/jobs -H 'Content-Type: model/gltf-binary' --data-binary "@$IN/rich.glb" \
    --url-query 'spec={"gltf":{"mesh":1,"primitive":1},"boundary":"rectangle","normalize":true}'
expect_eq "rich.glb (raw body) accepted" "$CODE" 202
JOBS+=("$(body_get id)|$IN/rich.glb|1|1|normalized")
# the same document exported "separate" (.gltf + .bin as multipart file
# parts): its result is a GLB, checked against rich.glb like the others
mkdir -p "$IN/separate"
check "glb_to_gltf.py (rich)" python3 "$SRC/tools/glb_to_gltf.py" "$IN/rich.glb" "$IN/separate/rich.gltf"
req POST /v1/jobs -F "mesh=@$IN/separate/rich.gltf" -F "file=@$IN/separate/rich.bin" -F 'spec={"gltf":{"mesh":1,"primitive":1},"charts":"single"}'
expect_eq "rich.gltf + rich.bin (file parts) accepted" "$CODE" 202
JOBS+=("$(body_get id)|$IN/rich.glb|1|1|")

# closed models: refused as one chart, an atlas by default. ATLAS_JOBS
# rows: "id|input file|mesh|primitive" (also the jobs above whose
# statistics say they became atlases).
ATLAS_JOBS=()
tetrahedron "$IN/tet.obj"
obj_to_gltf "$IN/tet.obj" "$IN/tet.glb"
obj_to_gltf "$IN/tet.obj" "$IN/tet.gltf"
req POST /v1/jobs -F "mesh=@$IN/tet.glb" -F 'spec={"charts":"single"}'
expect_eq "tet.glb as one chart refused" "$CODE" 422
expect_eq "tet.glb: why" "$(body_get code)" closed_surface
for f in "$IN/tet.glb" "$IN/tet.gltf"; do
    req POST /v1/jobs -F "mesh=@$f"
    expect_eq "$(basename "$f") accepted by default" "$CODE" 202
    ATLAS_JOBS+=("$(body_get id)|$f")
done

# ../shared/data/meshes: MANIFEST.md classes these as no disk (closed when
# welded, several components apart, or Draco-compressed without its buffer):
# refused as one chart; all but Box-Draco are atlases by default
declare -A REFUSED=(
    [AnimatedMorphSphere-embedded.gltf]=closed_surface
    [BoxTextured-embedded.gltf]=closed_surface
    [BoxTextured.glb]=closed_surface
    [Box-Draco.gltf]=unsupported
)
M="${CM_SHARED_MESHES:-}"
shared=0
if [[ -n "$M" && -d "$M" ]]; then
    for f in "$M"/*.gltf "$M"/*.glb; do
        [[ -f "$f" ]] || continue
        b=$(basename "$f")
        shared=$((shared + 1))
        if [[ -n "${REFUSED[$b]:-}" ]]; then
            req POST /v1/jobs -F "mesh=@$f" -F 'spec={"charts":"single"}'
            expect_eq "$b refused as one chart" "$CODE" 422
            expect_eq "$b: why" "$(body_get code)" "${REFUSED[$b]}"
            req POST /v1/jobs -F "mesh=@$f"
            if [[ "${REFUSED[$b]}" == unsupported ]]; then
                expect_eq "$b refused by default too (unreadable)" "$CODE" 422
                expect_eq "$b: why" "$(body_get code)" unsupported
            else
                expect_eq "$b accepted by default" "$CODE" 202
                ATLAS_JOBS+=("$(body_get id)|$f")
            fi
        else
            submit "$b" "$f" ""
        fi
    done
    note "$shared glTF files from $M (${#REFUSED[@]} refused as one chart at submission, as expected)"
else
    note "../shared/data/meshes not found: the project's own glTF files only"
fi

# ---- results ----------------------------------------------------------------
RESULTS=()   # "result file|input file|mesh|primitive|normalized|flipped"
for row in "${JOBS[@]}"; do
    IFS='|' read -r id file mesh prim norm <<<"$row"
    b=$(basename "$file")
    expect_eq "$b: job $id" "$(wait_final "$id" 600)" succeeded
    req GET "/v1/jobs/$id/stats"
    expect_eq "$b: stats" "$CODE" 200
    if [[ "$(body_get atlas)" != null ]]; then # a disk whose natural map missed the bounds
        note "$b: job $id is an atlas of $(body_get atlas.charts) chart(s)"
        ATLAS_JOBS+=("$id|$file|$mesh|$prim")
        continue
    fi
    flipped=$(body_get quality.flipped_faces)
    req GET "/v1/jobs/$id/result"
    expect_eq "$b: result" "$CODE" 200
    case "$file" in
        *.glb) expect_eq "$b: the result keeps the input's format" "$(header Content-Type)" model/gltf-binary ;;
        *) expect_eq "$b: the result keeps the input's format" "$(header Content-Type)" model/gltf+json ;;
    esac
    for fmt in glb gltf; do
        req GET "/v1/jobs/$id/result?format=$fmt"
        expect_eq "$b: result as $fmt" "$CODE" 200
        out="$OUT/${b%.*}-$id.$fmt"
        cp "$CM_T/body" "$out"
        RESULTS+=("$out|$file|$mesh|$prim|$norm|$flipped")
    done
done
CM_CHECKS=$((CM_CHECKS + 1))
(( ${#RESULTS[@]} >= 8 )) || fail "only ${#RESULTS[@]} one-chart glTF results to check"

# atlases: the closed models, and disks the statistics said are atlases
ATLAS_FILES=()
for row in "${ATLAS_JOBS[@]}"; do
    IFS='|' read -r id file mesh prim <<<"$row"
    b=$(basename "$file")
    expect_eq "$b (atlas): job $id" "$(wait_final "$id" 600)" succeeded
    req GET "/v1/jobs/$id/stats"
    expect_eq "$b (atlas): stats" "$CODE" 200
    cp "$CM_T/body" "$OUT/${b%.*}-$id.json"
    charts=$(body_get atlas.charts)
    CM_CHECKS=$((CM_CHECKS + 1))
    [[ "$charts" =~ ^[0-9]+$ ]] && (( charts >= 1 )) || fail "$b (atlas): atlas.charts is '$charts'"
    expect_eq "$b (atlas): no flipped face" "$(body_get quality.flipped_faces)" 0
    expect_eq "$b (atlas): no overlapping pair" "$(body_get quality.overlapping_pairs)" 0
    req GET "/v1/jobs/$id/result"
    case "$file" in
        *.glb) expect_eq "$b (atlas): the result keeps the input's format" "$(header Content-Type)" model/gltf-binary ;;
        *) expect_eq "$b (atlas): the result keeps the input's format" "$(header Content-Type)" model/gltf+json ;;
    esac
    for fmt in glb gltf; do
        req GET "/v1/jobs/$id/result?format=$fmt"
        expect_eq "$b (atlas): result as $fmt" "$CODE" 200
        out="$OUT/${b%.*}-$id-atlas.$fmt"
        cp "$CM_T/body" "$out"
        ATLAS_FILES+=("$out")
        problems=$(gltf_atlas_check "$out" "$file" "$OUT/${b%.*}-$id.json" "${mesh:-0}" "${prim:-0}")
        check "$b (atlas) as $fmt: split primitive, UVs, origins, orientation (${problems:-ok})" \
            test -z "$problems"
        # three.js reads it: the mapped primitives (the whole scene unless
        # one was chosen) with complete uvs in [0,1]^2, counter-clockwise,
        # everything else as the input had it
        sel=()
        [[ -n "$mesh" ]] && sel=(--mesh "$mesh" --primitive "${prim:-0}")
        rc=0
        "$NODE" "$CLIENTS_DIR/load_three.mjs" --input "$file" --result "$out" --atlas "${sel[@]}" \
            >"$CM_T/three-atlas.txt" 2>&1 || rc=$?
        note "$(grep '^load_three:' "$CM_T/three-atlas.txt" | sed "s|$OUT/||")"
        check "$b (atlas) as $fmt: three.js GLTFLoader loads it with complete UVs ($(grep FAIL "$CM_T/three-atlas.txt" | head -3))" \
            test "$rc" -eq 0
    done
    req GET "/v1/jobs/$id/result?format=obj"
    expect_eq "$b (atlas): result as obj" "$CODE" 200
    cp "$CM_T/body" "$OUT/${b%.*}-$id-atlas.obj"
    rc=0
    report=$(python3 "$SRC/tests/cli/uvcheck.py" "$OUT/${b%.*}-$id-atlas.obj" --require-bounds --max-seam 30) || rc=$?
    note "$b (atlas) as obj: $report"
    expect_eq "$b (atlas) as obj: uvcheck.py --require-bounds ($report)" "$rc" 0
    req GET "/v1/jobs/$id/preview.svg"
    check "$b (atlas): the preview is an SVG" is_svg "$CM_T/body"
done
# the whole scene of rich.glb: every triangle primitive mapped, three.js
# reads complete uvs on each, the LINES primitive and the scene graph as
# they were
expect_eq "rich.glb scene: job" "$(wait_final "$SCENE_JOB" 600)" succeeded
req GET "/v1/jobs/$SCENE_JOB/result"
expect_eq "rich.glb scene: result" "$CODE" 200
cp "$CM_T/body" "$OUT/rich-scene.glb"
ATLAS_FILES+=("$OUT/rich-scene.glb")
rc=0
"$NODE" "$CLIENTS_DIR/load_three.mjs" --input "$IN/rich.glb" --result "$OUT/rich-scene.glb" --atlas \
    >"$CM_T/three-scene.txt" 2>&1 || rc=$?
note "$(grep '^load_three:' "$CM_T/three-scene.txt" | sed "s|$OUT/||")"
check "rich.glb scene: three.js GLTFLoader loads every primitive with complete UVs ($(grep FAIL "$CM_T/three-scene.txt" | head -3))" \
    test "$rc" -eq 0
# negative control: the input itself has no uv on most primitives
"$NODE" "$CLIENTS_DIR/load_three.mjs" --input "$IN/rich.glb" --result "$IN/rich.glb" --atlas >"$CM_T/three-scene-neg.txt" 2>&1 &&
    fail "load_three.mjs --atlas passed the input, which has no new UVs"
CM_CHECKS=$((CM_CHECKS + 1))
(( ${#ATLAS_FILES[@]} >= 4 )) || fail "only ${#ATLAS_FILES[@]} glTF atlas results to check"

# ---- the Khronos glTF validator --------------------------------------------
files=()
for row in "${RESULTS[@]}"; do files+=("${row%%|*}"); done
files+=("${ATLAS_FILES[@]}")
"$NODE" "$CLIENTS_DIR/validate_gltf.mjs" "${files[@]}" >"$CM_T/validator.txt" 2>&1
rc=$?
CM_CHECKS=$((CM_CHECKS + 1))
if (( rc != 0 )); then
    cat "$CM_T/validator.txt" >&2
    fail "the glTF validator found errors (exit $rc)"
fi
grep -E '^  (error|warning)' "$CM_T/validator.txt" | head -n 20
note "$(tail -n 1 "$CM_T/validator.txt")"

# negative control: a result (the sample's, as .gltf) whose new TEXCOORD_0
# accessor runs past its buffer view
python3 - "${files[1]}" "$CM_T/broken.gltf" <<'EOF'
import json, sys
d = json.load(open(sys.argv[1]))
a = d["accessors"][d["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"]]
a["count"] += 1000
json.dump(d, open(sys.argv[2], "w"))
EOF
check "the validator flags a broken result" \
    "$NODE" "$CLIENTS_DIR/validate_gltf.mjs" --expect-errors "$CM_T/broken.gltf" >"$CM_T/validator-neg.txt" 2>&1

# ---- three.js GLTFLoader -----------------------------------------------------
for row in "${RESULTS[@]}"; do
    IFS='|' read -r out file mesh prim norm flipped <<<"$row"
    args=(--input "$file" --result "$out")
    [[ -n "$mesh" ]] && args+=(--mesh "$mesh" --primitive "$prim")
    [[ -n "$norm" ]] && args+=(--normalized)
    [[ "$flipped" =~ ^[0-9]+$ ]] && args+=(--flipped "$flipped")
    CM_CHECKS=$((CM_CHECKS + 1))
    "$NODE" "$CLIENTS_DIR/load_three.mjs" "${args[@]}" >"$CM_T/three.txt" 2>&1 || {
        cat "$CM_T/three.txt" >&2
        fail "three.js GLTFLoader check failed on $(basename "$out") (from $(basename "$file"))"
    }
    grep '^load_three:' "$CM_T/three.txt" | sed "s|$OUT/||"
done
# negative control: the input itself has no UVs on the sample's primitive
CM_CHECKS=$((CM_CHECKS + 1))
"$NODE" "$CLIENTS_DIR/load_three.mjs" --input "$IN/sample.gltf" --result "$IN/sample.gltf" >"$CM_T/three-neg.txt" 2>&1 &&
    fail "load_three.mjs passed a file without TEXCOORD_0"
grep -q "no uv (TEXCOORD_0)" "$CM_T/three-neg.txt" || fail "load_three.mjs failed for another reason: $(cat "$CM_T/three-neg.txt")"

# ---- the OpenAPI document: redocly lint --------------------------------------
redocly() { "$NODE" "$CLIENTS_DIR/node_modules/@redocly/cli/bin/cli.js" "$@"; }
req GET /v1/openapi.json
expect_eq "GET /v1/openapi.json" "$CODE" 200
cp "$CM_T/body" "$CM_T/served-openapi.json"
check "the served document is api/openapi.json, byte for byte" cmp -s "$CM_T/served-openapi.json" "$SRC/api/openapi.json"
for doc in "$SRC/api/openapi.json" "$CM_T/served-openapi.json"; do
    CM_CHECKS=$((CM_CHECKS + 1))
    redocly lint --config "$CLIENTS_DIR/redocly.yaml" --format stylish "$doc" >"$CM_T/lint.txt" 2>&1 || {
        cat "$CM_T/lint.txt" >&2
        fail "redocly lint found errors in $doc"
    }
    note "redocly lint $(basename "$doc"): $(grep -E 'valid|warning|error' "$CM_T/lint.txt" | tail -n 1)"
done
# negative control: a dangling $ref must fail the lint
python3 - "$SRC/api/openapi.json" "$CM_T/broken-openapi.json" <<'EOF'
import json, sys
d = json.load(open(sys.argv[1]))
d["components"]["schemas"].pop("Problem")
json.dump(d, open(sys.argv[2], "w"))
EOF
CM_CHECKS=$((CM_CHECKS + 1))
redocly lint --config "$CLIENTS_DIR/redocly.yaml" "$CM_T/broken-openapi.json" >"$CM_T/lint-neg.txt" 2>&1 &&
    fail "redocly lint passed a document with a dangling \$ref"

stop_daemon TERM
expect_eq "exit status" "$DAEMON_RC" 0
finish
